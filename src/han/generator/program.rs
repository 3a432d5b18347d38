//! What rooms a house has: the room types of each floor, their widths and how they split
//! between the two sides of the hallway.

use rand::Rng;
use rand_pcg::Pcg64;

use super::builder::{Builder, uni};

/// Optional rooms: (name, probability, floor preference: 0 ground, 1 upper, 2 basement-or-ground).
pub(super) const EXTRAS: &[(&str, f32, u8)] = &[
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
pub(super) fn width_range(name: &str) -> (f32, f32) {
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

pub(super) struct Slot {
    pub(super) ty: usize,
    pub(super) width: f32,
    pub(super) public: bool,
}

impl Builder<'_> {
    pub(super) fn slot(&self, ty: usize, rng: &mut Pcg64) -> Slot {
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

    /// The room types of every floor: bedrooms mostly upstairs, bathrooms, the public rooms on
    /// the main floor, optional extras by their floor preference, closets.
    pub(super) fn plan_floors(
        &self,
        rng: &mut Pcg64,
        floors: usize,
        main: usize,
    ) -> Vec<Vec<usize>> {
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
    pub(super) fn floor_levels(&self, rng: &mut Pcg64, floors: usize) -> Vec<f32> {
        let mut z = 0.0f32;
        let mut floor_z = Vec::with_capacity(floors);
        for _ in 0..floors {
            floor_z.push(z);
            z += self.cfg.floor_height * uni(rng, 0.93, 1.1);
        }
        floor_z
    }

    /// Splits a floor's rooms between the two sides of the hallway (the garage, if any, on side
    /// 1); returns the sides and the width each fills.
    pub(super) fn arrange_sides(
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
}
