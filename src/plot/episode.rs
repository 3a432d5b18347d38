//! The map of one episode (`hari render`, `hari eval --render`): a top-down view of its house,
//! one panel per floor, with the rooms, the graph, start, goal and target, the path taken and a
//! marker for every intention.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use anyhow::{bail, ensure};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::{draw_err, render_sized};
use crate::eval::{TraceEpisode, intention_named};
use crate::framework::Intention;
use crate::han::house::House;
use crate::han::world::World;

/// Size of every episode map, pixels (width, height).
pub const CANVAS: (u32, u32) = (1280, 860);
/// The path taken (moves), drawn in no other element of the map but its legend entry.
pub const PATH_COLOR: RGBColor = RGBColor(25, 25, 70);

const TITLE_H: i32 = 66;
/// Width of the legend column at the right edge, pixels.
pub const LEGEND_W: i32 = 270;
const MARGIN: i32 = 10;
const PANEL_HEADER: i32 = 22;

const EDGE: RGBColor = RGBColor(165, 165, 165);
const CUR: RGBColor = RGBColor(31, 119, 180);
const GOAL: RGBColor = RGBColor(44, 160, 44);
const SUB: RGBColor = RGBColor(255, 127, 14);
const DO_STOP: RGBColor = RGBColor(90, 90, 90);
const DONE: RGBColor = RGBColor(214, 39, 40);
const AUTO_POP: RGBColor = RGBColor(148, 103, 189);
const START: RGBColor = RGBColor(0, 110, 0);
const GOAL_VP: RGBColor = RGBColor(200, 0, 0);
const TARGET: RGBColor = RGBColor(240, 190, 0);

/// Pastel room colours (ColorBrewer Set3), assigned so that neighbouring rooms differ.
const ROOM_COLORS: [RGBColor; 12] = [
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

/// What [`draw`] drew.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeMap {
    /// Panels (floors) drawn.
    pub floors: usize,
    /// Image size in pixels.
    pub size: (u32, u32),
}

/// Floors of a house from its viewpoints' heights: the camera heights where many viewpoints lie
/// (at least max(4, 8 %) of them within ±0.35 m) are the floor levels, at least 1.8 m apart,
/// densest first, each at the median height of the viewpoints around it; every viewpoint
/// (stairs included) belongs to the nearest level. Returns the
/// levels' heights, ascending, and each viewpoint's floor index into them.
pub fn floors(z: &[f32]) -> (Vec<f32>, Vec<usize>) {
    const WINDOW: f32 = 0.35;
    const SEPARATION: f32 = 1.8;
    let n = z.len();
    if n == 0 {
        return (Vec::new(), Vec::new());
    }
    let density: Vec<usize> = z
        .iter()
        .map(|&a| z.iter().filter(|&&b| (a - b).abs() <= WINDOW).count())
        .collect();
    let min_density = 4usize.max((0.08 * n as f64).ceil() as usize);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| density[b].cmp(&density[a]).then(z[a].total_cmp(&z[b])));
    let mut levels: Vec<f32> = Vec::new();
    for i in order {
        if density[i] < min_density && !levels.is_empty() {
            break;
        }
        if levels.iter().all(|&c| (z[i] - c).abs() >= SEPARATION) {
            // The level's height: the median of the viewpoints around it.
            let mut near: Vec<f32> = z
                .iter()
                .copied()
                .filter(|&b| (z[i] - b).abs() <= WINDOW)
                .collect();
            near.sort_by(f32::total_cmp);
            levels.push(near[near.len() / 2]);
        }
    }
    levels.sort_by(f32::total_cmp);
    let floor = z
        .iter()
        .map(|&v| {
            (0..levels.len())
                .min_by(|&a, &b| (v - levels[a]).abs().total_cmp(&(v - levels[b]).abs()))
                .expect("at least one level")
        })
        .collect();
    (levels, floor)
}

