//! Procedural houses shaped like Matterport3D's (the embedded default world).
//!
//! Every floor is a hallway spine with rooms on both sides; public rooms (living, dining, kitchen)
//! open onto each other, bedrooms may carry a closet or an ensuite bathroom at their back, the
//! ground floor may end in an entryway, porch, yard and garage, and floors are joined by U-shaped
//! stair flights in a stairwell off the hallway, at a place drawn per house (or, with
//! [`StairPlacement::WestEnd`], beyond the hallway's west end in every house). Viewpoints sit
//! on a jittered grid about [`GeneratorConfig::spacing`] metres apart at camera height; edges
//! join near viewpoints of a room (a spanning tree plus most other pairs within
//! [`GeneratorConfig::edge_radius`]) and pass through doorways and open plans between rooms, so
//! the graph is connected. Objects are drawn per room by category weight × room affinity and
//! placed inside the room at the category's height. Everything is a pure function of
//! `(config, vocabulary, seed, house index)`.

use burn::config::Config;
use rand::Rng;
use rand_pcg::Pcg64;

use super::house::HouseSpec;
use super::vocabulary::Vocabulary;

mod builder;
mod floors;
mod objects;
mod program;
mod stairs;

use builder::Builder;
use objects::Sampler;

/// Settings of the procedural house generator.
#[derive(Config, Debug)]
pub struct GeneratorConfig {
    /// Target distance between neighbouring viewpoints of a room, metres.
    #[config(default = 2.0)]
    pub spacing: f32,
    /// Random displacement of a viewpoint from its grid cell centre, as a fraction of the cell.
    #[config(default = 0.15)]
    pub jitter: f32,
    /// Viewpoints of a room closer than this (metres) are candidates for an edge.
    #[config(default = 2.7)]
    pub edge_radius: f32,
    /// Probability of keeping a candidate edge that is not on the room's spanning tree.
    #[config(default = 0.8)]
    pub edge_keep: f32,
    /// Camera height above the floor, metres (Matterport3D: ≈ 1.5).
    #[config(default = 1.5)]
    pub camera_height: f32,
    /// Mean storey height, metres.
    #[config(default = 3.0)]
    pub floor_height: f32,
    /// Probabilities of 1, 2 and 3 floors (Matterport3D: about 37 %, 41 %, 22 %).
    #[config(default = "[0.37, 0.41, 0.22]")]
    pub floor_probs: [f32; 3],
    /// Fewest bedrooms of a house.
    #[config(default = 1)]
    pub min_bedrooms: usize,
    /// Most bedrooms of a house.
    #[config(default = 5)]
    pub max_bedrooms: usize,
    /// Scale of the probabilities of optional rooms (office, laundry, tv, …).
    #[config(default = 1.0)]
    pub extra_rooms: f32,
    /// Longest hallway region before the spine is split into several hallway regions, metres.
    #[config(default = 8.0)]
    pub hallway_max: f32,
    /// Objects per square metre of floor.
    #[config(default = 0.42)]
    pub object_density: f32,
    /// Probability of placing each of a room type's signature objects (bed in a bedroom, …).
    #[config(default = 0.85)]
    pub anchor_prob: f32,
    /// Fewest viewpoints of a house.
    #[config(default = 40)]
    pub min_nodes: usize,
    /// Most viewpoints of a house.
    #[config(default = 250)]
    pub max_nodes: usize,
    /// Where the stairwell joining the floors stands: `along_hallway` (the default: a room off
    /// the hallway at a random distance along it, the same on every floor) or `west_end` (in
    /// line with the hallway, beyond its west end, beside the public rooms: the same place in
    /// every house, which made stairs tasks the easiest of unseen houses). See README "Worlds".
    #[config(default = "StairPlacement::AlongHallway")]
    pub stairs: StairPlacement,
    /// How a house is turned on the ground plane: `random` (the default: a multiple of 90°
    /// and a mirror image, drawn per house, as Matterport3D scans face any way) or `aligned`
    /// (every house laid out facing the same way: the entrance always east, the public rooms
    /// always north, which descriptions' absolute headings expose). See README "Worlds".
    #[config(default = "Orientation::Random")]
    pub orientation: Orientation,
}

