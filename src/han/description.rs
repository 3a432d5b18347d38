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

/// Objects farther than this (metres, exclusive) are left out of a dense d^s.
pub const STATE_RADIUS: f32 = 5.0;
/// Objects farther than this (metres, exclusive) are left out of a dense d^g.
pub const GOAL_RADIUS: f32 = 3.0;
/// At most this many objects in a description (M_max, Table 4).
pub const MAX_OBJECTS: usize = 20;

/// Heading bin of the vector (dx, dy): atan2(dx, dy) (0 = +y, clockwise) rounded to the nearest
/// of the 12 multiples of 30°.
#[inline]
pub fn horz_bin(dx: f32, dy: f32) -> u8 {
    let deg = dx.atan2(dy).to_degrees().rem_euclid(360.0);
    ((deg / 30.0).round() as u32 % HORZ_BINS as u32) as u8
}

/// Elevation bin of (dx, dy, dz): the elevation angle rounded to the nearest of −30°, 0°, +30°
/// (clamped), returned as 0, 1, 2.
#[inline]
pub fn vert_bin(dx: f32, dy: f32, dz: f32) -> u8 {
    let elev = dz.atan2((dx * dx + dy * dy).sqrt()).to_degrees();
    ((elev / 30.0).round().clamp(-1.0, 1.0) as i32 + 1) as u8
}

/// Distance bin: ⌊d⌋ metres capped at 4.
#[inline]
pub fn dist_bin(d: f32) -> u8 {
    (d.max(0.0).floor() as u32).min(DIST_BINS as u32 - 1) as u8
}

/// The feature set of a thing at `to` seen from `from`.
pub fn relative(name: u32, kind: FeatureType, from: [f32; 3], to: [f32; 3]) -> FeatureSet {
    let (dx, dy, dz) = (to[0] - from[0], to[1] - from[1], to[2] - from[2]);
    FeatureSet {
        name,
        horz: horz_bin(dx, dy),
        vert: vert_bin(dx, dy, dz),
        dist: dist_bin((dx * dx + dy * dy + dz * dz).sqrt()),
        kind,
    }
}

/// A room's feature set: its name, with zero angles and distance.
pub fn room_feature(name: u32) -> FeatureSet {
    FeatureSet {
        name,
        horz: 0,
        vert: 0,
        dist: 0,
        kind: FeatureType::Room,
    }
}

/// Variable-length lists stored back to back (compressed sparse rows).
#[derive(Clone, Debug, Default)]
pub struct Csr<T> {
    start: Vec<u32>,
    items: Vec<T>,
}

impl<T: Copy> Csr<T> {
    pub fn new() -> Self {
        Csr {
            start: vec![0],
            items: Vec::new(),
        }
    }

    pub fn push_row(&mut self, row: impl IntoIterator<Item = T>) {
        self.items.extend(row);
        self.start.push(self.items.len() as u32);
    }

    #[inline]
    pub fn row(&self, i: usize) -> &[T] {
        &self.items[self.start[i] as usize..self.start[i + 1] as usize]
    }

    pub fn rows(&self) -> usize {
        self.start.len() - 1
    }
}

/// What a sparse d^s holds. §5's (the default, and the only one any stage is trained or
/// evaluated with) drops the room name and the objects outside the 100 most frequent
/// categories; the others put back one or both, so that an evaluation can measure what each part
/// of a dense d^s is worth to a trained π̂ (`hari eval --sparse-state`, a diagnosis only).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SparseState {
    /// §5: no room name, frequent objects only.
    FrequentObjects,
    /// The room name put back, frequent objects only.
    FrequentObjectsAndRoom,
    /// Every object of the dense d^s, no room name.
    AllObjects,
    /// The dense d^s itself.
    Dense,
}

impl SparseState {
    pub const ALL: [SparseState; 4] = [
        Self::FrequentObjects,
        Self::FrequentObjectsAndRoom,
        Self::AllObjects,
        Self::Dense,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Self::FrequentObjects => "frequent_objects",
            Self::FrequentObjectsAndRoom => "frequent_objects_and_room",
            Self::AllObjects => "all_objects",
            Self::Dense => "dense",
        }
    }

    /// The sparse d^s of a viewpoint from its dense one (room first, then objects).
    /// `frequent(token)` says whether an object category is among the most frequent.
    pub fn from_dense<'a>(
        self,
        dense: &'a [FeatureSet],
        frequent: impl Fn(u32) -> bool + 'a,
    ) -> impl Iterator<Item = FeatureSet> + 'a {
        let room = matches!(self, Self::FrequentObjectsAndRoom | Self::Dense);
        let tail = matches!(self, Self::AllObjects | Self::Dense);
        dense.iter().copied().filter(move |f| match f.kind {
            FeatureType::Room => room,
            _ => tail || frequent(f.name),
        })
    }
}

impl std::str::FromStr for SparseState {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|v| v.name()).collect();
                format!(
                    "'{s}' is not a sparse d^s; expected one of {}",
                    names.join(", ")
                )
            })
    }
}

