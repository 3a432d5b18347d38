//! Room types and the household object vocabulary of the HAN worlds (§5 "State Description",
//! Appendix "Representation of State Descriptions").
//!
//! [`Vocabulary::builtin`] is a table written for this project: Matterport3D region types with
//! approximate region frequencies, and 400+ household object categories ordered roughly by how
//! often Matterport3D / REVERIE annotate them. Category weights follow a Zipf law over that rank
//! (`w = 1000 / (rank + 5)`), each category carries a per-room-type affinity (a stove is far more
//! likely in a kitchen than in a bathroom) and a typical height range of its centre above the
//! floor, so that objects lie below, level with and above a viewpoint camera (≈ 1.5 m).
//!
//! [`Vocabulary::from_category_mapping`] reads Matterport's own `category_mapping.tsv` instead.

use std::collections::HashMap;
use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};

/// Height of a Matterport3D viewpoint camera above the floor, in metres.
pub const CAMERA_HEIGHT: f32 = 1.5;

/// A room (region) type, e.g. `kitchen`.
#[derive(Clone, Debug, PartialEq)]
pub struct RoomType {
    /// Name shared with the Matterport3D world (`living room`, `laundryroom`, …).
    pub name: String,
    /// One-character Matterport3D region label code (`k` kitchen, `a` bathroom, …).
    pub code: char,
    /// Relative frequency of this region type among Matterport3D regions.
    pub freq: f32,
}

/// A household object category.
#[derive(Clone, Debug, PartialEq)]
pub struct Category {
    pub name: String,
    /// Unnormalised frequency weight (Zipf-like over the builtin table; instance count when read
    /// from `category_mapping.tsv`).
    pub weight: f32,
    /// Multiplier of `weight` per room type (index into [`Vocabulary::room_types`]).
    pub room_affinity: Vec<f32>,
    /// Range of the object's centre height above the floor, metres (`[lo, hi]`, lo <= hi).
    pub height: [f32; 2],
}

/// Room types plus object categories.
#[derive(Clone, Debug, PartialEq)]
pub struct Vocabulary {
    pub room_types: Vec<RoomType>,
    pub categories: Vec<Category>,
}

/// Matterport3D region types: (code, name, approximate share of regions in per mille).
/// Codes and names follow the region labels of Matterport's `data_organization.md`.
const ROOM_TYPES: &[(char, &str, f32)] = &[
    ('h', "hallway", 140.0),
    ('a', "bathroom", 120.0),
    ('b', "bedroom", 110.0),
    ('c', "closet", 60.0),
    ('s', "stairs", 60.0),
    ('k', "kitchen", 45.0),
    ('l', "living room", 45.0),
    ('p', "porch", 45.0),
    ('z', "other room", 45.0),
    ('d', "dining room", 40.0),
    ('e', "entryway", 40.0),
    ('x', "outdoor", 40.0),
    ('t', "toilet", 35.0),
    ('o', "office", 30.0),
    ('f', "familyroom", 30.0),
    ('j', "laundryroom", 25.0),
    ('u', "utilityroom", 20.0),
    ('n', "lounge", 20.0),
    ('v', "tv", 15.0),
    ('y', "balcony", 15.0),
    ('g', "garage", 10.0),
    ('w', "workout", 10.0),
    ('r', "rec", 10.0),
    ('B', "bar", 8.0),
    ('S', "spa", 8.0),
    ('Z', "junk", 6.0),
    ('i', "library", 5.0),
    ('m', "meetingroom", 5.0),
    ('D', "dining booth", 5.0),
    ('C', "classroom", 3.0),
];

/// Name of the room type with Matterport3D region label `code` (`None` for `-`, no label, or an
/// unknown code). Lets the Matterport3D loader and the generator share room names.
pub fn room_name_for_code(code: char) -> Option<&'static str> {
    ROOM_TYPES
        .iter()
        .find(|(c, _, _)| *c == code)
        .map(|(_, n, _)| *n)
}

/// Height classes: range of an object's centre above the floor.
#[derive(Clone, Copy, Debug)]
enum H {
    /// On the floor: rugs, mats.
    F,
    /// Low: seats, ottomans, boxes, toilets.
    L,
    /// Table / counter height.
    T,
    /// Tall furniture centre: wardrobes, refrigerators, doors.
    M,
    /// Eye level on walls: pictures, mirrors, windows, screens.
    E,
    /// High on walls: curtain rods, clocks, sconces, vents.
    W,
    /// Ceiling: lights, fans, ducts, beams.
    C,
}

impl H {
    fn range(self) -> [f32; 2] {
        match self {
            H::F => [0.0, 0.08],
            H::L => [0.15, 0.55],
            H::T => [0.45, 1.0],
            H::M => [0.8, 1.3],
            H::E => [1.15, 1.8],
            H::W => [1.8, 2.3],
            H::C => [2.3, 2.75],
        }
    }
}

