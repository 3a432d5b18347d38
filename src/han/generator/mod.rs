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

use super::house::{HouseSpec, Object, Room};
use super::vocabulary::Vocabulary;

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

/// Width (along the hallway) and depth of a stairwell off the hallway, metres.
const STAIRWELL_W: f32 = 4.0;
const STAIRWELL_D: f32 = 2.6;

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

/// Per-room-type cumulative category weights (weight × affinity).
struct Sampler {
    cum: Vec<Vec<f32>>,
}

impl Sampler {
    fn new(vocab: &Vocabulary) -> Self {
        let cum = (0..vocab.room_types.len())
            .map(|r| {
                let mut acc = 0.0;
                vocab
                    .categories
                    .iter()
                    .map(|c| {
                        acc += c.weight.max(0.0)
                            * c.room_affinity.get(r).copied().unwrap_or(1.0).max(0.0);
                        acc
                    })
                    .collect()
            })
            .collect();
        Sampler { cum }
    }

    fn draw(&self, room_type: usize, rng: &mut Pcg64) -> Option<usize> {
        let cum = self.cum.get(room_type)?;
        let total = *cum.last()?;
        if total <= 0.0 {
            return None;
        }
        let u = rng.random::<f32>() * total;
        Some(cum.partition_point(|&c| c <= u).min(cum.len() - 1))
    }
}

#[derive(Clone, Copy, Debug)]
struct Rect {
    x0: f32,
    y0: f32,
    x1: f32,
    y1: f32,
}

impl Rect {
    fn new(x0: f32, y0: f32, x1: f32, y1: f32) -> Self {
        Rect {
            x0: x0.min(x1),
            y0: y0.min(y1),
            x1: x0.max(x1),
            y1: y0.max(y1),
        }
    }
    fn w(&self) -> f32 {
        self.x1 - self.x0
    }
    fn h(&self) -> f32 {
        self.y1 - self.y0
    }
    fn area(&self) -> f32 {
        self.w() * self.h()
    }
}

struct RoomGeo {
    ty: usize,
    rect: Rect,
    floor_z: f32,
    nodes: Vec<u32>,
}

/// Room types the generator names, resolved against the vocabulary (fallback: type 0).
#[derive(Clone, Copy)]
struct Types {
    hallway: usize,
    bathroom: usize,
    bedroom: usize,
    closet: usize,
    stairs: usize,
    kitchen: usize,
    living: usize,
    dining: usize,
    entryway: usize,
    porch: usize,
    outdoor: usize,
    garage: usize,
    balcony: usize,
    toilet: usize,
}

fn sample_weighted(weights: &[f32], rng: &mut Pcg64) -> usize {
    let total: f32 = weights.iter().map(|w| w.max(0.0)).sum();
    let mut u = rng.random::<f32>() * total;
    for (i, w) in weights.iter().enumerate() {
        u -= w.max(0.0);
        if u < 0.0 {
            return i;
        }
    }
    weights.len() - 1
}

fn uni(rng: &mut Pcg64, lo: f32, hi: f32) -> f32 {
    lo + (hi - lo) * rng.random::<f32>()
}

/// Optional rooms: (name, probability, floor preference: 0 ground, 1 upper, 2 basement-or-ground).
const EXTRAS: &[(&str, f32, u8)] = &[
    ("office", 0.45, 0),
    ("laundryroom", 0.55, 2),
    ("familyroom", 0.35, 2),
    ("toilet", 0.4, 0),
    ("utilityroom", 0.3, 2),
    ("other room", 0.3, 1),
    ("tv", 0.2, 2),
    ("lounge", 0.15, 0),
    ("workout", 0.12, 2),
    ("rec", 0.12, 2),
    ("bar", 0.08, 2),
    ("junk", 0.06, 2),
    ("spa", 0.04, 2),
    ("library", 0.05, 0),
    ("dining booth", 0.04, 0),
    ("meetingroom", 0.03, 0),
    ("classroom", 0.02, 0),
];

/// Width range (along the hallway) of a room type, metres.
fn width_range(name: &str) -> (f32, f32) {
    match name {
        "living room" | "rec" | "familyroom" => (4.5, 7.0),
        "kitchen" => (3.5, 5.5),
        "dining room" | "tv" | "library" | "workout" | "lounge" | "spa" => (3.5, 5.0),
        "bedroom" => (3.0, 4.5),
        "bathroom" => (2.2, 3.2),
        "closet" => (1.2, 2.0),
        "toilet" => (1.4, 2.0),
        "laundryroom" | "utilityroom" | "junk" => (2.0, 3.2),
        "garage" => (5.5, 7.0),
        "meetingroom" | "classroom" => (4.5, 6.5),
        "dining booth" => (2.5, 3.5),
        _ => (2.8, 4.2),
    }
}

