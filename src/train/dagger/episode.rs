//! A DAgger episode: the pre-training descriptions of the appendix (d^g variants, d^s with
//! feature sets dropped), π*'s labels, the intention-like events and the β-mixture's step.

use rand::Rng as _;

use super::DaggerConfig;
use crate::framework::{Assistant as _, IntentionEnvConfig, Rng};
use crate::han::assistant::HanAssistant;
use crate::han::description::{DescKind, FeatureSet, FeatureType, HanDesc, relative};
use crate::han::tasks::HanTask;
use crate::han::world::{HanState, Tokens, World};
use crate::model::DescBatch;

/// The d^g variants of pre-training.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum GoalVariant {
    Dense,
    /// Target object's feature set and the goal room's name only.
    TargetAndRoom,
    /// The Action feature set of the next ground-truth move.
    NextAction,
}

/// Draws the d^g variant of the appendix for a task whose start is `hops` moves from its goal
/// ("if g₁ is not adjacent or equals to s₁": one third each when it is).
pub fn goal_variant(hops: u8, rng: &mut Rng) -> GoalVariant {
    if hops <= 1 {
        [
            GoalVariant::Dense,
            GoalVariant::TargetAndRoom,
            GoalVariant::NextAction,
        ][rng.random_range(0..3)]
    } else if rng.random::<bool>() {
        GoalVariant::Dense
    } else {
        GoalVariant::TargetAndRoom
    }
}

/// The feature sets of a pre-training d^g.
pub fn goal_features(
    world: &World,
    house: u16,
    task: &HanTask,
    variant: GoalVariant,
    out: &mut Vec<FeatureSet>,
) {
    out.clear();
    let h = world.house(house);
    match variant {
        GoalVariant::Dense => world.features(
            HanDesc {
                house,
                node: task.goal,
                kind: DescKind::GoalDense,
                extra: 0,
            },
            out,
        ),
        GoalVariant::TargetAndRoom => world.target_and_room(house, task.goal, task.target, out),
        // At the goal itself the next ground-truth action is the stop.
        GoalVariant::NextAction if task.start == task.goal => out.push(
            *world
                .candidates(HanState {
                    house,
                    node: task.start,
                })
                .last()
                .unwrap(),
        ),
        GoalVariant::NextAction => {
            let next = h.next_hop(task.start, task.goal);
            out.push(relative(
                Tokens::ACTION_GO,
                FeatureType::Action,
                h.pos(task.start),
                h.pos(next),
            ));
        }
    }
}

/// Random feature dropping of d^s: keep m ~ Uniform(min(5, M+1), M+1) of the M+1 sets, in order.
pub fn drop_features(dense: &[FeatureSet], rng: &mut Rng, out: &mut Vec<FeatureSet>) {
    out.clear();
    let total = dense.len();
    if total == 0 {
        return;
    }
    let m = rng.random_range(total.min(5)..=total);
    let mut keep = rand::seq::index::sample(rng, total, m).into_vec();
    keep.sort_unstable();
    out.extend(keep.into_iter().map(|i| dense[i]));
}

/// π*'s action at `s` toward `g` as an index into `World::candidates(s)`.
pub fn oracle_index(world: &World, s: HanState, goal: u16) -> usize {
    let h = world.house(s.house);
    let nb = h.neighbours(s.node);
    if s.node == goal {
        nb.len()
    } else {
        let next = h.next_hop(s.node, goal);
        nb.iter()
            .position(|&u| u == next)
            .expect("next hop is a neighbour")
    }
}

/// The intention-like events of a pre-training episode (see [`DaggerConfig::event_prob`]).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Event {
    /// As after `Cur`: no move; the next d^s is the full dense description.
    Cur,
    /// As after `Goal`: no move; the top goal's d^g becomes its dense description.
    Goal,
    /// As after `Sub`: no move; the assistant's subgoal (dense d^g, or the next action when
    /// adjacent) is pushed and π̂ is labelled toward it until it stops there (pop) or its Do
    /// budget runs out.
    Sub,
}

