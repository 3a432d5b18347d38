//! The human-assisted navigation (HAN) problem of §5.

pub mod description;
pub mod generator;
pub mod house;
pub mod mp3d;
pub mod stats;
pub mod vocabulary;
