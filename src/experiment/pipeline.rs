//! The stages of an experiment: π̂ pre-trained and ψθ trained per variant, each in a run
//! directory named by its configuration, loaded when it finished (here or in the committed
//! stages) instead of retrained.

use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::agents::exec::Exec;
use crate::agents::learned::LearnedExec;
use crate::config::Preset;
use crate::framework::{IntentionEnvConfig, Task};
use crate::han::assistant::HanAssistant;
use crate::han::source::{LoadedWorld, WorldSource, datasets, load_world};
use crate::han::tasks::{Dataset, HanTask, Split};
use crate::han::world::World;
use crate::model::{BackendKind, ExecutionModel, IntentionActor};
use crate::train::a2c::{TrainSpec, train};
use crate::train::dagger::{DaggerConfig, DaggerProblem, PretrainSpec, continues, pretrain};
use crate::train::run::RunDir;

use super::{Variant, variant_name};

/// A world, its datasets and where runs go.
pub struct Pipeline {
    pub preset: Preset,
    pub world: LoadedWorld,
    pub datasets: Vec<Dataset>,
    pub runs: PathBuf,
    pub backend: BackendKind,
    pub quiet: bool,
    /// Trainers show burn-train's live dashboard (`--tui`).
    pub tui: bool,
    /// Finished stages to reuse before training anything (committed results ship theirs in
    /// `results/<preset>/stages/`); `None` trains whatever `runs` lacks.
    pub stages: Option<PathBuf>,
    /// Refuse to train: every stage must already be finished in `runs` or `stages` (CI's
    /// regression check re-evaluates committed stages and must never retrain one silently).
    pub reuse_only: bool,
    /// The ranks π̂'s pre-training and ψθ's A2C share their updates with (`mpirun`; one
    /// process: `Single`).
    pub collective: std::sync::Arc<dyn crate::train::collective::Collective>,
    /// Every stage directory this pipeline opened, for [`Pipeline::export_stages`].
    used: std::sync::Mutex<Vec<RunDir>>,
    /// The evaluations run so far, reused by the experiments that follow.
    pub memo: super::evaluator::Memo,
}

impl Pipeline {
    pub fn new(
        preset: Preset,
        source: &WorldSource,
        runs: PathBuf,
        backend: BackendKind,
        quiet: bool,
    ) -> anyhow::Result<Self> {
        let world = load_world(&preset, source)?;
        let datasets = datasets(&preset, &world)?;
        Ok(Pipeline {
            preset,
            world,
            datasets,
            runs,
            backend,
            quiet,
            tui: false,
            stages: None,
            reuse_only: false,
            collective: std::sync::Arc::new(crate::train::collective::Single),
            used: Default::default(),
            memo: Default::default(),
        })
    }

    /// Opens the run directory of a stage, filled from [`Pipeline::stages`] when that holds it
    /// finished.
    fn stage_dir(&self, stage: &str, cfg: serde_json::Value) -> anyhow::Result<RunDir> {
        let dir = RunDir::open(&self.runs, stage, &self.preset.name, cfg)?;
        if let Some(stages) = &self.stages
            && dir.seed_from(stages)?
            && !self.quiet
        {
            eprintln!(
                "reusing the committed stage {}",
                stages.join(dir.path.file_name().unwrap()).display()
            );
        }
        if self.reuse_only && !dir.progress()?.done {
            anyhow::bail!(
                "--reuse-only: the {stage} stage {} is not finished in {} nor in {} (its config: {})",
                dir.path.file_name().unwrap().to_string_lossy(),
                self.runs.display(),
                self.stages
                    .as_ref()
                    .map_or("(no --stages)".into(), |s| s.display().to_string()),
                dir.file("config.json").display()
            );
        }
        let mut used = self.used.lock().unwrap_or_else(|e| e.into_inner());
        if !used.iter().any(|d| d.path == dir.path) {
            used.push(dir.clone());
        }
        Ok(dir)
    }

    /// Copies every finished stage this pipeline used to `out` (what `stages` reads back).
    pub fn export_stages(&self, out: &Path) -> anyhow::Result<()> {
        for d in self.used.lock().unwrap_or_else(|e| e.into_inner()).iter() {
            if d.progress()?.done {
                d.export_to(out)?;
            }
        }
        Ok(())
    }

    pub fn dataset(&self, s: Split) -> &Dataset {
        self.datasets
            .iter()
            .find(|d| d.header.split == s)
            .expect("all nine splits are built")
    }

    fn resolved(&self, s: Split) -> anyhow::Result<Vec<(u16, &HanTask)>> {
        let w = &self.world.world;
        self.dataset(s)
            .tasks
            .iter()
            .map(|t| {
                Ok((
                    w.house_index(&t.house).with_context(|| {
                        format!("task {} names unknown house {}", t.id, t.house)
                    })?,
                    t,
                ))
            })
            .collect()
    }

    pub fn tasks(&self, s: Split) -> anyhow::Result<Vec<Task<World>>> {
        self.dataset(s).framework_tasks(&self.world.world)
    }

    fn exec_config(&self) -> crate::model::ExecutionModelConfig {
        let mut c = self.preset.exec_model.clone();
        if c.vocab_size == 0 {
            c.vocab_size = self.world.world.tokens.len();
        }
        c
    }