/// How a procedural house is turned ([`GeneratorConfig::orientation`]).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Orientation {
    /// As laid out: hallway along +x, entrance at its east end, public rooms at +y.
    Aligned,
    /// Turned by k·90° (k uniform in 0..4) about the origin, then mirrored (x → −x) with
    /// probability ½; drawn from a stream of its own, so the layout is the aligned one's.
    Random,
}

/// Where a house's stairwell stands ([`GeneratorConfig::stairs`]).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StairPlacement {
    /// In line with the hallway spine, beyond its west end (x < 0): every house alike.
    WestEnd,
    /// On side 1 of the hallway, `STAIRWELL_W` metres wide, starting at a uniformly drawn
    /// distance along it; side 1's rooms are laid out around it.
    AlongHallway,
}

impl GeneratorConfig {
    /// The configuration as recorded in a world's stamp (and so in every run hash). `stairs`
    /// is left out when it is `west_end`, and `orientation` when it is `aligned`, so that the
    /// stages trained before each option existed (on that layout) keep their names.
    pub fn stamp(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).expect("generator config serialises");
        if let Some(m) = v.as_object_mut() {
            if self.stairs == StairPlacement::WestEnd {
                m.remove("stairs");
            }
            if self.orientation == Orientation::Aligned {
                m.remove("orientation");
            }
        }
        v
    }
}

impl Default for GeneratorConfig {
    fn default() -> Self {
        Self::new()
    }
}

/// `n` houses `proc-<seed>-0` … `proc-<seed>-<n-1>`.
pub fn generate_houses(
    cfg: &GeneratorConfig,
    vocab: &Vocabulary,
    n: usize,
    seed: u64,
) -> Vec<HouseSpec> {
    let sampler = Sampler::new(vocab);
    (0..n)
        .map(|i| generate_with(cfg, vocab, &sampler, seed, i))
        .collect()
}

/// House `index` of the world seeded by `seed` (id `proc-<seed>-<index>`).
pub fn generate_house(
    cfg: &GeneratorConfig,
    vocab: &Vocabulary,
    seed: u64,
    index: usize,
) -> HouseSpec {
    generate_with(cfg, vocab, &Sampler::new(vocab), seed, index)
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn rng_for(seed: u64, index: usize) -> Pcg64 {
    let a = splitmix(seed);
    let b = splitmix(a ^ splitmix(index as u64 ^ 0x5eed));
    Pcg64::new(((a as u128) << 64) | b as u128, index as u128)
}

fn generate_with(
    cfg: &GeneratorConfig,
    vocab: &Vocabulary,
    sampler: &Sampler,
    seed: u64,
    index: usize,
) -> HouseSpec {
    let mut rng = rng_for(seed, index);
    let id = format!("proc-{seed}-{index}");
    let mut scale = 1.0f32;
    let mut best: Option<(usize, HouseSpec)> = None;
    for _ in 0..64 {
        let mut b = Builder::new(cfg, vocab, scale);
        b.build(&mut rng);
        let n = b.pos.len();
        let miss = if n < cfg.min_nodes {
            scale *= 0.97;
            cfg.min_nodes - n
        } else if n > cfg.max_nodes {
            scale *= 1.03;
            n - cfg.max_nodes
        } else {
            0
        };
        if best.as_ref().is_none_or(|(m, _)| miss < *m) {
            b.place_objects(sampler, &mut rng);
            best = Some((miss, b.finish(id.clone())));
        }
        if miss == 0 {
            break;
        }
    }
    let mut spec = best.expect("at least one attempt").1;
    if cfg.orientation == Orientation::Random {
        turn(
            &mut spec,
            &mut rng_for(crate::streams::Stream::HouseTurn.seed(seed), index),
        );
    }
    spec
}

/// Turns a house by k·90° about the origin and mirrors it with probability ½ (exact in floats:
/// only swaps and negations), viewpoints and objects alike.
fn turn(spec: &mut HouseSpec, rng: &mut Pcg64) {
    let k = rng.random_range(0..4u8);
    let mirror = rng.random_bool(0.5);
    let map = |p: &mut [f32; 3]| {
        let (x, y) = (p[0], p[1]);
        let (x, y) = match k {
            0 => (x, y),
            1 => (-y, x),
            2 => (-x, -y),
            _ => (y, -x),
        };
        p[0] = if mirror { -x } else { x };
        p[1] = y;
    };
    spec.pos.iter_mut().for_each(map);
    spec.objects.iter_mut().for_each(|o| map(&mut o.pos));
}
