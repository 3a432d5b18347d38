//! The frozen π̂ as the execution policy of the intention phase: what A2C rolls out with and
//! what the evaluations run ([`Exec`]; optionally the skyline, which fulfils subgoals perfectly).

use crate::agents::learned::{LearnedExec, SharedFeatures, SkylineExec};
use crate::framework::{ExecInput, ExecView, ExecutionPolicy, Rng};
use crate::han::world::World;

/// The frozen π̂ as the execution policy of the intention phase (optionally the skyline).
pub enum Exec {
    Learned(LearnedExec),
    Skyline(SkylineExec<LearnedExec>),
}

impl Exec {
    pub fn new(exec: LearnedExec, skyline: bool) -> Self {
        if skyline {
            Exec::Skyline(SkylineExec::learned(exec))
        } else {
            Exec::Learned(exec)
        }
    }

    /// The frozen π̂ it runs.
    pub fn model(&self) -> &crate::model::ExecutionModel {
        match self {
            Exec::Learned(e) => &e.model,
            Exec::Skyline(s) => &s.inner.model,
        }
    }

    pub fn features(&self) -> SharedFeatures {
        match self {
            Exec::Learned(e) => e.features.clone(),
            Exec::Skyline(s) => s.inner.features.clone(),
        }
    }

    fn as_policy(&mut self) -> &mut dyn ExecutionPolicy<World> {
        match self {
            Exec::Learned(e) => e,
            Exec::Skyline(s) => s,
        }
    }
}

impl ExecutionPolicy<World> for Exec {
    fn reset(&mut self, n: usize) {
        self.as_policy().reset(n)
    }

    fn step(
        &mut self,
        world: &World,
        inputs: &[ExecInput<World>],
        rng: &mut Rng,
        out: &mut [ExecView<u16>],
    ) {
        self.as_policy().step(world, inputs, rng, out)
    }
}