// Affinity profiles: `code weight` pairs, `*` for every other room type.
const ANY: &str = "*1";
const HOME: &str = "l2 f2 b1.5 d1.5 v1.5 n1.5 o1 e1 h0.8 *0.4";
const KIT: &str = "k10 D2 B2 d1 j0.3 *0.03";
const KITD: &str = "k8 d6 D5 B3 l0.5 f0.5 *0.05";
const BATH: &str = "a10 t6 S4 *0.02";
const TOI: &str = "t10 a8 *0.01";
const BED: &str = "b10 c0.5 *0.03";
const BEDC: &str = "b6 c8 j1 *0.05";
const LIV: &str = "l8 f8 v6 n5 r3 i1 o0.5 b0.3 *0.05";
const SEAT: &str = "l5 f5 v4 n5 d2 o2 b1 r2 e1 m2 C2 B2 *0.2";
const DIN: &str = "d10 D8 k4 B2 *0.05";
const OFF: &str = "o10 i5 m5 C5 b0.5 *0.05";
const READ: &str = "i10 o6 l2 f2 b2 n2 C3 *0.1";
const LAUN: &str = "j10 u5 g1 a0.5 *0.02";
const GAR: &str = "g10 u3 x1 Z2 *0.01";
const OUT: &str = "x10 p8 y6 *0.01";
const PORCH: &str = "p10 y8 x5 *0.02";
const ENTRY: &str = "e10 h3 c1 *0.1";
const HALL: &str = "h10 e6 s4 *0.2";
const STAIR: &str = "s20 h2 *0.01";
const GYM: &str = "w10 r2 g1 S1 *0.01";
const REC: &str = "r10 n3 B3 f2 *0.02";
const BARP: &str = "B10 n4 r3 k1 *0.02";
const SPA: &str = "S10 a3 w2 *0.01";
const MEET: &str = "m10 C6 o3 *0.02";
const CLASS: &str = "C10 m3 i2 *0.02";
const MEDIA: &str = "v10 l4 f5 n3 r3 b1.5 o1 *0.05";
const CLOSET: &str = "c10 b3 e1 j1 *0.02";
const WET: &str = "a6 k6 t5 j3 S2 B2 u1 *0.02";
const FIRE: &str = "l8 f6 n5 d2 i2 b1 v3 *0.01";
const KIDS: &str = "b6 r5 f3 *0.1";

