//! The trained models as framework agents: π̂ as an [`ExecutionPolicy`] over the HAN world, and
//! ψθ as an [`IntentionPolicy`] reading π̂'s outputs (b^s_t, p_t).
//!
//! π̂ is frozen here (plain device, no autodiff). Descriptions of a viewpoint never change, so
//! their encodings are computed once and cached; a goal description is encoded once for as long
//! as it stays on top of the stack.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard};

use burn::tensor::{Device, Int, Tensor, TensorData, s};

use crate::framework::{
    ExecInput, ExecView, ExecutionPolicy, Intention, IntentionObs, IntentionPolicy, Rng,
};
use crate::han::description::{DescKind, FeatureSet, HanDesc};
use crate::han::world::World;
use crate::model::{
    DescTensors, Encoded, ExecutionModel, IntentionActor, IntentionInput, Memory, RecurrentState,
    Segment, greedy_masked, sample_masked,
};

/// What a row of [`ExecFeatures`] holds and what `Do` executes. Part of every ψθ run's
/// configuration, so that runs trained under other semantics are never reused.
pub const TRAINING_SEMANTICS: &str =
    "rows: b^s_t, top-k p_t, H(p_t), p_t(a_done); skyline rows one-hot; Do: argmax incl. a_done";

/// Row width of the features π̂ hands to ψθ: b^s_t, the sorted top-k of p_t, H(p_t) and
/// p_t(a_done) (then [`STACK_CONTEXT`] entries when the stack context is on).
pub fn feature_width(hidden: usize, top_k: usize) -> usize {
    hidden + top_k + 2
}

pub use crate::model::intention::STACK_CONTEXT;

/// The stack context of one π̂ input (see [`STACK_CONTEXT`]).
fn stack_context(inp: &ExecInput<World>, out: &mut [f32]) {
    if out.is_empty() {
        return;
    }
    out.fill(0.0);
    out[0] = inp.depth.saturating_sub(1) as f32;
    let kind = match inp.goal_desc.kind {
        DescKind::GoalDense | DescKind::Edited => 2,
        DescKind::NextAction => 3,
        _ => 1,
    };
    out[kind] = 1.0;
}

/// [`ExecFeatures`] as π̂ and ψθ share them. A mutex rather than a `RefCell`, so that a frozen π̂
/// can be moved to the thread that rolls out its shard (A2C's `a2c.shards`); it is never
/// contended (π̂ writes, then ψθ reads, on one thread).
pub type SharedFeatures = Arc<Mutex<ExecFeatures>>;

/// The features behind `f`, locked (a panic while they were held leaves them usable: rows
/// are rewritten at every step).
pub fn features_of(f: &SharedFeatures) -> MutexGuard<'_, ExecFeatures> {
    f.lock().unwrap_or_else(|e| e.into_inner())
}

/// Per-episode outputs of the last π̂ step, shared with the intention policy.
#[derive(Clone, Debug, Default)]
pub struct ExecFeatures {
    /// Row width ([`feature_width`]).
    pub width: usize,
    /// Width of the b^s_t part at the start of each row (π̂'s hidden size).
    pub belief: usize,
    /// Width of the stack context at the end of each row (0 or [`STACK_CONTEXT`]).
    pub context: usize,
    /// `[n * width]`, row = episode index.
    pub rows: Vec<f32>,
}

impl ExecFeatures {
    /// Episode `e`'s row, split into its b^s_t part and its p_t summary (the stack context,
    /// when on, is [`ExecFeatures::context_mut`]).
    pub fn row_mut(&mut self, e: usize) -> (&mut [f32], &mut [f32]) {
        let (w, c) = (self.width, self.context);
        self.rows[e * w..(e + 1) * w - c].split_at_mut(self.belief)
    }

    /// Episode `e`'s stack context (empty when off).
    pub fn context_mut(&mut self, e: usize) -> &mut [f32] {
        let (w, c) = (self.width, self.context);
        &mut self.rows[(e + 1) * w - c..(e + 1) * w]
    }
}

