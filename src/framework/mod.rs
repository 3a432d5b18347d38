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
pub use goal_stack::{GoalEntry, GoalStack};
pub use intention_env::{
    EpisodeEnd, Intention, IntentionEnvConfig, IntentionEpisode, Mask, StepOutcome,
};
pub use pomdp::{Assistant, ExecInput, ExecView, ExecutionEnv, ExecutionPolicy, Rng, Task};
pub use rollout::{EpisodeResult, IntentionObs, IntentionPolicy, Rollout, StepRecord};
