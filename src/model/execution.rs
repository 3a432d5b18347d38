//! Execution policy π̂ (appendix "Model Architecture"): a V&L-BERT-style encoder/decoder.
//!
//! * Encoder: feature-set embeddings (summed, see [`super::features`]) → LayerNorm → dropout →
//!   Transformer over the feature sets of ONE description, padding-masked. No positional
//!   encoding: a description is a set.
//! * Decoder, once per step: Transformer self-attention over
//!   `[b^s_{t−1}; enc(d^s_t); enc(d^g_t); cand_t]` (each segment gets a learned segment
//!   embedding; `cand_t` are the embedded action candidates). The output at the belief position
//!   is `b^s_t`; candidate `c` is scored `⟨W_q b^s_t, W_k h_c⟩ / √d` against the decoder's output
//!   `h_c` at that candidate's position, and padding candidates get [`NEG_LOGIT`].

use burn::config::Config;
use burn::module::{Module, Param};
use burn::nn::attention::MhaInput;
use burn::nn::transformer::{
    TransformerEncoder, TransformerEncoderConfig, TransformerEncoderInput, TransformerEncoderLayer,
};
use burn::nn::{
    Dropout, DropoutConfig, Embedding, EmbeddingConfig, Initializer, LayerNorm, LayerNormConfig,
    Linear, LinearConfig,
};
use burn::tensor::activation::{log_softmax, quiet_softmax, softmax};
use burn::tensor::{Bool, Device, Int, Tensor, TensorData, s};

use super::features::{DescTensors, FeatureEmbedding, FeatureEmbeddingConfig};

/// Logit given to padding candidates / illegal intentions: finite, so that
/// `softmax → 0`, `p · log p → 0` and every gradient stays finite.
pub const NEG_LOGIT: f32 = -1.0e9;

/// Segment ids of the decoder input.
const SEG_BELIEF: usize = 0;
const SEG_STATE: usize = 1;
const SEG_GOAL: usize = 2;
const SEG_CAND: usize = 3;

/// Configuration of [`ExecutionModel`]; defaults are the paper's Table 4.
#[derive(Config, Debug)]
pub struct ExecutionModelConfig {
    /// Number of name tokens (object/room names, ActionGo, ActionStop, …; token 0 = padding);
    /// 0 in a preset means "the world's vocabulary size", filled in before `init`.
    #[config(default = 0)]
    pub vocab_size: usize,
    /// Hidden size of encoder and decoder (Table 4: 256).
    #[config(default = 256)]
    pub hidden: usize,
    /// Number of Transformer layers of the encoder (Table 4: 2 hidden layers).
    #[config(default = 2)]
    pub layers: usize,
    /// Number of Transformer layers of the decoder.
    #[config(default = 2)]
    pub decoder_layers: usize,
    /// Number of attention heads (Table 4: 8).
    #[config(default = 8)]
    pub heads: usize,
    /// Inner size of the position-wise feed-forward blocks (BERT: 4 × hidden).
    #[config(default = 1024)]
    pub d_ff: usize,
    /// Dropout on attention weights (Table 4: 0.1).
    #[config(default = 0.1)]
    pub attention_dropout: f64,
    /// Dropout on embeddings, residual branches and feed-forward activations (Table 4: 0.1).
    #[config(default = 0.1)]
    pub hidden_dropout: f64,
    /// Longest description accepted by [`ExecutionModel::encode`] (dense d^s ≤ 21 = room + 20
    /// objects; d^g ≤ 22).
    #[config(default = 32)]
    pub max_desc_len: usize,
    /// Most action candidates accepted per step.
    #[config(default = 32)]
    pub max_candidates: usize,
    /// LayerNorm epsilon.
    #[config(default = 1e-5)]
    pub layer_norm_eps: f64,
}

impl ExecutionModelConfig {
    fn transformer(&self, n_layers: usize, device: &Device) -> TransformerEncoder {
        let mut t = TransformerEncoderConfig::new(self.hidden, self.d_ff, self.heads, n_layers)
            .with_dropout(self.hidden_dropout)
            .with_layer_norm_eps(self.layer_norm_eps)
            .init(device);
        // burn's config has one dropout; give the attention weights their own.
        for layer in t.layers.iter_mut() {
            layer.mha.dropout = DropoutConfig::new(self.attention_dropout).init();
        }
        t
    }