/// The builtin categories in approximate frequency order: (name, height class, affinity).
#[rustfmt::skip]
const CATEGORIES: &[(&str, H, &str)] = &[
    ("picture", H::E, ANY), ("chair", H::T, SEAT), ("window", H::E, "*1 c0.2 s0.5"),
    ("pillow", H::T, "b10 l6 f6 v4 n4 *0.1"), ("light", H::C, ANY), ("cabinet", H::T, "k5 a4 j3 u3 g2 o2 *0.8"),
    ("curtain", H::E, "b4 l4 f3 d2 a1 v2 *0.5"), ("table", H::T, HOME), ("plant", H::T, "l3 f3 e3 p4 y4 x4 d2 *0.6"),
    ("decoration", H::E, HOME), ("lamp", H::T, "b5 l5 f4 o4 n3 v3 *0.3"), ("towel", H::M, "a10 t5 S6 k1 j2 *0.02"),
    ("mirror", H::E, "a10 t6 b4 e3 c2 S3 *0.3"), ("sink", H::T, WET), ("window frame", H::E, "*1 c0.2"),
    ("shelf", H::E, "k2 o3 i5 l2 c3 j2 u2 g2 *1"), ("dining chair", H::T, DIN), ("sofa chair", H::T, LIV),
    ("kitchen cabinet", H::E, KIT), ("toilet", H::L, TOI), ("stool", H::L, "k6 B8 d1 a1 r2 *0.2"),
    ("bed", H::T, BED), ("couch", H::T, LIV), ("nightstand", H::T, BED), ("armchair", H::T, LIV),
    ("stair", H::T, STAIR), ("column", H::M, "h3 l2 e3 p3 d2 *0.8"), ("tv", H::E, MEDIA),
    ("cushion", H::T, "l8 f8 v5 n5 b4 p1 *0.1"), ("desk", H::T, "o10 b3 i3 C4 m1 *0.05"), ("countertop", H::T, "k10 a5 B3 j2 *0.02"),
    ("box", H::L, "c4 g4 u4 Z6 o2 j2 *0.5"), ("vase", H::T, HOME), ("painting", H::E, HOME),
    ("shower wall", H::E, BATH), ("pot", H::T, "k6 p3 x3 y3 l1 *0.2"), ("coffee table", H::L, LIV),
    ("clothes", H::M, "c10 b5 j4 *0.05"), ("trash can", H::L, "k6 a4 o3 g2 t3 *0.5"), ("fireplace", H::T, FIRE),
    ("bench", H::L, "e4 p5 x4 h2 d2 w2 b1 *0.3"), ("bath cabinet", H::T, BATH), ("bathtub", H::L, "a10 S5 *0.01"),
    ("pillar", H::M, "h3 l2 e3 p4 *0.5"), ("faucet", H::T, WET), ("photo", H::E, HOME),
    ("vent", H::W, ANY), ("book", H::T, READ), ("ceiling duct", H::C, "u5 g5 h2 *1"),
    ("washbasin", H::T, BATH), ("toilet paper", H::T, TOI), ("ottoman", H::L, LIV),
    ("counter", H::T, "k8 B8 a3 j2 *0.1"), ("beam", H::C, ANY), ("dresser", H::T, BED),
    ("bottle", H::T, "k4 a4 B8 *0.3"), ("side table", H::T, LIV), ("kitchen counter", H::T, KIT),
    ("fan", H::C, "b3 l2 p3 *1"), ("table lamp", H::T, "b6 l5 f4 o4 *0.2"), ("shelves", H::E, "c4 i4 j3 u3 g3 k2 *0.6"),
    ("statue", H::T, "l3 e4 x3 p2 *0.5"), ("bookshelf", H::M, READ), ("refrigerator", H::M, "k10 g1 B2 *0.01"),
    ("step", H::L, "s10 p3 x2 e1 *0.05"), ("rug", H::F, "l5 b4 f4 d4 e3 h3 o2 *0.5"), ("round table", H::T, "d5 l3 k3 p2 *0.4"),
    ("wardrobe", H::M, BEDC), ("office chair", H::T, OFF), ("doorway", H::M, "h5 e3 *1"),
    ("dining table", H::T, DIN), ("stand", H::T, HOME), ("frame", H::E, HOME),
    ("decor", H::E, HOME), ("end table", H::T, LIV), ("monitor", H::E, OFF),
    ("basket", H::L, "j6 a3 b3 k3 c3 *0.5"), ("container", H::T, "k5 j3 u3 g3 *0.5"), ("light switch", H::M, ANY),
    ("windowsill", H::T, "*1 c0.2"), ("toiletry", H::T, BATH), ("books", H::T, READ),
    ("footstool", H::L, LIV), ("stove", H::T, KIT), ("oven", H::T, KIT),
    ("skylight", H::C, "h3 l2 k2 *1"), ("purse", H::T, "b5 c5 e3 *0.2"), ("closet", H::M, "b6 c8 h3 e3 *0.1"),
    ("bathroom countertop object", H::T, BATH), ("clock", H::W, "k4 l3 o3 d3 *0.5"), ("drawer", H::T, "b5 k4 c4 o3 *0.4"),
    ("washing machine", H::T, LAUN), ("wainscoting", H::T, "d3 h2 l2 *0.6"), ("arch", H::W, "h5 e4 l2 d2 *0.3"),
    ("art", H::E, HOME), ("chandelier", H::C, "d10 e5 l4 D4 B2 *0.1"), ("railing", H::T, "s10 y6 p5 h2 *0.05"),
    ("desk chair", H::T, OFF), ("shower curtain", H::E, BATH), ("sofa", H::T, LIV),
    ("shoes", H::F, "c8 e8 b3 *0.1"), ("drawers", H::T, BEDC), ("heater", H::L, "a3 b3 u4 g2 *0.5"),
    ("vanity", H::T, BATH), ("rack", H::M, "j5 c5 g3 u3 k2 *0.3"), ("microwave", H::E, KIT),
    ("ceiling fan", H::C, "b6 l5 f4 p4 *0.3"), ("post", H::M, "p6 x6 y3 h1 *0.2"), ("bin", H::L, "k4 o3 g3 u3 *0.5"),
    ("bowl", H::T, KITD), ("plate", H::T, KITD), ("blinds", H::E, "b3 o3 l2 k2 *0.8"),
    ("pedestal", H::L, "l3 e3 i2 *0.5"), ("ceiling pipe", H::C, "u8 g8 j3 Z3 *0.2"), ("tissue box", H::T, "a5 b5 l3 t3 *0.3"),
    ("tv stand", H::L, MEDIA), ("fire alarm", H::W, "h5 k3 e3 *0.8"), ("decorative object", H::T, HOME),
    ("chest", H::L, "b6 l2 c3 *0.3"), ("tree", H::M, "x10 p5 y2 *0.02"), ("shower curtain rod", H::W, BATH),
    ("air conditioner", H::W, "b4 l3 o3 u3 *0.5"), ("swivel chair", H::T, OFF), ("pipe", H::W, "u8 g6 j4 a2 *0.2"),
    ("kitchen countertop object", H::T, KIT), ("mask", H::E, "l3 e3 n3 *0.5"), ("picture frame", H::E, HOME),
    ("flowerpot", H::T, "p6 y6 x4 l2 k2 *0.3"), ("candle", H::T, "d4 l4 a3 S4 b2 *0.3"), ("shower head", H::W, BATH),
    ("handle", H::M, ANY), ("mat", H::F, "a6 e6 k4 p4 w4 *0.3"), ("shelving", H::M, "c5 g5 u5 j4 i3 *0.3"),
    ("bucket", H::L, "j5 u5 g5 x2 *0.1"), ("blanket", H::T, "b10 l4 f4 v3 *0.05"), ("barricade", H::T, "x5 g5 Z5 *0.1"),
    ("bathroom cabinet", H::E, BATH), ("pillows", H::T, "b10 l5 f5 *0.1"), ("knickknack", H::T, HOME),
    ("toilet paper dispenser", H::T, TOI), ("fire extinguisher", H::T, "k5 g5 h3 u3 *0.3"), ("switch", H::M, ANY),
    ("flowers", H::T, "d5 l4 e4 k2 x2 *0.3"), ("shower", H::E, BATH), ("printer", H::T, OFF),
    ("clothes dryer", H::T, LAUN), ("soap", H::T, WET), ("curtain rod", H::W, "b4 l4 f3 d2 *0.5"),
    ("towels", H::M, "a10 S6 j4 *0.02"), ("thermostat", H::E, "h6 e3 l2 *0.5"), ("cup", H::T, KITD),
    ("paper towel", H::T, "k10 a3 j2 *0.05"), ("keyboard", H::T, OFF), ("telephone", H::T, "o6 k3 b2 l2 *0.3"),
    ("dishwasher", H::L, KIT), ("kitchen island", H::T, KIT), ("soap dispenser", H::T, WET),
    ("wall decoration", H::E, HOME), ("clutter", H::T, "Z10 g4 u4 c3 *0.3"), ("sculpture", H::T, "l4 e4 x3 i2 *0.4"),
    ("ladder", H::M, "g8 u6 Z4 j2 *0.02"), ("flower", H::T, "d4 l3 x4 p3 *0.3"), ("clothes hanger", H::M, CLOSET),
    ("hat", H::E, "c6 e6 b3 *0.1"), ("staircase railing", H::T, STAIR), ("seat", H::L, SEAT),
    ("shower door", H::M, BATH), ("fence", H::T, "x10 p6 y4 *0.01"), ("radiator", H::L, "b4 l4 a4 h3 *0.5"),
    ("plant pot", H::L, "p6 y6 x5 l2 *0.3"), ("ball", H::L, "r8 w8 x4 b2 g2 *0.05"), ("toilet paper holder", H::T, TOI),
    ("mirror frame", H::E, "a8 b4 e3 *0.3"), ("staircase", H::T, STAIR), ("cloth", H::T, "k3 j4 a3 *0.3"),
    ("bedside table", H::T, BED), ("archway", H::W, "h6 e4 l2 *0.3"), ("piano", H::T, "l8 f5 n5 r3 i2 *0.02"),
    ("food", H::T, KITD), ("office table", H::T, OFF), ("exit sign", H::W, "h8 e6 s4 m3 C3 *0.1"),
    ("bathroom object", H::T, BATH), ("treadmill", H::T, GYM), ("scale", H::F, "a10 w5 k2 *0.02"),
    ("phone", H::T, "o5 b3 l3 k3 *0.3"), ("basin", H::T, BATH), ("sign", H::E, "e4 h4 m3 C3 x3 *0.3"),
    ("lounge chair", H::T, "p8 y6 x6 n5 S4 l2 *0.1"), ("chest of drawers", H::T, BEDC), ("wall sconce", H::W, "h5 b4 l4 a4 d3 *0.5"),
    ("carpet", H::F, "b6 l6 f5 h3 o3 *0.5"), ("towel bar", H::M, BATH), ("wooden chair", H::T, SEAT),
    ("display case", H::M, "l4 i5 d3 B3 *0.3"), ("headboard", H::T, BED), ("garage door", H::M, GAR),
    ("potted plant", H::T, "l4 e4 p5 y5 x3 *0.4"), ("decorative plate", H::E, "d6 k5 l3 *0.2"), ("kitchen shelf", H::E, KIT),
    ("range hood", H::E, KIT), ("candlestick", H::T, "d6 l4 B2 *0.3"), ("bottles", H::T, "B8 k5 a3 *0.2"),
    ("bathroom utensils", H::T, BATH), ("molding", H::C, ANY), ("cupboard", H::M, "k8 d3 j3 c3 *0.3"),
    ("bag", H::L, "b5 c5 e5 o2 *0.4"), ("computer desk", H::T, OFF), ("floor lamp", H::M, "l6 f5 b4 o4 n4 v3 *0.2"),
    ("ceiling light", H::C, ANY), ("guitar", H::T, "b5 r6 l3 f3 *0.1"), ("light fixture", H::C, ANY),
    ("stair rail", H::T, STAIR), ("tray", H::T, "k5 d4 l3 B4 *0.3"), ("hanger", H::M, CLOSET),
    ("shower soap shelf", H::M, BATH), ("trash bin", H::L, "k6 o4 a3 g3 *0.4"), ("ornament", H::T, HOME),
    ("weight machine", H::T, GYM), ("toilet brush", H::L, TOI), ("crown molding", H::C, "l3 d3 e3 *1"),
    ("whiteboard", H::E, "o6 m8 C10 *0.02"), ("figurine", H::T, HOME), ("baseboard", H::F, ANY),
    ("closet door", H::M, CLOSET), ("doll", H::T, KIDS), ("teapot", H::T, KITD),
    ("coat", H::M, "e8 c8 b2 *0.1"), ("window shade", H::E, "b4 l3 o3 *0.6"), ("pew", H::L, "C5 m3 *0.02"),
    ("bulletin board", H::E, "o6 C8 m6 k2 *0.1"), ("ledge", H::M, ANY), ("candles", H::T, "d4 l4 a3 S5 *0.3"),
    ("pool table", H::T, "r10 B4 n3 *0.01"), ("commode", H::L, TOI), ("wall art", H::E, HOME),
    ("fruit bowl", H::T, KITD), ("ceiling lamp", H::C, ANY), ("dress", H::M, "c10 b4 *0.02"),
    ("highchair", H::T, "k6 d6 *0.05"), ("door handle", H::M, ANY), ("smoke alarm", H::C, "h6 b3 k3 *0.6"),
    ("pan", H::T, KIT), ("computer", H::T, OFF), ("easel", H::M, "o4 C6 r3 l2 *0.2"),
    ("laptop", H::T, "o8 b4 l3 i3 m3 *0.2"), ("robe", H::M, "a6 b5 c6 S6 *0.05"), ("garage door opener", H::C, GAR),
    ("shower handle", H::M, BATH), ("stuffed animal", H::T, KIDS), ("placemat", H::T, DIN),
    ("door stopper", H::F, ANY), ("window curtain", H::E, "b4 l4 d2 *0.6"), ("drum set", H::L, "r8 n3 b2 *0.02"),
    ("place setting", H::T, DIN), ("tap", H::T, WET), ("coat hanger", H::M, "e6 c6 *0.1"),
    ("trinket", H::T, HOME), ("chimney", H::W, FIRE), ("paper towel dispenser", H::E, "a6 t6 k5 *0.05"),
    ("display cabinet", H::M, "d6 l4 B4 i3 *0.2"), ("backsplash", H::E, KIT), ("massage table", H::T, SPA),
    ("water cooler", H::T, "o6 k4 m4 w3 *0.1"), ("soap dish", H::T, BATH), ("paper", H::T, OFF),
    ("tissue paper", H::T, "a6 t6 b3 *0.1"), ("bathroom stall", H::M, TOI), ("file cabinet", H::T, OFF),
    ("trim", H::W, ANY), ("control panel", H::E, "h3 u5 g4 *0.3"), ("laundry basket", H::L, LAUN),
    ("shampoo", H::T, BATH), ("easy chair", H::T, LIV), ("grass", H::F, "x10 p3 *0.01"),
    ("knob", H::T, ANY), ("coat rack", H::M, "e10 h3 c3 *0.1"), ("curtain valance", H::W, "l4 b3 d3 *0.5"),
    ("kitchen appliance", H::T, KIT), ("wall cabinet", H::E, "k6 j5 g4 a3 u3 *0.2"), ("plush toy", H::L, KIDS),
    ("toy", H::L, KIDS), ("bedside lamp", H::T, BED), ("suitcase", H::L, "c6 b5 g2 *0.1"),
    ("breaker box", H::E, "g8 u8 j4 h2 *0.05"), ("footrest", H::L, LIV), ("umbrella", H::M, "p6 y5 x6 e4 *0.1"),
    ("throw pillow", H::T, "l8 f6 b6 n4 *0.1"), ("dressing table", H::T, BED), ("landing", H::F, STAIR),
    ("elevator", H::M, "h6 e6 *0.1"), ("hook", H::E, "e5 a5 c4 j3 *0.3"), ("sheet", H::T, "b10 j3 *0.02"),
    ("bathroom sink", H::T, BATH), ("projector", H::W, "m8 C8 v6 r2 *0.05"), ("coffee maker", H::T, KIT),
    ("bust", H::T, "i5 l3 e3 *0.3"), ("pole", H::M, "x5 p5 g2 *0.3"), ("exercise machine", H::T, GYM),
    ("pantry", H::M, "k10 c2 *0.02"), ("recliner", H::T, MEDIA), ("rod", H::W, CLOSET),
    ("bar", H::T, BARP), ("bedpost", H::T, BED), ("shirt", H::M, "c10 b4 j4 *0.02"),
    ("pitcher", H::T, KITD), ("kettle", H::T, KIT), ("locker", H::M, "w8 g3 S4 *0.05"),
    ("shower niche", H::E, BATH), ("bidet", H::L, TOI), ("globe", H::T, READ),
    ("closet shelf", H::W, CLOSET), ("hamper", H::L, "j8 a5 b4 c4 *0.05"), ("candelabra", H::T, "d6 l4 *0.2"),
    ("lampshade", H::M, "b5 l5 f4 *0.3"), ("stove hood", H::E, KIT), ("bean bag chair", H::L, "r6 b4 f4 v4 *0.1"),
    ("car", H::T, "g10 x4 *0.005"), ("shower bar", H::M, BATH), ("canister", H::T, KIT),
    ("wooden desk", H::T, OFF), ("wire casing", H::W, ANY), ("tool", H::T, "g8 u8 Z3 *0.05"),
    ("book rack", H::M, READ), ("backpack", H::L, "b5 e5 c4 o3 *0.1"), ("hunting trophy", H::W, "l4 n5 i3 r3 f3 *0.1"),
    ("window valance", H::W, "l3 b3 k2 d2 *0.5"), ("recycling bin", H::L, "k6 g6 u4 o3 *0.1"), ("handrail", H::T, "s10 h2 a1 *0.05"),
    ("exercise bike", H::T, GYM), ("firewood", H::L, "l3 f3 p5 x5 g3 *0.02"), ("small table", H::T, HOME),
    ("sconce", H::W, "h4 b3 l3 a3 *0.5"), ("urinal", H::T, "t10 a3 *0.005"), ("mantel", H::M, FIRE),
    ("shower rod", H::W, BATH), ("rowing machine", H::L, GYM), ("wall panel", H::E, ANY),
    ("ceiling beam", H::C, ANY), ("christmas tree", H::M, "l8 f6 e3 *0.05"), ("showcase", H::M, "l4 d4 i3 B3 *0.2"),
    ("tablet", H::T, "o5 b4 l3 *0.2"), ("storage shelving", H::M, "g8 u8 c5 j4 Z4 *0.1"), ("support beam", H::C, "g5 u5 Z3 h2 *0.5"),
    ("podium", H::T, "C8 m6 *0.02"), ("doorknob", H::M, ANY), ("safe", H::L, "c6 o5 b3 *0.05"),
    ("ceiling vent", H::C, ANY), ("pouf", H::L, LIV), ("vacuum cleaner", H::L, "c6 u6 j5 g3 *0.1"),
    ("cutting board", H::T, KIT), ("smoke detector", H::C, "h6 b3 k3 e3 *0.6"), ("hedge", H::T, "x10 p4 *0.01"),
    ("stationery", H::T, OFF), ("medicine cabinet", H::E, BATH), ("bath mat", H::F, BATH),
    ("towel rack", H::M, BATH), ("jacuzzi", H::L, "S10 a4 x3 y2 *0.01"), ("toaster", H::T, KIT),
    ("centerpiece", H::T, DIN), ("sauna bench", H::L, SPA), ("massage chair", H::T, "S8 n4 l2 w2 *0.05"),
    ("hot tub", H::L, "S6 x8 p6 y4 *0.01"), ("patio chair", H::T, "p10 y8 x8 *0.02"), ("patio table", H::T, PORCH),
    ("outdoor umbrella", H::W, OUT), ("grill", H::T, "p8 x8 y6 g2 *0.01"), ("planter", H::L, "p8 y8 x8 e2 *0.1"),
    ("garden hose", H::F, "x10 p5 g5 *0.01"), ("doormat", H::F, "e10 p8 k1 *0.05"), ("mailbox", H::M, "x10 p8 e3 *0.01"),
    ("porch swing", H::T, PORCH), ("rocking chair", H::T, "p8 y4 l3 b3 *0.05"), ("deck chair", H::L, OUT),
    ("wind chime", H::W, PORCH), ("bird feeder", H::E, OUT), ("lantern", H::E, "p8 x6 y6 e3 *0.1"),
    ("wheelbarrow", H::L, "x8 g8 *0.01"), ("lawn mower", H::L, "g10 x5 *0.01"), ("bicycle", H::T, "g10 x4 p3 u2 *0.02"),
    ("tool box", H::L, "g10 u8 Z3 *0.02"), ("workbench", H::T, "g10 u8 *0.01"), ("shop vacuum", H::L, "g10 u6 *0.01"),
    ("paint can", H::L, "g8 u8 Z5 *0.01"), ("water heater", H::M, "u10 g8 j5 *0.01"), ("furnace", H::M, "u10 g6 *0.01"),
    ("electrical panel", H::E, "u10 g8 j3 *0.02"), ("sump pump", H::F, "u10 g4 *0.01"), ("storage bin", H::L, "g6 u6 c6 Z6 *0.1"),
    ("cardboard box", H::L, "g6 u6 Z8 c4 *0.1"), ("step stool", H::L, "k4 j4 c4 g4 *0.1"), ("broom", H::M, "j6 u6 k4 g4 *0.05"),
    ("mop", H::M, "j6 u6 g3 *0.03"), ("iron", H::T, LAUN), ("ironing board", H::T, LAUN),
    ("laundry detergent", H::T, LAUN), ("drying rack", H::T, LAUN), ("utility sink", H::T, "j8 u8 g6 *0.01"),
    ("dumbbell", H::F, GYM), ("yoga mat", H::F, "w10 b2 r2 *0.02"), ("weight bench", H::L, GYM),
    ("punching bag", H::M, GYM), ("elliptical", H::T, GYM), ("kettlebell", H::F, GYM),
    ("exercise ball", H::L, GYM), ("gym mirror", H::E, "w10 S2 *0.01"), ("barbell", H::L, GYM),
    ("dartboard", H::E, REC), ("foosball table", H::T, REC), ("ping pong table", H::T, REC),
    ("arcade machine", H::M, REC), ("card table", H::T, "r8 n4 f3 *0.05"), ("game console", H::L, MEDIA),
    ("bar stool", H::T, BARP), ("wine rack", H::M, "B10 k4 d3 u2 *0.05"), ("wine bottle", H::T, "B10 k4 d4 *0.05"),
    ("wine glass", H::T, "B10 d5 k4 *0.05"), ("bar counter", H::T, BARP), ("beer tap", H::T, BARP),
    ("cocktail shaker", H::T, BARP), ("liquor cabinet", H::M, "B10 d3 l2 n3 *0.02"), ("ice bucket", H::T, BARP),
    ("speaker", H::T, MEDIA), ("subwoofer", H::L, MEDIA), ("stereo", H::T, MEDIA),
    ("remote control", H::T, MEDIA), ("media console", H::L, MEDIA), ("dvd player", H::L, MEDIA),
    ("projector screen", H::W, "v8 m8 C8 r3 *0.02"), ("record player", H::T, "l5 n5 v4 f4 *0.05"), ("television stand", H::L, MEDIA),
    ("conference table", H::T, MEET), ("conference chair", H::T, MEET), ("flip chart", H::M, MEET),
    ("school desk", H::T, CLASS), ("blackboard", H::E, CLASS), ("chalk", H::T, CLASS),
    ("booth seat", H::T, "D10 B4 k2 *0.01"), ("booth table", H::T, "D10 B3 *0.01"), ("menu", H::T, "D8 B6 *0.02"),
    ("reading chair", H::T, READ), ("magazine rack", H::T, "l4 i5 n5 a2 *0.1"), ("magazine", H::T, "l4 i4 n4 a3 *0.2"),
    ("newspaper", H::T, "l4 k3 i3 *0.2"), ("encyclopedia", H::T, READ), ("reading lamp", H::T, READ),
    ("filing cabinet", H::T, OFF), ("paper shredder", H::L, OFF), ("desk lamp", H::T, OFF),
    ("pen holder", H::T, OFF), ("calendar", H::E, "o6 k5 *0.3"), ("router", H::T, "o6 l2 u3 *0.2"),
    ("mouse", H::T, OFF), ("notebook", H::T, OFF), ("stapler", H::T, OFF),
    ("crib", H::T, "b10 *0.01"), ("changing table", H::T, "b10 *0.02"), ("toy chest", H::L, KIDS),
    ("bunk bed", H::T, "b10 *0.005"), ("baby monitor", H::T, "b10 *0.02"), ("rocking horse", H::L, KIDS),
    ("alarm clock", H::T, BED), ("jewelry box", H::T, BED), ("vanity mirror", H::E, "b6 a6 *0.05"),
    ("bed frame", H::T, BED), ("mattress", H::T, "b10 Z2 *0.01"), ("duvet", H::T, "b10 *0.01"),
    ("bedspread", H::T, "b10 *0.01"), ("quilt", H::T, "b10 l1 *0.01"), ("bed skirt", H::L, "b10 *0.005"),
    ("shoe rack", H::L, "c8 e8 b3 *0.05"), ("garment bag", H::M, CLOSET), ("tie rack", H::M, CLOSET),
    ("clothes rod", H::W, CLOSET), ("sweater", H::M, "c10 b4 *0.02"), ("jacket", H::M, "e6 c8 b3 *0.05"),
    ("boots", H::F, "e8 c6 g2 *0.05"), ("slippers", H::F, "b8 c5 a3 *0.05"), ("scarf", H::M, "e6 c6 *0.05"),
    ("shower mat", H::F, BATH), ("shower caddy", H::E, BATH), ("bath towel", H::M, BATH),
    ("hand towel", H::T, BATH), ("toothbrush", H::T, BATH), ("toothbrush holder", H::T, BATH),
    ("hair dryer", H::T, BATH), ("lotion", H::T, BATH), ("razor", H::T, BATH),
    ("cotton swabs", H::T, BATH), ("bath tray", H::L, BATH), ("towel ring", H::M, BATH),
    ("plunger", H::F, TOI), ("air freshener", H::T, "t8 a6 *0.05"), ("magazine holder", H::L, "t6 a4 l2 *0.05"),
    ("sauna heater", H::L, SPA), ("steam room door", H::M, SPA), ("spa bath", H::L, SPA),
    ("cooktop", H::T, KIT), ("range", H::T, KIT), ("freezer", H::M, "k6 g6 u4 j2 *0.01"),
    ("spice rack", H::E, KIT), ("knife block", H::T, KIT), ("utensil holder", H::T, KIT),
    ("dish rack", H::T, KIT), ("blender", H::T, KIT), ("mixer", H::T, KIT),
    ("rice cooker", H::T, KIT), ("food processor", H::T, KIT), ("wine cooler", H::L, "k6 B8 *0.02"),
    ("oven mitt", H::T, KIT), ("dish towel", H::T, KIT), ("fruit", H::T, KITD),
    ("jar", H::T, KITD), ("mug", H::T, KITD), ("glass", H::T, KITD),
    ("wine", H::T, "B8 d4 k4 *0.05"), ("napkin", H::T, DIN), ("tablecloth", H::T, DIN),
    ("serving tray", H::T, DIN), ("china cabinet", H::M, "d10 k3 l2 *0.05"), ("buffet", H::T, "d10 k3 l2 *0.05"),
    ("sideboard", H::T, "d8 l4 k2 *0.1"), ("salt shaker", H::T, KITD), ("sugar bowl", H::T, KITD),
    ("console table", H::T, "e8 h6 l4 *0.2"), ("entry table", H::T, ENTRY), ("key holder", H::E, ENTRY),
    ("umbrella stand", H::L, ENTRY), ("shoe bench", H::L, ENTRY), ("front door", H::M, "e10 h2 *0.01"),
    ("intercom", H::E, "e8 h6 k2 *0.05"), ("doorbell", H::E, "e6 p8 *0.02"), ("coat closet", H::M, ENTRY),
    ("hall tree", H::M, ENTRY), ("runner rug", H::F, HALL), ("hallway table", H::T, HALL),
    ("banister", H::T, STAIR), ("newel post", H::T, STAIR), ("stair runner", H::F, STAIR),
    ("night light", H::L, "h6 b5 a4 *0.1"), ("wall clock", H::W, "k5 l4 d4 o4 *0.3"), ("mantel clock", H::M, FIRE),
    ("fireplace screen", H::L, FIRE), ("fireplace tools", H::L, FIRE), ("log holder", H::L, FIRE),
    ("throw blanket", H::T, LIV), ("loveseat", H::T, LIV), ("sectional sofa", H::T, LIV),
    ("accent chair", H::T, LIV), ("chaise lounge", H::T, "l6 b4 n6 y2 *0.05"), ("futon", H::T, "f6 r5 b4 *0.05"),
    ("bookcase", H::M, READ), ("curio cabinet", H::M, "l6 d6 *0.1"), ("aquarium", H::T, "l6 f6 o3 *0.02"),
    ("birdcage", H::M, "l5 f5 p3 *0.02"), ("pet bed", H::F, "l5 f5 b4 k2 *0.05"), ("litter box", H::F, "j8 u6 a4 *0.02"),
    ("dog bowl", H::F, "k8 j4 *0.02"), ("houseplant", H::T, "l5 f4 k3 b3 o3 *0.4"), ("hanging plant", H::W, "l4 k4 p6 y6 *0.2"),
    ("cactus", H::T, "l3 o3 p4 y4 *0.2"), ("bonsai", H::T, "l4 o4 i3 *0.1"), ("flower vase", H::T, HOME),
    ("wreath", H::E, "e8 p6 h3 *0.05"), ("wall mirror", H::E, "e6 h4 l4 b4 a4 *0.3"), ("poster", H::E, "b6 r6 o4 w4 *0.3"),
    ("tapestry", H::E, "b5 l4 n4 *0.2"), ("map", H::E, "o5 i6 h3 *0.2"), ("certificate", H::E, OFF),
    ("award", H::T, "o5 i5 l2 *0.1"), ("trophy", H::T, "o4 r5 b3 l3 *0.1"), ("photo album", H::T, READ),
    ("figure", H::T, HOME), ("music stand", H::M, "r5 l3 b3 *0.05"), ("violin", H::T, "l3 b3 r3 *0.02"),
    ("harp", H::T, "l4 n3 *0.01"), ("keyboard instrument", H::T, "r6 l3 b3 *0.02"), ("amplifier", H::L, "r8 b3 g2 *0.02"),
    ("sewing machine", H::T, "o4 u4 j4 b2 *0.03"), ("craft table", H::T, "o4 r4 u3 *0.03"), ("easel pad", H::M, "m6 C6 o3 *0.02"),
    ("dehumidifier", H::L, "u8 j6 g4 *0.03"), ("humidifier", H::L, "b6 o3 l2 *0.05"), ("space heater", H::L, "b4 o4 g3 *0.05"),
    ("portable fan", H::T, "b5 o4 g3 *0.1"), ("air purifier", H::L, "b5 l4 o4 *0.05"), ("wall heater", H::L, "a5 b3 h3 *0.05"),
    ("security camera", H::C, "e6 x6 p6 g4 h3 *0.1"), ("motion sensor", H::C, "h6 e5 *0.1"), ("sprinkler", H::C, "g4 u4 h3 *0.3"),
    ("emergency light", H::W, "h6 s6 g4 *0.1"), ("recessed light", H::C, ANY), ("pendant light", H::C, "k8 d8 B6 D5 *0.3"),
    ("track light", H::C, "k5 l4 i3 o3 *0.5"), ("spotlight", H::C, "l4 k3 x3 *0.5"), ("vanity light", H::E, BATH),
    ("outdoor light", H::W, OUT), ("string lights", H::W, "p6 y6 x6 b2 *0.05"), ("power outlet", H::L, ANY),
    ("cable box", H::L, MEDIA), ("modem", H::T, "o6 l3 u3 *0.1"), ("charger", H::T, "b5 o5 k3 *0.2"),
    ("extension cord", H::F, "o5 g4 u4 *0.1"), ("battery", H::T, "g5 u5 o3 *0.1"), ("flashlight", H::T, "g5 u5 c3 *0.1"),
];

