//! Presets: every hyper-parameter of a run, loaded from `experiments/<name>.toml`.
//!
//! `tiny` (CI, minutes), `small` (about an hour on 2 cores) and `paper` (the paper's Tables 3–4)
//! run the same code paths; they differ only in sizes and iteration counts. A preset file may
//! leave out any field (its default is the paper's value) but may not name an unknown one.

use std::path::Path;

use anyhow::{Context, bail};
use burn::config::Config;

use crate::agents::rules::Budgets;
use crate::framework::IntentionEnvConfig;
use crate::han::generator::GeneratorConfig;
use crate::han::tasks::{DatasetConfig, SparseGoal};
use crate::model::{ExecutionModelConfig, IntentionModelConfig};
use crate::train::a2c::A2cConfig;
use crate::train::dagger::DaggerConfig;

/// The presets shipped in `experiments/`, embedded so the binary runs from any directory.
pub const BUILTIN: [(&str, &str); 3] = [
    ("tiny", include_str!("../experiments/tiny.toml")),
    ("small", include_str!("../experiments/small.toml")),
    ("paper", include_str!("../experiments/paper.toml")),
];

/// Table 4's l_max, every preset's.
pub const L_MAX: u32 = 3;

/// Everything a run needs to know.
#[derive(Config, Debug)]
pub struct Preset {
    /// Preset name (tiny, small, paper, or a file's own name).
    pub name: String,
    /// Master seed: world generation, datasets, rollouts and training all derive from it.
    #[config(default = 1)]
    pub seed: u64,
    /// The procedural generator of the embedded default world.
    #[config(default = "GeneratorConfig::new()")]
    pub generator: GeneratorConfig,
    /// House partition and split sizes (appendix Table 3).
    #[config(default = "DatasetConfig::new()")]
    pub data: DatasetConfig,
    /// Intention environment: L, H, costs γ_a, subgoal budget, assistant cooperation.
    #[config(default = "IntentionEnvConfig::new()")]
    pub env: IntentionEnvConfig,
    /// What the sparse d^g₁ of a task request holds (the agent's reading of "find a ⟨object⟩ in
    /// the ⟨room⟩"): `target_and_room` (appendix) or `frequent_objects` (§5 read literally).
    /// π̂'s pre-training does not read it; ψθ's training and every evaluation do.
    #[config(default = "SparseGoal::TargetAndRoom")]
    pub sparse_goal: SparseGoal,
    /// l_max: farthest subgoal along the shortest path, in nodes (Table 4: 3).
    #[config(default = "L_MAX")]
    pub l_max: u32,
    /// Episodes stepped together during evaluation.
    #[config(default = 256)]
    pub eval_batch: usize,
    /// CPU threads of the flex backend's pool; 0 = one per core. It changes speed, not results;
    /// 1 suits stages run side by side.
    #[config(default = 0)]
    pub threads: usize,
    /// Mean counts X_a the random baseline matches (Table 1's learned-RL row until tuned).
    #[config(default = "Budgets::PAPER")]
    pub random_budgets: Budgets,
    /// π̂'s architecture (Table 4: hidden 256, 2 layers, 8 heads, dropout 0.1).
    #[config(default = "ExecutionModelConfig::new()")]
    pub exec_model: ExecutionModelConfig,
    /// DAgger pre-training of π̂ (Table 4: Adam 10⁻⁴, batch 32, 10⁵ iterations, H = 15).
    #[config(default = "DaggerConfig::new()")]
    pub dagger: DaggerConfig,
    /// ψθ / V_φ architecture (Table 4: LSTM hidden 512, 1 layer); `belief_size` must equal
    /// `exec_model.hidden`.
    #[config(default = "IntentionModelConfig::new()")]
    pub intent_model: IntentionModelConfig,
    /// Critic pre-training and A2C (Table 4: Adam 10⁻⁵, batch 32, 5·10³ + 5·10⁴ iterations).
    #[config(default = "A2cConfig::new()")]
    pub a2c: A2cConfig,
}

impl Preset {
    /// Loads a builtin preset by name, or a TOML file by path.
    pub fn load(name_or_path: &str) -> anyhow::Result<Self> {
        if let Some((_, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            return Self::parse(text, &format!("experiments/{name_or_path}.toml"));
        }
        let path = Path::new(name_or_path);
        if path.extension().is_some_and(|e| e == "toml") || path.exists() {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("{}: cannot read preset file", path.display()))?;
            return Self::parse(&text, &path.display().to_string());
        }
        let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
        bail!(
            "unknown preset '{name_or_path}': expected one of {} or a path to a .toml file",
            names.join(", ")
        )
    }

