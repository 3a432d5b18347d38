//! Advantage actor-critic for the intention policy ψθ and its critic V_φ (appendix "Training
//! Algorithms"), with the critic pre-trained alone first.
//!
//! An iteration samples a batch of training tasks, rolls them out in the intention environment
//! with the frozen π̂ ([`Exec`]) and ψθ sampling its intentions, then runs the recorded
//! inputs again through ψθ and V_φ with autodiff and takes one Adam step on
//!
//! * critic: ½ Σ_t (V_φ(b̄_t) − C_t)², whose gradient is the appendix's (V_φ − C_t) ∇V_φ;
//! * actor:  Σ_t (C_t − V_φ(b̄_t)) log ψθ(ā_t | b̄_t) − λ_H H(ψθ(· | b̄_t)). The appendix writes the
//!   actor gradient with (V_φ − C_t) for ascent; with costs, descending this loss lowers the
//!   probability of intentions whose cost-to-go C_t exceeds the critic's estimate.
//!
//! C_t = Σ_{j ≥ t} c̃_j is the shaped cost-to-go (undiscounted, horizon H); with
//! `bootstrap_steps = n > 0` it is cut after n steps and completed by V_φ(b̄_{t+n}) (detached), the
//! n-step form of A2C. Losses are averaged over the live (episode, step) pairs of the batch.

use std::cell::RefCell;
use std::sync::Arc;

use burn::config::Config;
use burn::module::Module;
use burn::optim::{GradientsAccumulator, GradientsParams};
use burn::tensor::{Device, Int, Tensor, TensorData};
use burn::train::{Interrupter, Learner, TrainOutput, TrainStep};
use indicatif::ProgressBar;
use rand::Rng as _;
use rayon::prelude::*;
use serde::Serialize;

use super::collective::Collective;
use super::learner::{StepOutput, dp2, dp3, dp4, dp5, validated_by_its_stage};
use super::run::{RunDir, load_module, save_module};
use super::stage::{self, StageOptions, StageRow, Trainer};
use crate::agents::exec::Exec;
use crate::agents::learned::{Decoding, LearnedIntention, StepInputs, batch_input, features_of};
use crate::eval::{EvalRow, run_agent};
use crate::framework::{Intention, IntentionEnvConfig, Rng, Rollout, Task};
use crate::han::assistant::HanAssistant;
use crate::han::tasks::Split;
use crate::han::world::World;
use crate::model::{
    IntentionActor, IntentionCritic, IntentionModelConfig, legal_mask, masked_entropy,
    masked_log_prob,
};
use crate::streams::{Stream, device_seed, shard_streams};

/// A2C hyper-parameters (Table 4 at `paper`).
#[derive(Config, Debug, PartialEq)]
pub struct A2cConfig {
    /// Critic pre-training iterations (Table 4: 5 × 10³).
    #[config(default = 5000)]
    pub critic_pretrain_iterations: usize,
    /// Joint actor-critic iterations (Table 4: 5 × 10⁴).
    #[config(default = 50000)]
    pub iterations: usize,
    /// Episodes per iteration (Table 4: 32).
    #[config(default = 32)]
    pub batch_size: usize,
    /// Adam learning rate of both actor and critic (Table 4: 10⁻⁵).
    #[config(default = 1e-5)]
    pub learning_rate: f64,
    /// Entropy regularisation weight λ_H (Table 4: 0.001).
    #[config(default = 0.001)]
    pub entropy_weight: f64,
    /// n of the cost-to-go target: 0 = the appendix's Monte-Carlo C_t = Σ_{j ≥ t} c̃_j; n > 0 =
    /// the n-step target Σ_{j=t}^{t+n−1} c̃_j + V_φ(b̄_{t+n}) of Mnih et al. (2016), which trades
    /// the variance of the far future for the critic's bias.
    #[config(default = 0)]
    pub bootstrap_steps: usize,
    /// Evaluate (sampling ψθ) on the validation splits every this many joint iterations.
    #[config(default = 5000)]
    pub eval_every: usize,
    /// Validation tasks per split at each evaluation.
    #[config(default = 500)]
    pub eval_tasks: usize,
    /// Write a checkpoint every this many iterations (critic pre-training included).
    #[config(default = 1000)]
    pub checkpoint_every: usize,
    /// Shards of each iteration's batch: rolled out and back-propagated side by side on the CPU
    /// pool's threads, or one per rank of a data-parallel run (`mpirun -np N hari train`, N =
    /// shards). Shard k rolls out its contiguous share of the batch's tasks with a stream of its
    /// own; every shard's losses are normalised by the live (episode, step) pairs of the whole
    /// batch and their gradients summed, so the update is still the batch's. 1 is one rollout of
    /// the whole batch from the iteration's stream. Not in the paper; the numbers depend on it
    /// (other streams), not on the thread count or on how many ranks share the shards.
    #[config(default = 1)]
    pub shards: usize,
}

