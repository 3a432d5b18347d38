//! A world: the houses of one dataset with their token vocabulary, the 100 most frequent object
//! categories and every precomputed description. It is the HAN execution environment E of §2.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use super::description::{
    DescKind, DescTokens, EDIT_OBJECTS, FeatureSet, FeatureType, GOAL_RADIUS, HanDesc,
    HouseDescriptions, MAX_OBJECTS, STATE_RADIUS, SparseGoal, SparseState, relative, room_feature,
};
use super::house::{House, HouseSpec, UNREACHABLE};
use crate::framework::{ExecutionEnv, Rng};

/// Number of object categories that survive in sparse descriptions (§5).
pub const FREQUENT_OBJECTS: usize = 100;

/// The token vocabulary: special tokens, then room names, then object names by frequency.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tokens {
    pub names: Vec<String>,
    #[serde(skip)]
    index: HashMap<String, u32>,
}

impl Tokens {
    /// Padding (never a real feature set).
    pub const PAD: u32 = 0;
    pub const ACTION_GO: u32 = 1;
    pub const ACTION_STOP: u32 = 2;
    pub const SPECIAL: [&'static str; 3] = ["<pad>", "ActionGo", "ActionStop"];

    pub fn from_names(names: Vec<String>) -> Self {
        let index = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i as u32))
            .collect();
        Tokens { names, index }
    }

    pub fn id(&self, name: &str) -> Option<u32> {
        self.index.get(name).copied()
    }

    pub fn name(&self, id: u32) -> &str {
        self.names
            .get(id as usize)
            .map(String::as_str)
            .unwrap_or("<unknown>")
    }

    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

/// One feature set a person may keep when editing a description ([`World::edit_candidates`]).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct EditCandidate {
    /// The object's index in the house (`None` for the room's name).
    pub object: Option<usize>,
    /// Its distance from the described viewpoint in metres (0 for the room).
    pub metres: f32,
    pub feature: FeatureSet,
}

/// A state of the HAN execution environment: a viewpoint of a house.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct HanState {
    pub house: u16,
    pub node: u16,
}

/// The houses of a dataset and everything derived from them.
#[derive(Clone, Debug)]
pub struct World {
    pub houses: Vec<House>,
    pub tokens: Tokens,
    /// The [`FREQUENT_OBJECTS`] most frequent object categories over all houses.
    pub frequent: Vec<String>,
    pub descriptions: Vec<HouseDescriptions>,
    /// Token of every object, per house.
    pub object_tokens: Vec<Vec<u32>>,
    /// Token of every room, per house.
    pub room_tokens: Vec<Vec<u32>>,
    /// What a sparse d^g holds ([`DescKind::GoalSparse`]); set from the dataset config.
    pub sparse_goal: SparseGoal,
}

/// The world's token vocabulary (special tokens, room names sorted, then object names by
/// frequency, ties by name, so that it is deterministic) and its [`FREQUENT_OBJECTS`] most
/// frequent object names.
fn vocabulary_of(houses: &[House]) -> (Tokens, Vec<String>) {
    let mut counts: HashMap<&str, usize> = HashMap::new();
    let mut room_names: Vec<&str> = Vec::new();
    for h in houses {
        for o in &h.spec.objects {
            *counts.entry(o.name.as_str()).or_default() += 1;
        }
        room_names.extend(h.spec.rooms.iter().map(|r| r.name.as_str()));
    }
    room_names.sort_unstable();
    room_names.dedup();
    let mut objects: Vec<(&str, usize)> = counts.into_iter().collect();
    // Most frequent first, ties by name, so the vocabulary is deterministic.
    objects.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
    let frequent: Vec<String> = objects
        .iter()
        .take(FREQUENT_OBJECTS)
        .map(|(n, _)| n.to_string())
        .collect();
    let mut names: Vec<String> = Tokens::SPECIAL.iter().map(|s| s.to_string()).collect();
    for r in &room_names {
        if !names.iter().any(|n| n == r) {
            names.push(r.to_string());
        }
    }
    let room_count = names.len();
    for (o, _) in &objects {
        if !names[..room_count].iter().any(|n| n == o) {
            names.push(o.to_string());
        }
    }
    let tokens = Tokens::from_names(names);
    (tokens, frequent)
}

