//! DAgger pre-training of the execution policy π̂ (appendix "Training Algorithms" and
//! "Representation of State Descriptions"; Ross et al. 2011).
//!
//! Each iteration rolls out a batch of pre-training tasks with a mixture of the learner and the
//! shortest-path oracle π* (the oracle's action is executed with probability β_i, which decays
//! linearly from 1 to 0 over `beta_decay` of the iterations), labels every visited state with
//! π*'s action and takes one Adam step on the mean cross-entropy of the batch's trajectories
//! (back-propagated through the belief b^s). This is the online form of DAgger used for
//! sequence policies (e.g. VNLA, Nguyen et al. 2019): the aggregated data set is the stream of
//! on-policy batches, and the loss keeps the belief's recurrence.
//!
//! Descriptions follow the appendix: d^s_t is the dense description with feature sets dropped
//! (keep m ~ Uniform(min(5, M+1), M+1) of its M+1 sets); d^g is dense or sparse (target object +
//! goal room) with equal probability, and when g₁ is adjacent to s₁ one third each of dense,
//! sparse, and the next ground-truth action.

mod episode;
mod step;
pub mod trace;
mod validation;

use std::sync::Arc;

use burn::config::Config;
use burn::module::Module;
use burn::optim::{GradientsAccumulator, GradientsParams};
use burn::tensor::{Device, Int, Tensor, TensorData};
use burn::train::{Interrupter, Learner, TrainOutput, TrainStep};
use indicatif::ProgressBar;
use rand::Rng as _;
use rand::seq::SliceRandom;
use rayon::prelude::*;
use serde::Serialize;

use super::collective::Collective;
use super::learner::{StepOutput, dp4, dp5, validated_by_its_stage};
use super::run::{RunDir, load_module, save_module};
use super::stage::{self, StageOptions, StageRow, Trainer};
use crate::agents::learned::LearnedExec;
use crate::framework::{IntentionEnvConfig, Rng};
use crate::han::assistant::HanAssistant;
use crate::han::description::FeatureSet;
use crate::han::tasks::HanTask;
use crate::han::world::World;
use crate::model::{ExecutionModel, ExecutionModelConfig, action_cross_entropy_from};
use crate::streams::{Stream, device_seed, shard_streams};
use episode::{Episode, Labelled, step_inputs};
pub use episode::{Event, GoalVariant, drop_features, goal_features, goal_variant, oracle_index};
use step::{carry_over, pi_hat_step, weighted_mean};
use trace::{DaggerTrace, DaggerTraceStep};
pub use validation::exec_success;

/// What DAgger's episodes and data are, beside its hyper-parameters. Part of every π̂ run's
/// configuration, so that a π̂ trained under other rules is never reused (a config hash alone
/// cannot see a change of code: stale stages reused under an unchanged hash are how committed
/// tables once disagreed with a fresh run).
pub const PRETRAIN_SEMANTICS: &str = "datasets v2 (node-counted paths, start = goal tasks); d^g: dense | target+room | next action (stop at the goal)";