/// Summary of a probability vector over `[moves…, a_done]`: top-k sorted descending
/// (zero-padded), the entropy, then p(a_done) — the CPU twin of [`crate::model::prob_summary`]
/// (same values; kept on the CPU because π̂'s probabilities are already there for the view, and
/// `tests/model.rs` checks the tensor one).
pub fn summarise(probs: &[f32], top_k: usize, sorted: &mut Vec<f32>, out: &mut [f32]) {
    debug_assert_eq!(out.len(), top_k + 2);
    sorted.clear();
    sorted.extend_from_slice(probs);
    sorted.sort_by(|a, b| b.total_cmp(a));
    for (k, o) in out[..top_k].iter_mut().enumerate() {
        *o = sorted.get(k).copied().unwrap_or(0.0);
    }
    out[top_k] = probs
        .iter()
        .filter(|&&p| p > 0.0)
        .map(|&p| -p * p.ln())
        .sum();
    out[top_k + 1] = probs.last().copied().unwrap_or(0.0);
}

/// The summary (`top_k + 2` entries) of a one-hot p_t, a certain executor's: top-1 = 1, the
/// rest of the top-k 0, entropy 0, p(a_done) = `stop`.
pub fn certain_summary(stop: bool, out: &mut [f32]) {
    let top_k = out.len() - 2;
    out.fill(0.0);
    if top_k > 0 {
        out[0] = 1.0;
    }
    out[top_k + 1] = if stop { 1.0 } else { 0.0 };
}

/// Softmax of the first `n` logits into `out`.
pub fn softmax_into(logits: &[f32], out: &mut Vec<f32>) {
    out.clear();
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    out.extend(logits.iter().map(|&x| (x - max).exp()));
    let z: f32 = out.iter().sum();
    out.iter_mut().for_each(|p| *p /= z);
}

/// The view of §4.3 from π̂'s probabilities over `[moves…, stop]`.
pub fn view_from_probs(probs: &[f32], moves: &[u16]) -> ExecView<u16> {
    let n_moves = moves.len();
    let best_move = (0..n_moves)
        .max_by(|&a, &b| probs[a].total_cmp(&probs[b]).then(b.cmp(&a)))
        .map(|i| moves[i]);
    let top = probs.iter().copied().fold(0.0f32, f32::max);
    let wants_stop = probs[n_moves] >= top;
    let entropy = probs
        .iter()
        .filter(|&&p| p > 0.0)
        .map(|&p| -p * p.ln())
        .sum();
    ExecView {
        best_move,
        wants_stop,
        top_prob: top,
        entropy,
        stop_prob: probs[n_moves],
    }
}

/// A frozen, trained π̂ acting in the HAN world.
pub struct LearnedExec {
    pub model: ExecutionModel,
    pub device: Device,
    /// Top-k of p_t exported to ψθ.
    pub top_k: usize,
    /// Encodings of viewpoint descriptions (they never change).
    cache: HashMap<HanDesc, Encoded>,
    /// With a one-layer decoder: the keys and values of every description met so far.
    memory: Option<MemoryBank>,
    /// b^s of the last step for all its inputs (`[rows, hidden]`), and each episode's row in it.
    last_belief: Option<Tensor<2>>,
    /// The beliefs the last step started from (same rows), for an input that replaces it (a
    /// shared handle on the step's input tensor, not a copy).
    last_input: Option<Tensor<2>>,
    belief_row: Vec<Option<usize>>,
    /// Outputs of the last step, for ψθ.
    pub features: SharedFeatures,
    scratch: Vec<FeatureSet>,
    probs: Vec<f32>,
    sorted: Vec<f32>,
}

impl LearnedExec {
    /// `model` must live on a plain (non-autodiff) device; call `.valid()` on a trained one.
    pub fn new(model: ExecutionModel, device: Device, top_k: usize) -> Self {
        let belief = model.hidden;
        let width = feature_width(belief, top_k);
        let memory = model
            .has_memory_path()
            .then(|| MemoryBank::new(belief, &device));
        LearnedExec {
            model,
            device,
            top_k,
            cache: HashMap::new(),
            memory,
            last_belief: None,
            last_input: None,
            belief_row: Vec::new(),
            features: Arc::new(Mutex::new(ExecFeatures {
                width,
                belief,
                context: 0,
                rows: Vec::new(),
            })),
            scratch: Vec::new(),
            probs: Vec::new(),
            sorted: Vec::new(),
        }
    }

