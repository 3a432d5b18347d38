//! One floor's panel, drawn layer by layer: rooms, edges, the path, viewpoints, landmarks,
//! marks and room names (placed clear of what is drawn).

use std::collections::{BTreeMap, BTreeSet};

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::glyphs::{arrowhead, cross, draw_mark, star};
use super::layout::Panel;
use super::tally::{Mark, Tally};
use super::{Area, DrawError, DrawResult, EDGE, GOAL_VP, PATH_COLOR, START, SUB, TARGET, font};
use crate::eval::TraceEpisode;
use crate::han::house::House;

/// One floor's panel as its drawing steps see it.
pub(super) struct FloorView<'a, 'b> {
    pub(super) root: &'a Area<'b>,
    pub(super) house: &'a House,
    pub(super) ep: &'a TraceEpisode,
    /// Each viewpoint's floor (see [`floors`]).
    pub(super) floor: &'a [usize],
    /// This panel's floor.
    pub(super) f: usize,
    pub(super) panel: &'a Panel,
    /// Each room's colour (see [`room_colors`]).
    pub(super) colors: &'a [RGBColor],
}

impl FloorView<'_, '_> {
    pub(super) fn on(&self, v: u16) -> bool {
        self.floor[v as usize] == self.f
    }

    /// Viewpoint `v`'s pixel.
    pub(super) fn px(&self, v: u16) -> (i32, i32) {
        self.panel.px(self.house.pos(v))
    }

