//! Descriptions → tensors, and the summed feature-set embedding of the appendix
//! ("Representation of State Descriptions").
//!
//! A feature set f = (name, horz, vert, dist, type) is embedded as
//! `E_name[name] + E_horz[horz] + E_vert[vert] + E_dist[dist] + E_type[type]`. The five tables are
//! stored as disjoint row ranges of ONE table, so that a whole padded batch is embedded by one
//! gather (and one scatter-add in the backward pass): row `name` for the name, `vocab + horz`,
//! `vocab + 12 + vert`, `vocab + 15 + dist`, `vocab + 20 + type`. Mathematically this is exactly
//! five separate tables.

use burn::config::Config;
use burn::module::Module;
use burn::nn::{Embedding, EmbeddingConfig};
use burn::tensor::{Bool, Device, Int, Tensor, TensorData};

use crate::han::description::{DIST_BINS, FeatureSet, HORZ_BINS, TYPE_BINS, VERT_BINS};

/// Number of embedded fields per feature set (name, horz, vert, dist, type).
pub const FIELDS_PER_SET: usize = 5;

/// Rows of the fused table after the vocabulary: 12 + 3 + 5 + 3.
pub const EXTRA_ROWS: usize = HORZ_BINS + VERT_BINS + DIST_BINS + TYPE_BINS;

/// A padded batch of descriptions (or of action-candidate lists), built on the CPU.
///
/// `ids` holds, for every (item, position), the five fused-table row indices; padding positions
/// hold the row indices of an all-zero feature set (name 0 = padding token) and are flagged in
/// `pad`. Building is one pass that fills two `Vec`s; [`DescBatch::to_tensors`] makes exactly two
/// tensors from them. Serialisable so that a DAgger iteration can be recorded and replayed
/// ([`crate::train::dagger::trace`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DescBatch {
    /// Number of items.
    pub batch: usize,
    /// Padded length (≥ 1, so that an empty description still yields a valid tensor).
    pub len: usize,
    /// Real number of feature sets of each item.
    pub lengths: Vec<usize>,
    /// `[batch * len * 5]` fused-table row indices, row-major (item, position, field).
    pub ids: Vec<i64>,
    /// `[batch * len]`, `true` on padding.
    pub pad: Vec<bool>,
    /// Vocabulary offset used for the non-name fields (the `vocab_size` of the model).
    pub vocab_size: usize,
    /// Largest name token id seen (checked against `vocab_size` when building).
    pub max_name: u32,
}

impl DescBatch {
    /// Pads `descs` to their longest length (at least 1). Panics if a name token id is
    /// `>= vocab_size` or a bin is out of range.
    pub fn new(descs: &[&[FeatureSet]], vocab_size: usize) -> Self {
        let len = descs.iter().map(|d| d.len()).max().unwrap_or(0).max(1);
        Self::with_len(descs, vocab_size, len)
    }

    /// Pads `descs` to exactly `len` positions (must be ≥ every length and ≥ 1).
    pub fn with_len(descs: &[&[FeatureSet]], vocab_size: usize, len: usize) -> Self {
        assert!(len >= 1, "padded length must be at least 1");
        let batch = descs.len();
        let v = vocab_size as i64;
        let (oh, ov, od, ot) = (
            v,
            v + HORZ_BINS as i64,
            v + (HORZ_BINS + VERT_BINS) as i64,
            v + (HORZ_BINS + VERT_BINS + DIST_BINS) as i64,
        );
        let mut ids = Vec::with_capacity(batch * len * FIELDS_PER_SET);
        let mut pad = Vec::with_capacity(batch * len);
        let mut lengths = Vec::with_capacity(batch);
        let mut max_name = 0u32;
        for desc in descs {
            assert!(
                desc.len() <= len,
                "description of length {} exceeds padded length {len}",
                desc.len()
            );
            lengths.push(desc.len());
            for f in desc.iter() {
                assert!(
                    (f.name as usize) < vocab_size,
                    "name token {} out of vocabulary of size {vocab_size}",
                    f.name
                );
                assert!(
                    (f.horz as usize) < HORZ_BINS,
                    "horz bin {} out of range",
                    f.horz
                );
                assert!(
                    (f.vert as usize) < VERT_BINS,
                    "vert bin {} out of range",
                    f.vert
                );
                assert!(
                    (f.dist as usize) < DIST_BINS,
                    "dist bin {} out of range",
                    f.dist
                );
                max_name = max_name.max(f.name);
                ids.extend_from_slice(&[
                    f.name as i64,
                    oh + f.horz as i64,
                    ov + f.vert as i64,
                    od + f.dist as i64,
                    ot + f.kind as i64,
                ]);
                pad.push(false);
            }
            for _ in desc.len()..len {
                ids.extend_from_slice(&[0, oh, ov, od, ot]);
            }
            pad.extend(std::iter::repeat_n(true, len - desc.len()));
        }
        DescBatch {
            batch,
            len,
            lengths,
            ids,
            pad,
            vocab_size,
            max_name,
        }
    }