    /// Runs π̂'s training step ([`ExecutionModel::step`]: every state and goal token projected
    /// at every step, the feed-forward at padding rows too) instead of
    /// [`ExecutionModel::step_with_memory`]: the same numbers, slower (for benchmarks).
    pub fn without_memory(mut self) -> Self {
        self.memory = None;
        self
    }

    /// Appends the stack context ([`STACK_CONTEXT`]) to every feature row ψθ reads.
    pub fn with_stack_context(self, on: bool) -> Self {
        {
            let mut f = features_of(&self.features);
            f.context = if on { STACK_CONTEXT } else { 0 };
            f.width = feature_width(f.belief, self.top_k) + f.context;
        }
        self
    }

    /// The encoding of `d`, computed once. Each description is encoded alone (batch of one, no
    /// padding) so that its encoding does not depend on which others happened to share a batch:
    /// results are then bit-identical whatever the cache's history (e.g. after a resume).
    fn encoding(&mut self, world: &World, d: HanDesc) -> Encoded {
        if let Some(e) = self.cache.get(&d) {
            return e.clone();
        }
        let e = self.encode(world, d);
        self.cache.insert(d, e.clone());
        e
    }

    /// The encoding of `d`, computed.
    fn encode(&mut self, world: &World, d: HanDesc) -> Encoded {
        let buf = &mut self.scratch;
        buf.clear();
        world.features(d, buf);
        buf.truncate(self.model.max_desc_len);
        self.model.encode(DescTensors::from_descs(
            &[buf.as_slice()],
            self.model.vocab_size,
            &self.device,
        ))
    }

    /// b^s_{t-1} of each input: one row gather when every episode stepped before and none
    /// replaces its last step (the usual case: the live set only shrinks), b^s_0 for a fresh
    /// batch, row by row otherwise: an input that replaces its episode's last step
    /// ([`ExecInput::replaces_last`]) takes the belief that step started from.
    fn previous_belief(&self, inputs: &[ExecInput<World>]) -> Tensor<2> {
        let rows: Vec<Option<usize>> = inputs.iter().map(|i| self.belief_row[i.episode]).collect();
        let replacing = inputs.iter().any(|i| i.replaces_last);
        match (
            &self.last_belief,
            rows.iter().all(Option::is_some) && !replacing,
            rows.iter().all(Option::is_none),
        ) {
            (_, _, true) if !replacing => self.model.initial_belief(inputs.len()),
            (Some(last), true, _) => {
                let idx: Vec<i64> = rows.iter().map(|r| r.unwrap() as i64).collect();
                last.clone().select(
                    0,
                    Tensor::<1, Int>::from_data(TensorData::new(idx, [inputs.len()]), &self.device),
                )
            }
            _ => {
                let init = self.model.initial_belief(1);
                let one = |(i, r): (&ExecInput<World>, Option<usize>)| {
                    let from = if i.replaces_last {
                        &self.last_input
                    } else {
                        &self.last_belief
                    };
                    match (r, from) {
                        (Some(r), Some(l)) => l.clone().slice(s![r..r + 1, ..]),
                        _ => {
                            assert!(
                                !i.replaces_last,
                                "episode {} replaces a step it never took",
                                i.episode
                            );
                            init.clone()
                        }
                    }
                };
                Tensor::cat(inputs.iter().zip(rows).map(one).collect(), 0)
            }
        }
    }
}

impl ExecutionPolicy<World> for LearnedExec {
    fn reset(&mut self, n: usize) {
        self.last_belief = None;
        self.last_input = None;
        self.belief_row.clear();
        self.belief_row.resize(n, None);
        let mut f = features_of(&self.features);
        let w = f.width;
        f.rows.clear();
        f.rows.resize(n * w, 0.0);
    }

