//! What the page shows: descriptions as text, an episode's state as JSON (what the person may
//! see in their role), and a house's map.

use serde::Serialize;

use super::episode::{Mode, PlayEpisode, Proposal};
use crate::framework::{EpisodeEnd, Intention};
use crate::han::assistant::HanAssistant;
use crate::han::description::{FeatureSet, FeatureType, HanDesc};
use crate::han::tasks::Split;
use crate::han::world::{HanState, Tokens, World};

/// A feature set as a person reads it: name, clock direction (12 o'clock = +y; descriptions are
/// not relative to a heading, the agent has none), distance and elevation bins.
pub fn feature_text(world: &World, f: &FeatureSet) -> String {
    let clock = if f.horz == 0 { 12 } else { f.horz };
    let dist = ["under 1 m", "1–2 m", "2–3 m", "3–4 m", "4 m or more"][f.dist.min(4) as usize];
    let vert = ["below", "level", "above"][f.vert.min(2) as usize];
    let name = world.tokens.name(f.name);
    match f.kind {
        FeatureType::Room => format!("room: {name}"),
        FeatureType::Action if f.name == Tokens::ACTION_STOP => "stop here".into(),
        FeatureType::Action => format!("move toward {clock} o'clock, {dist}, {vert}"),
        FeatureType::Object => format!("{name} at {clock} o'clock, {dist}, {vert}"),
    }
}

/// An f32 as the decimal a person wrote (0.01, not 0.009999999776).
fn short(x: f32) -> f64 {
    (f64::from(x) * 1e6).round() / 1e6
}

/// A description's feature sets as text.
pub fn desc_text(world: &World, d: HanDesc) -> Vec<String> {
    let mut feats = Vec::new();
    world.features(d, &mut feats);
    feats.iter().map(|f| feature_text(world, f)).collect()
}

/// The moves at `s` as text, in neighbour order (what `Do`'s move index counts).
fn moves_text(world: &World, s: HanState) -> Vec<String> {
    let c = world.candidates(s);
    c[..c.len() - 1]
        .iter()
        .map(|f| feature_text(world, f))
        .collect()
}

/// The state of `p` as its player may see it. In agent mode the true viewpoints stay hidden
/// until the episode ends.
pub fn episode_view(world: &World, assistant: &HanAssistant, p: &PlayEpisode) -> EpisodeView {
    let ep = &p.ep;
    let over = p.is_over();
    let reveal = p.mode == Mode::Assist || over;
    let top = ep.stack.top();
    let legal: Vec<&str> = ep.mask().iter().map(|i| i.name()).collect();
    let history = p
        .steps
        .iter()
        .map(|s| HistoryView {
            asked: s.outcome.asked.name(),
            auto_pop: s.outcome.auto_pop,
            cost: short(s.outcome.cost),
            intention: s.outcome.intention.name(),
            next_node: reveal.then_some(s.next_state.node),
            next_stack: reveal.then(|| s.next_stack.iter().map(|g| g.node).collect()),
            node: reveal.then_some(s.state.node),
            t: s.t + 1,
        })
        .collect();
    EpisodeView {
        agent_node: reveal.then_some(ep.state.node),
        costs: CostsView {
            cur: short(p.cfg.costs.cur),
            do_: short(p.cfg.costs.do_),
            goal: short(p.cfg.costs.goal),
            sub: short(p.cfg.costs.sub),
        },
        goal: reveal.then_some(p.task.goal.node),
        goal_desc: top.map(|g| desc_text(world, g.desc)).unwrap_or_default(),
        history,
        horizon: p.cfg.horizon,
        house: p.han.house.clone(),
        id: p.id,
        instruction: format!("Find a {} in the {}.", p.han.target_object, p.han.goal_room),
        legal: if p.mode == Mode::Agent {
            legal
        } else {
            Vec::new()
        },
        mode: p.mode,
        moves: if over {
            vec![]
        } else {
            moves_text(world, ep.state)
        },
        over,
        pending: pending_view(world, assistant, p),
        // task_error and the viewpoints' coordinates are f32, widened to f64 as the page has
        // always received them.
        result: p.result.as_ref().map(|r| ResultView {
            end: r.end,
            steps: r.steps.len(),
            success: r.success,
            task_error: f64::from(r.task_error),
            total_cost: short(r.total_cost),
        }),
        split: p.split,
        stack: StackView {
            capacity: ep.stack.capacity(),
            len: ep.stack.len(),
        },
        stack_nodes: reveal.then(|| ep.stack.entries().iter().map(|g| g.goal.node).collect()),
        start: reveal.then_some(p.task.start.node),
        state_desc: desc_text(world, ep.state_desc),
        t: ep.t,
        tab: None,
        task_id: p.han.id,
        task_index: p.index,
    }
}

/// Assist mode: the request waiting for the person and what the simulated assistant proposes.
fn pending_view(world: &World, assistant: &HanAssistant, p: &PlayEpisode) -> Option<PendingView> {
    let (Some(asked), Some(prop)) = (p.pending, p.proposal(world, assistant)) else {
        return None;
    };
    Some(match prop {
        Proposal::Describe { desc, keep } => {
            let mut all = Vec::new();
            world.edit_candidates(desc.house, desc.node, &mut all);
            let what = if asked == Intention::Cur {
                "where the agent is"
            } else {
                "the agent's current goal"
            };
            PendingView::Describe {
                asked: asked.name(),
                candidates: all
                    .iter()
                    .enumerate()
                    .map(|(k, c)| CandidateView {
                        index: k,
                        kept: keep.contains(&k),
                        metres: (f64::from(c.metres) * 10.0).round() / 10.0,
                        text: feature_text(world, &c.feature),
                    })
                    .collect(),
                described_node: desc.node,
                question: format!(
                    "The agent asks for a description of {what} (viewpoint {}). \
                    Keep, drop or add feature sets; the checked ones are the simulated assistant's answer.",
                    desc.node
                ),
            }
        }
        Proposal::Subgoal { node } => PendingView::Subgoal {
            asked: asked.name(),
            question: "The agent asks for a subgoal: click the viewpoint it should go to next \
                (the simulated assistant suggests the highlighted one).",
            suggested: node,
        },
    })
}