/// Affinity used by [`Vocabulary::from_category_mapping`] for each mpcat40 class (height, profile).
fn mpcat40_profile(class: &str) -> Option<(H, &'static str)> {
    Some(match class {
        "wall" | "door" | "window" | "column" | "board_panel" => (H::E, ANY),
        "floor" => (H::F, ANY),
        "ceiling" | "beam" => (H::C, ANY),
        "lighting" => (H::C, ANY),
        "chair" | "seating" => (H::T, SEAT),
        "table" | "furniture" => (H::T, HOME),
        "picture" => (H::E, HOME),
        "cabinet" => (H::T, "k5 a4 j3 u3 g2 o2 *0.8"),
        "cushion" => (H::T, "b10 l6 f6 v4 n4 *0.1"),
        "sofa" => (H::T, LIV),
        "bed" => (H::T, BED),
        "curtain" | "blinds" => (H::E, "b4 l4 f3 d2 a1 v2 *0.5"),
        "chest_of_drawers" => (H::T, BEDC),
        "plant" => (H::T, "l3 f3 e3 p4 y4 x4 d2 *0.6"),
        "sink" => (H::T, WET),
        "stairs" | "railing" => (H::T, STAIR),
        "toilet" => (H::L, TOI),
        "stool" => (H::L, "k6 B8 d1 a1 r2 *0.2"),
        "towel" | "shower" | "bathtub" => (H::M, BATH),
        "mirror" => (H::E, "a10 t6 b4 e3 c2 S3 *0.3"),
        "tv_monitor" => (H::E, MEDIA),
        "counter" => (H::T, "k10 a5 B3 j2 *0.02"),
        "fireplace" => (H::T, FIRE),
        "shelving" => (H::M, "c5 g5 u5 j4 i3 *0.3"),
        "gym_equipment" => (H::T, GYM),
        "appliances" => (H::T, "k10 j6 u3 g2 *0.05"),
        "clothes" => (H::M, CLOSET),
        "objects" | "misc" | "void" | "unlabeled" => (H::T, ANY),
        _ => return None,
    })
}