    /// Initialise and materialise every parameter (call `device.seed(..)` first for
    /// reproducibility; on an autodiff device for training).
    pub fn init(&self, device: &Device) -> ExecutionModel {
        assert!(
            self.hidden.is_multiple_of(self.heads),
            "hidden must be divisible by heads"
        );
        let d = self.hidden;
        ExecutionModel {
            embed: FeatureEmbeddingConfig::new(self.vocab_size, d).init(device),
            embed_norm: LayerNormConfig::new(d)
                .with_epsilon(self.layer_norm_eps)
                .init(device),
            embed_dropout: DropoutConfig::new(self.hidden_dropout).init(),
            encoder: self.transformer(self.layers, device),
            segment: EmbeddingConfig::new(4, d)
                .with_initializer(Initializer::Normal {
                    mean: 0.0,
                    std: 0.02,
                })
                .init(device),
            decoder: self.transformer(self.decoder_layers, device),
            init_belief: Initializer::Normal {
                mean: 0.0,
                std: 1.0,
            }
            .init([d], device),
            query: LinearConfig::new(d, d).init(device),
            key: LinearConfig::new(d, d).init(device),
            hidden: d,
            vocab_size: self.vocab_size,
            max_desc_len: self.max_desc_len,
            max_candidates: self.max_candidates,
        }
        .materialize()
    }
}

/// π̂. Build with [`ExecutionModelConfig::init`].
#[derive(Module, Debug)]
pub struct ExecutionModel {
    /// Summed feature-set embedding (shared by descriptions and candidates).
    pub embed: FeatureEmbedding,
    /// LayerNorm on embeddings.
    pub embed_norm: LayerNorm,
    /// Dropout on embeddings.
    pub embed_dropout: Dropout,
    /// Description encoder.
    pub encoder: TransformerEncoder,
    /// Segment embeddings (belief, state, goal, candidate).
    pub segment: Embedding,
    /// Decoder.
    pub decoder: TransformerEncoder,
    /// Learned b^s_0.
    pub init_belief: Param<Tensor<1>>,
    /// Query projection of b^s_t for candidate scoring.
    pub query: Linear,
    /// Key projection of the candidates' decoder outputs.
    pub key: Linear,
    /// Hidden size.
    pub hidden: usize,
    /// Vocabulary size (for building [`super::features::DescBatch`]es).
    pub vocab_size: usize,
    /// Longest accepted description.
    pub max_desc_len: usize,
    /// Most accepted candidates.
    pub max_candidates: usize,
}

/// Which segment a description's tokens take in the decoder.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum Segment {
    State,
    Goal,
}

/// The state or the goal tokens of a batch as the one-layer decoder's attention reads them
/// (see [`ExecutionModel::step_with_memory`]): keys and values `[batch, len, hidden]` (heads
/// side by side, zeros at padding) and the padding mask `[batch, len]`.
#[derive(Clone, Debug)]
pub struct Memory {
    pub key: Tensor<3>,
    pub value: Tensor<3>,
    pub pad_mask: Tensor<2, Bool>,
}

/// An encoded batch of descriptions: cache it while the description does not change.
#[derive(Clone, Debug)]
pub struct Encoded {
    /// `[batch, len, hidden]` encoder outputs.
    pub hidden: Tensor<3>,
    /// `[batch, len]`, `true` on padding.
    pub pad_mask: Tensor<2, Bool>,
    /// Real lengths.
    pub lengths: Vec<usize>,
}

impl Encoded {
    /// Number of items.
    pub fn batch(&self) -> usize {
        self.lengths.len()
    }

    /// Padded length.
    pub fn len(&self) -> usize {
        self.pad_mask.dims()[1]
    }

    /// Whether the padded length is zero (never for encodings made by π̂).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Items `indices` (in that order; repeats allowed), keeping the padded length.
    pub fn select(&self, indices: &[usize]) -> Encoded {
        let device = self.hidden.device();
        let idx = Tensor::<1, Int>::from_data(
            TensorData::new(
                indices.iter().map(|&i| i as i64).collect::<Vec<_>>(),
                [indices.len()],
            ),
            &device,
        );
        Encoded {
            hidden: self.hidden.clone().select(0, idx.clone()),
            pad_mask: self.pad_mask.clone().int().select(0, idx).bool(),
            lengths: indices.iter().map(|&i| self.lengths[i]).collect(),
        }
    }