    fn step(
        &mut self,
        world: &World,
        inputs: &[ExecInput<World>],
        _rng: &mut Rng,
        out: &mut [ExecView<u16>],
    ) {
        if inputs.is_empty() {
            return;
        }
        let prev = self.previous_belief(inputs);
        self.last_input = Some(prev.clone());
        let cands: Vec<&[FeatureSet]> = inputs.iter().map(|i| world.candidates(i.state)).collect();
        let cands = DescTensors::from_descs(&cands, self.model.vocab_size, &self.device);
        // Descriptions of viewpoints and goals never change: their encodings (with a one-layer
        // decoder, their keys and values) are computed once.
        let (belief, logits) = if let Some(mut bank) = self.memory.take() {
            for inp in inputs {
                for (d, seg) in [
                    (inp.state_desc, Segment::State),
                    (inp.goal_desc, Segment::Goal),
                ] {
                    if !bank.spans.contains_key(&(d, seg)) {
                        let enc = self.encode(world, d);
                        bank.add(&self.model, d, seg, &enc);
                    }
                }
            }
            bank.project(&self.model);
            let state = bank.batch(inputs.iter().map(|i| (i.state_desc, Segment::State)));
            let goal = bank.batch(inputs.iter().map(|i| (i.goal_desc, Segment::Goal)));
            self.memory = Some(bank);
            self.model.step_with_memory(prev, &state, &goal, cands)
        } else {
            let mut states = Vec::with_capacity(inputs.len());
            let mut goals = Vec::with_capacity(inputs.len());
            for inp in inputs {
                states.push(self.encoding(world, inp.state_desc));
                goals.push(self.encoding(world, inp.goal_desc));
            }
            let enc_s = Encoded::cat(states);
            let enc_g = Encoded::cat(goals);
            self.model.step(prev, &enc_s, &enc_g, cands)
        };
        let [m, n_cand] = logits.dims();
        let d = self.model.hidden;
        let logit_rows = logits
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .expect("f32 logits");
        let belief_rows = belief
            .clone()
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .expect("f32 belief");
        // Rows of the new belief tensor: this step's inputs only.
        self.belief_row.iter_mut().for_each(|r| *r = None);
        let mut feats = features_of(&self.features);
        for (k, inp) in inputs.iter().enumerate() {
            self.belief_row[inp.episode] = Some(k);
            let moves = world.house(inp.state.house).neighbours(inp.state.node);
            let real = moves.len() + 1;
            softmax_into(&logit_rows[k * n_cand..k * n_cand + real], &mut self.probs);
            out[k] = view_from_probs(&self.probs, moves);
            let (b, summary) = feats.row_mut(inp.episode);
            b.copy_from_slice(&belief_rows[k * d..(k + 1) * d]);
            summarise(&self.probs, self.top_k, &mut self.sorted, summary);
            stack_context(inp, feats.context_mut(inp.episode));
        }
        self.last_belief = Some(belief);
        debug_assert_eq!(m, inputs.len());
    }
}

/// The keys and values of the one-layer decoder's attention at the tokens of every description
/// a frozen π̂ has met, one row per token, so that a step gathers them instead of projecting
/// every token again (see [`ExecutionModel::step_with_memory`]). Kept in host memory: it only
/// grows, and a device tensor would be copied whole at every growth.
struct MemoryBank {
    /// `[rows * hidden]` each.
    key: Vec<f32>,
    value: Vec<f32>,
    hidden: usize,
    /// (description, segment) → (first row, number of tokens).
    spans: HashMap<(HanDesc, Segment), (usize, usize)>,
    /// Tokens of descriptions added since the last projection.
    pending: Vec<Tensor<2>>,
    pending_rows: usize,
    device: Device,
}

impl MemoryBank {
    fn new(hidden: usize, device: &Device) -> Self {
        MemoryBank {
            key: Vec::new(),
            value: Vec::new(),
            hidden,
            spans: HashMap::new(),
            pending: Vec::new(),
            pending_rows: 0,
            device: device.clone(),
        }
    }

    fn rows(&self) -> usize {
        self.key.len() / self.hidden
    }