    /// Parses and validates preset TOML; `origin` names the file in errors.
    pub fn parse(text: &str, origin: &str) -> anyhow::Result<Self> {
        let value: toml::Table =
            toml::from_str(text).with_context(|| format!("{origin}: not valid TOML"))?;
        // Every field defaults to the paper's (Table 4) value, so an empty or nameless file would
        // silently mean the full paper run: a preset must say its name.
        anyhow::ensure!(
            value.get("name").is_some_and(|n| n.is_str()),
            "{origin}: no `name = \"...\"` line; a preset names itself (fields it leaves out \
             take the paper's Table 4 values: `name = \"paper\"` alone is the full paper run, \
             hundreds of CPU hours)"
        );
        let reference = toml::Table::try_from(Preset::new("reference".into()))
            .expect("presets serialise to TOML");
        check_keys(&value, &reference, "", origin)?;
        // Fields a preset leaves out take their defaults (burn's Config derive needs them all).
        let mut merged = reference;
        merge(&mut merged, value);
        let preset: Preset = merged
            .try_into()
            .with_context(|| format!("{origin}: a field has the wrong type"))?;
        preset
            .validate()
            .with_context(|| format!("{origin}: invalid value"))?;
        Ok(preset)
    }

    /// The preset with π̂ pre-trained from seed `s` (`dagger.seed`): the preset's own seed is
    /// its own π̂ (`dagger.seed = 0`, the committed stage), any other seed another π̂ sample on
    /// the same world, datasets and evaluation episodes.
    pub fn with_pi_seed(mut self, s: u64) -> anyhow::Result<Self> {
        anyhow::ensure!(
            s >= 1,
            "--pi-seed {s}: π̂ seeds start at 1 (the preset's seed is {}, its own π̂)",
            self.seed
        );
        self.dagger.seed = if s == self.seed { 0 } else { s };
        Ok(self)
    }

    /// The seed π̂ is pre-trained from (`dagger.seed`, else the preset's).
    pub fn pi_seed(&self) -> u64 {
        self.dagger.seed_in(self.seed)
    }

    /// Checks every value that has a valid range.
    pub fn validate(&self) -> anyhow::Result<()> {
        self.env.validate().map_err(|e| e.within("env"))?;
        self.data.validate().map_err(|e| e.within("data"))?;
        crate::han::assistant::HanAssistant::new(self.l_max)?;
        crate::agents::RandomBudgets::new(self.random_budgets)?;
        if self.intent_model.belief_size != self.exec_model.hidden {
            bail!(
                "intent_model.belief_size = {} but exec_model.hidden = {}: ψθ reads π̂'s belief, so they must be equal",
                self.intent_model.belief_size,
                self.exec_model.hidden
            );
        }
        if !self.exec_model.hidden.is_multiple_of(self.exec_model.heads) {
            bail!(
                "exec_model.hidden = {} is not divisible by exec_model.heads = {}",
                self.exec_model.hidden,
                self.exec_model.heads
            );
        }
        for (name, v) in [
            ("dagger.iterations", self.dagger.iterations),
            ("dagger.batch_size", self.dagger.batch_size),
            ("dagger.max_steps", self.dagger.max_steps),
            ("dagger.eval_every", self.dagger.eval_every),
            ("dagger.checkpoint_every", self.dagger.checkpoint_every),
            ("dagger.shards", self.dagger.shards),
            ("a2c.batch_size", self.a2c.batch_size),
            ("a2c.eval_every", self.a2c.eval_every),
            ("a2c.checkpoint_every", self.a2c.checkpoint_every),
            ("a2c.shards", self.a2c.shards),
        ] {
            if v == 0 {
                bail!("{name} = 0: expected ≥ 1");
            }
        }
        let m = &self.exec_model;
        if self.dagger.shards > 1 && (m.attention_dropout > 0.0 || m.hidden_dropout > 0.0) {
            bail!(
                "dagger.shards = {} with exec_model.attention_dropout = {} and hidden_dropout = {}: \
                 shards side by side need π̂ without dropout (expected shards = 1, or both dropouts 0)",
                self.dagger.shards,
                m.attention_dropout,
                m.hidden_dropout
            );
        }
        let w = self.dagger.room_loss_weight;
        if !(w.is_finite() && w >= 0.0) {
            bail!("dagger.room_loss_weight = {w}: expected a finite number ≥ 0");
        }
        if self.a2c.shards > self.a2c.batch_size {
            bail!(
                "a2c.shards = {} with a2c.batch_size = {}: expected at most one shard per episode",
                self.a2c.shards,
                self.a2c.batch_size
            );
        }
        if self.eval_batch == 0 {
            bail!("eval_batch = 0: expected ≥ 1");
        }
        Ok(())
    }

    /// The preset as TOML (recorded beside every result).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("presets serialise to TOML")
    }
}

