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