impl A2cConfig {
    /// The configuration as recorded in ψθ's run hash: `shards` is left out when it is 1, so
    /// that the stages trained before the option existed keep their names.
    pub fn stamp(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).expect("A2C config serialises");
        if self.shards == 1
            && let Some(m) = v.as_object_mut()
        {
            m.remove("shards");
        }
        v
    }
}

/// Losses and rollout statistics of one iteration.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct A2cStats {
    pub actor_loss: f32,
    pub critic_loss: f32,
    pub entropy: f32,
    /// Mean Σ c̄_t and Σ c̃_t per episode.
    pub cost: f32,
    pub shaped_cost: f32,
    pub success: f32,
    /// Mean intentions per episode, by index.
    pub counts: [f32; Intention::COUNT],
}

/// A shard's rollout statistics as sums over its episodes (each intention count already divided
/// by the batch's episodes), so that the shards' sums give the batch's. A shard sums in `f32`
/// (one shard: exactly the batch's sums); shards and ranks are added in `f64`, where a few `f32`
/// values add exactly, so the sum does not depend on the order MPI adds the ranks in.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct RolloutSums {
    /// Σ c̄_t and Σ c̃_t over the shard's episodes.
    pub cost: f64,
    pub shaped_cost: f64,
    /// Episodes that reached the goal.
    pub successes: f64,
    /// Σ over episodes of each intention's count ÷ the batch's episodes.
    pub counts: [f64; Intention::COUNT],
    /// Live (episode, step) pairs: what the losses are averaged over.
    pub alive: f64,
}

impl RolloutSums {
    const LEN: usize = 4 + Intention::COUNT;

    fn to_array(self) -> [f64; Self::LEN] {
        let mut a = [0.0; Self::LEN];
        a[..4].copy_from_slice(&[self.cost, self.shaped_cost, self.successes, self.alive]);
        a[4..].copy_from_slice(&self.counts);
        a
    }

    fn from_array(a: [f64; Self::LEN]) -> Self {
        let mut counts = [0.0; Intention::COUNT];
        counts.copy_from_slice(&a[4..]);
        RolloutSums {
            cost: a[0],
            shaped_cost: a[1],
            successes: a[2],
            alive: a[3],
            counts,
        }
    }

    /// Element-wise sum.
    fn add(self, o: Self) -> Self {
        let (a, b) = (self.to_array(), o.to_array());
        Self::from_array(std::array::from_fn(|i| a[i] + b[i]))
    }

    /// These sums added across the ranks of `c`.
    fn across(self, c: &dyn Collective) -> Self {
        let mut a = self.to_array();
        c.sum_f64(&mut a);
        Self::from_array(a)
    }

    /// The batch's statistics (losses unset) from its sums over `episodes` episodes.
    pub fn stats(&self, episodes: usize) -> A2cStats {
        let m = episodes as f32;
        A2cStats {
            cost: self.cost as f32 / m,
            shaped_cost: self.shaped_cost as f32 / m,
            success: self.successes as f32 / m,
            counts: self.counts.map(|c| c as f32),
            ..A2cStats::default()
        }
    }
}

/// The trainable pair (one module, so that one Adam carries its moments from critic
/// pre-training into the joint phase).
#[derive(Module, Debug)]
pub struct ActorCritic {
    pub actor: IntentionActor,
    pub critic: IntentionCritic,
}