/// Signature objects of a room type, each placed with [`GeneratorConfig::anchor_prob`].
fn anchors(name: &str) -> &'static [&'static str] {
    match name {
        "kitchen" => &["stove", "refrigerator", "sink", "kitchen cabinet"],
        "bathroom" => &["toilet", "sink", "mirror", "bathtub"],
        "toilet" => &["toilet", "sink"],
        "bedroom" => &["bed", "nightstand", "lamp"],
        "living room" => &["couch", "coffee table", "tv"],
        "familyroom" => &["couch", "tv"],
        "tv" => &["tv", "couch"],
        "dining room" => &["dining table", "dining chair"],
        "office" => &["desk", "office chair"],
        "laundryroom" => &["washing machine", "clothes dryer"],
        "garage" => &["garage door", "car"],
        "closet" => &["clothes"],
        "stairs" => &["stair", "railing"],
        "workout" => &["treadmill"],
        "rec" => &["pool table"],
        "bar" => &["bar", "bar stool"],
        "spa" => &["jacuzzi"],
        "library" => &["bookshelf"],
        "entryway" => &["doormat"],
        "porch" => &["bench"],
        _ => &[],
    }
}

struct Slot {
    ty: usize,
    width: f32,
    public: bool,
}

/// What the main floor has at its entrance (nothing on the other floors).
#[derive(Clone, Copy, Default)]
struct Entrance {
    /// An entryway at the east end of the hallway spine.
    entry: bool,
    porch: bool,
    /// An outdoor yard beyond the porch (or the spine).
    yard: bool,
    garage: bool,
}

impl Entrance {
    fn draw(rng: &mut Pcg64) -> Self {
        let entry = rng.random_bool(0.65);
        let porch = rng.random_bool(0.6);
        let yard = rng.random_bool(0.45);
        let garage = rng.random_bool(0.3);
        Entrance {
            entry,
            porch,
            yard,
            garage,
        }
    }
}

/// A floor's rooms as drawn, before they are placed: hallway width, side depths, the rooms of
/// each side west to east and the width each side fills.
struct FloorLayout {
    cw: f32,
    depth: [f32; 2],
    sides: [Vec<Slot>; 2],
    used: [f32; 2],
}

/// Where a room `w` wide that would start at `x` starts when it may not overlap `gap`.
fn past_gap(x: f32, w: f32, gap: Option<(f32, f32)>) -> f32 {
    match gap {
        Some((a, b)) if x < b && x + w > a => b,
        _ => x,
    }
}

/// The width a side's rooms fill when they are laid out around `gap` (at least up to its end).
fn side_extent(list: &[Slot], gap: (f32, f32)) -> f32 {
    let x = list
        .iter()
        .fold(0.0, |x, s| past_gap(x, s.width, Some(gap)) + s.width);
    x.max(gap.1)
}

/// A floor being laid out: its level, hallway width, spine length and spine rooms (west to east).
struct Floor {
    z: f32,
    cw: f32,
    len: f32,
    spine: Vec<usize>,
}

/// One side of the hallway: side 0 (y > cw) or side 1 (y < 0), and the depth of its rooms.
#[derive(Clone, Copy)]
struct SideFrame {
    side: usize,
    /// y of the hallway wall the side's rooms start at.
    y_in: f32,
    /// +1 when the rooms extend towards +y, −1 towards −y.
    sign: f32,
    depth: f32,
}

impl SideFrame {
    fn new(side: usize, cw: f32, depth: f32) -> Self {
        let (y_in, sign) = if side == 0 { (cw, 1.0) } else { (0.0, -1.0) };
        SideFrame {
            side,
            y_in,
            sign,
            depth,
        }
    }

    /// y at distance `k` from the hallway wall, into the side.
    fn y(&self, k: f32) -> f32 {
        self.y_in + self.sign * k
    }
}

struct Builder<'a> {
    cfg: &'a GeneratorConfig,
    vocab: &'a Vocabulary,
    t: Types,
    /// Multiplies the viewpoint spacing (adjusted by retries to meet the node-count bounds).
    scale: f32,
    pos: Vec<[f32; 3]>,
    node_room: Vec<u32>,
    edges: Vec<[u32; 2]>,
    rooms: Vec<RoomGeo>,
    objects: Vec<Object>,
}