    /// The run directory of π̂'s pre-training.
    pub fn pretrain_dir(&self) -> anyhow::Result<RunDir> {
        let mut cfg = serde_json::json!({
            "stage": "pretrain",
            "semantics": crate::train::dagger::PRETRAIN_SEMANTICS,
            "world": self.world.stamp,
            "data": self.preset.data,
            "exec_model": self.exec_config(),
            "dagger": self.preset.dagger.stamp(),
            "seed": self.preset.seed,
            "backend": self.backend.name(),
        });
        // Sub events push the assistant's subgoal (l_max) with its Do budget (the budget
        // factor): a π̂ pre-trained with others is another π̂. Named only where they differ from
        // the values every committed π̂ was trained with, so that no committed stage is renamed.
        let d = &self.preset.dagger;
        let factor = self.preset.env.subgoal_budget_factor;
        let events = d.event_prob > 0.0 && d.max_events > 0;
        if events
            && (self.preset.l_max != crate::config::L_MAX
                || factor != IntentionEnvConfig::new().subgoal_budget_factor)
        {
            cfg["subgoal_events"] = serde_json::json!({
                "l_max": self.preset.l_max,
                "subgoal_budget_factor": factor,
            });
        }
        self.stage_dir("pretrain", cfg)
    }

    /// π̂, pre-trained with DAgger (or loaded when that stage finished before).
    pub fn pretrained(&self) -> anyhow::Result<ExecutionModel> {
        let dir = self.pretrain_dir()?;
        let spec = PretrainSpec {
            world: &self.world.world,
            assistant: HanAssistant::new(self.preset.l_max)?,
            env: self.preset.env.clone(),
            train: self.resolved(Split::Pretrain)?,
            val: self.resolved(Split::PretrainVal)?,
            model: self.exec_config(),
            dagger: self.preset.dagger.clone(),
            seed: self.preset.pi_seed(),
            device: self.backend.device(),
            top_k: self.preset.intent_model.top_k,
            quiet: self.quiet,
            stop_after: None,
            tui: self.tui,
            interrupter: None,
            collective: self.collective.clone(),
        };
        if !self.quiet {
            eprintln!("π̂ (trained here unless finished): {}", dir.path.display());
        }
        // A shorter π̂ of this configuration in `runs` is this one's first iterations: start
        // from its last checkpoint (rank 0 copies it, the others wait to read it).
        if self.collective.rank() == 0 {
            let every = self.preset.dagger.eval_every;
            let usable = |c: &serde_json::Value, it: usize| {
                continues(c, &dir.config) && it.is_multiple_of(every)
            };
            if let Some((from, it)) = dir.continue_from(&self.runs, "pretrain", usable)?
                && !self.quiet
            {
                eprintln!(
                    "π̂ continues {} from its iteration {it} (the same configuration and β \
                     schedule, fewer iterations)",
                    from.display()
                );
            }
        }
        self.collective.barrier();
        pretrain(&spec, &dir)
    }

    /// What a DAgger rollout reads in this pipeline's world and intention environment, with
    /// `cfg`, `assistant` and the autodiff `device` (benchmarks and tests call DAgger's
    /// functions directly).
    pub fn dagger_problem<'a>(
        &'a self,
        cfg: &'a DaggerConfig,
        assistant: &'a HanAssistant,
        device: &'a burn::tensor::Device,
    ) -> DaggerProblem<'a> {
        DaggerProblem {
            cfg,
            world: &self.world.world,
            assistant,
            env: &self.preset.env,
            device,
        }
    }

    pub fn learned_exec(&self, model: &ExecutionModel) -> LearnedExec {
        LearnedExec::new(
            model.clone(),
            self.backend.device(),
            self.preset.intent_model.top_k,
        )
        .with_stack_context(self.preset.intent_model.stack_context)
    }

    /// The run directory of ψθ's training in `v`.
    pub fn train_dir(&self, v: &Variant) -> anyhow::Result<RunDir> {
        let pre = self.pretrain_dir()?;
        let env = v.env(&self.preset);
        let cfg = serde_json::json!({
            "stage": "train",
            "pretrain": pre.path.file_name().map(|s| s.to_string_lossy().to_string()),
            "env": env.stamp(),
            "l_max": self.preset.l_max,
            "sparse_goal": self.preset.sparse_goal,
            "skyline": v.skyline,
            "semantics": crate::agents::learned::TRAINING_SEMANTICS,
            "intent_model": self.preset.intent_model,
            "a2c": self.preset.a2c.stamp(),
            "seed": v.train_seed(&self.preset),
            "backend": self.backend.name(),
        });
        self.stage_dir("train", cfg)
    }

    /// What ψθ's training in `v` reads: this pipeline's world, splits, preset and ranks
    /// (benchmarks change a field or two).
    pub fn train_spec(&self, v: &Variant) -> anyhow::Result<TrainSpec<'_>> {
        Ok(TrainSpec {
            world: &self.world.world,
            assistant: HanAssistant::new(self.preset.l_max)?,
            env: v.env(&self.preset),
            train: self.tasks(Split::Train)?,
            val: Split::VAL
                .iter()
                .map(|&s| Ok((s, self.tasks(s)?)))
                .collect::<anyhow::Result<_>>()?,
            model: self.preset.intent_model.clone(),
            a2c: self.preset.a2c.clone(),
            skyline: v.skyline,
            seed: v.train_seed(&self.preset),
            device: self.backend.device(),
            quiet: self.quiet,
            stop_after: None,
            tui: self.tui,
            interrupter: None,
            collective: self.collective.clone(),
        })
    }

    /// ψθ trained in `v` (or loaded).
    pub fn trained(
        &self,
        exec_model: &ExecutionModel,
        v: &Variant,
    ) -> anyhow::Result<IntentionActor> {
        let dir = self.train_dir(v)?;
        if !self.quiet {
            eprintln!(
                "ψθ, {} (trained here unless finished): {}",
                variant_name(v),
                dir.path.display()
            );
        }
        let spec = self.train_spec(v)?;
        train(
            &spec,
            &|| Exec::new(self.learned_exec(exec_model), v.skyline),
            &dir,
        )
    }
}
