//! Stairs joining the floors: U-shaped flights beyond the hallway's west end or in a stairwell
//! off it.

use super::builder::{Builder, Rect, RoomGeo, hdist2};

/// Width (along the hallway) and depth of a stairwell off the hallway, metres.
pub(super) const STAIRWELL_W: f32 = 4.0;
pub(super) const STAIRWELL_D: f32 = 2.6;

impl Builder<'_> {
    /// U-shaped flights at the west end (x < 0), in line with the hallway: flight `f` joins
    /// the westmost hallway viewpoints of floors `f` and `f + 1`.
    pub(super) fn add_stairs(&mut self, floor_z: &[f32], stair_feet: &[u32]) {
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
    pub(super) fn add_stairwell(&mut self, floor_z: &[f32], spines: &[Vec<usize>], x0: f32) {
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
    pub(super) fn add_flights(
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
}