impl<'a> Builder<'a> {
    fn new(cfg: &'a GeneratorConfig, vocab: &'a Vocabulary, scale: f32) -> Self {
        let r = |n: &str| vocab.room_type(n).unwrap_or(0);
        let t = Types {
            hallway: r("hallway"),
            bathroom: r("bathroom"),
            bedroom: r("bedroom"),
            closet: r("closet"),
            stairs: r("stairs"),
            kitchen: r("kitchen"),
            living: r("living room"),
            dining: r("dining room"),
            entryway: r("entryway"),
            porch: r("porch"),
            outdoor: r("outdoor"),
            garage: r("garage"),
            balcony: r("balcony"),
            toilet: r("toilet"),
        };
        Builder {
            cfg,
            vocab,
            t,
            scale,
            pos: Vec::new(),
            node_room: Vec::new(),
            edges: Vec::new(),
            rooms: Vec::new(),
            objects: Vec::new(),
        }
    }

    fn name(&self, ty: usize) -> &str {
        self.vocab
            .room_types
            .get(ty)
            .map(|t| t.name.as_str())
            .unwrap_or("")
    }

    fn slot(&self, ty: usize, rng: &mut Pcg64) -> Slot {
        let name = self.name(ty);
        let (lo, hi) = width_range(name);
        let public = matches!(
            name,
            "living room" | "dining room" | "kitchen" | "familyroom" | "tv" | "lounge"
        );
        Slot {
            ty,
            width: uni(rng, lo, hi),
            public,
        }
    }

    fn build(&mut self, rng: &mut Pcg64) {
        let floors = 1 + sample_weighted(&self.cfg.floor_probs, rng);
        // Floor index of the main (ground-entrance) level; a 3-floor house has a basement.
        let main = if floors == 3 { 1 } else { 0 };
        let plan = self.plan_floors(rng, floors, main);
        let entrance = Entrance::draw(rng);
        let floor_z = self.floor_levels(rng, floors);
        let outside = |f: usize| {
            if f == main {
                entrance
            } else {
                Entrance::default()
            }
        };
        match self.cfg.stairs {
            StairPlacement::WestEnd => {
                // First hallway viewpoint of every floor, for the stairs.
                let mut stair_feet: Vec<u32> = Vec::with_capacity(floors);
                for f in 0..floors {
                    let spine = self.build_floor(rng, &plan[f], floor_z[f], outside(f), f > main);
                    stair_feet.push(self.westmost_node(spine[0]));
                }
                self.add_stairs(&floor_z, &stair_feet);
            }
            StairPlacement::AlongHallway => {
                // Every floor's rooms are drawn first: the stairwell stands at the same place
                // on all floors, anywhere along the longest one's rooms (a shorter floor's
                // hallway runs on to it).
                let layouts: Vec<FloorLayout> = (0..floors)
                    .map(|f| self.draw_layout(rng, &plan[f], outside(f).garage))
                    .collect();
                let longest = layouts
                    .iter()
                    .map(|l| l.used[0].max(l.used[1]))
                    .fold(0.0, f32::max);
                let x0 = uni(rng, 0.0, (longest - STAIRWELL_W).max(0.0));
                let well = (x0, x0 + STAIRWELL_W);
                let mut spines = Vec::with_capacity(floors);
                for (f, layout) in layouts.into_iter().enumerate() {
                    let spine =
                        self.lay_floor(rng, layout, floor_z[f], outside(f), f > main, Some(well));
                    spines.push(spine);
                }
                self.add_stairwell(&floor_z, &spines, x0);
            }
        }
    }

    /// The room types of every floor: bedrooms mostly upstairs, bathrooms, the public rooms on
    /// the main floor, optional extras by their floor preference, closets.
    fn plan_floors(&self, rng: &mut Pcg64, floors: usize, main: usize) -> Vec<Vec<usize>> {
        let cfg = self.cfg;
        let t = self.t;
        let mut plan: Vec<Vec<usize>> = vec![Vec::new(); floors];
        let upper: Vec<usize> = (main + 1..floors).collect();
        let pick_upper = |rng: &mut Pcg64| {
            if upper.is_empty() {
                main
            } else {
                upper[rng.random_range(0..upper.len())]
            }
        };
        let lo_b = cfg.min_bedrooms.max(1);
        let nb = rng.random_range(lo_b..=cfg.max_bedrooms.max(lo_b));
        for _ in 0..nb {
            let f = if !upper.is_empty() && rng.random_bool(0.15) {
                main
            } else {
                pick_upper(rng)
            };
            plan[f].push(t.bedroom);
        }
        let n_bath = ((nb as f32 * 0.5 + rng.random::<f32>()).round() as usize).max(1);
        for k in 0..n_bath {
            let f = if k == 0 && floors > 1 && rng.random_bool(0.6) {
                main
            } else {
                pick_upper(rng)
            };
            plan[f].push(t.bathroom);
        }
        if floors == 3 && rng.random_bool(0.4) {
            plan[0].push(t.bathroom);
        }
        plan[main].extend([t.living, t.kitchen]);
        if rng.random_bool(0.75) {
            plan[main].push(t.dining);
        }
        for &(name, p, pref) in EXTRAS {
            if rng.random_bool((p * cfg.extra_rooms).clamp(0.0, 1.0) as f64) {
                let Some(ty) = self.vocab.room_type(name) else {
                    continue;
                };
                let f = match pref {
                    1 => pick_upper(rng),
                    2 if floors == 3 => 0,
                    _ => main,
                };
                plan[f].push(ty);
            }
        }
        if floors == 3 && plan[0].len() < 2 {
            for name in ["familyroom", "utilityroom"] {
                if let Some(ty) = self.vocab.room_type(name) {
                    plan[0].push(ty);
                }
            }
        }
        for rooms in plan.iter_mut() {
            if rng.random_bool(0.3) {
                rooms.push(t.closet);
            }
        }
        plan
    }

