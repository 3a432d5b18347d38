//! HARI itself (§2–§4), generic over the execution POMDP: nothing here knows about houses.
//!
//! - [`pomdp`]: the execution environment, execution policy π̂ and assistant (ρ_A, ω_A) traits.
//! - [`goal_stack`]: the goal stack of §4.2.
//! - [`intention_env`]: the intention environment of §4.1 and §4.3.
//! - [`cost`]: the cost function and reward shaping of §4.4.
//! - [`rollout`]: batched episodes and the intention-policy trait ψθ.

pub mod cost;
pub mod goal_stack;
pub mod intention_env;
pub mod pomdp;
pub mod rollout;

pub use cost::Costs;

/// A setting outside its valid range: every validator's error, naming the field (with its
/// section, e.g. `env.costs.do_`), the value and what is expected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field} = {value}: expected {expected}")]
pub struct InvalidValue {
    pub field: String,
    pub value: String,
    pub expected: String,
}

impl InvalidValue {
    pub fn new(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        InvalidValue {
            field: field.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// The same error for the field inside section `parent` (`parent.field`).
    pub fn within(mut self, parent: &str) -> Self {
        self.field = format!("{parent}.{}", self.field);
        self
    }
}
pub use goal_stack::{GoalEntry, GoalStack};
pub use intention_env::{
    BeliefAdvance, EmptySubgoal, EpisodeEnd, HorizonEnd, Intention, IntentionEnvConfig,
    IntentionEpisode, Mask, PrevIntention, StepOutcome, SubgoalSteps, UncooperativeDraw,
};
pub use pomdp::{Assistant, ExecInput, ExecView, ExecutionEnv, ExecutionPolicy, Rng, Task};
pub use rollout::{EpisodeResult, IntentionObs, IntentionPolicy, Rollout, StepRecord};
