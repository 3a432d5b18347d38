//! crates.io's `macerator` 0.5.2, re-exported whole but built without its `avx512` feature (see
//! Cargo.toml): every dispatched kernel then runs the same AVX2 (x86-64-v3) code on every CPU that
//! has AVX2, with or without AVX-512, and a seed gives the same numbers on both.
#![no_std]
pub use upstream::*;