    /// Floor levels (z of each floor), storeys of jittered height.
    fn floor_levels(&self, rng: &mut Pcg64, floors: usize) -> Vec<f32> {
        let mut z = 0.0f32;
        let mut floor_z = Vec::with_capacity(floors);
        for _ in 0..floors {
            floor_z.push(z);
            z += self.cfg.floor_height * uni(rng, 0.93, 1.1);
        }
        floor_z
    }

    /// U-shaped flights at the west end (x < 0), in line with the hallway: flight `f` joins
    /// the westmost hallway viewpoints of floors `f` and `f + 1`.
    fn add_stairs(&mut self, floor_z: &[f32], stair_feet: &[u32]) {
        let cw_mid = 0.9;
        let rect = Rect::new(-4.0, cw_mid - 1.3, 0.0, cw_mid + 1.3);
        let pts = [
            (-0.9, cw_mid - 0.6),
            (-3.1, cw_mid - 0.6),
            (-3.1, cw_mid + 0.6),
            (-0.9, cw_mid + 0.6),
        ];
        let feet: Vec<[u32; 2]> = stair_feet.windows(2).map(|w| [w[0], w[1]]).collect();
        self.add_flights(floor_z, &feet, rect, pts);
    }

    /// U-shaped flights in a stairwell on side 1 of the hallway from `x0` (the same x-range on
    /// every floor): flight `f` leaves floor `f`'s hallway and arrives on floor `f + 1`'s, each
    /// at the hallway viewpoint nearest the stairwell's door.
    fn add_stairwell(&mut self, floor_z: &[f32], spines: &[Vec<usize>], x0: f32) {
        let door = [x0 + 0.9, 0.0];
        let nearest = |b: &Self, spine: &[usize]| {
            spine
                .iter()
                .flat_map(|&r| b.rooms[r].nodes.iter().copied())
                .min_by(|&p, &q| {
                    hdist2(b.pos[p as usize], door).total_cmp(&hdist2(b.pos[q as usize], door))
                })
                .expect("hallway has viewpoints")
        };
        let feet: Vec<[u32; 2]> = spines
            .windows(2)
            .map(|w| [nearest(self, &w[0]), nearest(self, &w[1])])
            .collect();
        let rect = Rect::new(x0, -STAIRWELL_D, x0 + STAIRWELL_W, 0.0);
        let pts = [
            (x0 + 0.9, -0.7),
            (x0 + 3.1, -0.7),
            (x0 + 3.1, -1.9),
            (x0 + 0.9, -1.9),
        ];
        self.add_flights(floor_z, &feet, rect, pts);
    }

    /// One stairs room per flight, stacked in `rect`: four viewpoints at `pts` rising from
    /// floor `f` to floor `f + 1`, the first joined to `feet[f][0]`, the last to `feet[f][1]`,
    /// and the top of one flight to the bottom of the next.
    fn add_flights(
        &mut self,
        floor_z: &[f32],
        feet: &[[u32; 2]],
        rect: Rect,
        pts: [(f32, f32); 4],
    ) {
        let cfg = self.cfg;
        let mut prev_top: Option<u32> = None;
        for (f, foot) in feet.iter().enumerate() {
            let (z0, z1) = (floor_z[f], floor_z[f + 1]);
            let h = z1 - z0;
            let r = self.rooms.len() as u32;
            self.rooms.push(RoomGeo {
                ty: self.t.stairs,
                rect,
                floor_z: z0 + 0.5 * h - 0.5 * cfg.camera_height,
                nodes: Vec::new(),
            });
            let mut ids = Vec::new();
            for ((x, y), frac) in pts.into_iter().zip([0.0, 0.4, 0.6, 1.0]) {
                ids.push(self.add_node(r, [x, y, z0 + frac * h + cfg.camera_height]));
            }
            for w in ids.windows(2) {
                self.edges.push([w[0], w[1]]);
            }
            self.edges.push([ids[0], foot[0]]);
            self.edges.push([ids[3], foot[1]]);
            if let Some(p) = prev_top {
                self.edges.push([p, ids[0]]);
            }
            prev_top = Some(ids[3]);
        }
    }