impl ActorCritic {
    /// ψθ and V_φ as a run with `seed` starts them on `device`. The device's one RNG draws the
    /// parameters, eagerly, as a first iteration would draw them lazily (so the stages trained
    /// before keep their numbers): after iteration 0's device seed, ψθ's all at once in module
    /// order (the rollout's `valid()` copy), then V_φ's as its first two steps read them (the
    /// update). Under a lock, so that ranks that are threads of one process (the tests) take
    /// turns; without the eager draws the ranks would draw wherever they first read a parameter
    /// (rank > 0 in its start check), not the same values.
    pub fn fresh(model: &IntentionModelConfig, seed: u64, device: &Device) -> Self {
        static INIT: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let _turn = INIT.lock().unwrap_or_else(|e| e.into_inner());
        crate::model::backend::seed(device, seed);
        let fresh = ActorCritic {
            actor: model.init_actor(device),
            critic: model.init_critic(device),
        };
        device.seed(device_seed(seed, 0));
        crate::model::backend::draw_all(&fresh.actor);
        fresh.critic.draw_in_step_order();
        fresh
    }
}

/// Per-step arrays of a rollout, padded to the batch: what the A2C losses need.
pub struct RolloutBuffer {
    pub steps: Vec<StepInputs>,
    /// `[t][i]` shaped cost summed from t to the end, or over n steps with bootstrapping
    /// (0 where the episode has ended).
    pub cost_to_go: Vec<Vec<f32>>,
    /// `[t][i]` 1 where the target adds V_φ(b̄_{t+n}) (the episode still runs at t + n), else 0.
    pub bootstrap: Vec<Vec<f32>>,
    /// n (0: Monte-Carlo, no bootstrapping).
    pub n: usize,
}

/// Builds the cost-to-go table from the rollout's per-step shaped costs: `(sums, bootstrap)`,
/// with `sums[t][i]` = Σ_{j=t}^{t+n−1} c̃_j (n = 0: to the episode's end) and `bootstrap[t][i]` = 1
/// when episode i is still running at t + n, so that its target adds V_φ(b̄_{t+n}).
pub fn cost_to_go(shaped: &[Vec<f32>], steps: usize, n: usize) -> (Vec<Vec<f32>>, Vec<Vec<f32>>) {
    let m = shaped.len();
    let mut sums = vec![vec![0.0f32; m]; steps];
    let mut boot = vec![vec![0.0f32; m]; steps];
    for (i, costs) in shaped.iter().enumerate() {
        let len = costs.len().min(steps);
        let mut acc = 0.0f32;
        for t in (0..len).rev() {
            if n == 0 {
                acc += costs[t];
                sums[t][i] = acc;
            } else {
                sums[t][i] = costs[t..len.min(t + n)].iter().sum();
                boot[t][i] = if t + n < len { 1.0 } else { 0.0 };
            }
        }
    }
    (sums, boot)
}