/// One DAgger episode's goal stack: the main goal and at most one subgoal, each with its d^g.
struct EpisodeGoals {
    main: (u16, Vec<FeatureSet>),
    /// (node, d^g, moves left before the automatic pop).
    sub: Option<(u16, Vec<FeatureSet>, u32)>,
    /// The top goal's d^g is the dense one (a Goal event would change nothing).
    top_dense: bool,
}

impl EpisodeGoals {
    fn top(&self) -> (u16, &[FeatureSet]) {
        match &self.sub {
            Some((g, d, _)) => (*g, d),
            None => (self.main.0, &self.main.1),
        }
    }
}

/// Draws the event of one step, or `None` for a move (`events_left` = 0 draws nothing).
fn draw_event(
    cfg: &DaggerConfig,
    goals: &EpisodeGoals,
    events_left: usize,
    rng: &mut Rng,
) -> Option<Event> {
    if events_left == 0 || cfg.event_prob <= 0.0 || rng.random::<f64>() >= cfg.event_prob {
        return None;
    }
    let mut legal = [Event::Cur; 3];
    let mut n = 1;
    if !goals.top_dense {
        legal[n] = Event::Goal;
        n += 1;
    }
    if goals.sub.is_none() {
        legal[n] = Event::Sub;
        n += 1;
    }
    Some(legal[rng.random_range(0..n)])
}

/// The live episodes' inputs to one DAgger step: d^s (drawn into `bufs.1`), d^g when
/// `encode_goal`, the candidates' descriptions, and π*'s action at each.
pub(super) fn step_inputs(
    world: &World,
    eps: &mut [Episode],
    live: &[usize],
    encode_goal: bool,
    vocab: usize,
    bufs: (&mut Vec<FeatureSet>, &mut [Vec<FeatureSet>]),
    rng: &mut Rng,
) -> (DescBatch, Option<DescBatch>, DescBatch, Vec<usize>) {
    let (dense, sbufs) = bufs;
    for (k, &i) in live.iter().enumerate() {
        eps[i].describe(world, dense, &mut sbufs[k], rng);
    }
    let srefs: Vec<&[FeatureSet]> = sbufs[..live.len()].iter().map(Vec::as_slice).collect();
    let state = DescBatch::new(&srefs, vocab);
    let goal = encode_goal.then(|| {
        let grefs: Vec<&[FeatureSet]> = live.iter().map(|&i| eps[i].goals.top().1).collect();
        DescBatch::new(&grefs, vocab)
    });
    let cand_refs: Vec<&[FeatureSet]> = live
        .iter()
        .map(|&i| world.candidates(eps[i].state))
        .collect();
    let cands = DescBatch::new(&cand_refs, vocab);
    let targets: Vec<usize> = live
        .iter()
        .map(|&i| oracle_index(world, eps[i].state, eps[i].goals.top().0))
        .collect();
    (state, goal, cands, targets)
}

/// One episode of a DAgger batch.
pub(super) struct Episode {
    state: HanState,
    goals: EpisodeGoals,
    /// Moves made (the episode ends after `max_steps`).
    moved: usize,
    events_left: usize,
    /// The next d^s is the full dense description (after a Cur).
    dense_next: bool,
}

/// A step's labels for one episode: π*'s action, the learner's, and β.
#[derive(Copy, Clone)]
pub(super) struct Labelled {
    pub(super) target: usize,
    pub(super) learner: usize,
    pub(super) beta: f64,
}

/// What a step did to an episode.
pub(super) struct Advanced {
    /// It goes on.
    pub(super) live: bool,
    /// Its top goal's d^g changed (the batch's goals are encoded again).
    pub(super) goal_changed: bool,
    /// For a step whose label is a move: whether the learner agreed with π*.
    pub(super) agreed: Option<bool>,
}

