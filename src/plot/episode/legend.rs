//! The legend column: the map's symbols, the episode's counts and its steps in order.

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::glyphs::{arrowhead, cross, draw_mark, draw_step, star};
use super::layout::ROOM_COLORS;
use super::tally::Mark;
use super::{
    Area, CANVAS, DrawResult, EDGE, GOAL_VP, LEGEND_W, PATH_COLOR, START, SUB, TARGET, TITLE_H,
    font,
};
use crate::eval::{TraceEpisode, intention_named};
use crate::framework::Intention;
use crate::han::house::House;

/// The legend column as it is written, top to bottom.
pub(super) struct Legend<'a, 'b> {
    pub(super) root: &'a Area<'b>,
    /// Left edge of its text.
    pub(super) x: i32,
    /// Top of its next line.
    pub(super) y: i32,
}

impl Legend<'_, '_> {
    /// A line of text of `size` points, the next `advance` pixels lower.
    pub(super) fn line(&mut self, text: &str, size: u32, advance: i32) -> DrawResult {
        self.root
            .draw(&Text::new(text.to_string(), (self.x, self.y), font(size)))?;
        self.y += advance;
        Ok(())
    }

    /// A legend entry: the symbol `icon` draws centred at the point it is given, and its text.
    pub(super) fn entry(
        &mut self,
        text: &str,
        icon: &dyn Fn((i32, i32)) -> DrawResult,
    ) -> DrawResult {
        icon((self.x + 14, self.y + 7))?;
        self.root.draw(&Text::new(
            text.to_string(),
            (self.x + 34, self.y),
            font(13),
        ))?;
        self.y += 22;
        Ok(())
    }
}

/// Draws the legend column: the map's symbols, the episode's counts and its steps in order.
pub(super) fn draw_legend(
    root: &Area,
    house: &House,
    ep: &TraceEpisode,
    differed: usize,
) -> DrawResult {
    let (w, h) = (CANVAS.0 as i32, CANVAS.1 as i32);
    root.draw(&Rectangle::new(
        [(w - LEGEND_W, TITLE_H), (w - 4, h - 4)],
        RGBColor(120, 120, 120).stroke_width(1),
    ))?;
    let mut legend = Legend {
        root,
        x: w - LEGEND_W + 8,
        y: TITLE_H + 8,
    };
    legend.line("legend", 15, 26)?;
    legend_symbols(&mut legend, ep)?;
    legend_marks(&mut legend)?;
    legend_counts(&mut legend, house, ep, differed)?;
    legend.y += 12;
    legend.line("steps in order", 15, 26)?;
    legend_steps(&mut legend, ep)
}

/// The legend's entries for the map's symbols: start, goal, target, end, viewpoints, edges
/// and the path.
pub(super) fn legend_symbols(legend: &mut Legend, ep: &TraceEpisode) -> DrawResult {
    let root = legend.root;
    legend.entry("start viewpoint", &|c| {
        root.draw(&Rectangle::new(
            [(c.0 - 8, c.1 - 8), (c.0 + 8, c.1 + 8)],
            START.stroke_width(3),
        ))
    })?;
    legend.entry("goal viewpoint g₁", &|c| {
        root.draw(&Circle::new(c, 9, GOAL_VP.stroke_width(3)))
    })?;
    legend.entry(&format!("target: {}", ep.target_object), &|c| {
        star(root, c, 9.0, TARGET)
    })?;
    legend.entry("end (failure)", &|c| cross(root, c, 8, BLACK, 3))?;
    legend.entry("viewpoint (room colour)", &|c| {
        root.draw(&Circle::new(c, 4, ROOM_COLORS[0].filled()))?;
        root.draw(&Circle::new(c, 4, RGBColor(90, 90, 90).stroke_width(1)))
    })?;
    legend.entry("edge / edge to another floor", &|c| {
        root.draw(&PathElement::new(
            vec![(c.0 - 14, c.1 - 3), (c.0 + 14, c.1 - 3)],
            EDGE.stroke_width(1),
        ))?;
        root.draw(&DashedPathElement::new(
            vec![(c.0 - 14, c.1 + 3), (c.0 + 14, c.1 + 3)],
            3,
            3,
            EDGE.stroke_width(1),
        ))
    })?;
    legend.entry("path: Do moves (dashed: other floor)", &|c| {
        root.draw(&PathElement::new(
            vec![(c.0 - 14, c.1), (c.0 + 14, c.1)],
            PATH_COLOR.stroke_width(3),
        ))?;
        root.draw(&arrowhead(
            (c.0 - 14, c.1),
            (c.0 + 14, c.1),
            0.6,
            9.0,
            PATH_COLOR,
        ))
    })
}