/// The A2C losses over a buffer: (actor loss, critic loss, mean entropy), each `[1]`.
///
/// With `with_actor = false` (critic pre-training) ψθ is not run at all: an autodiff graph that
/// is built but never back-propagated stays registered in burn-autodiff and makes every later
/// `backward` slower (measured: 95 % of an iteration in its graph cleaner after 100 iterations).
///
/// `alive_total` is the live (episode, step) pairs the losses are averaged over: the buffer's
/// own, or the whole batch's when the buffer is one shard of it.
pub fn losses(
    ac: &ActorCritic,
    buffer: &RolloutBuffer,
    width: usize,
    entropy_weight: f64,
    with_actor: bool,
    alive_total: usize,
    device: &Device,
) -> (Tensor<1>, Tensor<1>, Tensor<1>) {
    let mut actor_state = None;
    let mut critic_state = None;
    let norm = 1.0 / alive_total.max(1) as f32;
    let row = |v: &[f32]| Tensor::<1>::from_data(TensorData::new(v.to_vec(), [v.len()]), device);
    // Forward through every step first: an n-step target needs V_φ of a later step.
    let mut values: Vec<Tensor<1>> = Vec::with_capacity(buffer.steps.len());
    let mut actor_out: Vec<(Tensor<1>, Tensor<1>)> = Vec::new();
    for step in &buffer.steps {
        let n = step.alive.len();
        let input = batch_input(step, width, device);
        let (value, st) = ac.critic.step(input.clone(), critic_state.take());
        critic_state = Some(st);
        values.push(value);
        if with_actor {
            let (logits, st) = ac.actor.step(input, actor_state.take());
            actor_state = Some(st);
            let legal = legal_mask(&step.legal, Intention::COUNT, device);
            let picked: Vec<i64> = step.action.iter().map(|&a| a as i64).collect();
            let actions = Tensor::<1, Int>::from_data(TensorData::new(picked, [n]), device);
            let logp = masked_log_prob(logits.clone(), legal.clone(), actions);
            actor_out.push((logp, masked_entropy(logits, legal)));
        }
    }
    let mut actor_terms: Vec<Tensor<1>> = Vec::new();
    let mut critic_terms: Vec<Tensor<1>> = Vec::new();
    let mut entropy_terms: Vec<Tensor<1>> = Vec::new();
    for (t, step) in buffer.steps.iter().enumerate() {
        let weights: Vec<f32> = step
            .alive
            .iter()
            .map(|&a| if a { norm } else { 0.0 })
            .collect();
        let alive = row(&weights);
        let mut target = row(&buffer.cost_to_go[t]);
        if buffer.n > 0 && t + buffer.n < values.len() {
            target = target + values[t + buffer.n].clone().detach() * row(&buffer.bootstrap[t]);
        }
        let value = values[t].clone();
        if let Some((logp, ent)) = actor_out.get(t) {
            let advantage = (target.clone() - value.clone().detach()) * alive.clone();
            let bonus = (ent.clone() * alive.clone())
                .sum()
                .mul_scalar(entropy_weight as f32);
            actor_terms.push((advantage * logp.clone()).sum() - bonus);
            // The statistic is computed off the graph, so nothing is left un-back-propagated.
            entropy_terms.push((ent.clone().detach() * alive.clone().detach()).sum());
        }
        let err = value - target;
        critic_terms.push((err.clone() * err * alive).sum().mul_scalar(0.5));
    }
    let sum = |v: Vec<Tensor<1>>| {
        v.into_iter()
            .reduce(|a, b| a + b)
            .unwrap_or_else(|| Tensor::zeros([1], device))
    };
    (sum(actor_terms), sum(critic_terms), sum(entropy_terms))
}

/// What a training run needs.
pub struct TrainSpec<'a> {
    pub world: &'a World,
    pub assistant: HanAssistant,
    pub env: IntentionEnvConfig,
    pub train: Vec<Task<World>>,
    /// Validation splits (name, tasks) evaluated every `eval_every` iterations.
    pub val: Vec<(Split, Vec<Task<World>>)>,
    pub model: IntentionModelConfig,
    pub a2c: A2cConfig,
    /// The skyline: π̂ fulfils subgoals perfectly.
    pub skyline: bool,
    pub seed: u64,
    pub device: Device,
    pub quiet: bool,
    /// burn-train's live dashboard instead of the progress bar.
    pub tui: bool,
    /// Stop (as if interrupted) once this many iterations are done, after checkpointing.
    pub stop_after: Option<usize>,
    /// Stops the run, after checkpointing, at the end of the iteration it is stopped in.
    pub interrupter: Option<Interrupter>,
    /// The ranks of a data-parallel run (one process: [`super::collective::Single`]); with N
    /// ranks, `a2c.shards` must be N, and rank r rolls out shard r.
    pub collective: Arc<dyn Collective>,
}

/// What the A2C rollouts and evaluations read.
#[derive(Clone, Copy)]
pub struct Problem<'a> {
    pub world: &'a World,
    pub assistant: &'a HanAssistant,
    pub env: &'a IntentionEnvConfig,
    /// Plain device (rollouts and evaluations run the frozen networks on it).
    pub device: &'a Device,
    pub seed: u64,
}

impl<'a> Problem<'a> {
    pub fn of(spec: &'a TrainSpec) -> Self {
        Problem {
            world: spec.world,
            assistant: &spec.assistant,
            env: &spec.env,
            device: &spec.device,
            seed: spec.seed,
        }
    }
}