impl World {
    /// Validates the houses, builds the vocabulary and precomputes all descriptions.
    pub fn build(specs: Vec<HouseSpec>) -> anyhow::Result<Self> {
        anyhow::ensure!(
            specs.len() <= u16::MAX as usize,
            "at most 65535 houses are supported"
        );
        let houses = specs
            .into_iter()
            .map(House::new)
            .collect::<Result<Vec<_>, _>>()?;
        let (tokens, frequent) = vocabulary_of(&houses);
        let frequent_set: std::collections::HashSet<&str> =
            frequent.iter().map(String::as_str).collect();
        let desc_tokens = DescTokens {
            action_go: Tokens::ACTION_GO,
            action_stop: Tokens::ACTION_STOP,
        };
        let mut descriptions = Vec::with_capacity(houses.len());
        let mut object_tokens = Vec::with_capacity(houses.len());
        let mut room_tokens = Vec::with_capacity(houses.len());
        for h in &houses {
            let rt: Vec<u32> = h
                .spec
                .rooms
                .iter()
                .map(|r| tokens.id(&r.name).expect("room in vocabulary"))
                .collect();
            let ot: Vec<u32> = h
                .spec
                .objects
                .iter()
                .map(|o| tokens.id(&o.name).expect("object in vocabulary"))
                .collect();
            let freq: Vec<bool> = h
                .spec
                .objects
                .iter()
                .map(|o| frequent_set.contains(o.name.as_str()))
                .collect();
            descriptions.push(HouseDescriptions::build(h, &rt, &ot, &freq, desc_tokens));
            object_tokens.push(ot);
            room_tokens.push(rt);
        }
        Ok(World {
            houses,
            tokens,
            frequent,
            descriptions,
            object_tokens,
            room_tokens,
            sparse_goal: SparseGoal::TargetAndRoom,
        })
    }

    /// Rebuilds every sparse d^s under `what` (an evaluation-time diagnosis; see
    /// [`SparseState`]).
    pub fn set_sparse_state(&mut self, what: SparseState) {
        let frequent: std::collections::HashSet<u32> = self
            .frequent
            .iter()
            .filter_map(|n| self.tokens.id(n))
            .collect();
        for d in &mut self.descriptions {
            d.set_sparse_state(what, |t| frequent.contains(&t));
        }
    }

    pub fn house(&self, h: u16) -> &House {
        &self.houses[h as usize]
    }

    /// The name token of the room viewpoint `node` of house `house` lies in.
    pub fn room_token(&self, house: u16, node: u16) -> u32 {
        self.room_tokens[house as usize][self.house(house).room_of(node) as usize]
    }

    /// Index of the house with id `id`.
    pub fn house_index(&self, id: &str) -> Option<u16> {
        self.houses
            .iter()
            .position(|h| h.id() == id)
            .map(|i| i as u16)
    }

    /// π̂'s action candidates at `s`: one Action feature set per neighbour, then ActionStop.
    pub fn candidates(&self, s: HanState) -> &[FeatureSet] {
        self.descriptions[s.house as usize]
            .actions
            .row(s.node as usize)
    }

    /// Expands a description handle into its feature sets (appended to `out`).
    pub fn features(&self, d: HanDesc, out: &mut Vec<FeatureSet>) {
        let descs = &self.descriptions[d.house as usize];
        let node = d.node as usize;
        match d.kind {
            DescKind::StateDense => out.extend_from_slice(descs.state_dense.row(node)),
            DescKind::StateSparse => out.extend_from_slice(descs.state_sparse.row(node)),
            DescKind::GoalDense => out.extend_from_slice(descs.goal_dense.row(node)),
            DescKind::GoalSparse if self.sparse_goal == SparseGoal::TargetAndRoom => {
                self.target_and_room(d.house, d.node, d.extra, out)
            }
            DescKind::GoalSparse => {
                let row = descs.goal_sparse.row(node);
                out.extend_from_slice(&row[..1]);
                if let Some(target) = self.target_feature(d)
                    && !row.contains(&target)
                {
                    out.push(target);
                }
                out.extend_from_slice(&row[1..]);
            }
            DescKind::Edited => {
                let mut all = Vec::new();
                self.edit_candidates(d.house, d.node, &mut all);
                out.extend(
                    all.iter()
                        .enumerate()
                        .filter(|&(k, _)| k < 32 && d.extra & (1 << k) != 0)
                        .map(|(_, c)| c.feature),
                );
            }
            DescKind::NextAction => {
                let h = self.house(d.house);
                out.push(relative(
                    Tokens::ACTION_GO,
                    FeatureType::Action,
                    h.pos(d.node),
                    h.pos(d.extra as u16),
                ));
            }
        }
    }

