//! The command line's closed sets of choices, typed, so that `--help` and every error list them.

use clap::ValueEnum;
use clap::builder::PossibleValue;

use crate::han::tasks::Split;

/// The name clap shows for a choice.
pub fn name<T: ValueEnum>(v: &T) -> String {
    v.to_possible_value()
        .map(|p| p.get_name().to_string())
        .unwrap_or_default()
}

/// `hari experiment NAME`.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExperimentName {
    /// Table 1 and Figure 2.
    Main,
    /// Table 2 (goal-stack sizes L = 1, 2, 3).
    #[value(alias = "stack_size")]
    Stack,
    /// Figure 3 (one cost for every request).
    #[value(alias = "cost_sweep")]
    Cost,
    /// The time limits H = 10, 20, 30.
    Horizon,
    /// Table 1's comparisons (learned RL − random, uncooperative − cooperative) over ψθ seeds
    /// 1–3, each seed with its own tuned random baseline.
    Seeds,
    /// `seeds` on π̂ seeds 1–3 (π̂ pre-trained from each; 1 is the preset's): Table 1's
    /// comparisons and dense state − no assistance over π̂ × ψθ seeds. Not part of `all`.
    #[value(name = "pi_seeds", alias = "pi-seeds")]
    PiSeeds,
    /// Figure 3 (`cost`) with ψθ seeds 1–3: mean success and counts ± one standard error over
    /// seeds. Not part of `all`.
    #[value(name = "cost_seeds", alias = "cost-seeds")]
    CostSeeds,
    /// `cost_seeds` on π̂ seeds 1–3: Figure 3 and learned RL − random at every cost over π̂ × ψθ
    /// seeds. Not part of `all`.
    #[value(name = "cost_pi_seeds", alias = "cost-pi-seeds")]
    CostPiSeeds,
    /// main, stack, cost, horizon and seeds (not pi_seeds, cost_seeds or cost_pi_seeds).
    All,
}

/// Which assistant answers requests (Table 1's uncooperative row answers a random request).
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum AssistantKind {
    Cooperative,
    Uncooperative,
}

/// Where houses come from.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum WorldKind {
    /// Our generator, deterministic by seed (no download).
    Procedural,
    /// Matterport3D `.house` files (`--mp3d-dir`).
    Mp3d,
    /// The public Matterport3D-derived files (`--mp3d-dir`).
    #[value(name = "mp3d-public")]
    Mp3dPublic,
}

/// A description's view: of the agent's viewpoint (d^s, 5 m) or of a goal (d^g, 3 m).
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    State,
    Goal,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Density {
    Dense,
    Sparse,
}

/// burn backend (wgpu / cuda only in a build with that cargo feature; the error says so).
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    Flex,
    Ndarray,
    Wgpu,
    Cuda,
}

impl Backend {
    pub fn kind(self) -> anyhow::Result<crate::model::BackendKind> {
        Ok(name(&self).parse()?)
    }
}

/// `hari eval --split`: the test or validation splits, all six, or one by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SplitChoice {
    Test,
    Val,
    All,
    One(Split),
}

impl SplitChoice {
    const VARIANTS: [SplitChoice; 12] = [
        SplitChoice::Test,
        SplitChoice::Val,
        SplitChoice::All,
        SplitChoice::One(Split::Pretrain),
        SplitChoice::One(Split::PretrainVal),
        SplitChoice::One(Split::Train),
        SplitChoice::One(Split::ValUnseenStr),
        SplitChoice::One(Split::ValUnseenObj),
        SplitChoice::One(Split::ValUnseenEnv),
        SplitChoice::One(Split::TestUnseenStr),
        SplitChoice::One(Split::TestUnseenObj),
        SplitChoice::One(Split::TestUnseenEnv),
    ];

    pub fn splits(self) -> Vec<Split> {
        match self {
            SplitChoice::Test => Split::TEST.to_vec(),
            SplitChoice::Val => Split::VAL.to_vec(),
            SplitChoice::All => Split::VAL.iter().chain(&Split::TEST).copied().collect(),
            SplitChoice::One(s) => vec![s],
        }
    }
}

impl ValueEnum for SplitChoice {
    fn value_variants<'a>() -> &'a [Self] {
        &Self::VARIANTS
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(match self {
            SplitChoice::Test => "test",
            SplitChoice::Val => "val",
            SplitChoice::All => "all",
            SplitChoice::One(s) => s.name(),
        }))
    }
}

/// `--exec`: the pre-trained π̂ (`learned`), the shortest-path oracle, or `noisy:p` (the optimal
/// move with probability p).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ExecChoice {
    Learned,
    Oracle,
    /// The optimal move with probability p ∈ [0, 1].
    Noisy(f32),
}

impl ExecChoice {
    pub fn is_learned(self) -> bool {
        self == ExecChoice::Learned
    }
}

impl std::fmt::Display for ExecChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExecChoice::Learned => f.write_str("learned"),
            ExecChoice::Oracle => f.write_str("oracle"),
            ExecChoice::Noisy(p) => write!(f, "noisy:{p}"),
        }
    }
}

impl std::str::FromStr for ExecChoice {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let noisy = s
            .strip_prefix("noisy:")
            .and_then(|p| p.parse::<f32>().ok())
            .filter(|p| (0.0..=1.0).contains(p));
        match (s, noisy) {
            ("learned", _) => Ok(ExecChoice::Learned),
            ("oracle", _) => Ok(ExecChoice::Oracle),
            (_, Some(p)) => Ok(ExecChoice::Noisy(p)),
            _ => Err(format!(
                "'{s}': expected learned, oracle or noisy:p with p a number in [0, 1]"
            )),
        }
    }
}

/// `hari eval --agent`: one agent by name, or `all` (the rule-based agents and the random
/// baseline).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AgentArg {
    All,
    One(crate::agents::AgentName),
}

impl std::str::FromStr for AgentArg {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "all" => Ok(AgentArg::All),
            _ => s
                .parse()
                .map(AgentArg::One)
                .map_err(|e| format!("{e}, or all")),
        }
    }
}

impl std::fmt::Display for AgentArg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AgentArg::All => f.write_str("all"),
            AgentArg::One(name) => write!(f, "{name}"),
        }
    }
}
