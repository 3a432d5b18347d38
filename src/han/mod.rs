//! The human-assisted navigation (HAN) problem of §5.

pub mod assistant;
pub mod description;
pub mod generator;
pub mod house;
pub mod mp3d;
pub mod source;
pub mod stats;
pub mod tasks;
pub mod vocabulary;
pub mod world;