    /// Item `i` alone, trimmed to its real length (at least 1).
    pub fn item(&self, i: usize) -> Encoded {
        let l = self.lengths[i].max(1);
        Encoded {
            hidden: self.hidden.clone().slice(s![i..i + 1, 0..l, ..]),
            pad_mask: self.pad_mask.clone().slice(s![i..i + 1, 0..l]),
            lengths: vec![self.lengths[i]],
        }
    }

    /// Concatenates encodings along the batch, padding each to the longest. Lets a caller keep
    /// one cached encoding per episode (e.g. its goal description) and assemble a batch.
    pub fn cat(items: Vec<Encoded>) -> Encoded {
        assert!(!items.is_empty(), "Encoded::cat of nothing");
        let len = items.iter().map(Encoded::len).max().unwrap();
        let mut hiddens = Vec::with_capacity(items.len());
        let mut masks = Vec::with_capacity(items.len());
        let mut lengths = Vec::new();
        for e in items {
            let [b, l, d] = e.hidden.dims();
            let device = e.hidden.device();
            if l < len {
                hiddens.push(Tensor::cat(
                    vec![e.hidden, Tensor::zeros([b, len - l, d], &device)],
                    1,
                ));
                let pad = Tensor::<2, Bool>::from_data(
                    TensorData::new(vec![true; b * (len - l)], [b, len - l]),
                    &device,
                );
                masks.push(Tensor::cat(vec![e.pad_mask, pad], 1));
            } else {
                hiddens.push(e.hidden);
                masks.push(e.pad_mask);
            }
            lengths.extend(e.lengths);
        }
        Encoded {
            hidden: Tensor::cat(hiddens, 0),
            pad_mask: Tensor::cat(masks, 0),
            lengths,
        }
    }

    /// Cuts the autodiff graph.
    pub fn detach(self) -> Encoded {
        Encoded {
            hidden: self.hidden.detach(),
            ..self
        }
    }
}

impl ExecutionModel {
    /// Embedding → LayerNorm → dropout, `[batch, len, hidden]`.
    fn embed_sets(&self, ids: Tensor<2, Int>) -> Tensor<3> {
        self.embed_dropout
            .forward(self.embed_norm.forward(self.embed.forward(ids)))
    }

    /// Segment embedding `k` as `[1, 1, hidden]`.
    fn seg(&self, k: usize) -> Tensor<3> {
        self.segment
            .weight
            .val()
            .slice(s![k..k + 1, ..])
            .reshape([1, 1, self.hidden])
    }

    /// Encodes a batch of descriptions.
    pub fn encode(&self, desc: DescTensors) -> Encoded {
        let len = desc.len();
        assert!(
            len <= self.max_desc_len,
            "description length {len} > max_desc_len {}",
            self.max_desc_len
        );
        let x = self.embed_sets(desc.ids);
        let hidden = self
            .encoder
            .forward(TransformerEncoderInput::new(x).mask_pad(desc.pad_mask.clone()));
        Encoded {
            hidden,
            pad_mask: desc.pad_mask,
            lengths: desc.lengths,
        }
    }

    /// Logits `[batch, names]` of `tokens` (name tokens) given b^s: the belief against those
    /// names' rows of the feature embedding (no parameters of their own). For
    /// [`crate::train::dagger::DaggerConfig::room_loss_weight`].
    pub fn name_logits(&self, belief: Tensor<2>, tokens: Tensor<1, Int>) -> Tensor<2> {
        let rows = self.embed.table.weight.val().select(0, tokens);
        belief.matmul(rows.transpose())
    }

    /// Learned b^s_0 expanded to `[batch, hidden]`.
    pub fn initial_belief(&self, batch: usize) -> Tensor<2> {
        self.init_belief
            .val()
            .reshape([1, self.hidden])
            .expand([batch, self.hidden])
    }