/// The rollout of one iteration's batch, or of one shard of it: `tasks` in the intention
/// environment with the frozen π̂ and ψθ sampling its intentions; returns the buffer the losses
/// need and the rollout's statistics as sums, the intention counts divided by the batch's
/// `episodes`.
pub fn rollout(
    problem: Problem,
    actor: &IntentionActor,
    exec: &mut Exec,
    tasks: &[Task<World>],
    bootstrap_steps: usize,
    episodes: usize,
    rng: &mut Rng,
) -> (RolloutBuffer, RolloutSums) {
    let mut psi = LearnedIntention::new(
        actor.valid(),
        problem.device.clone(),
        exec.features(),
        Decoding::Sample,
    );
    psi.record = true;
    let results = Rollout::default().run(
        problem.world,
        problem.assistant,
        problem.env,
        tasks,
        exec,
        &mut psi,
        rng,
        true,
    );
    let shaped: Vec<Vec<f32>> = results
        .iter()
        .map(|r| r.steps.iter().map(|s| s.outcome.shaped_cost).collect())
        .collect();
    let steps = std::mem::take(&mut psi.recorded);
    let n = bootstrap_steps;
    let (sums, bootstrap) = cost_to_go(&shaped, steps.len(), n);
    let buffer = RolloutBuffer {
        cost_to_go: sums,
        bootstrap,
        n,
        steps,
    };
    let m = episodes as f32;
    let mut counts = [0.0f32; Intention::COUNT];
    for r in &results {
        for (c, &k) in counts.iter_mut().zip(&r.counts) {
            *c += k as f32 / m;
        }
    }
    let alive: usize = buffer
        .steps
        .iter()
        .map(|s| s.alive.iter().filter(|&&a| a).count())
        .sum();
    let sums = RolloutSums {
        cost: results.iter().map(|r| r.total_cost).sum::<f32>().into(),
        shaped_cost: results
            .iter()
            .map(|r| r.total_shaped_cost)
            .sum::<f32>()
            .into(),
        successes: results.iter().filter(|r| r.success).count() as f64,
        counts: counts.map(f64::from),
        alive: alive as f64,
    };
    (buffer, sums)
}

/// One iteration's input to the update: the buffers of its rollout and how to weigh them.
pub struct A2cBatch {
    /// One buffer per shard this process rolled out (all of them in one process; its own on
    /// each rank of a data-parallel run).
    pub shards: Vec<RolloutBuffer>,
    /// Live (episode, step) pairs of the whole batch, every shard and rank included.
    pub alive: usize,
    /// The ranks that share the iteration (their loss values are summed across them).
    pub collective: Arc<dyn Collective>,
    /// π̂'s feature row width.
    pub width: usize,
    pub entropy_weight: f64,
    /// Critic pre-training: ψθ is neither run nor updated.
    pub critic_only: bool,
    /// The rollout's statistics (the losses are filled in by the step).
    pub stats: A2cStats,
    /// Autodiff device.
    pub device: Device,
}

/// Which losses an iteration descends.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// Critic pre-training: V_φ alone.
    #[default]
    Critic,
    /// ψθ and V_φ together.
    Joint,
}

impl StageRow for A2cRow {
    fn set_iteration(&mut self, done: usize) {
        self.iteration = done;
    }
}

/// One row of the training metrics: its fields are the columns of `metrics.csv`.
#[derive(Copy, Clone, Debug, Default, PartialEq, Serialize)]
pub struct A2cRow {
    /// Iterations done (critic pre-training included).
    pub iteration: usize,
    pub phase: Phase,
    #[serde(serialize_with = "dp5")]
    pub actor_loss: f32,
    #[serde(serialize_with = "dp5")]
    pub critic_loss: f32,
    #[serde(serialize_with = "dp4")]
    pub entropy: f32,
    /// Mean Σ c̄_t and Σ c̃_t per episode.
    #[serde(serialize_with = "dp4")]
    pub cost: f32,
    #[serde(serialize_with = "dp4")]
    pub shaped_cost: f32,
    #[serde(serialize_with = "dp4")]
    pub success: f32,
    /// Mean intentions per episode, by intention.
    #[serde(serialize_with = "dp3")]
    pub cur: f32,
    #[serde(serialize_with = "dp3")]
    pub goal: f32,
    #[serde(serialize_with = "dp3")]
    pub sub: f32,
    #[serde(rename = "do", serialize_with = "dp3")]
    pub do_: f32,
    #[serde(serialize_with = "dp3")]
    pub done: f32,
    /// Mean validation success over the validation splits, when evaluated.
    #[serde(serialize_with = "dp2")]
    pub val_success: Option<f64>,
}

