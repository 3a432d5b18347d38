//! The map of one episode (`hari render`, `hari eval --render`): a top-down view of its house,
//! one panel per floor, with the rooms, the graph, start, goal and target, the path taken and a
//! marker for every intention.

use std::path::Path;

use anyhow::{bail, ensure};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::{draw_err, render_sized};
use crate::eval::TraceEpisode;
use crate::han::house::House;
use crate::han::world::World;

mod floor_view;
mod glyphs;
mod layout;
mod legend;
mod levels;
mod tally;

use floor_view::FloorView;
use layout::{panels, room_colors};
use legend::draw_legend;
pub use levels::floors;
use tally::Tally;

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

/// What [`draw`] drew.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeMap {
    /// Panels (floors) drawn.
    pub floors: usize,
    /// Image size in pixels.
    pub size: (u32, u32),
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

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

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
