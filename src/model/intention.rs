//! Intention policy ψθ (actor) and critic V_φ (appendix "Model Architecture"): LSTMs stepped one
//! time step at a time for a batch of episodes.
//!
//! Input at step t: π̂'s belief b^s_t, a fixed-size view of π̂'s action distribution p_t
//! ([`prob_summary`]: the `top_k` largest probabilities, sorted, zero-padded, then the entropy
//! and the probability of a_done — the one entry of p_t whose identity is the same at every
//! viewpoint, so ψθ can tell when π̂ believes it has arrived),
//! and a learned embedding of the previous intention ā_{t−1} (5 intentions + [`START`]).
//! The actor maps the top LSTM output to logits over {Cur, Goal, Sub, Do, Done}; the critic to a
//! scalar. Legality masks are applied by [`masked_logits`] & co., never inside the modules.

use burn::config::Config;
use burn::module::Module;
use burn::nn::{Embedding, EmbeddingConfig, Linear, LinearConfig, LstmState};
use burn::tensor::activation::{log_softmax, sigmoid, softmax};
use burn::tensor::{Bool, Device, Int, Tensor, TensorData, s};
use rand::Rng;

use super::execution::NEG_LOGIT;

use crate::framework::Intention;

/// Entries of the optional stack context at the end of a feature row: |G_t| − 1, then a
/// one-hot of the top goal's d^g kind (the request's sparse one, a dense one, a next action).
pub const STACK_CONTEXT: usize = 4;

/// Number of intentions (the framework's |Ā|; the model's columns follow [`Intention::index`]).
pub const N_INTENTIONS: usize = Intention::COUNT;
/// Column of Cur (ask for a description of the current state).
pub const CUR: usize = Intention::Cur as usize;
/// Column of Goal (ask for a description of the goal).
pub const GOAL: usize = Intention::Goal as usize;
/// Column of Sub (ask for a subgoal).
pub const SUB: usize = Intention::Sub as usize;
/// Column of Do (let π̂ move).
pub const DO: usize = Intention::Do as usize;
/// Column of Done (pop the goal stack).
pub const DONE: usize = Intention::Done as usize;
/// "Previous intention" id at t = 1.
pub const START: usize = N_INTENTIONS;

/// Configuration of [`IntentionActor`] and [`IntentionCritic`]; defaults are Table 4.
#[derive(Config, Debug)]
pub struct IntentionModelConfig {
    /// Size of π̂'s belief b^s_t (π̂'s hidden size, Table 4: 256).
    #[config(default = 256)]
    pub belief_size: usize,
    /// Number of sorted top probabilities of p_t fed in (zero-padded when fewer candidates).
    #[config(default = 8)]
    pub top_k: usize,
    /// Size of the embedding of the previous intention.
    #[config(default = 32)]
    pub intention_embed: usize,
    /// LSTM hidden size (Table 4: 512).
    #[config(default = 512)]
    pub hidden: usize,
    /// Number of stacked LSTM layers (Table 4: 1).
    #[config(default = 1)]
    pub layers: usize,
    /// Number of intentions (Cur, Goal, Sub, Do, Done).
    #[config(default = 5)]
    pub n_intentions: usize,
    /// Also feed the stack context: |G_t| − 1 and the kind of the top goal's d^g (request,
    /// dense, next action). Not in the paper, whose ψθ cannot see the stack although the
    /// shaping potential Φ jumps on every push and pop (a deviation, see docs/deviations.md).
    #[config(default = false)]
    pub stack_context: bool,
}

impl IntentionModelConfig {
    /// Width of [`IntentionInput::features`]: `belief_size + top_k + 2` (+ the stack context).
    pub fn feature_size(&self) -> usize {
        self.belief_size + self.top_k + 2 + if self.stack_context { STACK_CONTEXT } else { 0 }
    }

    fn init_core(&self, device: &Device) -> IntentionCore {
        assert!(self.layers >= 1, "at least one LSTM layer");
        let d_in = self.feature_size() + self.intention_embed;
        let cells = (0..self.layers)
            .map(|l| {
                LstmCellConfig::new(if l == 0 { d_in } else { self.hidden }, self.hidden)
                    .init(device)
            })
            .collect();
        IntentionCore {
            prev_embed: EmbeddingConfig::new(self.n_intentions + 1, self.intention_embed)
                .init(device),
            cells,
            feature_size: self.feature_size(),
            top_k: self.top_k,
        }
    }