/// DAgger hyper-parameters (Table 4 at `paper`).
#[derive(Config, Debug, PartialEq)]
pub struct DaggerConfig {
    /// Training iterations (Table 4: 10⁵).
    #[config(default = 100000)]
    pub iterations: usize,
    /// Episodes per iteration (Table 4: 32).
    #[config(default = 32)]
    pub batch_size: usize,
    /// Adam learning rate (Table 4: 10⁻⁴).
    #[config(default = 1e-4)]
    pub learning_rate: f64,
    /// Max. time steps per episode H (Table 4: 15).
    #[config(default = 15)]
    pub max_steps: usize,
    /// Probability per step that an intention-like [`Event`] (Cur, Goal or Sub, uniformly among
    /// those that change something) happens instead of a move, so that π̂ meets in
    /// pre-training what ψθ puts it through: belief updates without a move, a d^g replaced
    /// mid-episode, subgoals pushed and popped. 0 is the appendix's plain DAgger. Not in the
    /// paper (a deviation, see README: at `small` it lifted validation success with a dense goal
    /// and dense states from 43.7 / 40.7 / 5.7 % to 72.0 / 64.0 / 11.7 %).
    #[config(default = 0.25)]
    pub event_prob: f64,
    /// Events per episode, at most (each adds one π̂ step beyond `max_steps` moves).
    #[config(default = 4)]
    pub max_events: usize,
    /// Share of the iterations over which β (probability of executing π*'s action) decays from 1 to 0.
    #[config(default = 0.5)]
    pub beta_decay: f64,
    /// Iterations over which β decays, a count that overrides `beta_decay` (0 = `beta_decay` of
    /// `iterations`). With it a longer π̂ is the shorter one trained on: runs that differ only in
    /// `iterations` and keep this count have the same first updates, and `hari pretrain`
    /// continues from the shorter's last checkpoint ([`continues`]). Not in the paper.
    #[config(default = 0)]
    pub beta_iterations: usize,
    /// Evaluate on the pre-training validation split every this many iterations.
    #[config(default = 2000)]
    pub eval_every: usize,
    /// Pre-training validation tasks evaluated (at most the split's size).
    #[config(default = 3000)]
    pub eval_tasks: usize,
    /// Write a checkpoint every this many iterations.
    #[config(default = 1000)]
    pub checkpoint_every: usize,
    /// Shards of each batch, rolled out and back-propagated side by side on the CPU pool's
    /// threads (data parallelism): a `small` π̂'s matrices are too small for burn-flex to split
    /// one rollout across cores, and two rollouts of half the batch cost less than one of all
    /// of it even on one thread (README "Benchmarks"). Their gradients are summed, each weighted by its share of the
    /// labelled states, so the update is still the batch's mean cross-entropy. 1 is one rollout
    /// of the whole batch. Not in the paper; the numbers depend on it (each shard draws from
    /// a stream of its own and sums in another order), not on the thread count. Needs π̂
    /// without dropout (the device's one RNG cannot be shared by shards deterministically).
    #[config(default = 1)]
    pub shards: usize,
    /// π̂'s own seed: its parameter initialisation and DAgger's streams (0 = the preset's
    /// `seed`). The world, the datasets, ψθ and the evaluation episodes keep the preset's, so
    /// π̂ samples are compared on the same tasks (issue: findings judged over π̂ seeds).
    #[config(default = 0)]
    pub seed: u64,
    /// Weight of an auxiliary cross-entropy that asks b^s_t to name the room the agent stands
    /// in (logits: b^s_t against the room names' rows of π̂'s name embedding, no new
    /// parameters). Not in the paper: 0 is its loss. A probe of why π̂ makes little of a dense
    /// d^s, whose room name its belief mostly drops (`hari eval --probe-belief`).
    #[config(default = 0.0)]
    pub room_loss_weight: f64,
}

impl DaggerConfig {
    /// The configuration as recorded in π̂'s run hash: `shards` is left out when it is 1 and
    /// `seed` when it is 0, so that the stages trained before the options existed keep their
    /// names.
    pub fn stamp(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).expect("DAgger config serialises");
        if let Some(m) = v.as_object_mut() {
            if self.shards == 1 {
                m.remove("shards");
            }
            if self.seed == 0 {
                m.remove("seed");
            }
            if self.room_loss_weight == 0.0 {
                m.remove("room_loss_weight");
            }
            if self.beta_iterations == 0 {
                m.remove("beta_iterations");
            }
        }
        v
    }

    /// Iterations over which β decays from 1 to 0.
    pub fn beta_span(&self) -> f64 {
        if self.beta_iterations > 0 {
            self.beta_iterations as f64
        } else {
            self.beta_decay * self.iterations as f64
        }
    }

    /// The seed π̂'s pre-training draws from in a preset whose seed is `preset_seed`.
    pub fn seed_in(&self, preset_seed: u64) -> u64 {
        if self.seed == 0 {
            preset_seed
        } else {
            self.seed
        }
    }
}

/// Statistics of one DAgger iteration.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct IterStats {
    pub loss: f32,
    /// Labelled states in the batch.
    pub states: usize,
    /// Share of learner moves that agreed with π*.
    pub agreement: f32,
    /// Learner moves that agreed with π*, of `moves` compared.
    pub agreed: usize,
    pub moves: usize,
}