impl Episode {
    pub(super) fn new(
        world: &World,
        house: u16,
        task: &HanTask,
        cfg: &DaggerConfig,
        rng: &mut Rng,
    ) -> Self {
        let v = goal_variant(task.hops(), rng);
        let mut buf = Vec::new();
        goal_features(world, house, task, v, &mut buf);
        Episode {
            state: HanState {
                house,
                node: task.start,
            },
            goals: EpisodeGoals {
                main: (task.goal, buf),
                sub: None,
                top_dense: v == GoalVariant::Dense,
            },
            moved: 0,
            events_left: cfg.max_events,
            dense_next: false,
        }
    }

    /// Where the agent stands.
    pub(super) fn state(&self) -> HanState {
        self.state
    }

    /// This step's d^s into `out`: the dense description after a Cur, else with feature sets
    /// dropped.
    fn describe(
        &mut self,
        world: &World,
        dense: &mut Vec<FeatureSet>,
        out: &mut Vec<FeatureSet>,
        rng: &mut Rng,
    ) {
        let s = self.state;
        dense.clear();
        world.features(
            HanDesc {
                house: s.house,
                node: s.node,
                kind: DescKind::StateDense,
                extra: 0,
            },
            dense,
        );
        if std::mem::take(&mut self.dense_next) {
            out.clone_from(dense);
        } else {
            drop_features(dense, rng, out);
        }
    }

    /// The episode's step after π̂'s: an event, or the β-mixture's move.
    pub(super) fn advance(
        &mut self,
        cfg: &DaggerConfig,
        world: &World,
        assistant: &HanAssistant,
        env: &IntentionEnvConfig,
        step: Labelled,
        rng: &mut Rng,
    ) -> Advanced {
        if let Some(e) = draw_event(cfg, &self.goals, self.events_left, rng) {
            self.events_left -= 1;
            return Advanced {
                live: true,
                goal_changed: self.event(e, world, assistant, env, rng),
                agreed: None,
            };
        }
        let act = if rng.random::<f64>() < step.beta {
            step.target
        } else {
            step.learner
        };
        let s = self.state;
        let nb = world.house(s.house).neighbours(s.node);
        let agreed = (step.target < nb.len()).then_some(step.learner == step.target);
        let g = &mut self.goals;
        let (mut live, mut goal_changed) = (false, false);
        if act < nb.len() {
            self.state = HanState {
                house: s.house,
                node: nb[act],
            };
            self.moved += 1;
            // The subgoal's Do budget, as in the intention environment.
            if let Some((_, _, left)) = &mut g.sub {
                *left -= 1;
                if *left == 0 {
                    g.sub = None;
                    g.top_dense = false;
                    goal_changed = true;
                }
            }
            live = self.moved < cfg.max_steps;
        } else if g.sub.take().is_some() {
            // Stopping on a subgoal pops it; the main goal's d^g is back on top.
            g.top_dense = false;
            goal_changed = true;
            live = true;
        }
        Advanced {
            live,
            goal_changed,
            agreed,
        }
    }

    /// Applies event `e`; returns whether the top goal's d^g changed.
    fn event(
        &mut self,
        e: Event,
        world: &World,
        assistant: &HanAssistant,
        env: &IntentionEnvConfig,
        rng: &mut Rng,
    ) -> bool {
        let s = self.state;
        let g = &mut self.goals;
        match e {
            Event::Cur => {
                self.dense_next = true;
                false
            }
            Event::Goal => {
                let top = g.top().0;
                let d = match &mut g.sub {
                    Some((_, d, _)) => d,
                    None => &mut g.main.1,
                };
                d.clear();
                world.features(
                    HanDesc {
                        house: s.house,
                        node: top,
                        kind: DescKind::GoalDense,
                        extra: 0,
                    },
                    d,
                );
                g.top_dense = true;
                true
            }
            Event::Sub => {
                let main = HanState {
                    house: s.house,
                    node: g.main.0,
                };
                let (sub, desc) = assistant.propose_subgoal(world, s, main, rng);
                let mut d = Vec::new();
                world.features(desc, &mut d);
                let budget = env.subgoal_budget(f32::from(world.dist(s, sub)));
                g.sub = Some((sub.node, d, budget));
                g.top_dense = desc.kind == DescKind::GoalDense;
                true
            }
        }
    }
}