/// Checks that `ep` can be an episode of `house`: every viewpoint it names exists, every move
/// follows an edge, the goal lies in the goal room and the target is the named object. An error
/// means that the trace was written on another world (or is corrupt).
pub fn check(house: &House, ep: &TraceEpisode) -> anyhow::Result<()> {
    let n = house.len();
    let hint = "render with the --preset, --world and --mp3d-dir that the trace was written with";
    let mut nodes = vec![
        ("start", ep.start),
        ("goal", ep.goal),
        ("final_node", ep.final_node),
    ];
    for s in &ep.steps {
        nodes.push(("node", s.node));
        nodes.push(("next_node", s.next_node));
        nodes.extend(s.stack.iter().chain(&s.next_stack).map(|&g| ("stack", g)));
    }
    if let Some((field, v)) = nodes.iter().find(|(_, v)| *v as usize >= n) {
        bail!(
            "the trace's {field} viewpoint {v} is out of range: house {} of this world has viewpoints 0..{n}; {hint}",
            house.id()
        );
    }
    for s in &ep.steps {
        if s.node != s.next_node && !house.neighbours(s.node).contains(&s.next_node) {
            bail!(
                "step {} moves from viewpoint {} to {}, which are not neighbours in house {} of this world; {hint}",
                s.t,
                s.node,
                s.next_node,
                house.id()
            );
        }
    }
    let room = &house.spec.rooms[house.room_of(ep.goal) as usize].name;
    ensure!(
        *room == ep.goal_room,
        "the trace's goal viewpoint {} is in a {room} in house {} of this world, not in a {}; {hint}",
        ep.goal,
        house.id(),
        ep.goal_room
    );
    if let Some(t) = ep.target {
        let name = house.spec.objects.get(t as usize).map(|o| o.name.as_str());
        ensure!(
            name == Some(ep.target_object.as_str()),
            "the trace's target object {t} ({}) is {} in house {} of this world; {hint}",
            ep.target_object,
            name.map_or("missing".to_string(), |s| format!("a {s}")),
            house.id()
        );
    }
    Ok(())
}

/// The target instance's position: the trace's `target`, or (older traces) the instance of
/// `target_object` nearest the goal viewpoint.
fn target_pos(house: &House, ep: &TraceEpisode) -> Option<[f32; 3]> {
    if let Some(o) = ep.target.and_then(|t| house.spec.objects.get(t as usize)) {
        return Some(o.pos);
    }
    let g = house.pos(ep.goal);
    house
        .spec
        .objects
        .iter()
        .filter(|o| o.name == ep.target_object)
        .map(|o| o.pos)
        .min_by(|a, b| dist2(*a, g).total_cmp(&dist2(*b, g)))
}

fn dist2(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum()
}