    /// The viewpoints on this floor.
    pub(super) fn viewpoints(&self) -> impl Iterator<Item = u16> + '_ {
        (0..self.house.len() as u16).filter(|&v| self.on(v))
    }

    /// Draws the panel, each layer over the ones before.
    pub(super) fn draw(
        &self,
        levels: &[f32],
        tally: &Tally,
        target: Option<[f32; 3]>,
    ) -> DrawResult {
        self.draw_frame(levels)?;
        self.draw_room_areas()?;
        self.draw_edges()?;
        self.draw_path(&tally.moves)?;
        self.draw_viewpoints()?;
        self.draw_pushes(&tally.pushes)?;
        let mut busy = self.draw_landmarks(target)?;
        self.draw_marks(&tally.marks, &mut busy)?;
        self.draw_room_names(&mut busy)
    }

    /// The panel's frame and its header (which floor, how many viewpoints).
    pub(super) fn draw_frame(&self, levels: &[f32]) -> DrawResult {
        let [cx, cy, cw, ch] = self.panel.cell;
        self.root.draw(&Rectangle::new(
            [(cx + 2, cy + 2), (cx + cw - 2, cy + ch - 2)],
            RGBColor(120, 120, 120).stroke_width(1),
        ))?;
        let count = self.floor.iter().filter(|&&k| k == self.f).count();
        let header = if levels.len() > 1 {
            format!(
                "floor {} of {} · cameras at z ≈ {:.1} m · {count} viewpoints",
                self.f + 1,
                levels.len(),
                levels[self.f]
            )
        } else {
            format!("one floor · {count} viewpoints")
        };
        self.root
            .draw(&Text::new(header, (cx + 8, cy + 6), font(14)))
    }

    /// Room areas: a translucent disc around every viewpoint in its room's colour.
    pub(super) fn draw_room_areas(&self) -> DrawResult {
        let blob = (0.9 * self.panel.scale).clamp(4.0, 26.0) as i32;
        for v in self.viewpoints() {
            let c = self.colors[self.house.room_of(v) as usize];
            self.root
                .draw(&Circle::new(self.px(v), blob, c.mix(0.35).filled()))?;
        }
        Ok(())
    }

    /// Edges; an edge to another floor is dashed toward the other end's (x, y).
    pub(super) fn draw_edges(&self) -> DrawResult {
        for &[a, b] in &self.house.spec.edges {
            let (a, b) = (a as u16, b as u16);
            let (pa, pb) = (self.px(a), self.px(b));
            match (self.on(a), self.on(b)) {
                (true, true) => self
                    .root
                    .draw(&PathElement::new(vec![pa, pb], EDGE.stroke_width(1)))?,
                (true, false) | (false, true) => self.root.draw(&DashedPathElement::new(
                    vec![pa, pb],
                    3,
                    3,
                    EDGE.stroke_width(1),
                ))?,
                _ => {}
            }
        }
        Ok(())
    }

    /// The path: every move once per direction, with an arrowhead at its middle.
    pub(super) fn draw_path(&self, moves: &BTreeSet<(u16, u16)>) -> DrawResult {
        for &(a, b) in moves {
            let (fa, fb) = (self.on(a), self.on(b));
            if !fa && !fb {
                continue;
            }
            let (pa, pb) = (self.px(a), self.px(b));
            if fa && fb {
                self.root
                    .draw(&PathElement::new(vec![pa, pb], PATH_COLOR.stroke_width(3)))?;
                self.root.draw(&arrowhead(pa, pb, 0.7, 9.0, PATH_COLOR))?;
            } else {
                self.root.draw(&DashedPathElement::new(
                    vec![pa, pb],
                    5,
                    4,
                    PATH_COLOR.stroke_width(3),
                ))?;
            }
        }
        Ok(())
    }

    /// Viewpoints in their room's colour.
    pub(super) fn draw_viewpoints(&self) -> DrawResult {
        for v in self.viewpoints() {
            let c = self.colors[self.house.room_of(v) as usize];
            let q = self.px(v);
            self.root.draw(&Circle::new(q, 4, c.filled()))?;
            self.root
                .draw(&Circle::new(q, 4, RGBColor(90, 90, 90).stroke_width(1)))?;
        }
        Ok(())
    }

    /// Subgoal arrows (dashed orange) and rings at the subgoals.
    pub(super) fn draw_pushes(&self, pushes: &BTreeSet<(u16, u16)>) -> DrawResult {
        for &(a, g) in pushes {
            if !self.on(a) && !self.on(g) {
                continue;
            }
            let (pa, pg) = (self.px(a), self.px(g));
            if a != g {
                self.root.draw(&DashedPathElement::new(
                    vec![pa, pg],
                    6,
                    4,
                    SUB.stroke_width(2),
                ))?;
                if self.on(g) {
                    self.root.draw(&arrowhead(pa, pg, 1.0, 10.0, SUB))?;
                }
            }
            if self.on(g) {
                self.root.draw(&Circle::new(pg, 9, SUB.stroke_width(2)))?;
            }
        }
        Ok(())
    }

    /// Target object, start, goal and (on failure) the end. Returns their boxes (x0, y0, x1,
    /// y1), which room names must not cover.
    pub(super) fn draw_landmarks(
        &self,
        target: Option<[f32; 3]>,
    ) -> Result<Vec<[i32; 4]>, DrawError> {
        let (root, ep) = (self.root, self.ep);
        let mut busy = Vec::new();
        if let Some(t) = target
            && self.on(ep.goal)
        {
            let (pt, pg) = (self.panel.px(t), self.px(ep.goal));
            root.draw(&DashedPathElement::new(
                vec![pt, pg],
                2,
                3,
                TARGET.stroke_width(1),
            ))?;
            star(root, pt, 9.0, TARGET)?;
            busy.push(around(pt, 10));
        }
        if self.on(ep.start) {
            let q = self.px(ep.start);
            busy.push(around(q, 10));
            root.draw(&Rectangle::new(
                [(q.0 - 9, q.1 - 9), (q.0 + 9, q.1 + 9)],
                START.stroke_width(3),
            ))?;
        }
        if self.on(ep.goal) {
            let q = self.px(ep.goal);
            busy.push(around(q, 13));
            root.draw(&Circle::new(q, 12, GOAL_VP.stroke_width(3)))?;
        }
        if !ep.success && self.on(ep.final_node) {
            let q = self.px(ep.final_node);
            busy.push(around(q, 10));
            cross(root, q, 9, BLACK, 3)?;
        }
        Ok(busy)
    }

    /// Intention marks, each in its slot around its viewpoint, with a count when > 1; their
    /// boxes join `busy`.
    pub(super) fn draw_marks(
        &self,
        marks: &BTreeMap<(u16, Mark), u32>,
        busy: &mut Vec<[i32; 4]>,
    ) -> DrawResult {
        for (&(v, m), &k) in marks {
            if !self.on(v) {
                continue;
            }
            let q = self.px(v);
            let a = m.angle().to_radians();
            let r = 17.0;
            let c = (
                q.0 + (r * a.cos()).round() as i32,
                q.1 - (r * a.sin()).round() as i32,
            );
            draw_mark(self.root, m, c)?;
            busy.push(around(c, 7));
            if k > 1 {
                let label = format!("{k}");
                // Outward of the mark, so it overlaps neither the mark nor the viewpoint.
                let o = (
                    c.0 + (9.0 * a.cos()).round() as i32 + if a.cos() < -0.1 { -7 } else { 0 },
                    c.1 - (9.0 * a.sin()).round() as i32 - 6,
                );
                busy.push([o.0, o.1, o.0 + 8 * label.len() as i32, o.1 + 13]);
                self.root
                    .draw(&Text::new(label, o, font(12).color(&BLACK)))?;
            }
        }
        Ok(())
    }

    /// Room names, once per room on this floor, near the room's centre (its viewpoints' mean
    /// pixel) where they cover no mark and no earlier name (see [`name_box`]); their boxes join
    /// `busy`.
    pub(super) fn draw_room_names(&self, busy: &mut Vec<[i32; 4]>) -> DrawResult {
        for (r, room) in self.house.spec.rooms.iter().enumerate() {
            let vs: Vec<(i32, i32)> = self
                .viewpoints()
                .filter(|&v| self.house.room_of(v) as usize == r)
                .map(|v| self.px(v))
                .collect();
            if vs.is_empty() {
                continue;
            }
            let centre = (
                vs.iter().map(|q| q.0).sum::<i32>() / vs.len() as i32,
                vs.iter().map(|q| q.1).sum::<i32>() / vs.len() as i32,
            );
            let style = font(12);
            let (tw, th) = self
                .root
                .estimate_text_size(&room.name, &style)
                .unwrap_or((60, 12));
            let b = name_box(centre, (tw as i32, th as i32), busy);
            self.root.draw(&Rectangle::new(
                [(b[0], b[1]), (b[2], b[3])],
                WHITE.mix(0.75).filled(),
            ))?;
            self.root
                .draw(&Text::new(room.name.clone(), (b[0] + 2, b[1] + 1), style))?;
            busy.push(b);
        }
        Ok(())
    }
}

