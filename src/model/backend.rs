//! Run-time backend selection.
//!
//! burn 0.22 has no backend type parameter: `Tensor<D, K>` and every module are backend-free,
//! and the [`Device`] a tensor lives on decides (at run time, through `burn-dispatch`) which
//! backend executes it. `Device::flex()` is the pure-Rust Flex backend (threaded with rayon,
//! SIMD), `Device::ndarray()` the deprecated NdArray backend (single-threaded in this crate's
//! feature set). Autodiff is a device decorator: `device.autodiff()` records gradients for
//! tensors created on it, `device.without_autodiff()` removes it again.
//!
//! The GPU backends are cargo features: `--features wgpu` adds `--backend wgpu`
//! (`Device::wgpu(DeviceKind::DefaultDevice)`, wgpu's own adapter choice) and `--features cuda`
//! adds `--backend cuda` (`Device::cuda(0)`). They compile here but were never run on a GPU by
//! this project; a CPU build refuses their names with the feature to enable.

use std::fmt;
use std::str::FromStr;

use burn::tensor::Device;

/// Sizes the process-wide rayon pool that burn-flex computes on (`0` = one thread per core).
/// The pool is built once per process: later calls, and calls after burn first used it, keep
/// the pool that exists (returns `false`). Its workers get the main thread's 8 MiB stack, as
/// the CLI runs whole commands on one (burn-autodiff's graph traversal recurses).
pub fn set_cpu_threads(threads: usize) -> bool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .stack_size(8 << 20)
        .build_global()
        .is_ok()
}

/// Backend to run the models on.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Default)]
pub enum BackendKind {
    /// `burn-flex` (pure Rust, SIMD, rayon-threaded): `Device::flex()`.
    #[default]
    Flex,
    /// `burn-ndarray` (deprecated in 0.22, single-threaded here): `Device::ndarray()`.
    Ndarray,
    /// burn-wgpu on wgpu's default adapter (cargo feature `wgpu`).
    #[cfg(feature = "wgpu")]
    Wgpu,
    /// burn-cuda on CUDA device 0 (cargo feature `cuda`).
    #[cfg(feature = "cuda")]
    Cuda,
}

impl BackendKind {
    /// The CPU kinds, which every build has: for benches and sweeps.
    pub const ALL: [BackendKind; 2] = [BackendKind::Flex, BackendKind::Ndarray];

    /// Plain device (no autodiff): frozen inference, e.g. π̂ while training ψθ.
    #[allow(deprecated)] // Device::ndarray is deprecated in 0.22 but still supported.
    pub fn device(self) -> Device {
        match self {
            BackendKind::Flex => Device::flex(),
            BackendKind::Ndarray => Device::ndarray(),
            #[cfg(feature = "wgpu")]
            BackendKind::Wgpu => Device::wgpu(burn::tensor::DeviceKind::DefaultDevice),
            #[cfg(feature = "cuda")]
            BackendKind::Cuda => Device::cuda(0),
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
            #[cfg(feature = "wgpu")]
            BackendKind::Wgpu => "wgpu",
            #[cfg(feature = "cuda")]
            BackendKind::Cuda => "cuda",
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
pub enum UnknownBackend {
    #[error(
        "unknown backend {0:?} (expected flex or ndarray, or wgpu / cuda in a build with that cargo feature)"
    )]
    Unknown(String),
    #[error(
        "backend {0:?} is not in this build: rebuild with `cargo build --release --features {0}`"
    )]
    NotBuilt(&'static str),
}

impl FromStr for BackendKind {
    type Err = UnknownBackend;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "flex" => Ok(BackendKind::Flex),
            "ndarray" | "nd-array" | "nd_array" => Ok(BackendKind::Ndarray),
            #[cfg(feature = "wgpu")]
            "wgpu" => Ok(BackendKind::Wgpu),
            #[cfg(not(feature = "wgpu"))]
            "wgpu" => Err(UnknownBackend::NotBuilt("wgpu")),
            #[cfg(feature = "cuda")]
            "cuda" => Ok(BackendKind::Cuda),
            #[cfg(not(feature = "cuda"))]
            "cuda" => Err(UnknownBackend::NotBuilt("cuda")),
            _ => Err(UnknownBackend::Unknown(s.to_string())),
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

/// Draws every parameter of `m` from the device's RNG now, in the module's order (as
/// `Module::valid` does). burn 0.22 draws a parameter lazily, at its first use
/// (`Module::materialize` does not force it), so a model first run later draws wherever that
/// happens: after another seed, or interleaved with another thread's draws.
pub fn draw_all<M: burn::module::Module>(m: &M) {
    struct Draw;
    impl burn::module::ModuleVisitor for Draw {
        fn visit_float<const D: usize>(
            &mut self,
            p: &burn::module::Param<burn::tensor::Tensor<D>>,
        ) {
            let _ = p.val();
        }
    }
    m.visit(&mut Draw);
}
