//! The symbols drawn on the map and in its legend: intention marks, arrows, crosses, stars.

use plotters::prelude::*;

use super::tally::Mark;
use super::{AUTO_POP, Area, CUR, DO_STOP, DONE, DrawResult, GOAL, PATH_COLOR, SUB};
use crate::eval::{TraceStep, intention_named};
use crate::framework::Intention;

/// One step's intention centred at `c`, as on the map: a Do that moved as an arrow, in a ring
/// when it popped its subgoal automatically.
pub(super) fn draw_step(root: &Area, st: &TraceStep, c: (i32, i32)) -> DrawResult {
    let moved = st.node != st.next_node;
    match intention_named(&st.intention).unwrap_or(Intention::Do) {
        Intention::Cur => draw_mark(root, Mark::Cur, c)?,
        Intention::Goal => draw_mark(root, Mark::Goal, c)?,
        Intention::Sub => draw_mark(root, Mark::Sub, c)?,
        Intention::Done if st.asked == "do" => draw_mark(root, Mark::DoStop, c)?,
        Intention::Done => draw_mark(root, Mark::Done, c)?,
        Intention::Do if moved => {
            root.draw(&PathElement::new(
                vec![(c.0 - 8, c.1), (c.0 + 2, c.1)],
                PATH_COLOR.stroke_width(3),
            ))?;
            root.draw(&arrowhead(
                (c.0 - 8, c.1),
                (c.0 + 8, c.1),
                0.99,
                9.0,
                PATH_COLOR,
            ))?;
        }
        Intention::Do => draw_mark(root, Mark::DoStop, c)?,
    }
    if st.auto_pop {
        root.draw(&Circle::new(c, 9, AUTO_POP.stroke_width(2)))?;
    }
    Ok(())
}

/// One intention mark centred at `c`.
pub(super) fn draw_mark(root: &Area, m: Mark, c: (i32, i32)) -> DrawResult {
    match m {
        Mark::Cur => {
            root.draw(&Circle::new(c, 5, CUR.filled()))?;
            root.draw(&Circle::new(c, 5, WHITE.stroke_width(1)))
        }
        Mark::Goal => root.draw(&Polygon::new(
            vec![
                (c.0, c.1 - 6),
                (c.0 + 6, c.1),
                (c.0, c.1 + 6),
                (c.0 - 6, c.1),
            ],
            GOAL.filled(),
        )),
        Mark::Sub => root.draw(&Polygon::new(
            vec![(c.0, c.1 - 6), (c.0 + 6, c.1 + 5), (c.0 - 6, c.1 + 5)],
            SUB.filled(),
        )),
        Mark::DoStop => root.draw(&Rectangle::new(
            [(c.0 - 5, c.1 - 5), (c.0 + 5, c.1 + 5)],
            DO_STOP.filled(),
        )),
        Mark::Done => root.draw(&Polygon::new(
            vec![(c.0 - 6, c.1 - 5), (c.0 + 6, c.1 - 5), (c.0, c.1 + 6)],
            DONE.filled(),
        )),
        Mark::AutoPop => root.draw(&Circle::new(c, 5, AUTO_POP.stroke_width(3))),
    }
}

/// Draws an × of half-size `r`.
pub(super) fn cross(root: &Area, c: (i32, i32), r: i32, color: RGBColor, width: u32) -> DrawResult {
    for (d0, d1) in [((-r, -r), (r, r)), ((-r, r), (r, -r))] {
        root.draw(&PathElement::new(
            vec![(c.0 + d0.0, c.1 + d0.1), (c.0 + d1.0, c.1 + d1.1)],
            color.stroke_width(width),
        ))?;
    }
    Ok(())
}

/// A filled arrowhead of length `len` pointing from `a` to `b`, its tip at fraction `at` of the
/// way.
pub(super) fn arrowhead(
    a: (i32, i32),
    b: (i32, i32),
    at: f64,
    len: f64,
    color: RGBColor,
) -> Polygon<(i32, i32)> {
    let (dx, dy) = (f64::from(b.0 - a.0), f64::from(b.1 - a.1));
    let d = (dx * dx + dy * dy).sqrt().max(1e-6);
    let (ux, uy) = (dx / d, dy / d);
    // Stop short of a viewpoint at the tip.
    let back = if at >= 1.0 { 10.0 } else { 0.0 };
    let tip = (
        f64::from(a.0) + dx * at - ux * back,
        f64::from(a.1) + dy * at - uy * back,
    );
    let base = (tip.0 - ux * len, tip.1 - uy * len);
    let half = len * 0.5;
    let pts = vec![
        (tip.0.round() as i32, tip.1.round() as i32),
        (
            (base.0 - uy * half).round() as i32,
            (base.1 + ux * half).round() as i32,
        ),
        (
            (base.0 + uy * half).round() as i32,
            (base.1 - ux * half).round() as i32,
        ),
    ];
    Polygon::new(pts, color.filled())
}

/// Draws a five-pointed star of outer radius `r`, outlined in black.
pub(super) fn star(root: &Area, c: (i32, i32), r: f64, color: RGBColor) -> DrawResult {
    let pts: Vec<(i32, i32)> = (0..10)
        .map(|k| {
            let a = std::f64::consts::FRAC_PI_2 + f64::from(k) * std::f64::consts::PI / 5.0;
            let rr = if k % 2 == 0 { r } else { r * 0.45 };
            (
                c.0 + (rr * a.cos()).round() as i32,
                c.1 - (rr * a.sin()).round() as i32,
            )
        })
        .collect();
    let mut outline = pts.clone();
    outline.push(pts[0]);
    root.draw(&Polygon::new(pts, color.filled()))?;
    root.draw(&PathElement::new(outline, BLACK.stroke_width(1)))
}