// The algorithm, top to bottom: β → rollout → labels → loss → step.

/// β_i, the probability of executing π*'s action at iteration `it`: it decays linearly from 1
/// to 0 over [`DaggerConfig::beta_span`] iterations (`beta_decay` of them by default).
pub fn beta(cfg: &DaggerConfig, it: usize) -> f64 {
    (1.0 - it as f64 / cfg.beta_span().max(1.0)).max(0.0)
}

/// Whether the π̂ run recorded as `shorter` (its `config.json`) is the first iterations of the
/// run recorded as `longer`: the same configuration but for fewer `iterations`, with β decaying
/// over the same number of iterations. Every update of a run is a function of its iteration
/// number and the state before it, so the longer run may start from the shorter's last
/// checkpoint and take the updates a run from scratch takes.
pub fn continues(shorter: &serde_json::Value, longer: &serde_json::Value) -> bool {
    // A recorded run's DAgger configuration: its stamp over the defaults it leaves out.
    let dagger = |v: &serde_json::Value| {
        let mut full = serde_json::to_value(DaggerConfig::new()).ok()?;
        for (k, x) in v.get("dagger")?.as_object()? {
            full[k] = x.clone();
        }
        serde_json::from_value::<DaggerConfig>(full).ok()
    };
    let rest = |v: &serde_json::Value| {
        let mut v = v.clone();
        if let Some(d) = v.get_mut("dagger").and_then(|d| d.as_object_mut()) {
            for k in ["iterations", "beta_decay", "beta_iterations"] {
                d.remove(k);
            }
        }
        v
    };
    match (dagger(shorter), dagger(longer)) {
        (Some(s), Some(l)) => {
            s.iterations < l.iterations
                && s.beta_span() == l.beta_span()
                && rest(shorter) == rest(longer)
        }
        _ => false,
    }
}

/// What a DAgger rollout reads besides π̂, its tasks, β and its stream: the configuration, the
/// world, the assistant answering Sub events, the intention environment and the (autodiff)
/// device.
#[derive(Clone, Copy)]
pub struct DaggerProblem<'a> {
    pub cfg: &'a DaggerConfig,
    pub world: &'a World,
    pub assistant: &'a HanAssistant,
    pub env: &'a IntentionEnvConfig,
    pub device: &'a Device,
}