/// Parses an affinity profile into one multiplier per room type.
fn parse_affinity(spec: &str, room_types: &[RoomType]) -> Result<Vec<f32>> {
    let mut default = None;
    let mut explicit: Vec<(usize, f32)> = Vec::new();
    for tok in spec.split_whitespace() {
        let mut chars = tok.chars();
        let code = chars.next().ok_or_else(|| anyhow!("empty token"))?;
        let w: f32 = chars
            .as_str()
            .parse()
            .with_context(|| format!("bad weight in `{tok}`"))?;
        if !(w.is_finite() && w >= 0.0) {
            bail!("weight in `{tok}` must be finite and non-negative");
        }
        if code == '*' {
            default = Some(w);
        } else {
            let r = room_types
                .iter()
                .position(|t| t.code == code)
                .ok_or_else(|| anyhow!("unknown room code `{code}` in `{tok}`"))?;
            explicit.push((r, w));
        }
    }
    let mut aff = vec![default.unwrap_or(0.0); room_types.len()];
    for (r, w) in explicit {
        aff[r] = w;
    }
    Ok(aff)
}

fn builtin_room_types() -> Vec<RoomType> {
    ROOM_TYPES
        .iter()
        .map(|&(code, name, freq)| RoomType {
            name: name.to_string(),
            code,
            freq,
        })
        .collect()
}