    /// One decoder step. Returns `(b^s_t [batch, hidden], logits [batch, max_cands])`; padding
    /// candidates have logit [`NEG_LOGIT`]. Every item must have at least one real candidate.
    pub fn step(
        &self,
        prev_belief: Tensor<2>,
        enc_state: &Encoded,
        enc_goal: &Encoded,
        candidates: DescTensors,
    ) -> (Tensor<2>, Tensor<2>) {
        let [batch, d] = prev_belief.dims();
        assert_eq!(enc_state.batch(), batch, "state batch size");
        assert_eq!(enc_goal.batch(), batch, "goal batch size");
        assert_eq!(candidates.batch(), batch, "candidate batch size");
        let n_cand = candidates.len();
        assert!(
            n_cand <= self.max_candidates,
            "{n_cand} candidates > max_candidates {}",
            self.max_candidates
        );
        debug_assert!(
            candidates.lengths.iter().all(|&l| l > 0),
            "an item has no action candidate"
        );
        let (ls, lg) = (enc_state.len(), enc_goal.len());

        let cand = self.embed_sets(candidates.ids) + self.seg(SEG_CAND);
        let seq = Tensor::cat(
            vec![
                prev_belief.reshape([batch, 1, d]) + self.seg(SEG_BELIEF),
                enc_state.hidden.clone() + self.seg(SEG_STATE),
                enc_goal.hidden.clone() + self.seg(SEG_GOAL),
                cand,
            ],
            1,
        );
        let mask = decoder_mask(
            &enc_state.pad_mask,
            &enc_goal.pad_mask,
            &candidates.pad_mask,
        );
        let out = decode_rows(&self.decoder, seq, mask, 1 + ls + lg);
        self.score(out, candidates.pad_mask)
    }

    /// b^s_t and the candidate logits from the decoder's rows `[batch, 1 + n_cand, hidden]`.
    fn score(&self, out: Tensor<3>, cand_pad: Tensor<2, Bool>) -> (Tensor<2>, Tensor<2>) {
        let [batch, rows, d] = out.dims();
        let n_cand = rows - 1;
        let belief = out.clone().slice(s![.., 0..1, ..]).reshape([batch, d]);
        let cand_out = out.slice(s![.., 1..1 + n_cand, ..]);

        let q = self.query.forward(belief.clone()).reshape([batch, d, 1]);
        let k = self.key.forward(cand_out);
        let logits = k
            .matmul(q)
            .reshape([batch, n_cand])
            .div_scalar((d as f32).sqrt())
            .mask_fill(cand_pad, NEG_LOGIT);
        (belief, logits)
    }

    /// Whether [`ExecutionModel::step_with_memory`] applies: a one-layer post-norm decoder
    /// reads the state and goal tokens only through its attention's keys and values.
    pub fn has_memory_path(&self) -> bool {
        self.decoder.layers.len() == 1 && !self.decoder.layers[0].norm_first
    }

    /// The decoder's inputs at the real tokens of the one description `enc` holds, as segment
    /// `segment` (`[l, hidden]`; `None` for an empty description).
    pub fn memory_tokens(&self, enc: &Encoded, segment: Segment) -> Option<Tensor<2>> {
        assert_eq!(enc.batch(), 1, "one description at a time");
        let l = enc.lengths[0];
        let seg = match segment {
            Segment::State => SEG_STATE,
            Segment::Goal => SEG_GOAL,
        };
        (l > 0).then(|| {
            (enc.hidden.clone().slice(s![.., 0..l, ..]) + self.seg(seg)).reshape([l, self.hidden])
        })
    }

    /// The keys and values of the decoder's attention at `tokens [rows, hidden]` (see
    /// [`ExecutionModel::memory_tokens`]), each `[rows, hidden]`, heads side by side.
    pub fn memory_kv(&self, tokens: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let mha = &self.decoder.layers[0].mha;
        let k = mha.key.forward(tokens.clone());
        let v = mha.value.forward(tokens);
        (k, v)
    }