/// The rollout of one DAgger iteration on `tasks` and its loss: the mean cross-entropy of π̂'s
/// action distributions against π*'s labels, back-propagating through the belief b^s.
///
/// Besides moves, an episode may meet the events π̂ meets under ψθ ([`Event`], with
/// probability [`DaggerConfig::event_prob`] per step): belief updates without a move, a d^g
/// replaced mid-episode, a subgoal pushed and popped. Every step, event or move, is labelled
/// with π*'s action toward the top goal. With `trace`, every step's tensor inputs are recorded
/// (for [`trace`]'s like-for-like speed comparison; the numbers do not change).
pub fn dagger_loss(
    model: &ExecutionModel,
    p: DaggerProblem,
    tasks: &[(u16, &HanTask)],
    beta: f64,
    rng: &mut Rng,
    mut trace: Option<&mut DaggerTrace>,
) -> (Tensor<1>, IterStats) {
    let DaggerProblem {
        cfg,
        world,
        assistant,
        env,
        device,
    } = p;
    let b = tasks.len();
    let vocab = model.vocab_size;
    let mut eps: Vec<Episode> = tasks
        .iter()
        .map(|&(house, task)| Episode::new(world, house, task, cfg, rng))
        .collect();
    let mut live: Vec<usize> = (0..b).collect();
    let mut belief = model.initial_belief(b);
    let mut enc_goal = None;
    let mut losses: Vec<Tensor<1>> = Vec::new();
    let mut weights: Vec<f32> = Vec::new();
    // (moves where the learner agreed with the oracle, moves)
    let mut agreement = (0usize, 0usize);
    let mut sbufs: Vec<Vec<FeatureSet>> = vec![Vec::new(); b];
    let mut dense = Vec::new();
    let rooms = (cfg.room_loss_weight > 0.0).then(|| RoomNames::of(world, device));
    assert!(
        rooms.is_none() || trace.is_none(),
        "a recorded DAgger iteration replays the paper's loss only (room_loss_weight = 0)"
    );
    for _t in 0..cfg.max_steps + cfg.max_events {
        if live.is_empty() {
            break;
        }
        // Goals are encoded again only after an event or a pop changed one (or the first step).
        let (state, goal, cands, targets) = step_inputs(
            world,
            &mut eps,
            &live,
            enc_goal.is_none(),
            vocab,
            (&mut dense, &mut sbufs),
            rng,
        );
        let (new_belief, eg, loss, learner) = pi_hat_step(
            model,
            belief,
            enc_goal.take(),
            (&state, goal.as_ref(), &cands),
            &targets,
            device,
        );
        let loss = match &rooms {
            Some(r) => {
                let targets: Vec<usize> = live
                    .iter()
                    .map(|&i| r.class(world, eps[i].state()))
                    .collect();
                let logits = model.name_logits(new_belief.clone(), r.tokens.clone());
                loss + action_cross_entropy_from(logits, &targets, None)
                    .mul_scalar(cfg.room_loss_weight)
            }
            None => loss,
        };
        losses.push(loss);
        weights.push(live.len() as f32);
        let labelled = labels(&targets, &learner, beta);
        let (keep, goal_changed) = advance_live(
            &mut eps,
            &live,
            &labelled,
            (cfg, world, assistant, env),
            &mut agreement,
            rng,
        );
        (belief, enc_goal) = carry_over(new_belief, eg, &keep, live.len(), !goal_changed, device);
        if let Some(tr) = trace.as_deref_mut() {
            tr.steps.push(DaggerTraceStep {
                state,
                goal,
                cands,
                targets,
                keep: keep.clone(),
            });
        }
        live = keep.iter().map(|&k| live[k]).collect();
    }
    iteration_loss(losses, &weights, agreement)
}

/// The room names of the world, for [`DaggerConfig::room_loss_weight`]: their tokens (sorted)
/// as an index tensor, each a class.
struct RoomNames {
    tokens: Tensor<1, Int>,
    sorted: Vec<u32>,
}

impl RoomNames {
    fn of(world: &World, device: &Device) -> Self {
        let mut sorted: Vec<u32> = world.room_tokens.iter().flatten().copied().collect();
        sorted.sort_unstable();
        sorted.dedup();
        let ids: Vec<i64> = sorted.iter().map(|&t| t as i64).collect();
        let n = ids.len();
        RoomNames {
            tokens: Tensor::from_data(TensorData::new(ids, [n]), device),
            sorted,
        }
    }

    /// The class of the room the agent stands in at `s`.
    fn class(&self, world: &World, s: crate::han::world::HanState) -> usize {
        self.sorted
            .binary_search(&world.room_token(s.house, s.node))
            .expect("a room name's token")
    }
}

/// The step's labels: per live episode, π*'s action (the cross-entropy's target), the
/// learner's, and β (the probability that π*'s is executed).
fn labels(targets: &[usize], learner: &[usize], beta: f64) -> Vec<Labelled> {
    targets
        .iter()
        .zip(learner)
        .map(|(&target, &learner)| Labelled {
            target,
            learner,
            beta,
        })
        .collect()
}

/// Every live episode takes its labelled step (a^β_t, or an event); returns the rows of `live`
/// that go on and whether any top goal changed. Counts (agreed, moves) into `agreement`.
fn advance_live(
    eps: &mut [Episode],
    live: &[usize],
    labelled: &[Labelled],
    (cfg, world, assistant, env): (&DaggerConfig, &World, &HanAssistant, &IntentionEnvConfig),
    agreement: &mut (usize, usize),
    rng: &mut Rng,
) -> (Vec<usize>, bool) {
    let mut keep = Vec::with_capacity(live.len());
    let mut goal_changed = false;
    for (k, &i) in live.iter().enumerate() {
        let st = eps[i].advance(cfg, world, assistant, env, labelled[k], rng);
        if let Some(a) = st.agreed {
            agreement.1 += 1;
            agreement.0 += usize::from(a);
        }
        goal_changed |= st.goal_changed;
        if st.live {
            keep.push(k);
        }
    }
    (keep, goal_changed)
}

