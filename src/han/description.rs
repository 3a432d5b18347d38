//! State descriptions (§5 "State Description", appendix "Representation of State Descriptions"):
//! a description is a set of feature sets (name, horizontal angle, vertical angle, distance,
//! type ∈ {Object, Room, Action}).

use serde::{Deserialize, Serialize};

/// Number of horizontal-angle bins (30° each, 0 = +y, clockwise).
pub const HORZ_BINS: usize = 12;
/// Number of vertical-angle bins (−30°, 0°, +30°).
pub const VERT_BINS: usize = 3;
/// Number of distance bins (floor of metres, capped at 4).
pub const DIST_BINS: usize = 5;
/// Number of feature-set types.
pub const TYPE_BINS: usize = 3;

/// Type of a feature set.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum FeatureType {
    Object = 0,
    Room = 1,
    Action = 2,
}

/// One feature set f = (f^name, f^horz, f^vert, f^dist, f^type); `name` is a token id of
/// the world's [`crate::han::world::Tokens`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct FeatureSet {
    pub name: u32,
    /// Horizontal bin k: heading π/6·k, 0 ≤ k < 12.
    pub horz: u8,
    /// Vertical bin k + 1 for elevation π/6·k, −1 ≤ k ≤ 1 (so 0, 1, 2).
    pub vert: u8,
    /// Distance bin: ⌊metres⌋ capped at 4.
    pub dist: u8,
    pub kind: FeatureType,
}