/// Which precomputed description a [`HanDesc`] names.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum DescKind {
    /// Dense d^s: room name + ≤ 20 nearest objects closer than 5 m.
    StateDense,
    /// Sparse d^s: the dense one without the room name and without infrequent objects.
    StateSparse,
    /// Dense d^g: room name + ≤ 20 nearest objects closer than 3 m.
    GoalDense,
    /// Sparse d^g of a task request (object index of the target in `extra`, `u32::MAX` for
    /// none): by default the appendix's room name + target object; with
    /// [`SparseGoal::FrequentObjects`] also the frequent objects of the
    /// dense d^g.
    GoalSparse,
    /// The Action feature set of the move from `node` to the neighbour `extra` (the assistant's
    /// answer to `Sub` when the agent is adjacent to the subgoal).
    NextAction,
    /// A person's edit of a description of `node` (`hari play`): the feature sets of
    /// [`crate::han::world::World::edit_candidates`] whose bit is set in `extra` (bit 0 the
    /// room's name, bit k the k-th nearest object), in candidate order.
    Edited,
}

/// Objects a person may pick from when editing a description: the nearest [`EDIT_OBJECTS`] of
/// the house, which include every object of the dense d^s and d^g (≤ [`MAX_OBJECTS`], nearest
/// first).
pub const EDIT_OBJECTS: usize = 31;

/// A description handle: which precomputed description of which viewpoint. Expanding it into
/// feature sets is [`crate::han::world::World::features`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct HanDesc {
    pub house: u16,
    pub node: u16,
    pub kind: DescKind,
    pub extra: u32,
}

/// Every description of every viewpoint of one house, computed once.
#[derive(Clone, Debug)]
pub struct HouseDescriptions {
    pub state_dense: Csr<FeatureSet>,
    pub state_sparse: Csr<FeatureSet>,
    pub goal_dense: Csr<FeatureSet>,
    /// Without the target object (added per task).
    pub goal_sparse: Csr<FeatureSet>,
    /// Per viewpoint: one Action feature set per neighbour (in [`crate::han::house::House::neighbours`]
    /// order), then ActionStop — π̂'s action candidates.
    pub actions: Csr<FeatureSet>,
}

/// Token ids the descriptions need.
#[derive(Copy, Clone, Debug)]
pub struct DescTokens {
    pub action_go: u32,
    pub action_stop: u32,
}

impl HouseDescriptions {
    /// Rebuilds every sparse d^s from the dense one under `what` (see [`SparseState`]).
    pub fn set_sparse_state(&mut self, what: SparseState, frequent: impl Fn(u32) -> bool + Copy) {
        let mut sparse = Csr::new();
        for v in 0..self.state_dense.rows() {
            sparse.push_row(what.from_dense(self.state_dense.row(v), frequent));
        }
        self.state_sparse = sparse;
    }

    /// Precomputes all descriptions of `house`. `room_token[r]` and `object_token[o]` are the name
    /// tokens of room r and object o; `frequent[o]` says whether o survives sparsification.
    pub fn build(
        house: &crate::han::house::House,
        room_token: &[u32],
        object_token: &[u32],
        frequent: &[bool],
        tokens: DescTokens,
    ) -> Self {
        let objects = &house.spec.objects;
        let mut d = HouseDescriptions {
            state_dense: Csr::new(),
            state_sparse: Csr::new(),
            goal_dense: Csr::new(),
            goal_sparse: Csr::new(),
            actions: Csr::new(),
        };
        let mut near: Vec<(f32, usize)> = Vec::with_capacity(objects.len());
        for v in 0..house.len() as u16 {
            let p = house.pos(v);
            near.clear();
            for (i, o) in objects.iter().enumerate() {
                let (dx, dy, dz) = (o.pos[0] - p[0], o.pos[1] - p[1], o.pos[2] - p[2]);
                let dist = (dx * dx + dy * dy + dz * dz).sqrt();
                if dist < STATE_RADIUS {
                    near.push((dist, i));
                }
            }
            // Nearest first, ties by object id.
            near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let room = room_feature(room_token[house.room_of(v) as usize]);
            let feat = |&(_, i): &(f32, usize)| {
                relative(object_token[i], FeatureType::Object, p, objects[i].pos)
            };
            let state: Vec<(f32, usize)> = near.iter().copied().take(MAX_OBJECTS).collect();
            let goal: Vec<(f32, usize)> = near
                .iter()
                .copied()
                .filter(|x| x.0 < GOAL_RADIUS)
                .take(MAX_OBJECTS)
                .collect();
            d.state_dense
                .push_row(std::iter::once(room).chain(state.iter().map(feat)));
            d.state_sparse
                .push_row(state.iter().filter(|x| frequent[x.1]).map(feat));
            d.goal_dense
                .push_row(std::iter::once(room).chain(goal.iter().map(feat)));
            d.goal_sparse.push_row(
                std::iter::once(room).chain(goal.iter().filter(|x| frequent[x.1]).map(feat)),
            );
            let actions = house
                .neighbours(v)
                .iter()
                .map(|&u| relative(tokens.action_go, FeatureType::Action, p, house.pos(u)))
                .chain(std::iter::once(FeatureSet {
                    name: tokens.action_stop,
                    horz: 0,
                    vert: 0,
                    dist: 0,
                    kind: FeatureType::Action,
                }));
            d.actions.push_row(actions);
        }
        d
    }
}

/// The sparse goal description d^g₁ the agent reads from a task request.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SparseGoal {
    /// The appendix's sparse d^g: the target object's feature set and the goal room's name (the
    /// variant π̂ is pre-trained on). The default: it reproduces Table 1's dense-goal gain.
    TargetAndRoom,
    /// §5 read literally: the dense d^g (room + objects within 3 m) less the objects outside the
    /// 100 most frequent categories, plus the target. It keeps most of the dense d^g (9.2 of its
    /// 11.4 feature sets on average in `small`), so Goal adds little.
    FrequentObjects,
}