/// The iteration's loss (the per-step cross-entropies weighted by their live episodes) and its
/// statistics.
fn iteration_loss(
    losses: Vec<Tensor<1>>,
    weights: &[f32],
    (agree, moves): (usize, usize),
) -> (Tensor<1>, IterStats) {
    let loss = weighted_mean(losses, weights);
    let loss_value = loss
        .clone()
        .into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .unwrap()[0];
    let stats = IterStats {
        loss: loss_value,
        states: weights.iter().sum::<f32>() as usize,
        agreement: agreement_share(agree, moves),
        agreed: agree,
        moves,
    };
    (loss, stats)
}

/// The share of learner moves that agreed with π* (1 when no move was compared).
fn agreement_share(agreed: usize, moves: usize) -> f32 {
    if moves == 0 {
        1.0
    } else {
        agreed as f32 / moves as f32
    }
}

/// The gradients of one DAgger iteration's loss ([`dagger_loss`]), its (detached) value and its
/// statistics, from [`DaggerConfig::shards`] rollouts side by side.
///
/// Shard k rolls out its contiguous share of `tasks` with a copy of π̂ whose parameters are
/// fresh autodiff leaves (so that the shards' graphs are apart and back-propagate in parallel;
/// burn merges graphs that share a node) and its own rng, drawn from `rng` in shard order. Its
/// mean cross-entropy, weighted by N_k / N (its labelled states over the batch's), is
/// back-propagated; the gradients are summed in shard order, so the result does not depend on
/// which thread ran what.
pub fn dagger_grads(
    model: &ExecutionModel,
    p: DaggerProblem,
    tasks: &[(u16, &HanTask)],
    beta: f64,
    rng: &mut Rng,
) -> (GradientsParams, Tensor<1>, IterStats) {
    if p.cfg.shards <= 1 {
        let (loss, stats) = dagger_loss(model, p, tasks, beta, rng, None);
        let grads = GradientsParams::from_grads(loss.backward(), model);
        return (grads, loss.detach(), stats);
    }
    let shards: Vec<_> = shard_streams(tasks, p.cfg.shards, rng)
        .into_iter()
        .map(|(c, r)| (model.valid().train(), c, r))
        .collect();
    let rolled: Vec<(ExecutionModel, Tensor<1>, IterStats)> = shards
        .into_par_iter()
        .map(|(m, c, mut r)| {
            let (loss, s) = dagger_loss(&m, p, c, beta, &mut r, None);
            (m, loss, s)
        })
        .collect();
    let total: usize = rolled.iter().map(|r| r.2.states).sum();
    let share = |s: &IterStats| s.states as f32 / total as f32;
    let parts: Vec<(GradientsParams, Tensor<1>)> = rolled
        .par_iter()
        .map(|(m, loss, s)| {
            let weighted = loss.clone().mul_scalar(share(s));
            let grads = GradientsParams::from_grads(weighted.backward(), m);
            (grads, weighted.detach())
        })
        .collect();
    let mut sum = GradientsAccumulator::<ExecutionModel>::new();
    let mut loss: Option<Tensor<1>> = None;
    for (grads, l) in parts {
        sum.accumulate(model, grads);
        loss = Some(match loss {
            Some(acc) => acc + l,
            None => l,
        });
    }
    let stats = merge_stats(rolled.iter().map(|r| r.2), total);
    (sum.grads(), loss.expect("at least one shard"), stats)
}

