//! Where the floor panels go (the grid that draws the house largest) and the rooms' colours.

use plotters::prelude::RGBColor;

use super::{CANVAS, LEGEND_W, MARGIN, PANEL_HEADER, TITLE_H};
use crate::han::house::House;

/// Pastel room colours (ColorBrewer Set3), assigned so that neighbouring rooms differ.
pub(super) const ROOM_COLORS: [RGBColor; 12] = [
    RGBColor(141, 211, 199),
    RGBColor(255, 237, 111),
    RGBColor(190, 186, 218),
    RGBColor(251, 128, 114),
    RGBColor(128, 177, 211),
    RGBColor(253, 180, 98),
    RGBColor(179, 222, 105),
    RGBColor(252, 205, 229),
    RGBColor(217, 217, 217),
    RGBColor(188, 128, 189),
    RGBColor(204, 235, 197),
    RGBColor(255, 255, 179),
];

/// A floor panel: where it sits and how metres map to pixels.
pub(super) struct Panel {
    /// The panel's cell (x, y, w, h): frame, header and map area.
    pub(super) cell: [i32; 4],
    /// Top-left pixel of the map area.
    pub(super) x0: i32,
    pub(super) y0: i32,
    /// Pixels per metre.
    pub(super) scale: f64,
    /// World (x, y) of the map area's top-left corner.
    pub(super) min_x: f64,
    pub(super) max_y: f64,
}

impl Panel {
    pub(super) fn px(&self, p: [f32; 3]) -> (i32, i32) {
        (
            self.x0 + ((f64::from(p[0]) - self.min_x) * self.scale).round() as i32,
            self.y0 + ((self.max_y - f64::from(p[1])) * self.scale).round() as i32,
        )
    }
}

/// Lays `floors` panels out in the map area (`w` × `h` pixels at (`x`, `y`)) for a house of
/// `span` metres: the grid (columns × rows) that draws the house largest. Returns the panels'
/// cells (x, y, w, h) and the scale.
pub(super) fn layout(
    floors: usize,
    span: (f64, f64),
    area: (i32, i32, i32, i32),
) -> (Vec<[i32; 4]>, f64) {
    let (x, y, w, h) = area;
    let mut best = (1usize, 0.0f64);
    for cols in 1..=floors {
        let rows = floors.div_ceil(cols);
        let cw = f64::from(w) / cols as f64 - 2.0 * f64::from(MARGIN);
        let ch = f64::from(h) / rows as f64 - f64::from(PANEL_HEADER) - 2.0 * f64::from(MARGIN);
        let s = (cw / span.0).min(ch / span.1);
        if s > best.1 {
            best = (cols, s);
        }
    }
    let cols = best.0;
    let rows = floors.div_ceil(cols);
    let (cw, ch) = (w / cols as i32, h / rows as i32);
    let cells = (0..floors)
        .map(|f| {
            let (c, r) = ((f % cols) as i32, (f / cols) as i32);
            [x + c * cw, y + r * ch, cw, ch]
        })
        .collect();
    (cells, best.1)
}

/// The floor panels for `floors` floors, laid out (see [`layout`]) in the canvas below the
/// title and left of the legend, each showing the house's bounding box (and the target's), with
/// 1 m of margin, centred in its cell.
pub(super) fn panels(house: &House, target: Option<[f32; 3]>, floors: usize) -> Vec<Panel> {
    let mut pts: Vec<[f32; 3]> = house.spec.pos.clone();
    pts.extend(target);
    let fold = |i: usize, f: fn(f64, f64) -> f64, init: f64| {
        pts.iter().map(|p| f64::from(p[i])).fold(init, f)
    };
    let (min_x, max_x) = (
        fold(0, f64::min, f64::INFINITY) - 1.0,
        fold(0, f64::max, f64::NEG_INFINITY) + 1.0,
    );
    let (min_y, max_y) = (
        fold(1, f64::min, f64::INFINITY) - 1.0,
        fold(1, f64::max, f64::NEG_INFINITY) + 1.0,
    );
    let span = ((max_x - min_x).max(2.0), (max_y - min_y).max(2.0));
    let (w, h) = (CANVAS.0 as i32, CANVAS.1 as i32);
    let (cells, scale) = layout(floors, span, (0, TITLE_H, w - LEGEND_W, h - TITLE_H));
    cells
        .iter()
        .map(|&[cx, cy, cw, ch]| {
            let (mw, mh) = (span.0 * scale, span.1 * scale);
            let ix = cx + MARGIN + ((f64::from(cw - 2 * MARGIN) - mw) / 2.0).max(0.0) as i32;
            let iy = cy
                + PANEL_HEADER
                + MARGIN
                + ((f64::from(ch - PANEL_HEADER - 2 * MARGIN) - mh) / 2.0).max(0.0) as i32;
            Panel {
                cell: [cx, cy, cw, ch],
                x0: ix,
                y0: iy,
                scale,
                min_x,
                max_y,
            }
        })
        .collect()
}

/// Greedy colouring of the rooms' adjacency (rooms joined by an edge), so that neighbouring
/// rooms get different colours.
pub(super) fn room_colors(house: &House) -> Vec<RGBColor> {
    let rooms = house.spec.rooms.len();
    let mut adj = vec![Vec::new(); rooms];
    for &[a, b] in &house.spec.edges {
        let (ra, rb) = (
            house.room_of(a as u16) as usize,
            house.room_of(b as u16) as usize,
        );
        if ra != rb {
            adj[ra].push(rb);
            adj[rb].push(ra);
        }
    }
    let mut color: Vec<Option<usize>> = vec![None; rooms];
    for r in 0..rooms {
        let used: Vec<usize> = adj[r].iter().filter_map(|&q| color[q]).collect();
        let c = (0..ROOM_COLORS.len())
            .map(|k| (k + r) % ROOM_COLORS.len())
            .find(|k| !used.contains(k))
            .unwrap_or(r % ROOM_COLORS.len());
        color[r] = Some(c);
    }
    color
        .into_iter()
        .map(|c| ROOM_COLORS[c.unwrap_or(0)])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    pub(super) fn layout_picks_the_grid_that_draws_largest() {
        // A long house: panels stacked; a square one: side by side.
        let (cells, _) = layout(2, (40.0, 10.0), (0, 0, 1000, 800));
        assert_eq!(cells[0][0], cells[1][0]);
        let (cells, _) = layout(2, (10.0, 10.0), (0, 0, 1000, 500));
        assert_eq!(cells[0][1], cells[1][1]);
    }
}