    /// What a person may keep in a description of `node` (`hari play`): the room's name, then
    /// the [`EDIT_OBJECTS`] nearest objects, nearest first, ties by object index — the order of
    /// the dense descriptions, so that a dense d^s or d^g is a prefix-closed selection of them.
    pub fn edit_candidates(&self, house: u16, node: u16, out: &mut Vec<EditCandidate>) {
        let h = self.house(house);
        let p = h.pos(node);
        out.clear();
        out.push(EditCandidate {
            object: None,
            metres: 0.0,
            feature: room_feature(self.room_token(house, node)),
        });
        let mut near: Vec<(f32, usize)> = h
            .spec
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let (dx, dy, dz) = (o.pos[0] - p[0], o.pos[1] - p[1], o.pos[2] - p[2]);
                ((dx * dx + dy * dy + dz * dz).sqrt(), i)
            })
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        out.extend(
            near.iter()
                .take(EDIT_OBJECTS)
                .map(|&(metres, i)| EditCandidate {
                    object: Some(i),
                    metres,
                    feature: relative(
                        self.object_tokens[house as usize][i],
                        FeatureType::Object,
                        p,
                        h.spec.objects[i].pos,
                    ),
                }),
        );
    }

    /// The [`DescKind::Edited`] mask that keeps exactly the feature sets of `d`, a dense d^s or
    /// d^g; `None` for other kinds.
    pub fn dense_mask(&self, d: HanDesc) -> Option<u32> {
        let radius = match d.kind {
            DescKind::StateDense => STATE_RADIUS,
            DescKind::GoalDense => GOAL_RADIUS,
            _ => return None,
        };
        let mut all = Vec::new();
        self.edit_candidates(d.house, d.node, &mut all);
        let objects = all[1..]
            .iter()
            .take(MAX_OBJECTS)
            .take_while(|c| c.metres < radius)
            .count();
        Some((1u32 << (objects + 1)) - 1)
    }

    /// The appendix's sparse d^g: the goal room's name and the target object `target` seen
    /// from the goal viewpoint `goal`.
    pub fn target_and_room(&self, house: u16, goal: u16, target: u32, out: &mut Vec<FeatureSet>) {
        out.push(room_feature(self.room_token(house, goal)));
        out.extend(self.target_feature(HanDesc {
            house,
            node: goal,
            kind: DescKind::GoalSparse,
            extra: target,
        }));
    }

    /// The target object's feature set in a sparse d^g, seen from the goal viewpoint.
    fn target_feature(&self, d: HanDesc) -> Option<FeatureSet> {
        let h = self.house(d.house);
        let o = h.spec.objects.get(d.extra as usize)?;
        let name = self.object_tokens[d.house as usize][d.extra as usize];
        Some(relative(name, FeatureType::Object, h.pos(d.node), o.pos))
    }

    /// Hop distance between two viewpoints of one house.
    #[inline]
    pub fn dist(&self, a: HanState, b: HanState) -> u8 {
        debug_assert_eq!(a.house, b.house);
        self.houses[a.house as usize].dist(a.node, b.node)
    }
}

impl ExecutionEnv for World {
    type State = HanState;
    /// A move: the neighbouring viewpoint to go to.
    type Action = u16;
    type Desc = HanDesc;

    /// ρ(s): the agent's own, sparse, description of where it is.
    #[inline]
    fn perceive(&self, s: HanState, _rng: &mut Rng) -> HanDesc {
        HanDesc {
            house: s.house,
            node: s.node,
            kind: DescKind::StateSparse,
            extra: 0,
        }
    }

    #[inline]
    fn transition(&self, s: HanState, a: u16, _rng: &mut Rng) -> HanState {
        debug_assert!(
            self.houses[s.house as usize]
                .neighbours(s.node)
                .contains(&a),
            "move to a non-neighbour"
        );
        HanState {
            house: s.house,
            node: a,
        }
    }

    /// The unweighted shortest-path length from s to g (§6 "Settings").
    #[inline]
    fn task_error(&self, s: HanState, g: HanState) -> f32 {
        let d = self.dist(s, g);
        if d == UNREACHABLE {
            f32::from(UNREACHABLE)
        } else {
            f32::from(d)
        }
    }
}