/// This rank's part of [`dagger_grads`] when each of the [`DaggerConfig::shards`] shards is a
/// rank of `c` (data-parallel DAgger): every rank draws the shards' streams from `rng` in shard
/// order and rolls out shard `c.rank()` alone; the labelled states are summed across ranks for
/// the weights N_k / N. The gradients returned are this shard's; the stage sums them across the
/// ranks (in rank order for a thread group; with two MPI ranks a sum of two, so in any order)
/// into what one process computes for all shards. The loss and statistics are already the
/// batch's.
pub fn rank_grads(
    model: &ExecutionModel,
    p: DaggerProblem,
    tasks: &[(u16, &HanTask)],
    beta: f64,
    rng: &mut Rng,
    c: &dyn Collective,
) -> (GradientsParams, Tensor<1>, IterStats) {
    assert_eq!(
        p.cfg.shards,
        c.size(),
        "data-parallel DAgger runs one shard per rank"
    );
    let own = shard_streams(tasks, p.cfg.shards, rng)
        .into_iter()
        .nth(c.rank())
        .map(|(chunk, mut r)| {
            let m = model.valid().train();
            let (loss, s) = dagger_loss(&m, p, chunk, beta, &mut r, None);
            (m, loss, s)
        });
    let mine = own.as_ref().map_or(IterStats::default(), |o| o.2);
    let mut counts = [mine.states as f64, mine.agreed as f64, mine.moves as f64];
    c.sum_f64(&mut counts);
    let total = counts[0] as usize;
    let share = mine.states as f32 / total as f32;
    let (grads, weighted) = match own {
        Some((m, loss, _)) => {
            let weighted = loss.mul_scalar(share);
            let grads = GradientsParams::from_grads(weighted.backward(), &m);
            let value = weighted
                .clone()
                .into_data()
                .convert::<f32>()
                .try_to_vec::<f32>()
                .unwrap()[0];
            (grads, value)
        }
        None => (GradientsParams::new(), 0.0),
    };
    // The batch's loss as one process sums it: the shards' weighted losses (the tensor's) and
    // their statistics' losses, in shard order.
    let mut losses = [weighted, mine.loss * share];
    c.sum_f32(&mut losses);
    let stats = IterStats {
        loss: losses[1],
        states: total,
        agreed: counts[1] as usize,
        moves: counts[2] as usize,
        agreement: agreement_share(counts[1] as usize, counts[2] as usize),
    };
    let loss = Tensor::<1>::from_data(TensorData::new(vec![losses[0]], [1]), p.device);
    (grads, loss, stats)
}

/// The batch's statistics from its shards': the loss weighted by each shard's share of the
/// `total` labelled states, the counts summed.
fn merge_stats(shards: impl Iterator<Item = IterStats>, total: usize) -> IterStats {
    let s = shards.fold(IterStats::default(), |a, s| IterStats {
        loss: a.loss + s.loss * (s.states as f32 / total as f32),
        states: a.states + s.states,
        agreed: a.agreed + s.agreed,
        moves: a.moves + s.moves,
        agreement: 0.0,
    });
    IterStats {
        agreement: agreement_share(s.agreed, s.moves),
        ..s
    }
}

// DAgger as a stage on burn-train's learner (run directory, checkpoints, metrics: `stage`).

/// Everything `pretrain` needs.
pub struct PretrainSpec<'a> {
    pub world: &'a World,
    /// Answers the Sub events (the intention environment's assistant).
    pub assistant: HanAssistant,
    /// The intention environment π̂ will serve (its subgoal budget rule, for the Sub events).
    pub env: IntentionEnvConfig,
    pub train: Vec<(u16, &'a HanTask)>,
    pub val: Vec<(u16, &'a HanTask)>,
    pub model: ExecutionModelConfig,
    pub dagger: DaggerConfig,
    pub seed: u64,
    /// Plain device of the chosen backend (training runs on its autodiff decorator).
    pub device: Device,
    /// ψθ's top-k, for the frozen π̂ handed back.
    pub top_k: usize,
    pub quiet: bool,
    /// burn-train's live dashboard instead of the progress bar.
    pub tui: bool,
    /// Stop (as if interrupted) once this many iterations are done, after checkpointing.
    pub stop_after: Option<usize>,
    /// Stops the run, after checkpointing, at the end of the iteration it is stopped in.
    pub interrupter: Option<Interrupter>,
    /// The ranks of a data-parallel run (one process: [`super::collective::Single`]); with N
    /// ranks, `dagger.shards` must be N.
    pub collective: Arc<dyn Collective>,
}

/// One row of the pre-training metrics: its fields are the columns of `metrics.csv`.
#[derive(Copy, Clone, Debug, Default, PartialEq, Serialize)]
pub struct DaggerRow {
    /// Iterations done.
    pub iteration: usize,
    #[serde(serialize_with = "dp5")]
    pub loss: f32,
    /// Share of learner moves that agreed with π*.
    #[serde(serialize_with = "dp4")]
    pub agreement: f32,
    #[serde(serialize_with = "dp4")]
    pub beta: f64,
    /// Labelled states in the batch.
    pub states: usize,
    /// Greedy validation success with dense descriptions, when evaluated.
    #[serde(serialize_with = "dp4")]
    pub val_success_dense: Option<f64>,
    /// The same with sparse descriptions.
    #[serde(serialize_with = "dp4")]
    pub val_success_sparse: Option<f64>,
}

impl StageRow for DaggerRow {
    fn set_iteration(&mut self, done: usize) {
        self.iteration = done;
    }
}

/// What DAgger's steps read: the world and its tasks, owned (burn-train's step inputs are
/// `'static`), on the autodiff device.
pub struct DaggerData {
    pub world: World,
    pub assistant: HanAssistant,
    pub env: IntentionEnvConfig,
    pub cfg: DaggerConfig,
    pub train: Vec<(u16, HanTask)>,
    pub device: Device,
    /// The ranks that share each iteration (rank r rolls out shard r).
    pub collective: Arc<dyn Collective>,
}

impl DaggerData {
    /// What its rollouts read.
    pub fn problem(&self) -> DaggerProblem<'_> {
        DaggerProblem {
            cfg: &self.cfg,
            world: &self.world,
            assistant: &self.assistant,
            env: &self.env,
            device: &self.device,
        }
    }
}