    /// Uploads the batch: one `Int` tensor `[batch, len * 5]` and one `Bool` tensor
    /// `[batch, len]`.
    pub fn to_tensors(&self, device: &Device) -> DescTensors {
        let ids = Tensor::<2, Int>::from_data(
            TensorData::new(self.ids.clone(), [self.batch, self.len * FIELDS_PER_SET]),
            device,
        );
        let pad_mask = Tensor::<2, Bool>::from_data(
            TensorData::new(self.pad.clone(), [self.batch, self.len]),
            device,
        );
        DescTensors {
            ids,
            pad_mask,
            lengths: self.lengths.clone(),
        }
    }
}

/// Device-side padded batch of descriptions (see [`DescBatch`]).
#[derive(Clone, Debug)]
pub struct DescTensors {
    /// `[batch, len * 5]` fused-table row indices.
    pub ids: Tensor<2, Int>,
    /// `[batch, len]`, `true` on padding.
    pub pad_mask: Tensor<2, Bool>,
    /// Real lengths (CPU copy).
    pub lengths: Vec<usize>,
}

impl DescTensors {
    /// Shorthand for `DescBatch::new(descs, vocab_size).to_tensors(device)`.
    pub fn from_descs(descs: &[&[FeatureSet]], vocab_size: usize, device: &Device) -> Self {
        DescBatch::new(descs, vocab_size).to_tensors(device)
    }

    /// Number of items.
    pub fn batch(&self) -> usize {
        self.lengths.len()
    }

    /// Padded length.
    pub fn len(&self) -> usize {
        self.pad_mask.dims()[1]
    }

    /// Whether the padded length is zero (never, for tensors built by [`DescBatch`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Action candidates have the same representation as descriptions (Action feature sets).
pub type CandBatch = DescBatch;
/// Device-side candidate lists; `pad_mask` marks the non-existent candidates.
pub type CandTensors = DescTensors;

/// Configuration of [`FeatureEmbedding`].
#[derive(Config, Debug)]
pub struct FeatureEmbeddingConfig {
    /// Number of name tokens (token 0 = padding).
    pub vocab_size: usize,
    /// Embedding size.
    pub d_model: usize,
}

impl FeatureEmbeddingConfig {
    /// Initialise (lazily; callers materialise).
    pub fn init(&self, device: &Device) -> FeatureEmbedding {
        FeatureEmbedding {
            table: EmbeddingConfig::new(self.vocab_size + EXTRA_ROWS, self.d_model).init(device),
            vocab_size: self.vocab_size,
            d_model: self.d_model,
        }
    }
}

/// Sum of the five feature embeddings of each feature set.
#[derive(Module, Debug)]
pub struct FeatureEmbedding {
    /// Fused table `[vocab + 23, d_model]`.
    pub table: Embedding,
    /// Vocabulary size (offset of the first non-name row).
    pub vocab_size: usize,
    /// Embedding size.
    pub d_model: usize,
}

impl FeatureEmbedding {
    /// `[batch, len * 5]` row indices → `[batch, len, d_model]` summed embeddings.
    pub fn forward(&self, ids: Tensor<2, Int>) -> Tensor<3> {
        let [batch, cols] = ids.dims();
        let len = cols / FIELDS_PER_SET;
        self.table
            .forward(ids)
            .reshape([batch, len, FIELDS_PER_SET, self.d_model])
            .sum_dim(2)
            .reshape([batch, len, self.d_model])
    }
}
