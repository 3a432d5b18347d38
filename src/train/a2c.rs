//! Advantage actor-critic for the intention policy ψθ and its critic V_φ (appendix "Training
//! Algorithms"), with the critic pre-trained alone first.
//!
//! An iteration samples a batch of training tasks, rolls them out in the intention environment
//! with the frozen π̂ ([`Exec`]) and ψθ sampling its intentions, then replays the recorded
//! inputs through ψθ and V_φ with autodiff and takes one Adam step on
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
use std::sync::{Arc, Mutex};

use burn::config::Config;
use burn::data::dataloader::Progress as LoaderProgress;
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, ExecutionError, Int, Tensor, TensorData};
use burn::train::metric::{
    Adaptor, ItemLazy, IterationSpeedMetric, LearningRateMetric, LossInput, LossMetric,
};
use burn::train::{
    EventProcessorTraining, InferenceStep, Interrupter, Learner, LearnerEvent,
    SupervisedLearningStrategy, SupervisedTrainingEventProcessor, TrainLoader, TrainOutput,
    TrainStep, TrainingComponents, TrainingItem, ValidLoader,
};
use rand::Rng as _;

use super::learner::{
    Checkpointing, Column, Launch, STOP_AFTER, ensure_resumable, fit_stage, outcome,
};
use super::run::{Progress, RunDir, load_module, progress_bar, save_module};
use crate::agents::exec::Exec;
use crate::agents::learned::{Decoding, LearnedIntention, StepInputs, batch_input};
use crate::eval::{EvalRow, run_agent};
use crate::framework::{Intention, IntentionEnvConfig, Rng, Rollout, Task};
use crate::han::assistant::HanAssistant;
use crate::han::tasks::Split;
use crate::han::world::World;
use crate::model::{
    IntentionActor, IntentionCritic, IntentionModelConfig, legal_mask, masked_entropy,
    masked_log_prob,
};
use crate::streams::{Stream, device_seed};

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

/// The trainable pair (one module, so that one Adam carries its moments from critic
/// pre-training into the joint phase).
#[derive(Module, Debug)]
pub struct ActorCritic {
    pub actor: IntentionActor,
    pub critic: IntentionCritic,
}

