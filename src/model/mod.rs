//! The neural models of the appendix as burn 0.22 modules.
//!
//! burn 0.22 modules and tensors carry no backend type parameter: the backend is chosen at run
//! time by the [`burn::tensor::Device`] the parameters are created on (see [`backend`]). Create
//! a model on `kind.autodiff_device()` to train it, on `kind.device()` (or call
//! `Module::valid()`) for frozen inference.
//!
//! * [`features`]: descriptions / candidate lists → padded tensors; summed feature embedding.
//! * [`execution`]: π̂ (encoder + decoder, `encode` / `step`, DAgger cross-entropy).
//! * [`intention`]: ψθ actor and V_φ critic (single-step LSTMs), masking and sampling helpers.

pub mod backend;
pub mod execution;
pub mod features;
pub mod intention;

pub use backend::{BackendKind, UnknownBackend};
pub use execution::{
    Encoded, ExecutionModel, ExecutionModelConfig, Memory, NEG_LOGIT, Segment,
    action_cross_entropy, action_cross_entropy_from, argmax_rows, decode_rows,
};
pub use features::{
    CandBatch, CandTensors, DescBatch, DescTensors, FeatureEmbedding, FeatureEmbeddingConfig,
};
pub use intention::{
    IntentionActor, IntentionCritic, IntentionInput, IntentionModelConfig, LstmCell,
    LstmCellConfig, RecurrentState, greedy_masked, legal_mask, masked_entropy, masked_log_prob,
    masked_log_softmax, masked_logits, masked_softmax, prob_summary, sample_masked,
};