impl Vocabulary {
    /// The project's own table (see the module docs).
    pub fn builtin() -> Self {
        let room_types = builtin_room_types();
        let categories = CATEGORIES
            .iter()
            .enumerate()
            .map(|(rank, &(name, h, aff))| Category {
                name: name.to_string(),
                weight: 1000.0 / (rank as f32 + 5.0),
                room_affinity: parse_affinity(aff, &room_types)
                    .unwrap_or_else(|e| panic!("builtin category {name}: {e}")),
                height: h.range(),
            })
            .collect();
        Vocabulary {
            room_types,
            categories,
        }
    }

    /// Reads Matterport3D's `metadata/category_mapping.tsv` (tab separated, with a header naming
    /// at least `raw_category`, `count` and `mpcat40`). Names are the raw categories (rows with the
    /// same name are merged, counts summed; rows with count 0 are skipped), weights the instance
    /// counts; room affinity and height come from the mpcat40 class (uniform affinity, table
    /// height when the class is empty or unknown). Room types are the builtin ones.
    pub fn from_category_mapping(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let file = path.display();
        let text = std::fs::read_to_string(path).with_context(|| format!("{file}: cannot read"))?;
        let mut lines = text.lines().enumerate();
        let (_, header) = lines
            .next()
            .ok_or_else(|| anyhow!("{file}: line 1: empty file, expected a header"))?;
        let header: Vec<&str> = header.trim_end_matches('\r').split('\t').collect();
        let col = |name: &str| {
            header
                .iter()
                .position(|h| h.trim() == name)
                .ok_or_else(|| anyhow!("{file}: line 1: header lacks the `{name}` field"))
        };
        let (c_name, c_count, c_class) = (col("raw_category")?, col("count")?, col("mpcat40")?);
        let room_types = builtin_room_types();
        let uniform = vec![1.0; room_types.len()];
        let mut index: HashMap<String, usize> = HashMap::new();
        let mut categories: Vec<Category> = Vec::new();
        for (i, line) in lines {
            let line_no = i + 1;
            let line = line.trim_end_matches('\r');
            if line.trim().is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split('\t').collect();
            let field = |c: usize, name: &str| {
                fields.get(c).map(|s| s.trim()).ok_or_else(|| {
                    anyhow!(
                        "{file}: line {line_no}: missing field `{name}` (column {})",
                        c + 1
                    )
                })
            };
            let name = field(c_name, "raw_category")?;
            if name.is_empty() {
                bail!("{file}: line {line_no}: field `raw_category` is empty");
            }
            let count_s = field(c_count, "count")?;
            let count: u64 = count_s.parse().map_err(|_| {
                anyhow!("{file}: line {line_no}: field `count` is `{count_s}`, expected a non-negative integer")
            })?;
            let class = fields.get(c_class).map(|s| s.trim()).unwrap_or("");
            if count == 0 {
                continue;
            }
            let name = name.replace('#', " ");
            if let Some(&k) = index.get(&name) {
                categories[k].weight += count as f32;
                continue;
            }
            let (h, aff) = match mpcat40_profile(class) {
                Some((h, p)) => (h, parse_affinity(p, &room_types).expect("profiles parse")),
                None => (H::T, uniform.clone()),
            };
            index.insert(name.clone(), categories.len());
            categories.push(Category {
                name,
                weight: count as f32,
                room_affinity: aff,
                height: h.range(),
            });
        }
        if categories.is_empty() {
            bail!("{file}: no category with a positive count");
        }
        Ok(Vocabulary {
            room_types,
            categories,
        })
    }

    /// Index of the room type named `name`.
    pub fn room_type(&self, name: &str) -> Option<usize> {
        self.room_types.iter().position(|t| t.name == name)
    }

    /// Index of the category named `name`.
    pub fn category(&self, name: &str) -> Option<usize> {
        self.categories.iter().position(|c| c.name == name)
    }

    /// Category indices sorted by decreasing weight (ties by index).
    pub fn by_frequency(&self) -> Vec<usize> {
        let mut idx: Vec<usize> = (0..self.categories.len()).collect();
        idx.sort_by(|&a, &b| {
            self.categories[b]
                .weight
                .total_cmp(&self.categories[a].weight)
                .then(a.cmp(&b))
        });
        idx
    }
}