/// Overwrites `base` with `over`, recursively through tables.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// Rejects keys that the reference table does not have, naming the full dotted key.
fn check_keys(
    value: &toml::Table,
    reference: &toml::Table,
    prefix: &str,
    origin: &str,
) -> anyhow::Result<()> {
    for (k, v) in value {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let Some(r) = reference.get(k) else {
            let known: Vec<&str> = reference.keys().map(String::as_str).collect();
            bail!(
                "{origin}: unknown field '{key}' (known here: {})",
                known.join(", ")
            );
        };
        if let (toml::Value::Table(vt), toml::Value::Table(rt)) = (v, r) {
            check_keys(vt, rt, &key, origin)?;
        }
    }
    Ok(())
}

impl<'a> From<&'a Preset> for crate::han::source::WorldSpec<'a> {
    fn from(p: &'a Preset) -> Self {
        crate::han::source::WorldSpec {
            data: &p.data,
            generator: &p.generator,
            seed: p.seed,
            sparse_goal: p.sparse_goal,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Preset;

    fn err(text: &str) -> String {
        format!("{:#}", Preset::parse(text, "my.toml").unwrap_err())
    }

    #[test]
    fn bad_presets_are_refused_naming_the_file_and_field() {
        let e = err("");
        assert!(e.contains("my.toml") && e.contains("name = "), "{e}");
        assert!(err("seed = 3").contains("no `name"));
        let e = err("name = \"x\"\nhorizn = 3");
        assert!(e.contains("unknown field 'horizn'"), "{e}");
        let e = err("name = \"x\"\n[env]\nhorizon = \"long\"");
        assert!(e.contains("my.toml") && e.contains("wrong type"), "{e}");
        let e = err("name = \"x\"\n[env.costs]\ndo_ = -1.0");
        assert!(e.contains("costs.do_ = -1"), "{e}");
        for (text, want) in [
            (
                "[env]\nstack_size = 0",
                "env.stack_size = 0: expected L ≥ 1",
            ),
            (
                "[data]\nmin_path_nodes = 1",
                "data.min_path_nodes = 1: expected ≥ 2",
            ),
            (
                "[data]\nmax_path_nodes = 3",
                "data.min_path_nodes = 5: expected ≤ max_path_nodes (3)",
            ),
            ("l_max = 0", "l_max = 0: expected l_max ≥ 1"),
            ("[dagger]\nshards = 0", "dagger.shards = 0: expected ≥ 1"),
            ("[a2c]\nshards = 0", "a2c.shards = 0: expected ≥ 1"),
            (
                "[a2c]\nbatch_size = 2\nshards = 3",
                "a2c.shards = 3 with a2c.batch_size = 2",
            ),
            (
                "[dagger]\nshards = 2",
                "dagger.shards = 2 with exec_model.attention_dropout = 0.1",
            ),
            (
                "[random_budgets]\ncur = -2.0",
                "random_budgets.cur = -2: expected a count ≥ 0",
            ),
        ] {
            let e = err(&format!("name = \"x\"\n{text}"));
            assert!(
                e.contains("my.toml: invalid value") && e.contains(want),
                "{e}"
            );
        }
        assert!(Preset::parse("name = \"x\"", "my.toml").is_ok());
    }

    #[test]
    fn one_shard_and_the_preset_seed_keep_the_run_hash_of_before_the_options() {
        let c = crate::train::dagger::DaggerConfig::new();
        assert!(c.stamp().get("shards").is_none());
        assert!(c.stamp().get("iterations").is_some());
        assert_eq!(c.clone().with_shards(2).stamp()["shards"], 2);
        assert!(c.stamp().get("seed").is_none());
        assert_eq!(c.clone().with_seed(2).stamp()["seed"], 2);
        assert_eq!((c.seed_in(7), c.with_seed(2).seed_in(7)), (7, 2));
        let a = crate::train::a2c::A2cConfig::new();
        assert!(a.stamp().get("shards").is_none());
        assert!(a.stamp().get("iterations").is_some());
        assert_eq!(a.with_shards(2).stamp()["shards"], 2);
    }

    #[test]
    fn the_preset_seed_is_its_own_pi_and_other_pi_seeds_write_beside_it() {
        let small = || Preset::load("small").unwrap();
        let own = small().with_pi_seed(1).unwrap();
        assert_eq!((own.dagger.seed, own.pi_seed()), (0, 1));
        assert_eq!(own.dagger.stamp(), small().dagger.stamp());
        let two = small().with_pi_seed(2).unwrap();
        assert_eq!((two.dagger.seed, two.pi_seed()), (2, 2));
        assert!(small().with_pi_seed(0).is_err());
        let src = crate::han::source::WorldSource::Procedural;
        let root = std::path::Path::new("results");
        use crate::experiment::{results_dir, stages_dir};
        assert_eq!(results_dir(root, &own, &src), root.join("small"));
        assert_eq!(results_dir(root, &two, &src), root.join("small/pi_seed2"));
        assert_eq!(stages_dir(root, &two, &src), root.join("small/stages"));
    }
}