/// One DAgger iteration's input: its batch of training tasks, β_i and the iteration's rng.
pub struct DaggerBatch {
    pub data: Arc<DaggerData>,
    pub tasks: Vec<usize>,
    pub beta: f64,
    pub rng: Rng,
}

/// DAgger's step: the rollout with the mixture of π̂ and π*, inside the step because its loss
/// back-propagates through π̂'s belief recurrence.
impl TrainStep for ExecutionModel {
    type Input = DaggerBatch;
    type Output = StepOutput<DaggerRow>;

    fn step(&self, batch: DaggerBatch) -> TrainOutput<StepOutput<DaggerRow>> {
        let DaggerBatch {
            data,
            tasks,
            beta,
            mut rng,
        } = batch;
        let d = &*data;
        let tasks: Vec<(u16, &HanTask)> = tasks
            .iter()
            .map(|&i| (d.train[i].0, &d.train[i].1))
            .collect();
        let (grads, loss, stats) = if d.collective.size() > 1 {
            rank_grads(self, d.problem(), &tasks, beta, &mut rng, &*d.collective)
        } else {
            dagger_grads(self, d.problem(), &tasks, beta, &mut rng)
        };
        let row = DaggerRow {
            loss: stats.loss,
            agreement: stats.agreement,
            beta,
            states: stats.states,
            ..DaggerRow::default()
        };
        TrainOutput {
            grads,
            item: StepOutput::new(loss, row),
        }
    }
}

validated_by_its_stage!(ExecutionModel);

/// DAgger as a stage's trainer.
struct Dagger {
    data: Arc<DaggerData>,
    val: Vec<(u16, HanTask)>,
    plain: Device,
    top_k: usize,
    seed: u64,
}

impl Dagger {
    /// The batch of iteration `it`: everything random in it derives from (seed, it), so that
    /// resuming is exact (the rollout, loss and gradients are the step's).
    fn batch(&self, it: usize) -> DaggerBatch {
        let cfg = &self.data.cfg;
        let mut rng = Stream::DaggerIteration(it).rng(self.seed);
        self.data.device.seed(device_seed(self.seed, it));
        let n = self.data.train.len();
        let tasks = (0..cfg.batch_size)
            .map(|_| rng.random_range(0..n))
            .collect();
        let beta = beta(cfg, it);
        DaggerBatch {
            data: self.data.clone(),
            tasks,
            beta,
            rng,
        }
    }