    /// [`ExecutionModel::step`] of a one-layer decoder ([`ExecutionModel::has_memory_path`])
    /// with the state and goal tokens' keys and values given, as a frozen π̂ caches them per
    /// description: only b^s_{t−1} and the candidates go through the key and value
    /// projections, and the feed-forward after the attention runs at the real rows only (not
    /// at the padding up to the batch's most candidates). Inference only (π̂'s training keeps
    /// `step`, whose gradients these shapes would sum in another order). Row for row the same
    /// operations on the same values as `step`, so the same bits (`tests/model.rs` checks it).
    pub fn step_with_memory(
        &self,
        prev_belief: Tensor<2>,
        state: &Memory,
        goal: &Memory,
        candidates: DescTensors,
    ) -> (Tensor<2>, Tensor<2>) {
        debug_assert!(self.has_memory_path());
        let [batch, d] = prev_belief.dims();
        let n_cand = candidates.len();
        assert!(
            n_cand <= self.max_candidates,
            "{n_cand} candidates > max_candidates {}",
            self.max_candidates
        );
        let device = prev_belief.device();
        let layer = &self.decoder.layers[0];
        let mha = &layer.mha;
        let (h, dk) = (mha.n_heads, mha.d_k);
        let x = Tensor::cat(
            vec![
                prev_belief.reshape([batch, 1, d]) + self.seg(SEG_BELIEF),
                self.embed_sets(candidates.ids) + self.seg(SEG_CAND),
            ],
            1,
        );
        let rows = 1 + n_cand;
        let mask = decoder_mask(&state.pad_mask, &goal.pad_mask, &candidates.pad_mask);
        let len = mask.dims()[1];
        // Keys and values in `step`'s token order: b^s_{t−1}, state, goal, candidates.
        let in_order = |own: Tensor<3>, state: &Tensor<3>, goal: &Tensor<3>| {
            Tensor::cat(
                vec![
                    own.clone().slice(s![.., 0..1, ..]),
                    state.clone(),
                    goal.clone(),
                    own.slice(s![.., 1..rows, ..]),
                ],
                1,
            )
        };
        let heads = |t: Tensor<3>, n: usize| t.reshape([batch, n, h, dk]).swap_dims(1, 2);
        let key = heads(
            in_order(mha.key.forward(x.clone()), &state.key, &goal.key),
            len,
        );
        let value = heads(
            in_order(mha.value.forward(x.clone()), &state.value, &goal.value),
            len,
        );
        let query = heads(mha.query.forward(x.clone()), rows);
        // burn's MultiHeadAttention::forward from here on, op for op.
        let scores = query
            .matmul(key.transpose())
            .div_scalar((dk as f32).sqrt())
            .mask_fill(mask.reshape([batch, 1, 1, len]), mha.min_float);
        let weights = if mha.quiet_softmax {
            quiet_softmax(scores, 3)
        } else {
            softmax(scores, 3)
        };
        let context = mha
            .dropout
            .forward(weights)
            .matmul(value)
            .swap_dims(1, 2)
            .reshape([batch, rows, d]);
        let context = mha.output.forward(context);
        // The rest of the layer works row by row: only the real rows (b^s and each item's own
        // candidates, not the batch's padding) go through it. Padding rows stay zero; their
        // logits are masked.
        let real: Vec<i64> = candidates
            .lengths
            .iter()
            .enumerate()
            .flat_map(|(i, &l)| (i * rows) as i64..(i * rows + 1 + l) as i64)
            .collect();
        let out = if real.len() == batch * rows {
            last_layer_rest(layer, x, context)
        } else {
            let n = real.len();
            let idx = Tensor::<1, Int>::from_data(TensorData::new(real, [n]), &device);
            let packed = |t: Tensor<3>| {
                t.reshape([batch * rows, d])
                    .select(0, idx.clone())
                    .reshape([1, n, d])
            };
            let y = last_layer_rest(layer, packed(x), packed(context)).reshape([n, d]);
            Tensor::zeros([batch * rows, d], &device)
                .select_assign(0, idx, y, burn::tensor::IndexingUpdateOp::Assign)
                .reshape([batch, rows, d])
        };
        self.score(out, candidates.pad_mask)
    }
}

