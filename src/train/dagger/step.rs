//! π̂'s tensor work in one DAgger step, shared by the rollout and its recorded trace.

use burn::tensor::{Device, Int, Tensor, TensorData};

use crate::model::{DescBatch, Encoded, ExecutionModel, action_cross_entropy_from, argmax_rows};

/// π̂'s tensor work in one DAgger step, the same for the rollout and its [`super::trace`]:
/// d^s encoded, d^g encoded when given (else `carried`, the previous step's encoding), the
/// decoder step, the learner's actions read back, and the step's mean cross-entropy against π*'s
/// `targets`. Returns (b^s_t, the goals' encoding, the loss, the learner's actions).
pub(super) fn pi_hat_step(
    model: &ExecutionModel,
    belief: Tensor<2>,
    carried: Option<Encoded>,
    (state, goal, cands): (&DescBatch, Option<&DescBatch>, &DescBatch),
    targets: &[usize],
    device: &Device,
) -> (Tensor<2>, Encoded, Tensor<1>, Vec<usize>) {
    let enc_s = model.encode(state.to_tensors(device));
    let eg = match goal {
        Some(g) => model.encode(g.to_tensors(device)),
        None => carried.expect("a step that encodes no goals carries the previous step's"),
    };
    let (new_belief, logits) = model.step(belief, &enc_s, &eg, cands.to_tensors(device));
    let learner = argmax_rows(&logits);
    let loss = action_cross_entropy_from(logits, targets, None);
    (new_belief, eg, loss, learner)
}

/// What the next step starts from: the rows `keep` of b^s_t and, when `keep_goals` (no top goal
/// changed), of the goals' encoding; otherwise the next step encodes its goals anew.
pub(super) fn carry_over(
    belief: Tensor<2>,
    goals: Encoded,
    keep: &[usize],
    live: usize,
    keep_goals: bool,
    device: &Device,
) -> (Tensor<2>, Option<Encoded>) {
    let goals = (keep_goals && !keep.is_empty()).then(|| {
        if keep.len() < live {
            goals.select(keep)
        } else {
            goals
        }
    });
    (keep_rows(belief, keep, live, device), goals)
}

/// The rows `keep` of the belief (all of it when every episode goes on or none does).
fn keep_rows(belief: Tensor<2>, keep: &[usize], live: usize, device: &Device) -> Tensor<2> {
    if keep.len() < live && !keep.is_empty() {
        let idx = Tensor::<1, Int>::from_data(
            TensorData::new(
                keep.iter().map(|&k| k as i64).collect::<Vec<_>>(),
                [keep.len()],
            ),
            device,
        );
        belief.select(0, idx)
    } else {
        belief
    }
}

/// The mean cross-entropy over the batch's labelled states: the steps' means weighted by their
/// live episodes.
pub(super) fn weighted_mean(losses: Vec<Tensor<1>>, weights: &[f32]) -> Tensor<1> {
    let total: f32 = weights.iter().sum();
    losses
        .into_iter()
        .zip(weights)
        .map(|(l, &w)| l.mul_scalar(w / total))
        .reduce(|a, c| a + c)
        .expect("at least one step")
}
