//! The agents of Table 1: the trained π̂ and ψθ as framework agents ([`learned`]; the frozen π̂
//! that A2C and the evaluations roll out with, [`exec`]), the
//! shortest-path oracle π* and a noisy oracle standing in for π̂ ([`oracle`]), the rule-based
//! intention policies ([`rules`]) and the uncertainty-based ones ([`uncertainty`]).

pub mod exec;
pub mod learned;
pub mod oracle;
pub mod rules;
pub mod uncertainty;

pub use oracle::{NoisyOracle, Oracle};
pub use rules::{Budgets, FirstIntention, RandomBudgets, RuleAgent, RuleKind};

use learned::Decoding;

/// An agent that `hari eval` and `hari play` run by name: a rule-based intention policy, the
/// budget-matched random baseline, or the trained ψθ with its decoding. The names are Table 1's
/// row names.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum AgentName {
    Rule(RuleKind),
    RandomMatched,
    Learned(Decoding),
}

impl AgentName {
    /// The agents `--agent all` runs (every one that needs no trained ψθ).
    pub const RULES: [AgentName; 5] = [
        AgentName::Rule(RuleKind::NoAssistance),
        AgentName::Rule(RuleKind::DenseGoal),
        AgentName::Rule(RuleKind::DenseState),
        AgentName::Rule(RuleKind::DenseGoalAndState),
        AgentName::RandomMatched,
    ];
    /// The trained ψθ, sampled (Table 1's "learned RL").
    pub const LEARNED_RL: AgentName = AgentName::Learned(Decoding::Sample);

    pub fn name(self) -> &'static str {
        match self {
            AgentName::Rule(k) => k.name(),
            AgentName::RandomMatched => "random_matched",
            AgentName::Learned(Decoding::Sample) => "learned_rl",
            AgentName::Learned(Decoding::Greedy) => "learned_rl_greedy",
        }
    }

    /// ψθ's decoding, for the learned agents.
    pub fn decoding(self) -> Option<Decoding> {
        match self {
            AgentName::Learned(d) => Some(d),
            _ => None,
        }
    }
}

impl std::fmt::Display for AgentName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for AgentName {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let learned = [Decoding::Sample, Decoding::Greedy].map(AgentName::Learned);
        AgentName::RULES
            .into_iter()
            .chain(learned)
            .find(|a| a.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = AgentName::RULES.iter().map(|a| a.name()).collect();
                format!(
                    "unknown agent '{s}': expected one of {}, learned_rl, learned_rl_greedy (the \
                     skyline is `--skyline` with any of them; the uncertainty baselines need \
                     thresholds tuned on validation and run in `hari experiment main`)",
                    names.join(", ")
                )
            })
    }
}