    /// Lays out one floor with its stairs at the west end; returns its spine rooms.
    fn build_floor(
        &mut self,
        rng: &mut Pcg64,
        program: &[usize],
        z: f32,
        outside: Entrance,
        upper: bool,
    ) -> Vec<usize> {
        let layout = self.draw_layout(rng, program, outside.garage);
        self.lay_floor(rng, layout, z, outside, upper, None)
    }

    /// Draws a floor's hallway width, side depths and rooms (not yet placed).
    fn draw_layout(&self, rng: &mut Pcg64, program: &[usize], garage: bool) -> FloorLayout {
        let cw = uni(rng, 1.4, 2.2);
        let depth = [uni(rng, 3.5, 5.5), uni(rng, 3.5, 5.5)];
        let (sides, used) = self.arrange_sides(rng, program, garage);
        FloorLayout {
            cw,
            depth,
            sides,
            used,
        }
    }

    /// Places a floor's spine, rooms and outdoors; `well` is the x-range side 1 leaves to a
    /// stairwell off the hallway. Returns the spine rooms, west to east.
    fn lay_floor(
        &mut self,
        rng: &mut Pcg64,
        layout: FloorLayout,
        z: f32,
        outside: Entrance,
        upper: bool,
        well: Option<(f32, f32)>,
    ) -> Vec<usize> {
        let FloorLayout {
            cw,
            depth,
            sides,
            mut used,
        } = layout;
        if let Some(w) = well {
            used[1] = side_extent(&sides[1], w);
        }
        let entry_len = if outside.entry {
            uni(rng, 2.5, 4.0)
        } else {
            0.0
        };
        let len = used[0].max(used[1]).max(4.0) + entry_len;
        let spine = self.lay_spine(rng, len - entry_len, len, cw, z, outside.entry);
        let floor = Floor { z, cw, len, spine };
        let mut balcony_done = !upper || !rng.random_bool(0.35);
        for (side, list) in sides.iter().enumerate() {
            let frame = SideFrame::new(side, cw, depth[side]);
            let gap = if side == 1 { well } else { None };
            self.lay_side(rng, &floor, frame, list, gap, &mut balcony_done);
        }
        self.add_outdoors(rng, &floor, outside);
        floor.spine
    }

    /// Splits a floor's rooms between the two sides of the hallway (the garage, if any, on side
    /// 1); returns the sides and the width each fills.
    fn arrange_sides(
        &self,
        rng: &mut Pcg64,
        program: &[usize],
        garage: bool,
    ) -> ([Vec<Slot>; 2], [f32; 2]) {
        let mut slots: Vec<Slot> = program.iter().map(|&ty| self.slot(ty, rng)).collect();
        // Shuffle, then keep the public rooms contiguous (open plan).
        for i in (1..slots.len()).rev() {
            let j = rng.random_range(0..=i);
            slots.swap(i, j);
        }
        slots.sort_by_key(|s| !s.public);
        let mut sides: [Vec<Slot>; 2] = [Vec::new(), Vec::new()];
        let mut used = [0.0f32; 2];
        for s in slots {
            // Public rooms go to side 0; the rest fill the emptier side.
            let side = usize::from(!s.public && used[0] > used[1]);
            used[side] += s.width;
            sides[side].push(s);
        }
        if garage {
            let g = self.slot(self.t.garage, rng);
            used[1] += g.width;
            sides[1].push(g);
        }
        (sides, used)
    }

    /// The hallway spine from x = 0 to `hall_len`, split into regions of at most hallway_max
    /// metres, then the entryway up to `len` when there is one; returns the rooms west to east.
    fn lay_spine(
        &mut self,
        rng: &mut Pcg64,
        hall_len: f32,
        len: f32,
        cw: f32,
        z: f32,
        entry: bool,
    ) -> Vec<usize> {
        let t = self.t;
        let n_seg = (hall_len / self.cfg.hallway_max).ceil().max(1.0) as usize;
        let mut spine: Vec<usize> = Vec::new();
        for k in 0..n_seg {
            let x0 = hall_len * k as f32 / n_seg as f32;
            let x1 = hall_len * (k + 1) as f32 / n_seg as f32;
            spine.push(self.add_room(rng, t.hallway, Rect::new(x0, 0.0, x1, cw), z));
        }
        if entry {
            spine.push(self.add_room(rng, t.entryway, Rect::new(hall_len, -0.3, len, cw + 0.3), z));
        }
        for w in spine.windows(2) {
            self.connect_open(w[0], w[1]);
        }
        spine
    }