/// Greedy colouring of the rooms' adjacency (rooms joined by an edge), so that neighbouring
/// rooms get different colours.
fn room_colors(house: &House) -> Vec<RGBColor> {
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

/// The marks drawn at a viewpoint, each in its own slot around it.
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Mark {
    Cur,
    Goal,
    Sub,
    /// `Do` when π̂'s best action was to stop: it terminated the top goal in place.
    DoStop,
    Done,
    AutoPop,
}

impl Mark {
    const ALL: [Mark; 6] = [
        Mark::Cur,
        Mark::Goal,
        Mark::Sub,
        Mark::DoStop,
        Mark::Done,
        Mark::AutoPop,
    ];

    /// Direction of the slot (degrees, counter-clockwise from east).
    fn angle(self) -> f64 {
        match self {
            Mark::Cur => 135.0,
            Mark::Goal => 90.0,
            Mark::Sub => 45.0,
            Mark::DoStop => 225.0,
            Mark::Done => 270.0,
            Mark::AutoPop => 315.0,
        }
    }

    fn label(self) -> &'static str {
        match self {
            Mark::Cur => "Cur (describe where I am)",
            Mark::Goal => "Goal (describe the goal)",
            Mark::Sub => "Sub (push a subgoal) → subgoal",
            Mark::DoStop => "Do where the executor stops (pops)",
            Mark::Done => "Done (pop the top goal)",
            Mark::AutoPop => "subgoal's Do budget ran out (auto pop)",
        }
    }
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// A floor panel: where it sits and how metres map to pixels.
struct Panel {
    /// Top-left pixel of the map area.
    x0: i32,
    y0: i32,
    /// Pixels per metre.
    scale: f64,
    /// World (x, y) of the map area's top-left corner.
    min_x: f64,
    max_y: f64,
}

impl Panel {
    fn px(&self, p: [f32; 3]) -> (i32, i32) {
        (
            self.x0 + ((f64::from(p[0]) - self.min_x) * self.scale).round() as i32,
            self.y0 + ((self.max_y - f64::from(p[1])) * self.scale).round() as i32,
        )
    }
}

/// Lays `floors` panels out in the map area (`w` × `h` pixels at (`x`, `y`)) for a house of
/// `span` metres: the grid (columns × rows) that draws the house largest. Returns the panels'
/// cells (x, y, w, h) and the scale.
fn layout(floors: usize, span: (f64, f64), area: (i32, i32, i32, i32)) -> (Vec<[i32; 4]>, f64) {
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

/// Draws `ep` on its house in `world` (see [`draw`]); an error when the house is not there.
pub fn draw_in(path: &Path, world: &World, ep: &TraceEpisode) -> anyhow::Result<EpisodeMap> {
    let Some(h) = world.house_index(&ep.house) else {
        let ids: Vec<&str> = world.houses.iter().map(|h| h.id()).take(6).collect();
        bail!(
            "the trace's house '{}' is not in this world ({} houses: {}{}); render with the --preset, --world and --mp3d-dir that the trace was written with",
            ep.house,
            world.houses.len(),
            ids.join(", "),
            if world.houses.len() > ids.len() {
                ", …"
            } else {
                ""
            }
        );
    };
    draw(path, world.house(h), ep)
}

/// Draws `ep` on `house` (checked with [`check`] first) into `path` as a PNG of [`CANVAS`] size,
/// written to a temporary file and renamed into place.
pub fn draw(path: &Path, house: &House, ep: &TraceEpisode) -> anyhow::Result<EpisodeMap> {
    check(house, ep)?;
    let z: Vec<f32> = house.spec.pos.iter().map(|p| p[2]).collect();
    let (levels, floor) = floors(&z);
    let nf = levels.len();
    render_sized(path, CANVAS, |root| {
        draw_map(root, house, ep, &levels, &floor).map_err(draw_err(path))
    })?;
    Ok(EpisodeMap {
        floors: nf,
        size: CANVAS,
    })
}

type DrawResult =
    Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

fn font(size: u32) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(&BLACK)
}

fn draw_map(
    root: &Area,
    house: &House,
    ep: &TraceEpisode,
    levels: &[f32],
    floor: &[usize],
) -> DrawResult {
    let target = target_pos(house, ep);
    // Bounding box of the house (and the target), 1 m of margin.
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
    let (cells, scale) = layout(levels.len(), span, (0, TITLE_H, w - LEGEND_W, h - TITLE_H));
    let panels: Vec<Panel> = cells
        .iter()
        .map(|&[cx, cy, cw, ch]| {
            // Centre the house in its cell.
            let (mw, mh) = (span.0 * scale, span.1 * scale);
            let ix = cx + MARGIN + ((f64::from(cw - 2 * MARGIN) - mw) / 2.0).max(0.0) as i32;
            let iy = cy
                + PANEL_HEADER
                + MARGIN
                + ((f64::from(ch - PANEL_HEADER - 2 * MARGIN) - mh) / 2.0).max(0.0) as i32;
            Panel {
                x0: ix,
                y0: iy,
                scale,
                min_x,
                max_y,
            }
        })
        .collect();
    let colors = room_colors(house);
    let n = house.len();
    let on = |v: u16, f: usize| floor[v as usize] == f;

    // Title.
    let outcome = if ep.success { "SUCCESS" } else { "FAILURE" };
    let end = match ep.end {
        crate::framework::EpisodeEnd::Done => "done",
        crate::framework::EpisodeEnd::Horizon => "horizon",
    };
    root.draw(&Text::new(
        format!(
            "{} · {} · task {} · {outcome} (end: {end}, task error {} hops, {} steps)",
            ep.agent,
            ep.split,
            ep.task_id,
            ep.task_error,
            ep.steps.len()
        ),
        (MARGIN, 10),
        font(21).color(if ep.success { &START } else { &GOAL_VP }),
    ))?;
    root.draw(&Text::new(
        format!(
            "house {} · \u{201c}find a {} in the {}\u{201d} · start {} → goal {} ({} hops) · L = {}, H = {}",
            ep.house,
            ep.target_object,
            ep.goal_room,
            ep.start,
            ep.goal,
            house.dist(ep.start, ep.goal),
            ep.stack_size,
            ep.horizon
        ),
        (MARGIN, 40),
        font(15),
    ))?;

    // Marks per viewpoint (counted), moves (directed edges) and subgoal pushes (from, subgoal).
    let mut marks: BTreeMap<(u16, Mark), u32> = BTreeMap::new();
    let mut moves: BTreeSet<(u16, u16)> = BTreeSet::new();
    let mut pushes: BTreeSet<(u16, u16)> = BTreeSet::new();
    let mut differed = 0;
    for s in &ep.steps {
        let i = intention_named(&s.intention).unwrap_or(Intention::Do);
        let do_stop = s.asked == "do" && s.intention == "done";
        if s.asked != s.intention && !do_stop {
            differed += 1;
        }
        if s.node != s.next_node {
            moves.insert((s.node, s.next_node));
        }
        let mark = match i {
            Intention::Cur => Some(Mark::Cur),
            Intention::Goal => Some(Mark::Goal),
            Intention::Sub => Some(Mark::Sub),
            // Older traces recorded a Do that stopped as `do` (no move).
            Intention::Done if do_stop => Some(Mark::DoStop),
            Intention::Do if s.node == s.next_node => Some(Mark::DoStop),
            Intention::Do => None,
            Intention::Done => Some(Mark::Done),
        };
        if let Some(m) = mark {
            *marks.entry((s.node, m)).or_default() += 1;
        }
        if i == Intention::Sub
            && s.next_stack.len() > s.stack.len()
            && let Some(&g) = s.next_stack.last()
        {
            pushes.insert((s.node, g));
        }
        if s.auto_pop {
            *marks.entry((s.next_node, Mark::AutoPop)).or_default() += 1;
        }
    }

    for (f, p) in panels.iter().enumerate() {
        let [cx, cy, cw, ch] = cells[f];
        root.draw(&Rectangle::new(
            [(cx + 2, cy + 2), (cx + cw - 2, cy + ch - 2)],
            RGBColor(120, 120, 120).stroke_width(1),
        ))?;
        let count = floor.iter().filter(|&&k| k == f).count();
        let header = if levels.len() > 1 {
            format!(
                "floor {} of {} · cameras at z ≈ {:.1} m · {count} viewpoints",
                f + 1,
                levels.len(),
                levels[f]
            )
        } else {
            format!("one floor · {count} viewpoints")
        };
        root.draw(&Text::new(header, (cx + 8, cy + 6), font(14)))?;

        // Room areas: a translucent disc around every viewpoint in its room's colour.
        let blob = (0.9 * p.scale).clamp(4.0, 26.0) as i32;
        for v in 0..n as u16 {
            if on(v, f) {
                let c = colors[house.room_of(v) as usize];
                root.draw(&Circle::new(p.px(house.pos(v)), blob, c.mix(0.35).filled()))?;
            }
        }
        // Edges; an edge to another floor is dashed toward the other end's (x, y).
        for &[a, b] in &house.spec.edges {
            let (a, b) = (a as u16, b as u16);
            let (pa, pb) = (p.px(house.pos(a)), p.px(house.pos(b)));
            match (on(a, f), on(b, f)) {
                (true, true) => root.draw(&PathElement::new(vec![pa, pb], EDGE.stroke_width(1)))?,
                (true, false) | (false, true) => root.draw(&DashedPathElement::new(
                    vec![pa, pb],
                    3,
                    3,
                    EDGE.stroke_width(1),
                ))?,
                _ => {}
            }
        }
        // The path: every move once per direction, with an arrowhead at its middle.
        for &(a, b) in &moves {
            let (fa, fb) = (on(a, f), on(b, f));
            if !fa && !fb {
                continue;
            }
            let (pa, pb) = (p.px(house.pos(a)), p.px(house.pos(b)));
            if fa && fb {
                root.draw(&PathElement::new(vec![pa, pb], PATH_COLOR.stroke_width(3)))?;
            } else {
                root.draw(&DashedPathElement::new(
                    vec![pa, pb],
                    5,
                    4,
                    PATH_COLOR.stroke_width(3),
                ))?;
            }
            if fa && fb {
                root.draw(&arrowhead(pa, pb, 0.7, 9.0, PATH_COLOR))?;
            }
        }
        // Viewpoints in their room's colour.
        for v in 0..n as u16 {
            if on(v, f) {
                let c = colors[house.room_of(v) as usize];
                let q = p.px(house.pos(v));
                root.draw(&Circle::new(q, 4, c.filled()))?;
                root.draw(&Circle::new(q, 4, RGBColor(90, 90, 90).stroke_width(1)))?;
            }
        }
        // Subgoal arrows (dashed orange) and rings at the subgoals.
        for &(a, g) in &pushes {
            let (pa, pg) = (p.px(house.pos(a)), p.px(house.pos(g)));
            if on(a, f) || on(g, f) {
                if a != g {
                    root.draw(&DashedPathElement::new(
                        vec![pa, pg],
                        6,
                        4,
                        SUB.stroke_width(2),
                    ))?;
                    if on(g, f) {
                        root.draw(&arrowhead(pa, pg, 1.0, 10.0, SUB))?;
                    }
                }
                if on(g, f) {
                    root.draw(&Circle::new(pg, 9, SUB.stroke_width(2)))?;
                }
            }
        }
        // Boxes (x0, y0, x1, y1) that room names must not cover: the marks, then placed names.
        let mut busy: Vec<[i32; 4]> = Vec::new();
        let around = |q: (i32, i32), r: i32| [q.0 - r, q.1 - r, q.0 + r, q.1 + r];
        // Target object, start, goal and (on failure) the end.
        if let Some(t) = target
            && on(ep.goal, f)
        {
            let (pt, pg) = (p.px(t), p.px(house.pos(ep.goal)));
            root.draw(&DashedPathElement::new(
                vec![pt, pg],
                2,
                3,
                TARGET.stroke_width(1),
            ))?;
            star(root, pt, 9.0, TARGET)?;
            busy.push(around(pt, 10));
        }
        if on(ep.start, f) {
            let q = p.px(house.pos(ep.start));
            busy.push(around(q, 10));
            root.draw(&Rectangle::new(
                [(q.0 - 9, q.1 - 9), (q.0 + 9, q.1 + 9)],
                START.stroke_width(3),
            ))?;
        }
        if on(ep.goal, f) {
            let q = p.px(house.pos(ep.goal));
            busy.push(around(q, 13));
            root.draw(&Circle::new(q, 12, GOAL_VP.stroke_width(3)))?;
        }
        if !ep.success && on(ep.final_node, f) {
            let q = p.px(house.pos(ep.final_node));
            busy.push(around(q, 10));
            cross(root, q, 9, BLACK, 3)?;
        }
        // Intention marks, each in its slot around its viewpoint, with a count when > 1.
        for (&(v, m), &k) in &marks {
            if !on(v, f) {
                continue;
            }
            let q = p.px(house.pos(v));
            let a = m.angle().to_radians();
            let r = 17.0;
            let c = (
                q.0 + (r * a.cos()).round() as i32,
                q.1 - (r * a.sin()).round() as i32,
            );
            draw_mark(root, m, c)?;
            busy.push(around(c, 7));
            if k > 1 {
                let label = format!("{k}");
                // Outward of the mark, so it overlaps neither the mark nor the viewpoint.
                let o = (
                    c.0 + (9.0 * a.cos()).round() as i32 + if a.cos() < -0.1 { -7 } else { 0 },
                    c.1 - (9.0 * a.sin()).round() as i32 - 6,
                );
                busy.push([o.0, o.1, o.0 + 8 * label.len() as i32, o.1 + 13]);
                root.draw(&Text::new(label, o, font(12).color(&BLACK)))?;
            }
        }
        // Room names, once per room on this floor, where they cover no mark and no earlier
        // name (or, when every place near the room does, as few as possible).
        for (r, room) in house.spec.rooms.iter().enumerate() {
            let vs: Vec<(i32, i32)> = (0..n as u16)
                .filter(|&v| on(v, f) && house.room_of(v) as usize == r)
                .map(|v| p.px(house.pos(v)))
                .collect();
            if vs.is_empty() {
                continue;
            }
            let cxy = (
                vs.iter().map(|q| q.0).sum::<i32>() / vs.len() as i32,
                vs.iter().map(|q| q.1).sum::<i32>() / vs.len() as i32,
            );
            let style = font(12);
            let (tw, th) = root
                .estimate_text_size(&room.name, &style)
                .unwrap_or((60, 12));
            let (tw, th) = (tw as i32, th as i32);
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
                let x = cxy.0 - tw / 2 + dx;
                let y = cxy.1 + dy;
                [x - 2, y - 1, x + tw + 2, y + th + 1]
            };
            let overlaps = |b: &[i32; 4]| {
                busy.iter()
                    .filter(|o| !(b[2] < o[0] || o[2] < b[0] || b[3] < o[1] || o[3] < b[1]))
                    .count()
            };
            let b = candidates
                .iter()
                .map(|&d| rect(d))
                .min_by_key(|b| overlaps(b))
                .expect("candidates");
            root.draw(&Rectangle::new(
                [(b[0], b[1]), (b[2], b[3])],
                WHITE.mix(0.75).filled(),
            ))?;
            root.draw(&Text::new(room.name.clone(), (b[0] + 2, b[1] + 1), style))?;
            busy.push(b);
        }
    }

    // Legend and counts.
    let lx = w - LEGEND_W + 8;
    let mut y = TITLE_H + 8;
    root.draw(&Rectangle::new(
        [(w - LEGEND_W, TITLE_H), (w - 4, h - 4)],
        RGBColor(120, 120, 120).stroke_width(1),
    ))?;
    root.draw(&Text::new("legend", (lx, y), font(15)))?;
    y += 26;
    let icon = (lx + 14, 0);
    let entry = |y: &mut i32, text: &str, f: &dyn Fn((i32, i32)) -> DrawResult| -> DrawResult {
        f((icon.0, *y + 7))?;
        root.draw(&Text::new(text.to_string(), (lx + 34, *y), font(13)))?;
        *y += 22;
        Ok(())
    };
    entry(&mut y, "start viewpoint", &|c| {
        root.draw(&Rectangle::new(
            [(c.0 - 8, c.1 - 8), (c.0 + 8, c.1 + 8)],
            START.stroke_width(3),
        ))
    })?;
    entry(&mut y, "goal viewpoint g₁", &|c| {
        root.draw(&Circle::new(c, 9, GOAL_VP.stroke_width(3)))
    })?;
    entry(&mut y, &format!("target: {}", ep.target_object), &|c| {
        star(root, c, 9.0, TARGET)
    })?;
    entry(&mut y, "end (failure)", &|c| cross(root, c, 8, BLACK, 3))?;
    entry(&mut y, "viewpoint (room colour)", &|c| {
        root.draw(&Circle::new(c, 4, ROOM_COLORS[0].filled()))?;
        root.draw(&Circle::new(c, 4, RGBColor(90, 90, 90).stroke_width(1)))
    })?;
    entry(&mut y, "edge / edge to another floor", &|c| {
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
    entry(&mut y, "path: Do moves (dashed: other floor)", &|c| {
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
    })?;
    for m in Mark::ALL {
        entry(&mut y, m.label(), &|c| {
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
    root.draw(&Text::new(
        "a number beside a mark counts it",
        (lx, y),
        font(12),
    ))?;
    y += 30;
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
        root.draw(&Text::new(
            l.clone(),
            (lx, y),
            font(if k == 0 { 15 } else { 13 }),
        ))?;
        y += if k == 0 { 24 } else { 20 };
    }
    if differed > 0 {
        root.draw(&Text::new(
            format!("{differed} answers differed from the request"),
            (lx, y),
            font(13),
        ))?;
        y += 20;
    }
    // The steps in order, ten to a row: each step's intention as on the map (a Do that moved
    // as an arrow; a ring for an automatic pop).
    y += 12;
    root.draw(&Text::new("steps in order", (lx, y), font(15)))?;
    y += 26;
    const PER_ROW: usize = 10;
    const CELL: i32 = 22;
    let rows_fit = ((h - 12 - y) / 28).max(0) as usize;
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
        let c = (lx + 36 + col * CELL, y + row * 28 + 7);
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

/// One intention mark centred at `c`.
fn draw_mark(root: &Area, m: Mark, c: (i32, i32)) -> DrawResult {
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
fn cross(root: &Area, c: (i32, i32), r: i32, color: RGBColor, width: u32) -> DrawResult {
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
fn arrowhead(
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
fn star(root: &Area, c: (i32, i32), r: f64, color: RGBColor) -> DrawResult {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floors_group_heights_and_stairs_join_the_nearest() {
        // Two floors of 10 viewpoints at 1.5 m and 4.5 m, and a staircase between them.
        let mut z: Vec<f32> = (0..10).map(|i| 1.5 + 0.01 * i as f32).collect();
        z.extend((0..10).map(|i| 4.5 - 0.01 * i as f32));
        z.extend([2.2, 3.2, 3.8]);
        let (levels, floor) = floors(&z);
        assert_eq!(levels.len(), 2, "{levels:?}");
        assert!(floor[..10].iter().all(|&f| f == 0));
        assert!(floor[10..20].iter().all(|&f| f == 1));
        assert_eq!(&floor[20..], &[0, 1, 1]);
        // One floor with a sunken room (0.6 m lower) stays one floor.
        let z: Vec<f32> = (0..20).map(|i| if i < 5 { 0.9 } else { 1.5 }).collect();
        assert_eq!(floors(&z).0.len(), 1);
        assert_eq!(floors(&[]).0.len(), 0);
        assert_eq!(floors(&[1.0]).1, vec![0]);
    }

    #[test]
    fn layout_picks_the_grid_that_draws_largest() {
        // A long house: panels stacked; a square one: side by side.
        let (cells, _) = layout(2, (40.0, 10.0), (0, 0, 1000, 800));
        assert_eq!(cells[0][0], cells[1][0]);
        let (cells, _) = layout(2, (10.0, 10.0), (0, 0, 1000, 500));
        assert_eq!(cells[0][1], cells[1][1]);
    }
}