/// The box (x0, y0, x1, y1) of half-size `r` around `q`.
pub(super) fn around(q: (i32, i32), r: i32) -> [i32; 4] {
    [q.0 - r, q.1 - r, q.0 + r, q.1 + r]
}

/// The box (x0, y0, x1, y1) of a `tw` × `th` name near `centre` that covers none of the boxes
/// in `busy` (or, when every place near it does, as few as possible): below, above, further
/// below and above, right, left, then furthest below and above.
pub(super) fn name_box(centre: (i32, i32), (tw, th): (i32, i32), busy: &[[i32; 4]]) -> [i32; 4] {
    let candidates = [
        (0, 12),
        (0, -12 - th),
        (0, 24),
        (0, -24 - th),
        (tw / 2 + 12, -th / 2),
        (-tw / 2 - 12, -th / 2),
        (0, 36),
        (0, -36 - th),
    ];
    let rect = |(dx, dy): (i32, i32)| {
        let x = centre.0 - tw / 2 + dx;
        let y = centre.1 + dy;
        [x - 2, y - 1, x + tw + 2, y + th + 1]
    };
    let overlaps = |b: &[i32; 4]| {
        busy.iter()
            .filter(|o| !(b[2] < o[0] || o[2] < b[0] || b[3] < o[1] || o[3] < b[1]))
            .count()
    };
    candidates
        .iter()
        .map(|&d| rect(d))
        .min_by_key(|b| overlaps(b))
        .expect("candidates")
}