/// Per-step arrays of a rollout, padded to the batch: what the A2C losses need.
pub struct Replay {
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

/// The A2C losses over a replay: (actor loss, critic loss, mean entropy), each `[1]`.
///
/// With `with_actor = false` (critic pre-training) ψθ is not run at all: an autodiff graph that
/// is built but never back-propagated stays registered in burn-autodiff and makes every later
/// `backward` slower (measured: 95 % of an iteration in its graph cleaner after 100 iterations).
pub fn losses(
    ac: &ActorCritic,
    replay: &Replay,
    width: usize,
    entropy_weight: f64,
    with_actor: bool,
    device: &Device,
) -> (Tensor<1>, Tensor<1>, Tensor<1>) {
    let mut actor_state = None;
    let mut critic_state = None;
    let alive_total: usize = replay
        .steps
        .iter()
        .map(|s| s.alive.iter().filter(|&&a| a).count())
        .sum();
    let norm = 1.0 / alive_total.max(1) as f32;
    let row = |v: &[f32]| Tensor::<1>::from_data(TensorData::new(v.to_vec(), [v.len()]), device);
    // Forward through every step first: an n-step target needs V_φ of a later step.
    let mut values: Vec<Tensor<1>> = Vec::with_capacity(replay.steps.len());
    let mut actor_out: Vec<(Tensor<1>, Tensor<1>)> = Vec::new();
    for step in &replay.steps {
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
    for (t, step) in replay.steps.iter().enumerate() {
        let weights: Vec<f32> = step
            .alive
            .iter()
            .map(|&a| if a { norm } else { 0.0 })
            .collect();
        let alive = row(&weights);
        let mut target = row(&replay.cost_to_go[t]);
        if replay.n > 0 && t + replay.n < values.len() {
            target = target + values[t + replay.n].clone().detach() * row(&replay.bootstrap[t]);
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
}

/// Columns of the training metrics CSV.
pub const METRICS: [&str; 14] = [
    "iteration",
    "phase",
    "actor_loss",
    "critic_loss",
    "entropy",
    "cost",
    "shaped_cost",
    "success",
    "cur",
    "goal",
    "sub",
    "do",
    "done",
    "val_success",
];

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

/// The rollout of one iteration: `tasks` in the intention environment with the frozen π̂ and ψθ
/// sampling its intentions; returns the replay the losses need and the rollout's statistics.
pub fn rollout(
    problem: Problem,
    actor: &IntentionActor,
    exec: &mut Exec,
    tasks: &[Task<World>],
    bootstrap_steps: usize,
    rng: &mut Rng,
) -> (Replay, A2cStats) {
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
    let replay = Replay {
        cost_to_go: sums,
        bootstrap,
        n,
        steps,
    };
    let m = results.len() as f32;
    let mut counts = [0.0f32; Intention::COUNT];
    for r in &results {
        for (c, &k) in counts.iter_mut().zip(&r.counts) {
            *c += k as f32 / m;
        }
    }
    let stats = A2cStats {
        cost: results.iter().map(|r| r.total_cost).sum::<f32>() / m,
        shaped_cost: results.iter().map(|r| r.total_shaped_cost).sum::<f32>() / m,
        success: results.iter().filter(|r| r.success).count() as f32 / m,
        counts,
        ..A2cStats::default()
    };
    (replay, stats)
}

/// One iteration's input to the update: the replay of its rollout and how to weigh it.
pub struct A2cBatch {
    pub replay: Replay,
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

/// One row of the training metrics (the [`Column`] metrics read it).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct A2cRow {
    pub iteration: usize,
    pub critic_only: bool,
    pub stats: A2cStats,
    /// Mean validation success over the validation splits, when evaluated.
    pub val: Option<f64>,
}

/// A step's output: the loss (for burn-train's `LossMetric`) and the row of `metrics.csv`.
pub struct A2cOutput {
    pub loss: Tensor<1>,
    pub row: A2cRow,
}

impl ItemLazy for A2cOutput {
    fn sync(self) -> Result<Self, ExecutionError> {
        Ok(A2cOutput {
            loss: self.loss.without_autodiff(),
            row: self.row,
        })
    }
}

impl Adaptor<LossInput> for A2cOutput {
    fn adapt(&self) -> LossInput {
        LossInput::new(self.loss.clone())
    }
}

impl Adaptor<A2cRow> for A2cOutput {
    fn adapt(&self) -> A2cRow {
        self.row
    }
}

fn scalar(t: &Tensor<1>) -> f32 {
    t.clone()
        .into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .unwrap()[0]
}

/// The update's loss (critic pre-training: the critic's alone), and the batch's statistics with
/// the losses filled in.
pub fn update_loss(ac: &ActorCritic, b: &A2cBatch) -> (Tensor<1>, A2cStats) {
    let with_actor = !b.critic_only;
    let (actor_loss, critic_loss, entropy) = losses(
        ac,
        &b.replay,
        b.width,
        b.entropy_weight,
        with_actor,
        &b.device,
    );
    let stats = A2cStats {
        actor_loss: scalar(&actor_loss),
        critic_loss: scalar(&critic_loss),
        entropy: scalar(&entropy),
        ..b.stats
    };
    let loss = if b.critic_only {
        critic_loss
    } else {
        actor_loss + critic_loss
    };
    (loss, stats)
}

/// The update's step: its loss and the loss's gradients.
impl TrainStep for ActorCritic {
    type Input = A2cBatch;
    type Output = A2cOutput;

    fn step(&self, b: A2cBatch) -> TrainOutput<A2cOutput> {
        let (loss, stats) = update_loss(self, &b);
        let grads = loss.backward();
        let row = A2cRow {
            critic_only: b.critic_only,
            stats,
            ..A2cRow::default()
        };
        TrainOutput::new(self, grads, A2cOutput { loss, row })
    }
}

/// ψθ is validated by [`evaluate`] inside the strategy, not by burn-train's validation loop.
impl InferenceStep for ActorCritic {
    type Input = ();
    type Output = ();

    fn step(&self, _: ()) {}
}

/// One A2C (or critic-only) iteration outside burn-train (the benchmarks' form: two Adams,
/// stepped directly); returns the updated pair and its statistics.
#[allow(clippy::too_many_arguments)]
pub fn a2c_step(
    ac: ActorCritic,
    optim_actor: &mut burn::optim::ModuleOptimizer,
    optim_critic: &mut burn::optim::ModuleOptimizer,
    critic_only: bool,
    spec: &TrainSpec,
    exec: &mut Exec,
    tasks: &[Task<World>],
    ad: &Device,
    rng: &mut Rng,
) -> (ActorCritic, A2cStats) {
    let n = spec.a2c.bootstrap_steps;
    let (replay, stats) = rollout(Problem::of(spec), &ac.actor, exec, tasks, n, rng);
    let width = exec.features().borrow().width;
    let batch = A2cBatch {
        replay,
        width,
        entropy_weight: spec.a2c.entropy_weight,
        critic_only,
        stats,
        device: ad.clone(),
    };
    let (loss, stats) = update_loss(&ac, &batch);
    let mut grads = loss.backward();
    let lr = spec.a2c.learning_rate;
    let ActorCritic { actor, critic } = ac;
    let critic_grads = GradientsParams::from_module(&mut grads, &critic);
    let critic = optim_critic.step(lr, critic, critic_grads);
    let actor = if critic_only {
        actor
    } else {
        let actor_grads = GradientsParams::from_module(&mut grads, &actor);
        optim_actor.step(lr, actor, actor_grads)
    };
    (ActorCritic { actor, critic }, stats)
}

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

/// The metrics of `metrics.csv`, in its column order, each formatted as the file holds it.
fn columns() -> [Column<A2cRow>; 14] {
    [
        Column::new("iteration", |r| Some(r.iteration.to_string())),
        Column::new("phase", |r| {
            Some(if r.critic_only { "critic" } else { "joint" }.into())
        }),
        Column::new("actor_loss", |r| Some(format!("{:.5}", r.stats.actor_loss))),
        Column::new("critic_loss", |r| {
            Some(format!("{:.5}", r.stats.critic_loss))
        }),
        Column::new("entropy", |r| Some(format!("{:.4}", r.stats.entropy))),
        Column::new("cost", |r| Some(format!("{:.4}", r.stats.cost))),
        Column::new("shaped_cost", |r| {
            Some(format!("{:.4}", r.stats.shaped_cost))
        }),
        Column::new("success", |r| Some(format!("{:.4}", r.stats.success))),
        Column::new("cur", |r| Some(format!("{:.3}", r.stats.counts[0]))),
        Column::new("goal", |r| Some(format!("{:.3}", r.stats.counts[1]))),
        Column::new("sub", |r| Some(format!("{:.3}", r.stats.counts[2]))),
        Column::new("do", |r| Some(format!("{:.3}", r.stats.counts[3]))),
        Column::new("done", |r| Some(format!("{:.3}", r.stats.counts[4]))),
        Column::new("val_success", |r| r.val.map(|v| format!("{v:.2}"))),
    ]
}

/// What the strategy owns of a [`TrainSpec`] (burn-train's strategies are `'static`).
struct A2cData {
    world: World,
    assistant: HanAssistant,
    env: IntentionEnvConfig,
    train: Vec<Task<World>>,
    val: Vec<(Split, Vec<Task<World>>)>,
    cfg: A2cConfig,
    seed: u64,
    device: Device,
    ad: Device,
}

impl A2cData {
    fn problem(&self) -> Problem<'_> {
        Problem {
            world: &self.world,
            assistant: &self.assistant,
            env: &self.env,
            device: &self.device,
            seed: self.seed,
        }
    }
}

/// Critic pre-training then A2C on burn-train's learner, in one launch: the iterations,
/// validation and checkpoints of one stage.
struct A2cStrategy {
    data: A2cData,
    exec: RefCell<Exec>,
    stop_after: Option<usize>,
    bar: indicatif::ProgressBar,
    dir: RunDir,
    launch: Launch,
    error: Mutex<Option<anyhow::Error>>,
}

type Processor = SupervisedTrainingEventProcessor<ActorCritic>;

impl SupervisedLearningStrategy<ActorCritic> for A2cStrategy {
    fn fit(
        &self,
        c: TrainingComponents<ActorCritic>,
        learner: Learner<ActorCritic>,
        _: TrainLoader<ActorCritic>,
        _: ValidLoader<ActorCritic>,
        _: usize,
    ) -> (ActorCritic, Processor) {
        let last = self.launch.progress.checkpoint;
        fit_stage(c, learner, last, &self.error, &self.bar, |l, p, ck, i| {
            self.iterations(l, p, ck, i)
        })
    }
}

impl A2cStrategy {
    /// The rollout of iteration `it` with the current ψθ: everything random in it derives from
    /// (seed, it), so that resuming is exact.
    fn batch(&self, it: usize, actor: &IntentionActor) -> A2cBatch {
        let d = &self.data;
        let mut rng = Stream::A2cIteration(it).rng(d.seed);
        d.ad.seed(device_seed(d.seed, it));
        let tasks: Vec<Task<World>> = (0..d.cfg.batch_size)
            .map(|_| d.train[rng.random_range(0..d.train.len())].clone())
            .collect();
        let exec = &mut *self.exec.borrow_mut();
        let n = d.cfg.bootstrap_steps;
        let (replay, stats) = rollout(d.problem(), actor, exec, &tasks, n, &mut rng);
        A2cBatch {
            replay,
            width: exec.features().borrow().width,
            entropy_weight: d.cfg.entropy_weight,
            critic_only: it < d.cfg.critic_pretrain_iterations,
            stats,
            device: d.ad.clone(),
        }
    }

    fn iterations(
        &self,
        learner: &mut Learner<ActorCritic>,
        processor: &mut Processor,
        ckpt: &mut Checkpointing<ActorCritic>,
        interrupter: &Interrupter,
    ) -> anyhow::Result<()> {
        let cfg = &self.data.cfg;
        let total = cfg.critic_pretrain_iterations + cfg.iterations;
        for it in self.launch.progress.iteration..total {
            // Rollout with the current actor, losses (in the step), update.
            let batch = self.batch(it, &learner.model().actor);
            learner.lr_step();
            let out = learner.train_step(batch);
            learner.optimizer_step(out.grads);
            let mut item = out.item;
            let done_it = it + 1;
            item.row.iteration = done_it;
            let joint = done_it.saturating_sub(cfg.critic_pretrain_iterations);
            if !item.row.critic_only && (joint % cfg.eval_every == 0 || done_it == total) {
                item.row.val = Some(self.validate(&learner.model().actor, &item.row));
            }
            let s = item.row.stats;
            let progress = LoaderProgress::new(done_it, total, None);
            let lr = Some(learner.lr_current());
            let event =
                LearnerEvent::ProcessedItem(TrainingItem::new(item, progress, Some(done_it), lr));
            interrupter.fail_on_error(processor.process_train(event));
            self.bar
                .set_message(format!("cost {:.3} critic {:.3}", s.cost, s.critic_loss));
            self.bar.inc(1);
            if self.stop_after == Some(done_it) && done_it < total {
                interrupter.stop(Some(STOP_AFTER));
            }
            let stop = interrupter.should_stop();
            if done_it % cfg.checkpoint_every == 0 || done_it == total || stop {
                ckpt.save(learner, processor, &self.launch.csv, &self.dir, done_it)?;
            }
            if stop {
                return Ok(());
            }
        }
        self.finish(&learner.model(), total)
    }

    /// Mean validation success of the current ψθ over the validation splits.
    fn validate(&self, actor: &IntentionActor, row: &A2cRow) -> f64 {
        let d = &self.data;
        let exec = &mut *self.exec.borrow_mut();
        let mut parts = Vec::new();
        let mut sum = 0.0;
        for (name, tasks) in &d.val {
            let take = &tasks[..tasks.len().min(d.cfg.eval_tasks)];
            let r = evaluate(actor, exec, d.problem(), take, *name, "learned_rl");
            parts.push(format!("{} {:.1}%", name.name(), r.success));
            sum += r.success;
        }
        self.bar.println(format!(
            "iteration {}: cost {:.3}, val success {}",
            row.iteration,
            row.stats.cost,
            parts.join(", ")
        ));
        sum / d.val.len().max(1) as f64
    }

    /// The finished stage's files: ψθ (`actor.bpk`, what reusing the stage loads) and V_φ.
    fn finish(&self, ac: &ActorCritic, total: usize) -> anyhow::Result<()> {
        save_module(ac.actor.clone(), &self.dir.file("actor.bpk"))?;
        save_module(ac.critic.clone(), &self.dir.file("critic.bpk"))?;
        self.dir.set_progress(&Progress {
            iteration: total,
            done: true,
            checkpoint: None,
        })
    }
}

/// Runs (or resumes, or reuses) critic pre-training + A2C in `dir` on burn-train's learner,
/// rolling out with `exec` (the frozen π̂).
pub fn train(spec: &TrainSpec, exec: Exec, dir: &RunDir) -> anyhow::Result<IntentionActor> {
    let ad = spec.device.clone().autodiff();
    crate::model::backend::seed(&ad, spec.seed);
    let fresh = ActorCritic {
        actor: spec.model.init_actor(&ad),
        critic: spec.model.init_critic(&ad),
    };
    let launch = Launch::open(dir, &METRICS, spec.interrupter.clone())?;
    if launch.progress.done {
        return Ok(load_module(fresh.actor, &dir.file("actor.bpk"))?.valid());
    }
    ensure_resumable(dir, &launch.progress)?;
    anyhow::ensure!(!spec.train.is_empty(), "the training split is empty");
    let cfg = &spec.a2c;
    let total = cfg.critic_pretrain_iterations + cfg.iterations;
    let data = A2cData {
        world: spec.world.clone(),
        assistant: spec.assistant,
        env: spec.env.clone(),
        train: spec.train.clone(),
        val: spec.val.clone(),
        cfg: cfg.clone(),
        seed: spec.seed,
        device: spec.device.clone(),
        ad,
    };
    let start = launch.progress.iteration;
    // burn-train takes a strategy as an `Arc` and runs it on the launching thread; the frozen
    // π̂ it rolls out with shares its outputs with ψθ through an `Rc`, so the strategy is not
    // `Send`.
    #[allow(clippy::arc_with_non_send_sync)]
    let strategy = Arc::new(A2cStrategy {
        data,
        exec: RefCell::new(exec),
        stop_after: spec.stop_after,
        bar: progress_bar(spec.quiet || spec.tui, "train ψθ", total, start),
        dir: dir.clone(),
        launch,
        error: Mutex::new(None),
    });
    let mut training = strategy
        .launch
        .training(dir, &METRICS, spec.tui, strategy.clone());
    for c in columns() {
        training = training.metric_train_numeric(c);
    }
    let training = training
        .metric_train_numeric(LossMetric::new())
        .metric_train_numeric(LearningRateMetric::new())
        .metric_train_numeric(IterationSpeedMetric::new());
    let learner = Learner::new(fresh, AdamConfig::new().init(), cfg.learning_rate);
    let result = training.launch(learner);
    Ok(outcome(result, &strategy.error, dir)?.actor)
}