impl A2cRow {
    /// The row of an iteration with statistics `s` (its iteration and validation unset).
    pub fn new(phase: Phase, s: &A2cStats) -> Self {
        let count = |i: Intention| s.counts[i.index()];
        A2cRow {
            iteration: 0,
            phase,
            actor_loss: s.actor_loss,
            critic_loss: s.critic_loss,
            entropy: s.entropy,
            cost: s.cost,
            shaped_cost: s.shaped_cost,
            success: s.success,
            cur: count(Intention::Cur),
            goal: count(Intention::Goal),
            sub: count(Intention::Sub),
            do_: count(Intention::Do),
            done: count(Intention::Done),
            val_success: None,
        }
    }

    /// Intentions per episode, all kinds together.
    pub fn intentions(&self) -> f32 {
        self.cur + self.goal + self.sub + self.do_ + self.done
    }
}

fn scalar(t: &Tensor<1>) -> f32 {
    t.clone()
        .into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .unwrap()[0]
}

/// One shard's loss (critic pre-training: the critic's alone, else actor + critic) and its
/// [actor loss, critic loss, entropy] values, normalised by the whole batch's live pairs.
pub fn update_loss(ac: &ActorCritic, b: &A2cBatch, shard: &RolloutBuffer) -> (Tensor<1>, [f32; 3]) {
    let with_actor = !b.critic_only;
    let (actor_loss, critic_loss, entropy) = losses(
        ac,
        shard,
        b.width,
        b.entropy_weight,
        with_actor,
        b.alive,
        &b.device,
    );
    let values = [scalar(&actor_loss), scalar(&critic_loss), scalar(&entropy)];
    let loss = if b.critic_only {
        critic_loss
    } else {
        actor_loss + critic_loss
    };
    (loss, values)
}

/// The update's step: its loss and the loss's gradients. With several shards in this process,
/// each is back-propagated apart, side by side, through a copy of the model whose parameters
/// are fresh autodiff leaves (burn merges graphs that share a node), and the gradients are summed
/// in shard order; so the result depends neither on which thread ran what nor on whether the
/// shards ran here or on ranks (whose gradients the stage sums in rank order).
impl TrainStep for ActorCritic {
    type Input = A2cBatch;
    type Output = StepOutput<A2cRow>;

    fn step(&self, b: A2cBatch) -> TrainOutput<StepOutput<A2cRow>> {
        // The loss values of the shards and ranks are added in f64, like the rollout's sums.
        let (grads, loss, mut values) = if let [shard] = &b.shards[..] {
            let (loss, values) = update_loss(self, &b, shard);
            let grads = GradientsParams::from_grads(loss.backward(), self);
            (grads, loss.detach(), values.map(f64::from))
        } else {
            let parts: Vec<(GradientsParams, Tensor<1>, [f32; 3])> = b
                .shards
                .par_iter()
                .map(|shard| {
                    let m = self.valid().train();
                    let (loss, values) = update_loss(&m, &b, shard);
                    let grads = GradientsParams::from_grads(loss.backward(), &m);
                    (grads, loss.detach(), values)
                })
                .collect();
            let mut sum = GradientsAccumulator::<ActorCritic>::new();
            let mut values = [0.0f64; 3];
            let mut loss_value = 0.0f64;
            for (grads, loss, v) in parts {
                sum.accumulate(self, grads);
                loss_value += f64::from(scalar(&loss));
                for (a, x) in values.iter_mut().zip(v) {
                    *a += f64::from(x);
                }
            }
            let loss =
                Tensor::<1>::from_data(TensorData::new(vec![loss_value as f32], [1]), &b.device);
            (sum.grads(), loss, values)
        };
        // Across ranks: the batch's loss values.
        let loss = if b.collective.size() > 1 {
            let mut loss_value = [f64::from(scalar(&loss))];
            b.collective.sum_f64(&mut values);
            b.collective.sum_f64(&mut loss_value);
            Tensor::<1>::from_data(TensorData::new(vec![loss_value[0] as f32], [1]), &b.device)
        } else {
            loss
        };
        let stats = A2cStats {
            actor_loss: values[0] as f32,
            critic_loss: values[1] as f32,
            entropy: values[2] as f32,
            ..b.stats
        };
        let phase = if b.critic_only {
            Phase::Critic
        } else {
            Phase::Joint
        };
        TrainOutput {
            grads,
            item: StepOutput::new(loss, A2cRow::new(phase, &stats)),
        }
    }
}

validated_by_its_stage!(ActorCritic);