    /// Actor ψθ (its parameters drawn lazily, at first use: see [`crate::model::backend::draw_all`]).
    pub fn init_actor(&self, device: &Device) -> IntentionActor {
        IntentionActor {
            core: self.init_core(device),
            head: LinearConfig::new(self.hidden, self.n_intentions).init(device),
        }
        .materialize()
    }

    /// Critic V_φ (its parameters drawn lazily, at first use).
    pub fn init_critic(&self, device: &Device) -> IntentionCritic {
        IntentionCritic {
            core: self.init_core(device),
            head: LinearConfig::new(self.hidden, 1).init(device),
        }
        .materialize()
    }
}

/// Configuration of [`LstmCell`].
#[derive(Config, Debug)]
pub struct LstmCellConfig {
    /// Input size.
    pub d_input: usize,
    /// Hidden size.
    pub d_hidden: usize,
}

impl LstmCellConfig {
    /// Initialise (lazily).
    pub fn init(&self, device: &Device) -> LstmCell {
        LstmCell {
            input: LinearConfig::new(self.d_input, 4 * self.d_hidden).init(device),
            recurrent: LinearConfig::new(self.d_hidden, 4 * self.d_hidden)
                .with_bias(false)
                .init(device),
            d_hidden: self.d_hidden,
        }
    }
}

/// Single-step LSTM cell with fused gates (two matmuls per step; burn's `Lstm` uses eight and
/// wants a `[batch, seq, d]` input).
#[derive(Module, Debug)]
pub struct LstmCell {
    /// `W_x`, `[d_input → 4·hidden]`, with bias; gate order i, f, g, o.
    pub input: Linear,
    /// `W_h`, `[hidden → 4·hidden]`, no bias.
    pub recurrent: Linear,
    /// Hidden size.
    pub d_hidden: usize,
}

impl LstmCell {
    /// `x [batch, d_input]`, state (zeros if `None`) → new state (`hidden` is the output).
    pub fn step(&self, x: Tensor<2>, state: Option<LstmState<2>>) -> LstmState<2> {
        let [batch, _] = x.dims();
        let h = self.d_hidden;
        let mut z = self.input.forward(x);
        let c = match state {
            Some(st) => {
                z = z + self.recurrent.forward(st.hidden);
                st.cell
            }
            None => Tensor::zeros([batch, h], &z.device()),
        };
        let i = sigmoid(z.clone().slice(s![.., 0..h]));
        let f = sigmoid(z.clone().slice(s![.., h..2 * h]));
        let g = z.clone().slice(s![.., 2 * h..3 * h]).tanh();
        let o = sigmoid(z.slice(s![.., 3 * h..4 * h]));
        let cell = f * c + i * g;
        let hidden = o * cell.clone().tanh();
        LstmState::new(cell, hidden)
    }
}

/// Recurrent state of a stack of [`LstmCell`]s (one [`LstmState`] per layer).
#[derive(Clone, Debug)]
pub struct RecurrentState {
    /// Per layer, bottom first.
    pub layers: Vec<LstmState<2>>,
}

impl RecurrentState {
    /// Cuts the autodiff graph (truncated BPTT).
    pub fn detach(self) -> Self {
        RecurrentState {
            layers: self
                .layers
                .into_iter()
                .map(|st| LstmState::new(st.cell.detach(), st.hidden.detach()))
                .collect(),
        }
    }

    /// Zeroes the state of the items where `reset[i]` (episodes that restart).
    pub fn reset(self, reset: &[bool]) -> Self {
        let Some(first) = self.layers.first() else {
            return self;
        };
        let device = first.hidden.device();
        let keep = Tensor::<2>::from_data(
            TensorData::new(
                reset
                    .iter()
                    .map(|&r| if r { 0.0f32 } else { 1.0 })
                    .collect::<Vec<_>>(),
                [reset.len(), 1],
            ),
            &device,
        );
        RecurrentState {
            layers: self
                .layers
                .into_iter()
                .map(|st| LstmState::new(st.cell * keep.clone(), st.hidden * keep.clone()))
                .collect(),
        }
    }