    fn add(&mut self, model: &ExecutionModel, d: HanDesc, seg: Segment, enc: &Encoded) {
        let len = enc.lengths[0];
        self.spans
            .insert((d, seg), (self.rows() + self.pending_rows, len));
        if let Some(tokens) = model.memory_tokens(enc, seg) {
            self.pending.push(tokens);
            self.pending_rows += len;
        }
    }

    /// Projects the pending tokens, all in one product, onto the bank.
    fn project(&mut self, model: &ExecutionModel) {
        if self.pending.is_empty() {
            return;
        }
        let (k, v) = model.memory_kv(Tensor::cat(std::mem::take(&mut self.pending), 0));
        let host = |t: Tensor<2>| {
            t.into_data()
                .convert::<f32>()
                .try_to_vec::<f32>()
                .expect("f32")
        };
        self.key.extend(host(k));
        self.value.extend(host(v));
        self.pending_rows = 0;
    }

    /// The memory of one segment of a batch, padded (zeros) as [`Encoded::cat`] pads
    /// encodings.
    fn batch(&self, items: impl Iterator<Item = (HanDesc, Segment)>) -> Memory {
        let spans: Vec<(usize, usize)> = items.map(|k| self.spans[&k]).collect();
        let len = spans.iter().map(|&(_, l)| l.max(1)).max().unwrap_or(1);
        let (n, d) = (spans.len(), self.hidden);
        let mut key = vec![0.0f32; n * len * d];
        let mut value = vec![0.0f32; n * len * d];
        let mut pad = vec![true; n * len];
        for (i, &(start, l)) in spans.iter().enumerate() {
            let (from, to) = (start * d..(start + l) * d, i * len * d..(i * len + l) * d);
            key[to.clone()].copy_from_slice(&self.key[from.clone()]);
            value[to].copy_from_slice(&self.value[from]);
            pad[i * len..i * len + l].fill(false);
        }
        let tensor = |v: Vec<f32>| Tensor::from_data(TensorData::new(v, [n, len, d]), &self.device);
        Memory {
            key: tensor(key),
            value: tensor(value),
            pad_mask: Tensor::from_data(TensorData::new(pad, [n, len]), &self.device),
        }
    }
}

/// The skyline of Table 1: π̂ whose subgoals are fulfilled perfectly — while a subgoal is on top
/// of the stack, a^do is the shortest-path move toward it and a_done is chosen at it, with
/// certainty. When `features` is given (π̂'s outputs shared with ψθ), the p_t part of those rows
/// is replaced by the perfect executor's one-hot distribution too, so the intention policy sees
/// the executor it is paired with (b^s_t stays π̂'s).
pub struct SkylineExec<P> {
    pub inner: P,
    pub features: Option<SharedFeatures>,
}

impl<P> SkylineExec<P> {
    /// Without shared features (rule-based intention policies read only the view).
    pub fn new(inner: P) -> Self {
        SkylineExec {
            inner,
            features: None,
        }
    }
}

impl SkylineExec<LearnedExec> {
    /// Around a learned π̂ whose features feed ψθ.
    pub fn learned(inner: LearnedExec) -> Self {
        let features = Some(inner.features.clone());
        SkylineExec { inner, features }
    }
}

impl<P: ExecutionPolicy<World>> ExecutionPolicy<World> for SkylineExec<P> {
    fn reset(&mut self, n: usize) {
        self.inner.reset(n)
    }

    fn step(
        &mut self,
        world: &World,
        inputs: &[ExecInput<World>],
        rng: &mut Rng,
        out: &mut [ExecView<u16>],
    ) {
        self.inner.step(world, inputs, rng, out);
        let mut feats = self.features.as_ref().map(features_of);
        for (inp, v) in inputs.iter().zip(out.iter_mut()) {
            if inp.depth > 1 {
                let h = world.house(inp.state.house);
                let arrived = inp.state.node == inp.goal.node;
                let next = (!arrived).then(|| h.next_hop(inp.state.node, inp.goal.node));
                *v = ExecView::certain(next, arrived);
                if let Some(f) = feats.as_mut() {
                    certain_summary(arrived, f.row_mut(inp.episode).1);
                }
            }
        }
    }
}

