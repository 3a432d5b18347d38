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
use crate::eval::{TraceEpisode, TraceStep, intention_named};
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
    /// The panel's cell (x, y, w, h): frame, header and map area.
    cell: [i32; 4],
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

type DrawError = DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;
type DrawResult = Result<(), DrawError>;

fn font(size: u32) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(&BLACK)
}

/// Draws the whole map: the title, one panel per floor and the legend column.
fn draw_map(
    root: &Area,
    house: &House,
    ep: &TraceEpisode,
    levels: &[f32],
    floor: &[usize],
) -> DrawResult {
    let target = target_pos(house, ep);
    let panels = panels(house, target, levels.len());
    let colors = room_colors(house);
    draw_title(root, house, ep)?;
    let tally = Tally::of(ep);
    for (f, panel) in panels.iter().enumerate() {
        let view = FloorView {
            root,
            house,
            ep,
            floor,
            f,
            panel,
            colors: &colors,
        };
        view.draw(levels, &tally, target)?;
    }
    draw_legend(root, house, ep, tally.differed)
}

/// The floor panels for `floors` floors, laid out (see [`layout`]) in the canvas below the
/// title and left of the legend, each showing the house's bounding box (and the target's), with
/// 1 m of margin, centred in its cell.
fn panels(house: &House, target: Option<[f32; 3]>, floors: usize) -> Vec<Panel> {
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

/// Draws the title: agent, split, task and outcome, then the task itself.
fn draw_title(root: &Area, house: &House, ep: &TraceEpisode) -> DrawResult {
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
    ))
}

/// What an episode's steps leave on the map.
struct Tally {
    /// Marks per viewpoint, counted.
    marks: BTreeMap<(u16, Mark), u32>,
    /// Moves (directed edges).
    moves: BTreeSet<(u16, u16)>,
    /// Subgoal pushes (from, subgoal).
    pushes: BTreeSet<(u16, u16)>,
    /// Steps whose answer differed from the request.
    differed: usize,
}

impl Tally {
    fn of(ep: &TraceEpisode) -> Self {
        let mut tally = Tally {
            marks: BTreeMap::new(),
            moves: BTreeSet::new(),
            pushes: BTreeSet::new(),
            differed: 0,
        };
        for s in &ep.steps {
            let i = intention_named(&s.intention).unwrap_or(Intention::Do);
            let do_stop = s.asked == "do" && s.intention == "done";
            if s.asked != s.intention && !do_stop {
                tally.differed += 1;
            }
            if s.node != s.next_node {
                tally.moves.insert((s.node, s.next_node));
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
                *tally.marks.entry((s.node, m)).or_default() += 1;
            }
            if i == Intention::Sub
                && s.next_stack.len() > s.stack.len()
                && let Some(&g) = s.next_stack.last()
            {
                tally.pushes.insert((s.node, g));
            }
            if s.auto_pop {
                *tally.marks.entry((s.next_node, Mark::AutoPop)).or_default() += 1;
            }
        }
        tally
    }
}

/// One floor's panel as its drawing steps see it.
struct FloorView<'a, 'b> {
    root: &'a Area<'b>,
    house: &'a House,
    ep: &'a TraceEpisode,
    /// Each viewpoint's floor (see [`floors`]).
    floor: &'a [usize],
    /// This panel's floor.
    f: usize,
    panel: &'a Panel,
    /// Each room's colour (see [`room_colors`]).
    colors: &'a [RGBColor],
}

impl FloorView<'_, '_> {
    fn on(&self, v: u16) -> bool {
        self.floor[v as usize] == self.f
    }

    /// Viewpoint `v`'s pixel.
    fn px(&self, v: u16) -> (i32, i32) {
        self.panel.px(self.house.pos(v))
    }

    /// The viewpoints on this floor.
    fn viewpoints(&self) -> impl Iterator<Item = u16> + '_ {
        (0..self.house.len() as u16).filter(|&v| self.on(v))
    }

    /// Draws the panel, each layer over the ones before.
    fn draw(&self, levels: &[f32], tally: &Tally, target: Option<[f32; 3]>) -> DrawResult {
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
    fn draw_frame(&self, levels: &[f32]) -> DrawResult {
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
    fn draw_room_areas(&self) -> DrawResult {
        let blob = (0.9 * self.panel.scale).clamp(4.0, 26.0) as i32;
        for v in self.viewpoints() {
            let c = self.colors[self.house.room_of(v) as usize];
            self.root
                .draw(&Circle::new(self.px(v), blob, c.mix(0.35).filled()))?;
        }
        Ok(())
    }

    /// Edges; an edge to another floor is dashed toward the other end's (x, y).
    fn draw_edges(&self) -> DrawResult {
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
    fn draw_path(&self, moves: &BTreeSet<(u16, u16)>) -> DrawResult {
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
    fn draw_viewpoints(&self) -> DrawResult {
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
    fn draw_pushes(&self, pushes: &BTreeSet<(u16, u16)>) -> DrawResult {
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
    fn draw_landmarks(&self, target: Option<[f32; 3]>) -> Result<Vec<[i32; 4]>, DrawError> {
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
    fn draw_marks(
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
    fn draw_room_names(&self, busy: &mut Vec<[i32; 4]>) -> DrawResult {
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
fn around(q: (i32, i32), r: i32) -> [i32; 4] {
    [q.0 - r, q.1 - r, q.0 + r, q.1 + r]
}

/// The box (x0, y0, x1, y1) of a `tw` × `th` name near `centre` that covers none of the boxes
/// in `busy` (or, when every place near it does, as few as possible): below, above, further
/// below and above, right, left, then furthest below and above.
fn name_box(centre: (i32, i32), (tw, th): (i32, i32), busy: &[[i32; 4]]) -> [i32; 4] {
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

/// The legend column as it is written, top to bottom.
struct Legend<'a, 'b> {
    root: &'a Area<'b>,
    /// Left edge of its text.
    x: i32,
    /// Top of its next line.
    y: i32,
}

impl Legend<'_, '_> {
    /// A line of text of `size` points, the next `advance` pixels lower.
    fn line(&mut self, text: &str, size: u32, advance: i32) -> DrawResult {
        self.root
            .draw(&Text::new(text.to_string(), (self.x, self.y), font(size)))?;
        self.y += advance;
        Ok(())
    }

    /// A legend entry: the symbol `icon` draws centred at the point it is given, and its text.
    fn entry(&mut self, text: &str, icon: &dyn Fn((i32, i32)) -> DrawResult) -> DrawResult {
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
fn draw_legend(root: &Area, house: &House, ep: &TraceEpisode, differed: usize) -> DrawResult {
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
fn legend_symbols(legend: &mut Legend, ep: &TraceEpisode) -> DrawResult {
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
fn legend_marks(legend: &mut Legend) -> DrawResult {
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
fn legend_counts(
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
fn legend_steps(legend: &mut Legend, ep: &TraceEpisode) -> DrawResult {
    const PER_ROW: usize = 10;
    const CELL: i32 = 22;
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

/// One step's intention centred at `c`, as on the map: a Do that moved as an arrow, in a ring
/// when it popped its subgoal automatically.
fn draw_step(root: &Area, st: &TraceStep, c: (i32, i32)) -> DrawResult {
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