    /// The viewpoint of `room` with the smallest x.
    fn westmost_node(&self, room: usize) -> u32 {
        self.rooms[room]
            .nodes
            .iter()
            .copied()
            .min_by(|&a, &b| self.pos[a as usize][0].total_cmp(&self.pos[b as usize][0]))
            .expect("hallway has viewpoints")
    }

    /// The spine room nearest to `x` along the hallway.
    fn spine_at(&self, floor: &Floor, x: f32) -> usize {
        *floor
            .spine
            .iter()
            .min_by(|&&a, &&c| {
                dist_to_rect(&self.rooms[a].rect, x)
                    .total_cmp(&dist_to_rect(&self.rooms[c].rect, x))
            })
            .expect("spine")
    }

    /// The rooms of one side of the hallway, west to east: each opens or has a door onto the
    /// hallway and may have a door to its western neighbour and back rooms; side 0 may get the
    /// floor's one balcony (upper floors only).
    fn lay_side(
        &mut self,
        rng: &mut Pcg64,
        floor: &Floor,
        frame: SideFrame,
        list: &[Slot],
        gap: Option<(f32, f32)>,
        balcony_done: &mut bool,
    ) {
        let t = self.t;
        let d = frame.depth;
        let mut x = 0.0;
        let mut prev: Option<(usize, bool)> = None;
        for s in list {
            let start = past_gap(x, s.width, gap);
            if start != x {
                // The stairwell stands between this room and the previous one.
                prev = None;
            }
            let (x0, x1) = (start, start + s.width);
            x = x1;
            let small = s.ty == t.closet || s.ty == t.toilet;
            let d_front = if small { d.min(uni(rng, 1.6, 2.6)) } else { d };
            let (front_d, back) = self.plan_back_rooms(rng, s, x0, d_front, frame);
            let r = self.add_room(
                rng,
                s.ty,
                Rect::new(x0, frame.y(0.0), x1, frame.y(front_d)),
                floor.z,
            );
            // Door (or open plan) to the hallway.
            let hall = self.spine_at(floor, 0.5 * (x0 + x1));
            if s.public {
                self.connect_open(r, hall);
            } else {
                let dx = uni(rng, x0 + 0.4, (x1 - 0.4).max(x0 + 0.4));
                self.connect_door(r, hall, [dx, frame.y_in]);
            }
            if let Some((p, p_public)) = prev {
                if s.public && p_public {
                    self.connect_open(p, r);
                } else if rng.random_bool(0.1) {
                    let dy = frame.y(uni(rng, 0.3, 0.3 + (front_d - 0.6).max(0.0)));
                    self.connect_door(p, r, [x0, dy]);
                }
            }
            for (bty, rect) in back {
                let b = self.add_room(rng, bty, rect, floor.z);
                let dx = 0.5 * (rect.x0 + rect.x1);
                self.connect_door(b, r, [dx, frame.y(front_d)]);
            }
            if !*balcony_done
                && frame.side == 0
                && s.width >= 3.0
                && (s.ty == t.bedroom || s.public)
                && front_d == d
            {
                *balcony_done = true;
                self.add_balcony(rng, floor, frame, r, x0, s.width);
            }
            prev = Some((r, s.public));
        }
    }

    /// Bedrooms may have a closet and/or an ensuite bathroom at their back: returns the depth
    /// left to the front room and the back rooms (type, rect) to add behind it.
    fn plan_back_rooms(
        &self,
        rng: &mut Pcg64,
        s: &Slot,
        x0: f32,
        d_front: f32,
        frame: SideFrame,
    ) -> (f32, Vec<(usize, Rect)>) {
        let t = self.t;
        let x1 = x0 + s.width;
        let mut back: Vec<(usize, Rect)> = Vec::new();
        let mut front_d = d_front;
        if s.ty == t.bedroom && d_front >= 4.0 {
            let bath = rng.random_bool(0.35) && s.width >= 2.4;
            let closet = rng.random_bool(0.5);
            if bath || closet {
                let bd = if bath {
                    uni(rng, 1.8, 2.2)
                } else {
                    uni(rng, 1.2, 1.6)
                };
                front_d = d_front - bd;
                let (y0, y1) = (frame.y(front_d), frame.y(d_front));
                if bath && closet && s.width >= 4.0 {
                    let mid = x0 + uni(rng, 2.2, s.width - 1.4);
                    back.push((t.bathroom, Rect::new(x0, y0, mid, y1)));
                    back.push((t.closet, Rect::new(mid, y0, x1, y1)));
                } else {
                    let ty = if bath { t.bathroom } else { t.closet };
                    back.push((ty, Rect::new(x0, y0, x1, y1)));
                }
            }
        }
        (front_d, back)
    }