    /// Items `indices` (e.g. to drop finished episodes from the batch).
    pub fn select(&self, indices: &[usize]) -> Self {
        let device = self.layers[0].hidden.device();
        let idx = index_tensor(indices, &device);
        RecurrentState {
            layers: self
                .layers
                .iter()
                .map(|st| {
                    LstmState::new(
                        st.cell.clone().select(0, idx.clone()),
                        st.hidden.clone().select(0, idx.clone()),
                    )
                })
                .collect(),
        }
    }

    /// Moves to `device` (e.g. from a plain to an autodiff device).
    pub fn to_device(self, device: &Device) -> Self {
        RecurrentState {
            layers: self
                .layers
                .into_iter()
                .map(|st| LstmState::new(st.cell.to_device(device), st.hidden.to_device(device)))
                .collect(),
        }
    }
}

/// One step's input to ψθ / V_φ.
#[derive(Clone, Debug)]
pub struct IntentionInput {
    /// `[batch, belief_size + top_k + 2]`: `[b^s_t ; top-k of p_t ; H(p_t) ; p_t(a_done)]`,
    /// detached.
    pub features: Tensor<2>,
    /// `[batch]` ā_{t−1} ∈ 0..=5 ([`START`] at t = 1).
    pub prev_intention: Tensor<1, Int>,
}

impl IntentionInput {
    /// Builds the input from π̂'s outputs (on any device; they are detached and moved to
    /// `device`, the actor's device). `prev_intention[i] ∈ 0..=5`; `stop[i]` is the column of
    /// a_done in row i of `exec_logits`.
    pub fn from_exec(
        belief: Tensor<2>,
        exec_logits: Tensor<2>,
        stop: &[usize],
        prev_intention: &[usize],
        top_k: usize,
        device: &Device,
    ) -> Self {
        let features = Tensor::cat(
            vec![
                belief.detach(),
                prob_summary(exec_logits.detach(), stop, top_k),
            ],
            1,
        )
        .to_device(device);
        IntentionInput {
            features,
            prev_intention: index_tensor(prev_intention, device),
        }
    }

    /// Batch size.
    pub fn batch(&self) -> usize {
        self.features.dims()[0]
    }
}

/// Shared trunk: previous-intention embedding + stacked LSTM cells.
#[derive(Module, Debug)]
pub struct IntentionCore {
    /// Embedding of ā_{t−1} (n_intentions + 1 rows).
    pub prev_embed: Embedding,
    /// LSTM layers.
    pub cells: Vec<LstmCell>,
    /// Expected width of [`IntentionInput::features`].
    pub feature_size: usize,
    /// `top_k` used to build the inputs.
    pub top_k: usize,
}

impl IntentionCore {
    /// Top-layer output `[batch, hidden]` and the new state.
    pub fn step(
        &self,
        input: IntentionInput,
        state: Option<RecurrentState>,
    ) -> (Tensor<2>, RecurrentState) {
        let [batch, width] = input.features.dims();
        assert_eq!(
            width, self.feature_size,
            "intention features must be belief_size + top_k + 2 (+ the stack context)"
        );
        let prev = self
            .prev_embed
            .forward(input.prev_intention.reshape([batch, 1]));
        let [_, _, e] = prev.dims();
        let mut x = Tensor::cat(vec![input.features, prev.reshape([batch, e])], 1);
        let mut old = state.map(|s| s.layers.into_iter());
        let mut layers = Vec::with_capacity(self.cells.len());
        for cell in &self.cells {
            let st = cell.step(x, old.as_mut().and_then(|it| it.next()));
            x = st.hidden.clone();
            layers.push(st);
        }
        (x, RecurrentState { layers })
    }
}

impl IntentionCore {
    /// The parameters a first step reads, drawn (see [`IntentionCritic::draw_in_step_order`]):
    /// the previous-intention embedding, then each layer's input projection.
    fn draw_first_step(&self) {
        let _ = self.prev_embed.weight.val();
        for c in &self.cells {
            let _ = c.input.weight.val();
            let _ = c.input.bias.as_ref().map(|b| b.val());
        }
    }