/// Evaluation of ψθ on `tasks`, sampling its intentions as the reported evaluation does.
pub fn evaluate(
    actor: &IntentionActor,
    exec: &mut Exec,
    problem: Problem,
    tasks: &[Task<World>],
    split: Split,
    agent: &str,
) -> EvalRow {
    let mut psi = LearnedIntention::new(
        actor.valid(),
        problem.device.clone(),
        exec.features(),
        Decoding::Sample,
    );
    let mut rng = Stream::A2cValidation.rng(problem.seed);
    let results = run_agent(
        problem.world,
        problem.assistant,
        problem.env,
        tasks,
        exec,
        &mut psi,
        &mut rng,
        256,
        false,
    );
    EvalRow::from_results(agent, split, &results)
}

/// Critic pre-training then A2C as one stage's trainer (burn-train's strategies are `'static`,
/// so it owns what it reads of a [`TrainSpec`]).
pub struct A2c {
    world: World,
    assistant: HanAssistant,
    env: IntentionEnvConfig,
    train: Vec<Task<World>>,
    val: Vec<(Split, Vec<Task<World>>)>,
    cfg: A2cConfig,
    seed: u64,
    device: Device,
    /// The autodiff device the update runs on.
    ad: Device,
    /// The frozen π̂ of each shard this process rolls out (its encodings and banks are its own).
    execs: RefCell<Vec<Exec>>,
    collective: Arc<dyn Collective>,
}

impl A2c {
    /// The trainer of `spec`, rolling out with frozen π̂s made by `exec` (one per shard this
    /// process rolls out), updating on `ad`.
    pub fn new(spec: &TrainSpec, exec: &dyn Fn() -> Exec, ad: Device) -> Self {
        let local = if spec.collective.size() > 1 {
            1
        } else {
            spec.a2c.shards
        };
        A2c {
            world: spec.world.clone(),
            assistant: spec.assistant,
            env: spec.env.clone(),
            train: spec.train.clone(),
            val: spec.val.clone(),
            cfg: spec.a2c.clone(),
            seed: spec.seed,
            device: spec.device.clone(),
            ad,
            execs: RefCell::new((0..local).map(|_| exec()).collect()),
            collective: spec.collective.clone(),
        }
    }

    fn problem(&self) -> Problem<'_> {
        Problem {
            world: &self.world,
            assistant: &self.assistant,
            env: &self.env,
            device: &self.device,
            seed: self.seed,
        }
    }

    /// The rollout of iteration `it` with the current ψθ: everything random in it derives from
    /// (seed, it), so that resuming is exact. With [`A2cConfig::shards`] > 1 the batch's tasks
    /// are cut into contiguous shards, each rolled out with its own stream (drawn from the
    /// iteration's in shard order), side by side here or one per rank.
    fn batch(&self, it: usize, actor: &IntentionActor) -> A2cBatch {
        let mut rng = Stream::A2cIteration(it).rng(self.seed);
        self.ad.seed(device_seed(self.seed, it));
        let episodes = self.cfg.batch_size;
        let tasks: Vec<Task<World>> = (0..episodes)
            .map(|_| self.train[rng.random_range(0..self.train.len())].clone())
            .collect();
        let execs = &mut *self.execs.borrow_mut();
        let n = self.cfg.bootstrap_steps;
        let problem = self.problem();
        let c = &*self.collective;
        let parts: Vec<(RolloutBuffer, RolloutSums)> = if self.cfg.shards == 1 {
            vec![rollout(
                problem,
                actor,
                &mut execs[0],
                &tasks,
                n,
                episodes,
                &mut rng,
            )]
        } else {
            let shards: Vec<(&[Task<World>], Rng)> =
                shard_streams(&tasks, self.cfg.shards, &mut rng)
                    .into_iter()
                    .enumerate()
                    .filter(|(k, _)| c.size() == 1 || *k == c.rank())
                    .map(|(_, s)| s)
                    .collect();
            execs
                .par_iter_mut()
                .zip(shards)
                .map(|(exec, (chunk, mut r))| {
                    rollout(problem, actor, exec, chunk, n, episodes, &mut r)
                })
                .collect()
        };
        let (shards, sums): (Vec<RolloutBuffer>, Vec<RolloutSums>) = parts.into_iter().unzip();
        let mut sums = sums
            .into_iter()
            .reduce(RolloutSums::add)
            .unwrap_or_default();
        if c.size() > 1 {
            sums = sums.across(c);
        }
        let width = features_of(&execs[0].features()).width;
        A2cBatch {
            shards,
            alive: sums.alive as usize,
            collective: self.collective.clone(),
            width,
            entropy_weight: self.cfg.entropy_weight,
            critic_only: it < self.cfg.critic_pretrain_iterations,
            stats: sums.stats(episodes),
            device: self.ad.clone(),
        }
    }

    /// Mean validation success of the current ψθ over the validation splits.
    fn success(&self, actor: &IntentionActor, row: &A2cRow, bar: &ProgressBar) -> f64 {
        let exec = &mut self.execs.borrow_mut()[0];
        let mut parts = Vec::new();
        let mut sum = 0.0;
        for (name, tasks) in &self.val {
            let take = &tasks[..tasks.len().min(self.cfg.eval_tasks)];
            let r = evaluate(actor, exec, self.problem(), take, *name, "learned_rl");
            parts.push(format!("{} {:.1}%", name.name(), r.success));
            sum += r.success;
        }
        bar.println(format!(
            "iteration {}: cost {:.3}, val success {}",
            row.iteration,
            row.cost,
            parts.join(", ")
        ));
        sum / self.val.len().max(1) as f64
    }
}