    /// A balcony beyond the full-depth room `r` (x from `x0`, `width` wide), with a door to it.
    fn add_balcony(
        &mut self,
        rng: &mut Pcg64,
        floor: &Floor,
        frame: SideFrame,
        r: usize,
        x0: f32,
        width: f32,
    ) {
        let d = frame.depth;
        let bw = uni(rng, 2.5, width.min(4.5));
        let bx = x0 + uni(rng, 0.0, width - bw);
        let depth = uni(rng, 1.4, 2.2);
        let rect = Rect::new(bx, frame.y(d), bx + bw, frame.y(d + depth));
        let b = self.add_room(rng, self.t.balcony, rect, floor.z);
        self.connect_door(b, r, [bx + 0.5 * bw, frame.y(d)]);
    }

    /// Entrance side: porch and yard beyond the east end of the spine.
    fn add_outdoors(&mut self, rng: &mut Pcg64, floor: &Floor, outside: Entrance) {
        let t = self.t;
        let (cw, z) = (floor.cw, floor.z);
        let mut outer = *floor.spine.last().expect("spine");
        let mut east = floor.len;
        if outside.porch {
            let pl = uni(rng, 2.0, 3.5);
            let p = self.add_room(rng, t.porch, Rect::new(east, -1.0, east + pl, cw + 1.0), z);
            self.connect_door(p, outer, [east, 0.5 * cw]);
            outer = p;
            east += pl;
        }
        if outside.yard {
            let yl = uni(rng, 4.0, 8.0);
            let y = self.add_room(
                rng,
                t.outdoor,
                Rect::new(east, -3.0, east + yl, cw + 3.0),
                z,
            );
            if outside.porch {
                self.connect_open(y, outer);
            } else {
                self.connect_door(y, outer, [east, 0.5 * cw]);
            }
        }
    }

    fn add_node(&mut self, room: u32, p: [f32; 3]) -> u32 {
        let id = self.pos.len() as u32;
        self.pos.push(p);
        self.node_room.push(room);
        self.rooms[room as usize].nodes.push(id);
        id
    }

    /// A room with a jittered viewpoint grid and its internal edges.
    fn add_room(&mut self, rng: &mut Pcg64, ty: usize, rect: Rect, floor_z: f32) -> usize {
        let cfg = self.cfg;
        let r = self.rooms.len();
        self.rooms.push(RoomGeo {
            ty,
            rect,
            floor_z,
            nodes: Vec::new(),
        });
        let s = cfg.spacing * self.scale;
        let nx = ((rect.w() / s).round() as usize).max(1);
        let ny = ((rect.h() / s).round() as usize).max(1);
        let (cx, cy) = (rect.w() / nx as f32, rect.h() / ny as f32);
        let zc = floor_z + cfg.camera_height + uni(rng, -0.05, 0.05);
        for i in 0..nx {
            for j in 0..ny {
                let x = rect.x0 + (i as f32 + 0.5) * cx + cfg.jitter * cx * uni(rng, -1.0, 1.0);
                let y = rect.y0 + (j as f32 + 0.5) * cy + cfg.jitter * cy * uni(rng, -1.0, 1.0);
                self.add_node(r as u32, [x, y, zc]);
            }
        }
        // Spanning tree (Prim) plus most candidate pairs within the edge radius.
        let nodes = self.rooms[r].nodes.clone();
        let n = nodes.len();
        let d = |a: u32, b: u32, pos: &[[f32; 3]]| hdist(pos[a as usize], pos[b as usize]);
        let mut in_tree = vec![false; n];
        let mut best = vec![(f32::INFINITY, 0usize); n];
        let mut tree = Vec::new();
        if n > 0 {
            in_tree[0] = true;
            for k in 1..n {
                best[k] = (d(nodes[0], nodes[k], &self.pos), 0);
            }
            for _ in 1..n {
                let k = (0..n)
                    .filter(|&k| !in_tree[k])
                    .min_by(|&a, &b| best[a].0.total_cmp(&best[b].0))
                    .expect("node left");
                in_tree[k] = true;
                tree.push((best[k].1.min(k), best[k].1.max(k)));
                for m in 0..n {
                    if !in_tree[m] {
                        let dm = d(nodes[k], nodes[m], &self.pos);
                        if dm < best[m].0 {
                            best[m] = (dm, k);
                        }
                    }
                }
            }
        }
        for a in 0..n {
            for b in a + 1..n {
                let on_tree = tree.contains(&(a, b));
                if on_tree
                    || (d(nodes[a], nodes[b], &self.pos) <= cfg.edge_radius
                        && rng.random::<f32>() < cfg.edge_keep)
                {
                    self.edges.push([nodes[a], nodes[b]]);
                }
            }
        }
        r
    }

