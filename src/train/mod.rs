//! The trainers of the appendix ("Training Algorithms"): DAgger pre-training of π̂
//! ([`dagger`]), then critic pre-training and advantage actor-critic for ψθ / V_φ ([`a2c`]).
//! [`run`] names run directories by their configuration, writes checkpoints atomically and
//! resumes interrupted stages. [`replay`] re-runs a recorded DAgger iteration's tensor work (for
//! the speed comparison with PyTorch in `cargo bench --bench training`).

pub mod a2c;
pub mod dagger;
pub mod learner;
pub mod replay;
pub mod run;