/// The decoder's output at the belief (row 0) and the candidates (rows `cand_start..`), as
/// `[batch, 1 + n_cand, hidden]`. Equal to `decoder.forward(seq)` at those rows: the last layer
/// reads every token as key and value but computes queries, the attention output and the
/// feed-forward only at the rows π̂ reads (b^s_t and the candidates' h_c). The state and goal
/// tokens' last-layer outputs are never used, and skipping them saves most of the decoder's
/// feed-forward (its GELU alone was 13 % of an A2C profile).
pub fn decode_rows(
    decoder: &TransformerEncoder,
    seq: Tensor<3>,
    mask: Tensor<2, Bool>,
    cand_start: usize,
) -> Tensor<3> {
    let (last, earlier) = decoder.layers.split_last().expect("a decoder has a layer");
    let mut x = seq;
    for layer in earlier {
        x = layer.forward(x, Some(mask.clone()), None);
    }
    let [_, len, _] = x.dims();
    let rows = |t: Tensor<3>| {
        Tensor::cat(
            vec![
                t.clone().slice(s![.., 0..1, ..]),
                t.slice(s![.., cand_start..len, ..]),
            ],
            1,
        )
    };
    // burn's TransformerEncoderLayer::forward, row-restricted after the keys and values.
    let kv = if last.norm_first {
        last.norm_2.forward(x.clone())
    } else {
        x.clone()
    };
    let attn = MhaInput::new(rows(kv.clone()), kv.clone(), kv).mask_pad(mask);
    let context = last.mha.forward(attn).context;
    last_layer_rest(last, rows(x), context)
}

/// The decoder's padding mask `[batch, 1 + state + goal + candidates]` (b^s is never padding).
fn decoder_mask(
    state: &Tensor<2, Bool>,
    goal: &Tensor<2, Bool>,
    cands: &Tensor<2, Bool>,
) -> Tensor<2, Bool> {
    let batch = state.dims()[0];
    let belief = Tensor::<2, Bool>::from_data(
        TensorData::new(vec![false; batch], [batch, 1]),
        &state.device(),
    );
    Tensor::cat(vec![belief, state.clone(), goal.clone(), cands.clone()], 1)
}

/// The rest of burn's `TransformerEncoderLayer::forward` after the attention: residual,
/// norms and feed-forward at the rows `x` (the layer's input there) with their attention
/// output `context`.
fn last_layer_rest(last: &TransformerEncoderLayer, x: Tensor<3>, context: Tensor<3>) -> Tensor<3> {
    let mut y = x + last.dropout.forward(context);
    let residual = if last.norm_first {
        last.norm_1.forward(y.clone())
    } else {
        y = last.norm_1.forward(y);
        y.clone()
    };
    y = y + last.dropout.forward(last.pwff.forward(residual));
    if !last.norm_first {
        y = last.norm_2.forward(y);
    }
    y
}

/// Mean cross-entropy of `logits [batch, n]` against oracle indices `targets [batch]`
/// (DAgger). With `weights [batch]` (e.g. 1 for live episodes, 0 for finished ones) it is the
/// weighted mean `Σ w·nll / max(Σ w, 1e-8)`. Returns shape `[1]`.
pub fn action_cross_entropy(
    logits: Tensor<2>,
    targets: Tensor<1, Int>,
    weights: Option<Tensor<1>>,
) -> Tensor<1> {
    let [batch, _] = logits.dims();
    let nll = log_softmax(logits, 1)
        .gather(1, targets.reshape([batch, 1]))
        .reshape([batch])
        .neg();
    match weights {
        None => nll.mean(),
        Some(w) => (nll * w.clone()).sum().div(w.sum().clamp_min(1e-8)),
    }
}

/// [`action_cross_entropy`] with CPU targets and optional CPU weights.
pub fn action_cross_entropy_from(
    logits: Tensor<2>,
    targets: &[usize],
    weights: Option<&[f32]>,
) -> Tensor<1> {
    let device = logits.device();
    let t = Tensor::<1, Int>::from_data(
        TensorData::new(
            targets.iter().map(|&i| i as i64).collect::<Vec<_>>(),
            [targets.len()],
        ),
        &device,
    );
    let w =
        weights.map(|w| Tensor::<1>::from_data(TensorData::new(w.to_vec(), [w.len()]), &device));
    action_cross_entropy(logits, t, w)
}

/// Row-wise argmax of `logits` (greedy action indices), on the CPU.
pub fn argmax_rows(logits: &Tensor<2>) -> Vec<usize> {
    let [_, n] = logits.dims();
    let v = logits
        .to_data()
        .try_to_vec_as::<f32>()
        .expect("logits are f32");
    v.chunks(n)
        .map(|row| {
            row.iter()
                .enumerate()
                .fold((0, f32::NEG_INFINITY), |(bi, bv), (i, &x)| {
                    if x > bv { (i, x) } else { (bi, bv) }
                })
                .0
        })
        .collect()
}