    /// A doorway at `door` (x, y): joins the viewpoints of `a` and `b` nearest to it.
    fn connect_door(&mut self, a: usize, b: usize, door: [f32; 2]) {
        let near = |room: &RoomGeo, pos: &[[f32; 3]]| {
            *room
                .nodes
                .iter()
                .min_by(|&&p, &&q| {
                    hdist2(pos[p as usize], door).total_cmp(&hdist2(pos[q as usize], door))
                })
                .expect("room has viewpoints")
        };
        let (u, v) = (
            near(&self.rooms[a], &self.pos),
            near(&self.rooms[b], &self.pos),
        );
        self.edges.push([u, v]);
    }

    /// An open boundary: joins all cross pairs within the edge radius (at least the nearest pair).
    fn connect_open(&mut self, a: usize, b: usize) {
        let mut nearest = (f32::INFINITY, 0, 0);
        let mut any = false;
        for &u in &self.rooms[a].nodes {
            for &v in &self.rooms[b].nodes {
                let d = hdist(self.pos[u as usize], self.pos[v as usize]);
                if d <= self.cfg.edge_radius {
                    self.edges.push([u, v]);
                    any = true;
                }
                if d < nearest.0 {
                    nearest = (d, u, v);
                }
            }
        }
        if !any {
            self.edges.push([nearest.1, nearest.2]);
        }
    }

    fn place_objects(&mut self, sampler: &Sampler, rng: &mut Pcg64) {
        let cfg = self.cfg;
        for (r, room) in self.rooms.iter().enumerate() {
            let rect = room.rect;
            let name = self
                .vocab
                .room_types
                .get(room.ty)
                .map(|t| t.name.as_str())
                .unwrap_or("");
            let target = (rect.area() * cfg.object_density * uni(rng, 0.7, 1.3))
                .round()
                .max(1.0) as usize;
            let mut picks: Vec<usize> = Vec::with_capacity(target + 4);
            for a in anchors(name) {
                if let Some(c) = self.vocab.category(a)
                    && rng.random::<f32>() < cfg.anchor_prob
                {
                    picks.push(c);
                }
            }
            while picks.len() < target {
                match sampler.draw(room.ty, rng) {
                    Some(c) => picks.push(c),
                    None => break,
                }
            }
            for c in picks {
                let cat = &self.vocab.categories[c];
                let hz = uni(rng, cat.height[0], cat.height[1].max(cat.height[0]));
                let m = 0.3f32.min(rect.w() / 4.0).min(rect.h() / 4.0);
                let (x, y) = if (1.1..2.3).contains(&cat.height[0]) {
                    // Wall-mounted: against one of the four walls.
                    let off = uni(rng, 0.05, 0.2).min(rect.w() / 2.0).min(rect.h() / 2.0);
                    match rng.random_range(0..4) {
                        0 => (uni(rng, rect.x0 + m, rect.x1 - m), rect.y0 + off),
                        1 => (uni(rng, rect.x0 + m, rect.x1 - m), rect.y1 - off),
                        2 => (rect.x0 + off, uni(rng, rect.y0 + m, rect.y1 - m)),
                        _ => (rect.x1 - off, uni(rng, rect.y0 + m, rect.y1 - m)),
                    }
                } else {
                    (
                        uni(rng, rect.x0 + m, rect.x1 - m),
                        uni(rng, rect.y0 + m, rect.y1 - m),
                    )
                };
                self.objects.push(Object {
                    name: cat.name.clone(),
                    pos: [x, y, room.floor_z + hz],
                    room: Some(r as u32),
                });
            }
        }
    }

    fn finish(self, id: String) -> HouseSpec {
        let rooms = self
            .rooms
            .iter()
            .map(|r| Room {
                name: self
                    .vocab
                    .room_types
                    .get(r.ty)
                    .map(|t| t.name.clone())
                    .unwrap_or_default(),
            })
            .collect();
        HouseSpec {
            id,
            pos: self.pos,
            node_room: self.node_room,
            edges: self.edges,
            rooms,
            objects: self.objects,
            node_names: Vec::new(),
        }
    }
}

fn dist_to_rect(r: &Rect, x: f32) -> f32 {
    if x < r.x0 {
        r.x0 - x
    } else if x > r.x1 {
        x - r.x1
    } else {
        0.0
    }
}

fn hdist(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

fn hdist2(a: [f32; 3], p: [f32; 2]) -> f32 {
    (a[0] - p[0]).powi(2) + (a[1] - p[1]).powi(2)
}