    /// Those a second step adds: each layer's recurrent projection.
    fn draw_second_step(&self) {
        for c in &self.cells {
            let _ = c.recurrent.weight.val();
        }
    }
}

/// Actor ψθ.
#[derive(Module, Debug)]
pub struct IntentionActor {
    /// Trunk.
    pub core: IntentionCore,
    /// Output layer → intention logits.
    pub head: Linear,
}

impl IntentionActor {
    /// Raw (unmasked) intention logits `[batch, n_intentions]` and the new state. Apply
    /// [`masked_logits`] / [`masked_log_softmax`] / [`sample_masked`] with the legality mask.
    pub fn step(
        &self,
        input: IntentionInput,
        state: Option<RecurrentState>,
    ) -> (Tensor<2>, RecurrentState) {
        let (h, st) = self.core.step(input, state);
        (self.head.forward(h), st)
    }
}

/// Critic V_φ.
#[derive(Module, Debug)]
pub struct IntentionCritic {
    /// Trunk.
    pub core: IntentionCore,
    /// Output layer → V.
    pub head: Linear,
}

impl IntentionCritic {
    /// Draws every parameter from the device's RNG now, in the order its first two steps read
    /// them: the previous-intention embedding and each layer's input projection, the head, then
    /// each layer's recurrent projection. burn 0.22 draws a parameter lazily, at its first use
    /// (`Module::materialize` does not force it); this is where A2C's first update would.
    pub fn draw_in_step_order(&self) {
        self.core.draw_first_step();
        let _ = self.head.weight.val();
        let _ = self.head.bias.as_ref().map(|b| b.val());
        self.core.draw_second_step();
    }

    /// Values `[batch]` and the new state.
    pub fn step(
        &self,
        input: IntentionInput,
        state: Option<RecurrentState>,
    ) -> (Tensor<1>, RecurrentState) {
        let (h, st) = self.core.step(input, state);
        let [batch, _] = h.dims();
        (self.head.forward(h).reshape([batch]), st)
    }
}

fn index_tensor(indices: &[usize], device: &Device) -> Tensor<1, Int> {
    Tensor::<1, Int>::from_data(
        TensorData::new(
            indices.iter().map(|&i| i as i64).collect::<Vec<_>>(),
            [indices.len()],
        ),
        device,
    )
}

/// `[batch, k + 2]`: the k largest probabilities of `softmax(logits)` in decreasing order
/// (zeros past the number of columns), the entropy of the distribution, then the probability in
/// column `stop[i]` (a_done's). Padding logits ([`NEG_LOGIT`]) count as probability 0 and add 0
/// to the entropy.
pub fn prob_summary(logits: Tensor<2>, stop: &[usize], k: usize) -> Tensor<2> {
    let [batch, n] = logits.dims();
    assert_eq!(stop.len(), batch, "one a_done column per row");
    let device = logits.device();
    let logp = log_softmax(logits, 1);
    let p = logp.clone().exp();
    let entropy = (p.clone() * logp).sum_dim(1).neg();
    let p_stop = p
        .clone()
        .gather(1, index_tensor(stop, &device).reshape([batch, 1]));
    let mut parts = Vec::with_capacity(4);
    if k > 0 {
        let sorted = p.sort_descending(1);
        let take = k.min(n);
        parts.push(sorted.slice(s![.., 0..take]));
        if take < k {
            parts.push(Tensor::zeros([batch, k - take], &device));
        }
    }
    parts.push(entropy);
    parts.push(p_stop);
    Tensor::cat(parts, 1)
}

/// Legality mask tensor `[batch, n]` (`true` = legal) from a row-major `&[bool]`.
pub fn legal_mask(legal: &[bool], n: usize, device: &Device) -> Tensor<2, Bool> {
    assert!(
        n > 0 && legal.len().is_multiple_of(n),
        "mask length is not a multiple of n"
    );
    Tensor::<2, Bool>::from_data(
        TensorData::new(legal.to_vec(), [legal.len() / n, n]),
        device,
    )
}

