//! π̂'s validation during pre-training: its greedy success alone.

use crate::agents::learned::LearnedExec;
use crate::framework::{ExecInput, ExecView, ExecutionPolicy as _};
use crate::han::description::{DescKind, HanDesc};
use crate::han::tasks::HanTask;
use crate::han::world::{HanState, World};
use crate::streams::Stream;

/// Greedy success rate of a frozen π̂ on `tasks`, alone (no assistance), with dense or sparse
/// descriptions: it stops when a_done is its most probable action or after `max_steps` moves;
/// success = it ends at the goal.
pub fn exec_success(
    exec: &mut LearnedExec,
    world: &World,
    tasks: &[(u16, &HanTask)],
    dense: bool,
    max_steps: usize,
    batch: usize,
) -> f64 {
    let mut rng = Stream::ExecValidation.rng(0);
    let mut ok = 0usize;
    for chunk in tasks.chunks(batch.max(1)) {
        exec.reset(chunk.len());
        let mut states: Vec<HanState> = chunk
            .iter()
            .map(|&(house, t)| HanState {
                house,
                node: t.start,
            })
            .collect();
        let mut live: Vec<usize> = (0..chunk.len()).collect();
        let mut views = vec![ExecView::default(); chunk.len()];
        let mut first = true;
        for _ in 0..=max_steps {
            if live.is_empty() {
                break;
            }
            let inputs: Vec<ExecInput<World>> = live
                .iter()
                .map(|&i| alone_input(i, chunk[i], states[i], dense, first))
                .collect();
            first = false;
            exec.step(world, &inputs, &mut rng, &mut views[..live.len()]);
            let mut next = Vec::with_capacity(live.len());
            for (k, &i) in live.iter().enumerate() {
                if let Some(m) = views[k].a_do() {
                    states[i] = HanState {
                        house: states[i].house,
                        node: m,
                    };
                    next.push(i);
                }
            }
            live = next;
        }
        ok += chunk
            .iter()
            .zip(&states)
            .filter(|((_, t), s)| s.node == t.goal)
            .count();
    }
    ok as f64 / tasks.len().max(1) as f64
}

/// π̂'s input for episode `i` of task `(house, t)` at `s`, with no assistance: dense or sparse
/// descriptions throughout.
fn alone_input(
    i: usize,
    (house, t): (u16, &HanTask),
    s: HanState,
    dense: bool,
    first: bool,
) -> ExecInput<World> {
    let (state_kind, goal_desc) = if dense {
        let goal = HanDesc {
            house,
            node: t.goal,
            kind: DescKind::GoalDense,
            extra: 0,
        };
        (DescKind::StateDense, goal)
    } else {
        (DescKind::StateSparse, t.to_task(house).goal_desc)
    };
    ExecInput {
        episode: i,
        state_desc: HanDesc {
            house,
            node: s.node,
            kind: state_kind,
            extra: 0,
        },
        goal_desc,
        state: s,
        goal: HanState {
            house,
            node: t.goal,
        },
        goal_changed: first,
        depth: 1,
        replaces_last: false,
    }
}