/// A house as the page draws it (the body of the map reply).
#[derive(Clone, Debug, Serialize)]
pub struct MapView<'a> {
    pub edges: &'a [[u32; 2]],
    pub floors: usize,
    pub house: &'a str,
    pub nodes: Vec<MapNode>,
    pub rooms: Vec<&'a str>,
    pub target: Option<MapTarget<'a>>,
}

/// One viewpoint of the map.
#[derive(Clone, Debug, Serialize)]
pub struct MapNode {
    pub floor: usize,
    pub id: u16,
    pub room: u32,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// The target object.
#[derive(Clone, Debug, Serialize)]
pub struct MapTarget<'a> {
    pub name: &'a str,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// A house as the page draws it.
pub fn map_view<'a>(world: &'a World, p: &PlayEpisode) -> MapView<'a> {
    let h = world.house(p.task.start.house);
    let z: Vec<f32> = (0..h.len() as u16).map(|i| h.pos(i)[2]).collect();
    // The floors `hari render` draws as panels.
    let (levels, floor) = crate::plot::episode::floors(&z);
    let target = h.spec.objects.get(p.han.target as usize);
    MapView {
        edges: &h.spec.edges,
        floors: levels.len().max(1),
        house: h.id(),
        nodes: (0..h.len() as u16)
            .map(|i| {
                let q = h.pos(i);
                MapNode {
                    floor: floor[i as usize],
                    id: i,
                    room: h.room_of(i),
                    x: f64::from(q[0]),
                    y: f64::from(q[1]),
                    z: f64::from(q[2]),
                }
            })
            .collect(),
        rooms: h.spec.rooms.iter().map(|r| r.name.as_str()).collect(),
        target: target.map(|o| MapTarget {
            name: &o.name,
            x: f64::from(o.pos[0]),
            y: f64::from(o.pos[1]),
            z: f64::from(o.pos[2]),
        }),
    }
}

/// An episode as its player may see it: the body of every episode reply. Fields in name order
/// (the order the page has always received them in).
#[derive(Clone, Debug, Serialize)]
pub struct EpisodeView {
    /// The agent's viewpoint (assist mode, or once the episode is over).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub agent_node: Option<u16>,
    pub costs: CostsView,
    /// The task's goal viewpoint (when revealed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal: Option<u16>,
    pub goal_desc: Vec<String>,
    pub history: Vec<HistoryView>,
    pub horizon: usize,
    pub house: String,
    pub id: u64,
    pub instruction: String,
    /// Agent mode: the intentions legal now (empty in assist mode).
    pub legal: Vec<&'static str>,
    pub mode: Mode,
    pub moves: Vec<String>,
    pub over: bool,
    /// Assist mode: the request waiting for the person (`null` when none).
    pub pending: Option<PendingView>,
    pub result: Option<ResultView>,
    pub split: Split,
    pub stack: StackView,
    /// The goal stack's viewpoints, bottom first (when revealed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stack_nodes: Option<Vec<u16>>,
    /// The task's start viewpoint (when revealed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start: Option<u16>,
    pub state_desc: Vec<String>,
    pub t: u32,
    /// The tab token, in the replies that hand one out (start and takeover).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tab: Option<String>,
    pub task_id: u32,
    pub task_index: usize,
}

/// The intention costs.
#[derive(Clone, Debug, Serialize)]
pub struct CostsView {
    pub cur: f64,
    #[serde(rename = "do")]
    pub do_: f64,
    pub goal: f64,
    pub sub: f64,
}

/// The goal stack's size.
#[derive(Clone, Debug, Serialize)]
pub struct StackView {
    pub capacity: usize,
    pub len: usize,
}

/// One step of the episode so far.
#[derive(Clone, Debug, Serialize)]
pub struct HistoryView {
    pub asked: &'static str,
    pub auto_pop: bool,
    pub cost: f64,
    pub intention: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub next_node: Option<u16>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub next_stack: Option<Vec<u16>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub node: Option<u16>,
    /// 1 for the first step.
    pub t: u32,
}

/// How the episode ended.
#[derive(Clone, Debug, Serialize)]
pub struct ResultView {
    pub end: EpisodeEnd,
    pub steps: usize,
    pub success: bool,
    pub task_error: f64,
    pub total_cost: f64,
}

/// Assist mode: the request waiting for the person and what the simulated assistant proposes.
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum PendingView {
    /// Cur or Goal: the edit candidates of the described viewpoint, the proposed ones kept.
    Describe {
        asked: &'static str,
        candidates: Vec<CandidateView>,
        described_node: u16,
        question: String,
    },
    /// Sub: the suggested subgoal.
    Subgoal {
        asked: &'static str,
        question: &'static str,
        suggested: u16,
    },
}

/// One feature set the person may keep in a description.
#[derive(Clone, Debug, Serialize)]
pub struct CandidateView {
    pub index: usize,
    pub kept: bool,
    pub metres: f64,
    pub text: String,
}