/// `logits` with illegal entries set to [`NEG_LOGIT`] (finite: gradients stay finite and are 0
/// for illegal entries).
pub fn masked_logits(logits: Tensor<2>, legal: Tensor<2, Bool>) -> Tensor<2> {
    logits.mask_fill(legal.bool_not(), NEG_LOGIT)
}

/// Log-probabilities over legal intentions (illegal ones ≈ −1e9).
pub fn masked_log_softmax(logits: Tensor<2>, legal: Tensor<2, Bool>) -> Tensor<2> {
    log_softmax(masked_logits(logits, legal), 1)
}

/// Probabilities over legal intentions (exactly 0 on illegal ones).
pub fn masked_softmax(logits: Tensor<2>, legal: Tensor<2, Bool>) -> Tensor<2> {
    softmax(masked_logits(logits, legal), 1)
}

/// Entropy `[batch]` of the masked distribution (illegal entries contribute 0).
pub fn masked_entropy(logits: Tensor<2>, legal: Tensor<2, Bool>) -> Tensor<1> {
    let [batch, _] = logits.dims();
    let logp = masked_log_softmax(logits, legal);
    (logp.clone().exp() * logp)
        .sum_dim(1)
        .reshape([batch])
        .neg()
}

/// `log ψ(a_i | b_i)` `[batch]` of the taken intentions under the masked distribution.
pub fn masked_log_prob(
    logits: Tensor<2>,
    legal: Tensor<2, Bool>,
    actions: Tensor<1, Int>,
) -> Tensor<1> {
    let [batch, _] = logits.dims();
    masked_log_softmax(logits, legal)
        .gather(1, actions.reshape([batch, 1]))
        .reshape([batch])
}

fn rows_f32(logits: &Tensor<2>) -> (Vec<f32>, usize) {
    let [_, n] = logits.dims();
    (
        logits
            .to_data()
            .try_to_vec_as::<f32>()
            .expect("logits are f32"),
        n,
    )
}

/// Samples one intention per row from `softmax(logits)` restricted to `legal` (row-major
/// `[batch * n]`, `true` = legal). Never returns an illegal index: the distribution is
/// renormalised over legal entries on the CPU, and non-finite or underflowing weights fall back
/// to uniform over the legal entries. Panics if a row has no legal intention.
pub fn sample_masked<R: Rng + ?Sized>(
    logits: &Tensor<2>,
    legal: &[bool],
    rng: &mut R,
) -> Vec<usize> {
    let (v, n) = rows_f32(logits);
    assert_eq!(v.len(), legal.len(), "mask shape differs from logits");
    v.chunks(n)
        .zip(legal.chunks(n))
        .map(|(row, ok)| {
            let legal_idx: Vec<usize> = (0..n).filter(|&i| ok[i]).collect();
            assert!(!legal_idx.is_empty(), "no legal intention in a row");
            let max = legal_idx
                .iter()
                .map(|&i| row[i])
                .fold(f32::NEG_INFINITY, f32::max);
            let w: Vec<f64> = legal_idx
                .iter()
                .map(|&i| ((row[i] - max) as f64).exp())
                .collect();
            let total: f64 = w.iter().sum();
            if !(total.is_finite() && total > 0.0) {
                return legal_idx[rng.random_range(0..legal_idx.len())];
            }
            let mut u = rng.random::<f64>() * total;
            for (j, &wj) in w.iter().enumerate() {
                if u < wj {
                    return legal_idx[j];
                }
                u -= wj;
            }
            // Rounding: the last legal entry with positive weight.
            legal_idx[w.iter().rposition(|&x| x > 0.0).unwrap_or(0)]
        })
        .collect()
}

/// Most probable legal intention per row. Panics if a row has no legal intention.
pub fn greedy_masked(logits: &Tensor<2>, legal: &[bool]) -> Vec<usize> {
    let (v, n) = rows_f32(logits);
    assert_eq!(v.len(), legal.len(), "mask shape differs from logits");
    v.chunks(n)
        .zip(legal.chunks(n))
        .map(|(row, ok)| {
            (0..n)
                .filter(|&i| ok[i])
                .fold(None, |best: Option<usize>, i| match best {
                    Some(b) if row[b] >= row[i] || row[i].is_nan() => Some(b),
                    _ => Some(i),
                })
                .expect("no legal intention in a row")
        })
        .collect()
}