/// Index of "no previous intention" in ψθ's intention embedding.
pub const NO_PREV: usize = crate::model::intention::START;

/// What one rollout step of [`LearnedIntention`] recorded, for the A2C update (full batch rows;
/// rows of finished episodes are zero and have `alive = false`).
#[derive(Clone, Debug, Default)]
pub struct StepInputs {
    pub features: Vec<f32>,
    pub prev: Vec<usize>,
    pub legal: Vec<bool>,
    pub action: Vec<usize>,
    pub alive: Vec<bool>,
}

/// How ψθ turns its distribution over intentions into one intention.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Decoding {
    /// ā_t ~ ψθ(· | b̄_t): the stochastic policy whose expected cost A2C minimises. Training
    /// rolls out with it, and evaluation reports it by default.
    Sample,
    /// The most probable legal intention. Not what A2C optimises: measured at `small`, greedy
    /// decoding of the cooperative ψθ never asks Goal and loses 10 points on val UnseenStr.
    Greedy,
}

/// ψθ acting on π̂'s shared outputs. Runs the LSTM over the whole batch each step (rows of
/// finished episodes are fed zeros and ignored), exactly as the A2C update replays it.
pub struct LearnedIntention {
    pub actor: IntentionActor,
    pub device: Device,
    pub features: SharedFeatures,
    /// Sample from ψθ or take its most probable legal intention.
    pub decoding: Decoding,
    /// Keep [`StepInputs`] of every step (training).
    pub record: bool,
    pub recorded: Vec<StepInputs>,
    state: Option<RecurrentState>,
    n: usize,
}

impl LearnedIntention {
    pub fn new(
        actor: IntentionActor,
        device: Device,
        features: SharedFeatures,
        decoding: Decoding,
    ) -> Self {
        LearnedIntention {
            actor,
            device,
            features,
            decoding,
            record: false,
            recorded: Vec::new(),
            state: None,
            n: 0,
        }
    }
}

/// Full-batch actor input from per-episode rows.
pub fn batch_input(s: &StepInputs, width: usize, device: &Device) -> IntentionInput {
    let n = s.prev.len();
    IntentionInput {
        features: Tensor::from_data(TensorData::new(s.features.clone(), [n, width]), device),
        prev_intention: Tensor::from_data(
            TensorData::new(s.prev.iter().map(|&p| p as i64).collect::<Vec<_>>(), [n]),
            device,
        ),
    }
}

impl IntentionPolicy for LearnedIntention {
    fn reset(&mut self, n: usize, _rng: &mut Rng) {
        self.n = n;
        self.state = None;
        self.recorded.clear();
    }

    fn act(&mut self, obs: &[IntentionObs], rng: &mut Rng, out: &mut [Intention]) {
        let n = self.n;
        let feats = features_of(&self.features);
        let w = feats.width;
        let mut step = StepInputs {
            features: vec![0.0; n * w],
            prev: vec![NO_PREV; n],
            legal: vec![true; n * Intention::COUNT],
            action: vec![Intention::Do.index(); n],
            alive: vec![false; n],
        };
        for o in obs {
            let i = o.episode;
            step.features[i * w..(i + 1) * w].copy_from_slice(&feats.rows[i * w..(i + 1) * w]);
            step.prev[i] = o.prev.map_or(NO_PREV, Intention::index);
            for a in Intention::ALL {
                step.legal[i * 5 + a.index()] = o.mask.contains(a);
            }
            step.alive[i] = true;
        }
        drop(feats);
        let (logits, state) = self
            .actor
            .step(batch_input(&step, w, &self.device), self.state.take());
        self.state = Some(state);
        let picks = match self.decoding {
            Decoding::Sample => sample_masked(&logits, &step.legal, rng),
            Decoding::Greedy => greedy_masked(&logits, &step.legal),
        };
        for (k, o) in obs.iter().enumerate() {
            let a = Intention::ALL[picks[o.episode]];
            out[k] = a;
            step.action[o.episode] = a.index();
        }
        if self.record {
            self.recorded.push(step);
        }
    }
}
