//! The trainers of the appendix ("Training Algorithms"): DAgger pre-training of π̂
//! ([`dagger`]), then critic pre-training and advantage actor-critic for ψθ / V_φ ([`a2c`]).
//! [`stage`] runs either on burn-train's learner (checkpoints, `metrics.csv`, progress,
//! interruption; [`learner`] holds burn-train's side of it); [`run`] names run directories by
//! their configuration and resumes interrupted stages. [`collective`] holds the ranks of a
//! data-parallel run (DAgger's shards as MPI processes) and sums their gradients.
//! [`dagger::trace`] re-runs a recorded DAgger iteration's tensor work (for the speed comparison
//! with PyTorch in `cargo bench --bench training`).

pub mod a2c;
pub mod collective;
pub mod dagger;
pub mod learner;
pub mod run;
pub mod stage;