impl Trainer for A2c {
    type Model = ActorCritic;
    type Row = A2cRow;

    fn total(&self) -> usize {
        self.cfg.critic_pretrain_iterations + self.cfg.iterations
    }

    fn checkpoint_every(&self) -> usize {
        self.cfg.checkpoint_every
    }

    fn batch(&self, learner: &Learner<ActorCritic>, it: usize) -> A2cBatch {
        // The rollout with the current actor (the losses are the step's).
        self.batch(it, &learner.model().actor)
    }

    fn validate(
        &self,
        learner: &Learner<ActorCritic>,
        done: usize,
        row: &mut A2cRow,
        bar: &ProgressBar,
    ) {
        let joint = done.saturating_sub(self.cfg.critic_pretrain_iterations);
        if row.phase == Phase::Joint
            && (joint.is_multiple_of(self.cfg.eval_every) || done == self.total())
        {
            row.val_success = Some(self.success(&learner.model().actor, row, bar));
        }
    }

    fn message(&self, row: &A2cRow) -> String {
        format!("cost {:.3} critic {:.3}", row.cost, row.critic_loss)
    }

    /// ψθ (`actor.bpk`, what reusing the stage loads) and V_φ.
    fn finish(&self, ac: &ActorCritic, dir: &RunDir) -> anyhow::Result<()> {
        save_module(ac.actor.clone(), &dir.file("actor.bpk"))?;
        save_module(ac.critic.clone(), &dir.file("critic.bpk"))
    }
}

/// Runs (or resumes, or reuses) critic pre-training + A2C in `dir` on burn-train's learner,
/// rolling out with frozen π̂s made by `exec` (one per shard this process rolls out). Under
/// several ranks ([`TrainSpec::collective`]) each rolls out its shard, rank 0 alone writing
/// `dir`.
pub fn train(
    spec: &TrainSpec,
    exec: &dyn Fn() -> Exec,
    dir: &RunDir,
) -> anyhow::Result<IntentionActor> {
    let ranks = spec.collective.size();
    anyhow::ensure!(
        ranks == 1 || spec.a2c.shards == ranks,
        "{ranks} ranks with a2c.shards = {}: data-parallel A2C runs one shard per rank \
         (expected a2c.shards = {ranks} in the preset)",
        spec.a2c.shards
    );
    let ad = spec.device.clone().autodiff();
    let fresh = ActorCritic::fresh(&spec.model, spec.seed, &ad);
    if dir.progress()?.done {
        return Ok(load_module(fresh.actor, &dir.file("actor.bpk"))?.valid());
    }
    anyhow::ensure!(!spec.train.is_empty(), "the training split is empty");
    let opts = StageOptions {
        label: "train ψθ",
        learning_rate: spec.a2c.learning_rate,
        quiet: spec.quiet,
        tui: spec.tui,
        stop_after: spec.stop_after,
        interrupter: spec.interrupter.clone(),
        collective: spec.collective.clone(),
        device: spec.device.clone(),
    };
    Ok(stage::run(A2c::new(spec, exec, ad), fresh, &opts, dir)?.actor)
}
