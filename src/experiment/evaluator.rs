//! Agents evaluated on the frozen π̂, one executor per kind for a whole experiment.

use crate::agents::exec::Exec;
use crate::agents::learned::{Decoding, LearnedIntention};
use crate::eval::{EvalRow, run_agent};
use crate::framework::{EpisodeResult, IntentionPolicy};
use crate::han::assistant::HanAssistant;
use crate::han::tasks::Split;
use crate::han::world::World;
use crate::model::{ExecutionModel, IntentionActor};

use super::Variant;
use super::pipeline::Pipeline;

/// An intention policy to evaluate: a ready-made one, or the learned ψθ with its decoding, which
/// reads π̂'s shared outputs and is therefore built per run.
pub enum Agent<'a> {
    Policy(Box<dyn IntentionPolicy>),
    Learned(&'a IntentionActor, Decoding),
}

/// Runs agents on the frozen π̂. It keeps one π̂ executor per kind (plain and skyline) for all
/// its runs, so each description is encoded once per experiment, not once per (agent, split).
pub struct Evaluator<'p> {
    pub p: &'p Pipeline,
    plain: Exec,
    skyline: Exec,
}

impl<'p> Evaluator<'p> {
    pub fn new(p: &'p Pipeline, exec_model: &ExecutionModel) -> Self {
        Evaluator {
            p,
            plain: Exec::new(p.learned_exec(exec_model), false),
            skyline: Exec::new(p.learned_exec(exec_model), true),
        }
    }

    /// Runs `agent` on split `s` in variant `v`.
    pub fn run(
        &mut self,
        v: &Variant,
        s: Split,
        agent: Agent,
        record: bool,
    ) -> anyhow::Result<Vec<EpisodeResult<World>>> {
        let p = self.p;
        let env = v.env(&p.preset);
        let assistant = HanAssistant::new(p.preset.l_max)?;
        let tasks = p.tasks(s)?;
        let exec = if v.skyline {
            &mut self.skyline
        } else {
            &mut self.plain
        };
        let mut psi: Box<dyn IntentionPolicy> = match agent {
            Agent::Policy(psi) => psi,
            Agent::Learned(actor, decoding) => Box::new(LearnedIntention::new(
                actor.clone(),
                p.backend.device(),
                exec.features(),
                decoding,
            )),
        };
        let mut rng = crate::eval::split_rng(p.preset.seed, s);
        Ok(run_agent(
            &p.world.world,
            &assistant,
            &env,
            &tasks,
            exec,
            &mut *psi,
            &mut rng,
            p.preset.eval_batch,
            record,
        ))
    }

    /// [`Evaluator::run`] aggregated into one table row named `name`.
    pub fn row(
        &mut self,
        name: &str,
        v: &Variant,
        s: Split,
        agent: Agent,
    ) -> anyhow::Result<EvalRow> {
        Ok(EvalRow::from_results(
            name,
            s,
            &self.run(v, s, agent, false)?,
        ))
    }
}
