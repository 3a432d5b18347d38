//! Agents that do not learn: the shortest-path oracle π* and a noisy oracle standing in for π̂
//! ([`oracle`]), and the rule-based intention policies of Table 1 ([`rules`]).

pub mod learned;
pub mod oracle;
pub mod rules;
pub mod uncertainty;

pub use oracle::{NoisyOracle, Oracle};
pub use rules::{Budgets, RandomBudgets, RuleAgent, RuleKind};
