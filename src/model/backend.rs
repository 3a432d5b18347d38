//! Run-time backend selection.
//!
//! burn 0.22 has no backend type parameter: `Tensor<D, K>` and every module are backend-free,
//! and the [`Device`] a tensor lives on decides (at run time, through `burn-dispatch`) which
//! backend executes it. `Device::flex()` is the pure-Rust Flex backend (threaded with rayon,
//! SIMD), `Device::ndarray()` the deprecated NdArray backend (single-threaded in this crate's
//! feature set). Autodiff is a device decorator: `device.autodiff()` records gradients for
//! tensors created on it, `device.without_autodiff()` removes it again.

use std::fmt;
use std::str::FromStr;

use burn::tensor::Device;

/// Sizes the process-wide rayon pool that burn-flex computes on (`0` = one thread per core).
/// The pool is built once per process: later calls, and calls after burn first used it, keep
/// the pool that exists (returns `false`).
pub fn set_cpu_threads(threads: usize) -> bool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .is_ok()
}

/// CPU backend to run the models on.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Default)]
pub enum BackendKind {
    /// `burn-flex` (pure Rust, SIMD, rayon-threaded): `Device::flex()`.
    #[default]
    Flex,
    /// `burn-ndarray` (deprecated in 0.22, single-threaded here): `Device::ndarray()`.
    Ndarray,
}

impl BackendKind {
    /// Every kind, for benches and sweeps.
    pub const ALL: [BackendKind; 2] = [BackendKind::Flex, BackendKind::Ndarray];

    /// Plain device (no autodiff): frozen inference, e.g. π̂ while training ψθ.
    #[allow(deprecated)] // Device::ndarray is deprecated in 0.22 but still supported.
    pub fn device(self) -> Device {
        match self {
            BackendKind::Flex => Device::flex(),
            BackendKind::Ndarray => Device::ndarray(),
        }
    }

    /// Autodiff device over the same backend, for training.
    pub fn autodiff_device(self) -> Device {
        self.device().autodiff()
    }

    /// `autodiff_device()` when `train`, else `device()`.
    pub fn device_for(self, train: bool) -> Device {
        if train {
            self.autodiff_device()
        } else {
            self.device()
        }
    }

    /// Lower-case name (what [`FromStr`] accepts).
    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Flex => "flex",
            BackendKind::Ndarray => "ndarray",
        }
    }
}

impl fmt::Display for BackendKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Error of [`BackendKind::from_str`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown backend {0:?} (expected \"flex\" or \"ndarray\")")]
pub struct UnknownBackend(pub String);

impl FromStr for BackendKind {
    type Err = UnknownBackend;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "flex" => Ok(BackendKind::Flex),
            "ndarray" | "nd-array" | "nd_array" => Ok(BackendKind::Ndarray),
            _ => Err(UnknownBackend(s.to_string())),
        }
    }
}

/// Seed the backend RNG used by parameter initialisation and dropout.
///
/// In 0.22 both CPU backends keep ONE process-global RNG (`SEED` mutex), whatever device is
/// passed: seeding, then initialising a model, is only reproducible if no other thread draws
/// from that RNG in between. The model `init` functions materialise every (lazy) parameter
/// immediately so that the draws happen right after the seed.
pub fn seed(device: &Device, seed: u64) {
    device.seed(seed);
}
