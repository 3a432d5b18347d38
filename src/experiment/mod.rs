//! The experiments of §6: pre-train π̂, train ψθ in each setting, evaluate every agent, and
//! write the tables and figures.
//!
//! * `main`  — Table 1 (test splits, all agents) and Figure 2 (ψθ's requests per split and over
//!   time, on validation).
//! * `stack` — Table 2 (stack sizes L = 1, 2, 3, validation).
//! * `cost`  — Figure 3 (one cost for Cur, Goal, Sub and Do, varied; validation).
//! * `seeds` — Table 1's learned RL − random and uncooperative − cooperative over ψθ seeds.
//! * `pi_seeds` — `seeds` and dense state − no assistance over π̂ seeds × ψθ seeds.
//! * `cost_seeds` — Figure 3 over ψθ seeds 1–3 (mean ± one standard error).
//!
//! Every stage lives in a run directory named by its configuration ([`crate::train::run`]), so a
//! stage that already finished is loaded instead of retrained, and an interrupted one resumes.
//!
//! By role: `pipeline` (the stages, trained once and reused), `evaluator` (agents on the
//! frozen π̂), `tuning` (baselines tuned on validation), `table1` (Table 1 and Figure 2),
//! `sweeps` (Table 2, Figure 3 and the time limits), `report` (the paper-shaped tables).

mod evaluator;
mod pipeline;
mod report;
mod seeds;
mod sweeps;
mod table1;
mod tuning;

use std::path::{Path, PathBuf};

use crate::atomic::write_atomic;
use crate::config::Preset;
use crate::framework::{Costs, IntentionEnvConfig};
use crate::han::source::WorldSource;

pub use evaluator::{Agent, Evaluator};
pub use pipeline::Pipeline;
pub use report::{paper_shape, paper_table};
pub use seeds::{PI_SEEDS, PSI_SEEDS, mean_se, pi_seeds_experiment, seeds_experiment};
pub use sweeps::{
    COSTS, HORIZONS, cost_experiment, cost_pi_seeds_experiment, cost_seeds_experiment,
    horizon_experiment, stack_experiment,
};
pub use table1::main_experiment;
pub use tuning::{BudgetFit, mean_budgets, tune_budgets};

/// A setting ψθ is trained and evaluated in.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    pub uncooperative: bool,
    /// π̂ fulfils subgoals perfectly.
    pub skyline: bool,
    pub stack_size: usize,
    pub horizon: usize,
    pub costs: Costs,
    /// Seed of ψθ's training alone (critic pre-training and A2C); `None`: the preset's seed.
    /// The world, the datasets, π̂ and the evaluation episodes keep the preset's seed, so ψθ
    /// seeds are compared on the same tasks.
    pub psi_seed: Option<u64>,
}

impl Variant {
    pub fn of(preset: &Preset) -> Self {
        Variant {
            uncooperative: preset.env.uncooperative,
            skyline: false,
            stack_size: preset.env.stack_size,
            horizon: preset.env.horizon,
            costs: preset.env.costs.clone(),
            psi_seed: None,
        }
    }

    /// The seed ψθ's training draws from.
    pub fn train_seed(&self, preset: &Preset) -> u64 {
        self.psi_seed.unwrap_or(preset.seed)
    }

    pub fn env(&self, preset: &Preset) -> IntentionEnvConfig {
        let mut env = preset.env.clone();
        env.uncooperative = self.uncooperative;
        env.stack_size = self.stack_size;
        env.horizon = self.horizon;
        env.costs = self.costs.clone();
        env
    }
}

/// The experiments of §6, by the ψθ variants they train.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Study {
    /// Table 1 and Figure 2.
    Main,
    /// Table 2.
    Stack,
    /// Figure 3.
    Cost,
    /// The time limits.
    Horizon,
    /// Table 1's comparisons over ψθ seeds.
    Seeds,
    /// Figure 3 over ψθ seeds (not part of `all`).
    CostSeeds,
}

