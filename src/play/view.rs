//! What the page shows: descriptions as text, an episode's state as JSON (what the person may
//! see in their role), and a house's map.

use serde_json::{Value, json};

use super::episode::{Mode, PlayEpisode, Proposal};
use crate::framework::Intention;
use crate::han::assistant::HanAssistant;
use crate::han::description::{FeatureSet, FeatureType, HanDesc};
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
pub fn episode_view(world: &World, assistant: &HanAssistant, p: &PlayEpisode) -> Value {
    let ep = &p.ep;
    let over = p.is_over();
    let reveal = p.mode == Mode::Assist || over;
    let top = ep.stack.top();
    let legal: Vec<&str> = ep.mask().iter().map(|i| i.name()).collect();
    let history: Vec<Value> = p
        .steps
        .iter()
        .map(|s| {
            let mut h = json!({
                "t": s.t + 1,
                "asked": s.outcome.asked.name(),
                "intention": s.outcome.intention.name(),
                "cost": short(s.outcome.cost),
                "auto_pop": s.outcome.auto_pop,
            });
            if reveal {
                h["node"] = json!(s.state.node);
                h["next_node"] = json!(s.next_state.node);
                h["next_stack"] = json!(s.next_stack.iter().map(|g| g.node).collect::<Vec<_>>());
            }
            h
        })
        .collect();
    let mut v = json!({
        "id": p.id,
        "mode": p.mode.name(),
        "split": p.split.name(),
        "task_index": p.index,
        "task_id": p.han.id,
        "house": p.han.house,
        "instruction": format!("Find a {} in the {}.", p.han.target_object, p.han.goal_room),
        "t": ep.t,
        "horizon": p.cfg.horizon,
        "costs": {"cur": short(p.cfg.costs.cur), "goal": short(p.cfg.costs.goal), "sub": short(p.cfg.costs.sub), "do": short(p.cfg.costs.do_)},
        "stack": {"len": ep.stack.len(), "capacity": ep.stack.capacity()},
        "legal": if p.mode == Mode::Agent { json!(legal) } else { json!([]) },
        "state_desc": desc_text(world, ep.state_desc),
        "goal_desc": top.map(|g| desc_text(world, g.desc)).unwrap_or_default(),
        "moves": if over { vec![] } else { moves_text(world, ep.state) },
        "history": history,
        "over": over,
        "result": p.result.as_ref().map(|r| json!({
            "success": r.success,
            "task_error": r.task_error,
            "end": r.end,
            "total_cost": short(r.total_cost),
            "steps": r.steps.len(),
        })),
    });
    if reveal {
        v["agent_node"] = json!(ep.state.node);
        v["start"] = json!(p.task.start.node);
        v["goal"] = json!(p.task.goal.node);
        v["stack_nodes"] = json!(
            ep.stack
                .entries()
                .iter()
                .map(|g| g.goal.node)
                .collect::<Vec<_>>()
        );
    }
    v["pending"] = pending_view(world, assistant, p);
    v
}

/// Assist mode: the request waiting for the person and what the simulated assistant proposes.
fn pending_view(world: &World, assistant: &HanAssistant, p: &PlayEpisode) -> Value {
    let (Some(asked), Some(prop)) = (p.pending, p.proposal(world, assistant)) else {
        return Value::Null;
    };
    match prop {
        Proposal::Describe { desc, keep } => {
            let mut all = Vec::new();
            world.edit_candidates(desc.house, desc.node, &mut all);
            let what = if asked == Intention::Cur {
                "where the agent is"
            } else {
                "the agent's current goal"
            };
            json!({
                "asked": asked.name(),
                "question": format!("The agent asks for a description of {what} (viewpoint {}). \
                    Keep, drop or add feature sets; the checked ones are the simulated assistant's answer.", desc.node),
                "described_node": desc.node,
                "candidates": all.iter().enumerate().map(|(k, c)| json!({
                    "index": k,
                    "text": feature_text(world, &c.feature),
                    "metres": (f64::from(c.metres) * 10.0).round() / 10.0,
                    "kept": keep.contains(&k),
                })).collect::<Vec<_>>(),
            })
        }
        Proposal::Subgoal { node } => json!({
            "asked": asked.name(),
            "question": "The agent asks for a subgoal: click the viewpoint it should go to next \
                (the simulated assistant suggests the highlighted one).",
            "suggested": node,
        }),
    }
}

/// A house as the page draws it.
pub fn map_view(world: &World, p: &PlayEpisode) -> Value {
    let h = world.house(p.task.start.house);
    let z: Vec<f32> = (0..h.len() as u16).map(|i| h.pos(i)[2]).collect();
    // The floors `hari render` draws as panels.
    let (levels, floor) = crate::plot::episode::floors(&z);
    let target = h.spec.objects.get(p.han.target as usize);
    json!({
        "house": h.id(),
        "floors": levels.len().max(1),
        "nodes": (0..h.len() as u16).map(|i| {
            let q = h.pos(i);
            json!({"id": i, "x": q[0], "y": q[1], "z": q[2], "floor": floor[i as usize], "room": h.room_of(i)})
        }).collect::<Vec<_>>(),
        "edges": h.spec.edges,
        "rooms": h.spec.rooms.iter().map(|r| r.name.clone()).collect::<Vec<_>>(),
        "target": target.map(|o| json!({"name": o.name, "x": o.pos[0], "y": o.pos[1], "z": o.pos[2]})),
    })
}