    /// Greedy validation success of the current π̂, dense and sparse.
    fn success(&self, model: &ExecutionModel, row: &DaggerRow, bar: &ProgressBar) -> (f64, f64) {
        let cfg = &self.data.cfg;
        let mut val: Vec<(u16, &HanTask)> = self.val.iter().map(|(h, t)| (*h, t)).collect();
        val.shuffle(&mut Stream::DaggerValidationTasks.rng(self.seed));
        val.truncate(cfg.eval_tasks);
        let world = &self.data.world;
        let valid = model.valid();
        // Dense and sparse side by side, one frozen π̂ each: every episode's numbers are those of
        // one run after the other (each run has its own stream), and a core that the one-thread
        // validation left idle is used.
        let success = |dense: bool| {
            let mut exec = LearnedExec::new(valid.clone(), self.plain.clone(), self.top_k);
            exec_success(&mut exec, world, &val, dense, cfg.max_steps, 256)
        };
        let (d, s) = rayon::join(|| success(true), || success(false));
        bar.println(format!(
            "iteration {}: loss {:.3}, val success dense {:.1}%, sparse {:.1}%",
            row.iteration,
            row.loss,
            100.0 * d,
            100.0 * s
        ));
        (d, s)
    }
}

impl Trainer for Dagger {
    type Model = ExecutionModel;
    type Row = DaggerRow;

    fn total(&self) -> usize {
        self.data.cfg.iterations
    }

    fn checkpoint_every(&self) -> usize {
        self.data.cfg.checkpoint_every
    }

    fn batch(&self, _: &Learner<ExecutionModel>, it: usize) -> DaggerBatch {
        self.batch(it)
    }

    fn validate(
        &self,
        learner: &Learner<ExecutionModel>,
        done: usize,
        row: &mut DaggerRow,
        bar: &ProgressBar,
    ) {
        let cfg = &self.data.cfg;
        if done.is_multiple_of(cfg.eval_every) || done == cfg.iterations {
            let (dense, sparse) = self.success(&learner.model(), row, bar);
            row.val_success_dense = Some(dense);
            row.val_success_sparse = Some(sparse);
        }
    }

    fn message(&self, row: &DaggerRow) -> String {
        format!("loss {:.3}", row.loss)
    }

    fn finish(&self, model: &ExecutionModel, dir: &RunDir) -> anyhow::Result<()> {
        save_module(model.clone(), &dir.file("model.bpk"))
    }
}

/// Runs (or resumes, or reuses) DAgger pre-training in `dir` on burn-train's learner; returns
/// the trained π̂ on the plain device.
pub fn pretrain(spec: &PretrainSpec, dir: &RunDir) -> anyhow::Result<ExecutionModel> {
    let ad = spec.device.clone().autodiff();
    crate::model::backend::seed(&ad, spec.seed);
    let fresh = spec.model.init(&ad);
    if dir.progress()?.done {
        return Ok(load_module(fresh, &dir.file("model.bpk"))?.valid());
    }
    anyhow::ensure!(!spec.train.is_empty(), "the pre-training split is empty");
    let ranks = spec.collective.size();
    anyhow::ensure!(
        ranks == 1 || spec.dagger.shards == ranks,
        "{} ranks with dagger.shards = {}: data-parallel DAgger runs one shard per rank \
         (expected dagger.shards = {ranks} in the preset)",
        ranks,
        spec.dagger.shards
    );
    let owned = |v: &[(u16, &HanTask)]| v.iter().map(|&(h, t)| (h, t.clone())).collect();
    let data = DaggerData {
        world: spec.world.clone(),
        assistant: spec.assistant,
        env: spec.env.clone(),
        cfg: spec.dagger.clone(),
        train: owned(&spec.train),
        device: ad,
        collective: spec.collective.clone(),
    };
    let trainer = Dagger {
        data: Arc::new(data),
        val: owned(&spec.val),
        plain: spec.device.clone(),
        top_k: spec.top_k,
        seed: spec.seed,
    };
    let opts = StageOptions {
        label: "pretrain π̂",
        learning_rate: spec.dagger.learning_rate,
        quiet: spec.quiet,
        tui: spec.tui,
        stop_after: spec.stop_after,
        interrupter: spec.interrupter.clone(),
        collective: spec.collective.clone(),
        device: spec.device.clone(),
    };
    stage::run(trainer, fresh, &opts, dir)
}
