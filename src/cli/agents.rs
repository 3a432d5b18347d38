//! The agents the command line runs by name, and the world, datasets and trained models a
//! command needs, built once.

use anyhow::bail;
use burn::tensor::Device;

use super::choices::ExecChoice;
use super::{RunArgs, WorldArgs, pipeline};
use crate::agents::exec::Exec;
use crate::agents::learned::{Decoding, LearnedExec, LearnedIntention, SkylineExec};
use crate::agents::{AgentName, NoisyOracle, Oracle, RandomBudgets, RuleAgent};
use crate::config::Preset;
use crate::experiment::Variant;
use crate::framework::{ExecutionPolicy, IntentionPolicy};
use crate::han::source::{WorldSource, datasets, load_world};
use crate::han::tasks::Dataset;
use crate::han::world::World;
use crate::model::{ExecutionModel, IntentionActor};

/// A privileged executor: `oracle` or `noisy:p` (π̂ is loaded by [`load`], not here).
pub fn parse_exec(exec: ExecChoice) -> anyhow::Result<Box<dyn ExecutionPolicy<World>>> {
    Ok(match exec {
        ExecChoice::Oracle => Box::new(Oracle),
        ExecChoice::Noisy(p) => Box::new(NoisyOracle::new(p)?),
        ExecChoice::Learned => bail!("--exec learned is π̂, not a privileged executor"),
    })
}

/// A ψ that needs no training, by name.
pub fn make_agent(name: AgentName, preset: &Preset) -> anyhow::Result<Box<dyn IntentionPolicy>> {
    Ok(match name {
        AgentName::Rule(kind) => Box::new(RuleAgent { kind }),
        AgentName::RandomMatched => Box::new(RandomBudgets::new(preset.random_budgets)?),
        AgentName::Learned(_) => bail!("{name} is the trained ψθ: it is loaded with π̂"),
    })
}

/// The trained models a command runs.
pub struct Learned {
    pub model: ExecutionModel,
    pub device: Device,
    /// ψθ of the variant, when the command asked for it.
    pub actor: Option<IntentionActor>,
}

/// A command's world and datasets, with the trained models when its executor is `learned`.
pub struct Loaded {
    pub world: World,
    pub source: WorldSource,
    pub datasets: Vec<Dataset>,
    pub learned: Option<Learned>,
}

/// Builds the world once: from the pipeline that loads (or trains) π̂ — and ψθ of `psi`, when
/// given — for `exec = learned`, else directly.
pub fn load(
    world: &WorldArgs,
    run: &RunArgs,
    preset: &Preset,
    exec: ExecChoice,
    psi: Option<&Variant>,
) -> anyhow::Result<Loaded> {
    let source = world.source()?;
    if !exec.is_learned() {
        if psi.is_some() {
            bail!(
                "ψθ reads the trained π̂'s outputs, so it needs --exec learned (got --exec {exec})"
            );
        }
        parse_exec(exec)?;
        let w = load_world(preset, &source)?;
        let datasets = datasets(preset, &w)?;
        return Ok(Loaded {
            world: w.world,
            source,
            datasets,
            learned: None,
        });
    }
    let p = pipeline(world, run, preset.clone())?;
    let model = p.pretrained()?;
    let actor = psi.map(|v| p.trained(&model, v)).transpose()?;
    Ok(Loaded {
        learned: Some(Learned {
            model,
            device: p.backend.device(),
            actor,
        }),
        world: p.world.world,
        source,
        datasets: p.datasets,
    })
}

impl Learned {
    /// π̂ as an executor (the skyline's when `skyline`), sharing its outputs with ψθ.
    pub fn exec(&self, preset: &Preset, skyline: bool) -> Exec {
        Exec::new(
            LearnedExec::new(
                self.model.clone(),
                self.device.clone(),
                preset.intent_model.top_k,
            )
            .with_stack_context(preset.intent_model.stack_context),
            skyline,
        )
    }

    /// ψθ reading `exec`'s outputs.
    pub fn policy(&self, exec: &Exec, decoding: Decoding) -> Option<LearnedIntention> {
        let actor = self.actor.as_ref()?;
        Some(LearnedIntention::new(
            actor.clone(),
            self.device.clone(),
            exec.features(),
            decoding,
        ))
    }
}

/// A privileged executor by name, wrapped as the skyline's when `skyline`.
pub fn privileged_exec(
    exec: ExecChoice,
    skyline: bool,
) -> anyhow::Result<Box<dyn ExecutionPolicy<World>>> {
    Ok(if skyline {
        Box::new(SkylineExec::new(parse_exec(exec)?))
    } else {
        parse_exec(exec)?
    })
}