/// The legend's entries for the intention marks (Sub with its dashed arrow to a ring).
pub(super) fn legend_marks(legend: &mut Legend) -> DrawResult {
    let root = legend.root;
    for m in Mark::ALL {
        legend.entry(m.label(), &|c| {
            if m == Mark::Sub {
                root.draw(&DashedPathElement::new(
                    vec![(c.0 - 2, c.1), (c.0 + 16, c.1)],
                    4,
                    3,
                    SUB.stroke_width(2),
                ))?;
                root.draw(&Circle::new((c.0 + 16, c.1), 6, SUB.stroke_width(2)))?;
                draw_mark(root, m, (c.0 - 8, c.1))
            } else {
                draw_mark(root, m, c)
            }
        })?;
    }
    legend.line("a number beside a mark counts it", 12, 30)
}

/// The episode's counts: requests per intention, auto pops, costs and where it ended.
pub(super) fn legend_counts(
    legend: &mut Legend,
    house: &House,
    ep: &TraceEpisode,
    differed: usize,
) -> DrawResult {
    let count = |i: Intention| {
        ep.steps
            .iter()
            .filter(|s| intention_named(&s.asked) == Some(i))
            .count()
    };
    let total_cost: f32 = ep.steps.iter().map(|s| s.cost).sum();
    let lines = [
        "episode".to_string(),
        format!(
            "Cur {} · Goal {} · Sub {}",
            count(Intention::Cur),
            count(Intention::Goal),
            count(Intention::Sub)
        ),
        format!(
            "Do {} · Done {} · auto pops {}",
            count(Intention::Do),
            count(Intention::Done),
            ep.steps.iter().filter(|s| s.auto_pop).count()
        ),
        format!("total cost {total_cost:.3}"),
        format!(
            "costs Cur {} Goal {} Sub {} Do {}",
            ep.costs.cur, ep.costs.goal, ep.costs.sub, ep.costs.r#do
        ),
        format!(
            "final viewpoint {} ({} hops from g₁)",
            ep.final_node,
            house.dist(ep.final_node, ep.goal)
        ),
    ];
    for (k, l) in lines.iter().enumerate() {
        if k == 0 {
            legend.line(l, 15, 24)?;
        } else {
            legend.line(l, 13, 20)?;
        }
    }
    if differed > 0 {
        legend.line(
            &format!("{differed} answers differed from the request"),
            13,
            20,
        )?;
    }
    Ok(())
}

/// The steps in order, ten to a row, as many rows as fit above the legend's bottom (then how
/// many more there were).
pub(super) fn legend_steps(legend: &mut Legend, ep: &TraceEpisode) -> DrawResult {
    pub(super) const PER_ROW: usize = 10;
    pub(super) const CELL: i32 = 22;
    let (root, lx, y) = (legend.root, legend.x, legend.y);
    let rows_fit = ((CANVAS.1 as i32 - 12 - y) / 28).max(0) as usize;
    let shown = ep.steps.len().min(rows_fit * PER_ROW);
    for (k, st) in ep.steps.iter().take(shown).enumerate() {
        let (row, col) = ((k / PER_ROW) as i32, (k % PER_ROW) as i32);
        if col == 0 {
            root.draw(&Text::new(
                format!("{}", k + 1),
                (lx, y + row * 28 + 1),
                font(12),
            ))?;
        }
        draw_step(root, st, (lx + 36 + col * CELL, y + row * 28 + 7))?;
    }
    if shown < ep.steps.len() {
        let row = shown.div_ceil(PER_ROW) as i32;
        root.draw(&Text::new(
            format!("… and {} more", ep.steps.len() - shown),
            (lx, y + row * 28),
            font(12),
        ))?;
    }
    Ok(())
}
