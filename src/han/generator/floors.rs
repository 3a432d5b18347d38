//! Laying floors out: the hallway spine, the rooms on each of its sides (with back rooms and a
//! balcony) and the entrance's outdoors beyond its east end.

use rand::Rng;
use rand_pcg::Pcg64;

use super::StairPlacement;
use super::builder::{Builder, Rect, dist_to_rect, sample_weighted, uni};
use super::program::Slot;
use super::stairs::STAIRWELL_W;

/// What the main floor has at its entrance (nothing on the other floors).
#[derive(Clone, Copy, Default)]
pub(super) struct Entrance {
    /// An entryway at the east end of the hallway spine.
    pub(super) entry: bool,
    pub(super) porch: bool,
    /// An outdoor yard beyond the porch (or the spine).
    pub(super) yard: bool,
    pub(super) garage: bool,
}

impl Entrance {
    pub(super) fn draw(rng: &mut Pcg64) -> Self {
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
pub(super) struct FloorLayout {
    pub(super) cw: f32,
    pub(super) depth: [f32; 2],
    pub(super) sides: [Vec<Slot>; 2],
    pub(super) used: [f32; 2],
}

/// Where a room `w` wide that would start at `x` starts when it may not overlap `gap`.
pub(super) fn past_gap(x: f32, w: f32, gap: Option<(f32, f32)>) -> f32 {
    match gap {
        Some((a, b)) if x < b && x + w > a => b,
        _ => x,
    }
}

/// The width a side's rooms fill when they are laid out around `gap` (at least up to its end).
pub(super) fn side_extent(list: &[Slot], gap: (f32, f32)) -> f32 {
    let x = list
        .iter()
        .fold(0.0, |x, s| past_gap(x, s.width, Some(gap)) + s.width);
    x.max(gap.1)
}

/// A floor being laid out: its level, hallway width, spine length and spine rooms (west to east).
pub(super) struct Floor {
    pub(super) z: f32,
    pub(super) cw: f32,
    pub(super) len: f32,
    pub(super) spine: Vec<usize>,
}

/// One side of the hallway: side 0 (y > cw) or side 1 (y < 0), and the depth of its rooms.
#[derive(Clone, Copy)]
pub(super) struct SideFrame {
    pub(super) side: usize,
    /// y of the hallway wall the side's rooms start at.
    pub(super) y_in: f32,
    /// +1 when the rooms extend towards +y, −1 towards −y.
    pub(super) sign: f32,
    pub(super) depth: f32,
}

impl SideFrame {
    pub(super) fn new(side: usize, cw: f32, depth: f32) -> Self {
        let (y_in, sign) = if side == 0 { (cw, 1.0) } else { (0.0, -1.0) };
        SideFrame {
            side,
            y_in,
            sign,
            depth,
        }
    }

    /// y at distance `k` from the hallway wall, into the side.
    pub(super) fn y(&self, k: f32) -> f32 {
        self.y_in + self.sign * k
    }
}

impl Builder<'_> {
    pub(super) fn build(&mut self, rng: &mut Pcg64) {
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

    /// Lays out one floor with its stairs at the west end; returns its spine rooms.
    pub(super) fn build_floor(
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
    pub(super) fn draw_layout(
        &self,
        rng: &mut Pcg64,
        program: &[usize],
        garage: bool,
    ) -> FloorLayout {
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
    pub(super) fn lay_floor(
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

    /// The hallway spine from x = 0 to `hall_len`, split into regions of at most hallway_max
    /// metres, then the entryway up to `len` when there is one; returns the rooms west to east.
    pub(super) fn lay_spine(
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
    pub(super) fn westmost_node(&self, room: usize) -> u32 {
        self.rooms[room]
            .nodes
            .iter()
            .copied()
            .min_by(|&a, &b| self.pos[a as usize][0].total_cmp(&self.pos[b as usize][0]))
            .expect("hallway has viewpoints")
    }

    /// The spine room nearest to `x` along the hallway.
    pub(super) fn spine_at(&self, floor: &Floor, x: f32) -> usize {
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
    pub(super) fn lay_side(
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
    pub(super) fn plan_back_rooms(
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
    pub(super) fn add_balcony(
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
    pub(super) fn add_outdoors(&mut self, rng: &mut Pcg64, floor: &Floor, outside: Entrance) {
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
}
