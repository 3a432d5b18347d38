//! A recorded DAgger iteration (a trace), re-run: the same tensor computation without the rollout.
//!
//! [`super::dagger_loss`] can record, for every step of its rollout, what it fed π̂:
//! the padded state descriptions, the goal descriptions when they were encoded anew, the action
//! candidates, π*'s labels and the episodes that went on. [`trace_loss`] runs exactly those
//! encoder and decoder calls again and returns the same loss, so that the tensor work of one
//! DAgger update can be timed on its own and, from the JSON of [`DaggerTrace`], beside the
//! equivalent PyTorch step (`benches/torch_dagger.py`, run by `cargo bench --bench training`)
//! on identical shapes.

use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use super::step::{carry_over, pi_hat_step, weighted_mean};
use crate::model::{DescBatch, Encoded, ExecutionModel, ExecutionModelConfig};

/// One step of a recorded rollout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DaggerTraceStep {
    /// d^s of every live episode.
    pub state: DescBatch,
    /// d^g of every live episode when encoded anew at this step; `None` reuses the previous
    /// step's encoding, restricted to the episodes it kept.
    pub goal: Option<DescBatch>,
    /// The live episodes' action candidates.
    pub cands: DescBatch,
    /// π*'s candidate index per live episode.
    pub targets: Vec<usize>,
    /// Rows (of this step's live episodes) that go on to the next step.
    pub keep: Vec<usize>,
}

/// Every step of one DAgger iteration, with the model configuration it ran on.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DaggerTrace {
    /// Steps in order.
    pub steps: Vec<DaggerTraceStep>,
}

impl DaggerTrace {
    /// Labelled states (the sum of the steps' live episodes).
    pub fn states(&self) -> usize {
        self.steps.iter().map(|s| s.targets.len()).sum()
    }
}

/// What `benches/torch_dagger.py` needs to build the same π̂ and run the same steps.
#[derive(Clone, Debug, Serialize)]
pub struct TraceFile<'a> {
    /// π̂'s configuration (sizes, dropouts, LayerNorm epsilon).
    pub model: &'a ExecutionModelConfig,
    /// Rows of the fused feature-embedding table (vocabulary + bins).
    pub embedding_rows: usize,
    /// Adam's learning rate.
    pub learning_rate: f64,
    /// The recorded iterations.
    pub iterations: &'a [DaggerTrace],
}

/// The loss of the recorded iteration under `model`: the rollout's own step
/// (`pi_hat_step`, `carry_over`) on the recorded inputs, weighted as the rollout weights it.
pub fn trace_loss(model: &ExecutionModel, trace: &DaggerTrace, device: &Device) -> Tensor<1> {
    let first = trace.steps.first().expect("a trace has at least one step");
    let mut belief = model.initial_belief(first.state.batch);
    let mut enc_goal: Option<Encoded> = None;
    let mut losses = Vec::with_capacity(trace.steps.len());
    let mut weights = Vec::with_capacity(trace.steps.len());
    for (i, step) in trace.steps.iter().enumerate() {
        let live = step.state.batch;
        let (new_belief, eg, loss, _) = pi_hat_step(
            model,
            belief,
            enc_goal.take(),
            (&step.state, step.goal.as_ref(), &step.cands),
            &step.targets,
            device,
        );
        losses.push(loss);
        weights.push(live as f32);
        // The rollout kept the goals' encoding exactly when the next step encodes none.
        let keep_goals = trace.steps.get(i + 1).is_some_and(|n| n.goal.is_none());
        (belief, enc_goal) = carry_over(new_belief, eg, &step.keep, live, keep_goals, device);
    }
    weighted_mean(losses, &weights)
}