impl Study {
    /// The experiment's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Study::Main => "main",
            Study::Stack => "stack",
            Study::Cost => "cost",
            Study::Horizon => "horizon",
            Study::Seeds => "seeds",
            Study::CostSeeds => "cost_seeds",
        }
    }

    /// The ψθ variants this experiment trains, in its order: the one list the experiments
    /// iterate over and `--jobs` trains side by side beforehand.
    pub fn variants(self, preset: &Preset) -> Vec<Variant> {
        let base = Variant::of(preset);
        match self {
            Study::Main => vec![
                base.clone(),
                Variant {
                    uncooperative: true,
                    ..base.clone()
                },
                Variant {
                    skyline: true,
                    ..base
                },
            ],
            Study::Seeds => PSI_SEEDS
                .iter()
                .flat_map(|&s| seeds::seed_variants(preset, s))
                .collect(),
            // Table 2 and Figure 3 over ψθ seeds: every L (cost) with each of PSI_SEEDS.
            Study::Stack | Study::CostSeeds => PSI_SEEDS
                .iter()
                .flat_map(|&seed| {
                    self.sweep(preset).into_iter().map(move |(_, v)| Variant {
                        psi_seed: Some(seed),
                        ..v
                    })
                })
                .collect(),
            _ => self.sweep(preset).into_iter().map(|(_, v)| v).collect(),
        }
    }

    /// A sweep's points: each x value (L, the cost, H) with its variant, in order. Table 1
    /// sweeps nothing: empty for [`Study::Main`].
    pub fn sweep(self, preset: &Preset) -> Vec<(f64, Variant)> {
        let base = Variant::of(preset);
        match self {
            Study::Main | Study::Seeds => Vec::new(),
            Study::CostSeeds => Study::Cost.sweep(preset),
            Study::Stack => (1..=3)
                .map(|l| {
                    let v = Variant {
                        stack_size: l,
                        ..base.clone()
                    };
                    (l as f64, v)
                })
                .collect(),
            Study::Cost => COSTS
                .iter()
                .map(|&c| {
                    let v = Variant {
                        costs: Costs::uniform(c as f32),
                        ..base.clone()
                    };
                    (c, v)
                })
                .collect(),
            Study::Horizon => HORIZONS
                .iter()
                .map(|&h| {
                    let v = Variant {
                        horizon: h,
                        ..base.clone()
                    };
                    (h as f64, v)
                })
                .collect(),
        }
    }
}

pub fn variant_name(v: &Variant) -> String {
    let c = &v.costs;
    let costs = if Costs::uniform(c.cur) == *c {
        format!("cost={}", c.cur)
    } else {
        format!(
            "costs Cur={} Goal={} Sub={} Do={}",
            c.cur, c.goal, c.sub, c.do_
        )
    };
    let mut s = format!("L={} H={} {costs}", v.stack_size, v.horizon);
    if v.uncooperative {
        s.push_str(" uncooperative");
    }
    if v.skyline {
        s.push_str(" skyline");
    }
    if let Some(seed) = v.psi_seed {
        s.push_str(&format!(" ψθ seed {seed}"));
    }
    s
}

/// Where an experiment writes: `results/<preset>[-<world>]/`, on another π̂ seed than the
/// preset's in its `pi_seed<S>/` subfolder.
pub fn results_dir(root: &Path, preset: &Preset, source: &WorldSource) -> PathBuf {
    let home = preset_home(root, preset, source);
    match preset.dagger.seed {
        0 => home,
        s => home.join(format!("pi_seed{s}")),
    }
}

/// Where the finished stages behind an experiment's tables go (and are reused from):
/// `results/<preset>[-<world>]/stages/`, one folder for every π̂ seed (a stage's folder name is
/// the hash of its configuration, π̂'s included).
pub fn stages_dir(root: &Path, preset: &Preset, source: &WorldSource) -> PathBuf {
    preset_home(root, preset, source).join("stages")
}

fn preset_home(root: &Path, preset: &Preset, source: &WorldSource) -> PathBuf {
    match source {
        WorldSource::Procedural => root.join(&preset.name),
        s => root.join(format!("{}-{}", preset.name, s.name())),
    }
}

pub(super) fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    write_atomic(path, |f| f.write_all(text.as_bytes()))
}

pub(super) fn stamp(p: &Pipeline, experiment: &str) -> String {
    format!(
        "# experiment {experiment} · preset {} · world {} · seed {} · backend {}\n{}",
        p.preset.name,
        p.world.source.name(),
        p.preset.seed,
        p.backend.name(),
        p.preset.to_toml()
    )
}
