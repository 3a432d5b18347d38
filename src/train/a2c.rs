//! Advantage actor-critic for the intention policy ψθ and its critic V_φ (appendix "Training
//! Algorithms"), with the critic pre-trained alone first.
//!
//! An iteration samples a batch of training tasks, rolls them out in the intention environment
//! with the frozen π̂ ([`LearnedExec`]) and ψθ sampling its intentions, then replays the recorded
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
use std::rc::Rc;

use burn::config::Config;
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Int, Tensor, TensorData};
use rand::{Rng as _, SeedableRng};

use super::run::{
    MetricsCsv, Progress, RunDir, load_module, load_optim, progress_bar, save_module, save_optim,
};
use crate::agents::learned::{
    Decoding, ExecFeatures, LearnedExec, LearnedIntention, SkylineExec, StepInputs, batch_input,
};
use crate::eval::{EvalRow, run_agent};
use crate::framework::{ExecutionPolicy, IntentionEnvConfig, Rng, Rollout, Task};
use crate::han::assistant::HanAssistant;
use crate::han::tasks::Split;
use crate::han::world::World;
use crate::model::{
    IntentionActor, IntentionCritic, IntentionPolicyConfig, legal_mask, masked_entropy,
    masked_log_prob,
};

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
    pub counts: [f32; 5],
}

/// The trainable pair.
#[derive(Clone, Debug)]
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
            let legal = legal_mask(&step.legal, 5, device);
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
    pub model: IntentionPolicyConfig,
    pub a2c: A2cConfig,
    /// The skyline: π̂ fulfils subgoals perfectly.
    pub skyline: bool,
    pub seed: u64,
    pub device: Device,
    pub quiet: bool,
    /// Stop (as if interrupted) once this many iterations are done, after checkpointing.
    pub stop_after: Option<usize>,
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

/// The frozen π̂ as the execution policy of the intention phase (optionally the skyline).
pub enum Exec {
    Learned(LearnedExec),
    Skyline(SkylineExec<LearnedExec>),
}

impl Exec {
    pub fn new(exec: LearnedExec, skyline: bool) -> Self {
        if skyline {
            Exec::Skyline(SkylineExec::learned(exec))
        } else {
            Exec::Learned(exec)
        }
    }

    pub fn features(&self) -> Rc<RefCell<ExecFeatures>> {
        match self {
            Exec::Learned(e) => e.features.clone(),
            Exec::Skyline(s) => s.inner.features.clone(),
        }
    }

    fn as_policy(&mut self) -> &mut dyn ExecutionPolicy<World> {
        match self {
            Exec::Learned(e) => e,
            Exec::Skyline(s) => s,
        }
    }
}

impl ExecutionPolicy<World> for Exec {
    fn reset(&mut self, n: usize) {
        self.as_policy().reset(n)
    }

    fn step(
        &mut self,
        world: &World,
        inputs: &[crate::framework::ExecInput<World>],
        rng: &mut Rng,
        out: &mut [crate::framework::ExecView<u16>],
    ) {
        self.as_policy().step(world, inputs, rng, out)
    }
}

/// One A2C (or critic-only) iteration; returns the updated pair and its statistics.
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
    let feats = exec.features();
    let width = feats.borrow().width;
    let mut psi = LearnedIntention::new(
        ac.actor.valid(),
        spec.device.clone(),
        feats,
        Decoding::Sample,
    );
    psi.record = true;
    let mut rollout = Rollout::default();
    let results = rollout.run(
        spec.world,
        &spec.assistant,
        &spec.env,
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
    let n = spec.a2c.bootstrap_steps;
    let (sums, bootstrap) = cost_to_go(&shaped, steps.len(), n);
    let replay = Replay {
        cost_to_go: sums,
        bootstrap,
        n,
        steps,
    };
    let (actor_loss, critic_loss, entropy) = losses(
        &ac,
        &replay,
        width,
        spec.a2c.entropy_weight,
        !critic_only,
        ad,
    );
    let scalar = |t: &Tensor<1>| {
        t.clone()
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .unwrap()[0]
    };
    let n = results.len() as f32;
    let mut counts = [0.0f32; 5];
    for r in &results {
        for (c, &k) in counts.iter_mut().zip(&r.counts) {
            *c += k as f32 / n;
        }
    }
    let stats = A2cStats {
        actor_loss: scalar(&actor_loss),
        critic_loss: scalar(&critic_loss),
        entropy: scalar(&entropy),
        cost: results.iter().map(|r| r.total_cost).sum::<f32>() / n,
        shaped_cost: results.iter().map(|r| r.total_shaped_cost).sum::<f32>() / n,
        success: results.iter().filter(|r| r.success).count() as f32 / n,
        counts,
    };
    let ActorCritic { actor, critic } = ac;
    let loss = if critic_only {
        critic_loss
    } else {
        actor_loss + critic_loss
    };
    let mut grads = loss.backward();
    let critic_grads = GradientsParams::from_module(&mut grads, &critic);
    let critic = optim_critic.step(spec.a2c.learning_rate, critic, critic_grads);
    let actor = if critic_only {
        actor
    } else {
        let actor_grads = GradientsParams::from_module(&mut grads, &actor);
        optim_actor.step(spec.a2c.learning_rate, actor, actor_grads)
    };
    (ActorCritic { actor, critic }, stats)
}

/// Evaluation of ψθ on `tasks`, sampling its intentions as the reported evaluation does.
pub fn evaluate(
    actor: &IntentionActor,
    exec: &mut Exec,
    spec: &TrainSpec,
    tasks: &[Task<World>],
    split: Split,
    agent: &str,
) -> EvalRow {
    let mut psi = LearnedIntention::new(
        actor.valid(),
        spec.device.clone(),
        exec.features(),
        Decoding::Sample,
    );
    let mut rng = Rng::seed_from_u64(spec.seed ^ 0xe7a1);
    let results = run_agent(
        spec.world,
        &spec.assistant,
        &spec.env,
        tasks,
        exec,
        &mut psi,
        &mut rng,
        256,
        false,
    );
    EvalRow::from_results(agent, split, &results)
}

/// Runs (or resumes, or reuses) critic pre-training + A2C in `dir`.
pub fn train(spec: &TrainSpec, exec: &mut Exec, dir: &RunDir) -> anyhow::Result<IntentionActor> {
    let cfg = &spec.a2c;
    let ad = spec.device.clone().autodiff();
    crate::model::backend::seed(&ad, spec.seed);
    let fresh = ActorCritic {
        actor: spec.model.init_actor(&ad),
        critic: spec.model.init_critic(&ad),
    };
    let progress = dir.progress()?;
    if progress.done {
        return Ok(load_module(fresh.actor, &dir.file("actor.bpk"))?.valid());
    }
    let mut optim_actor = AdamConfig::new().init();
    let mut optim_critic = AdamConfig::new().init();
    let start = progress.iteration;
    let mut ac = if start > 0 {
        optim_actor = load_optim(optim_actor, &dir.file("optim_actor.bpk"))?;
        optim_critic = load_optim(optim_critic, &dir.file("optim_critic.bpk"))?;
        ActorCritic {
            actor: load_module(fresh.actor, &dir.file("checkpoint_actor.bpk"))?,
            critic: load_module(fresh.critic, &dir.file("checkpoint_critic.bpk"))?,
        }
    } else {
        fresh
    };
    anyhow::ensure!(!spec.train.is_empty(), "the training split is empty");
    let total = cfg.critic_pretrain_iterations + cfg.iterations;
    let mut metrics = MetricsCsv::open(dir.file("metrics.csv"), &METRICS, start)?;
    let bar = progress_bar(spec.quiet, "train ψθ", total, start);
    let mut batch: Vec<Task<World>> = Vec::with_capacity(cfg.batch_size);
    for it in start..total {
        let mut rng =
            Rng::seed_from_u64(spec.seed ^ 0xa2c ^ (it as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
        ad.seed(spec.seed.wrapping_add(it as u64));
        batch.clear();
        batch.extend(
            (0..cfg.batch_size).map(|_| spec.train[rng.random_range(0..spec.train.len())].clone()),
        );
        let critic_only = it < cfg.critic_pretrain_iterations;
        let (next, s) = a2c_step(
            ac,
            &mut optim_actor,
            &mut optim_critic,
            critic_only,
            spec,
            exec,
            &batch,
            &ad,
            &mut rng,
        );
        ac = next;
        let done_it = it + 1;
        let joint = done_it.saturating_sub(cfg.critic_pretrain_iterations);
        let mut val = String::new();
        if !critic_only && (joint % cfg.eval_every == 0 || done_it == total) {
            let mut parts = Vec::new();
            let mut sum = 0.0;
            for (name, tasks) in &spec.val {
                let take = &tasks[..tasks.len().min(cfg.eval_tasks)];
                let row = evaluate(&ac.actor, exec, spec, take, *name, "learned_rl");
                parts.push(format!("{} {:.1}%", name.name(), row.success));
                sum += row.success;
            }
            val = format!("{:.2}", sum / spec.val.len().max(1) as f64);
            bar.println(format!(
                "iteration {done_it}: cost {:.3}, val success {}",
                s.cost,
                parts.join(", ")
            ));
        }
        let c = s.counts;
        metrics.push(&[
            done_it.to_string(),
            if critic_only {
                "critic".into()
            } else {
                "joint".into()
            },
            format!("{:.5}", s.actor_loss),
            format!("{:.5}", s.critic_loss),
            format!("{:.4}", s.entropy),
            format!("{:.4}", s.cost),
            format!("{:.4}", s.shaped_cost),
            format!("{:.4}", s.success),
            format!("{:.3}", c[0]),
            format!("{:.3}", c[1]),
            format!("{:.3}", c[2]),
            format!("{:.3}", c[3]),
            format!("{:.3}", c[4]),
            val,
        ]);
        bar.set_message(format!("cost {:.3} critic {:.3}", s.cost, s.critic_loss));
        bar.inc(1);
        let interrupted = spec.stop_after == Some(done_it) && done_it < total;
        if done_it % cfg.checkpoint_every == 0 || done_it == total || interrupted {
            save_module(ac.actor.clone(), &dir.file("checkpoint_actor.bpk"))?;
            save_module(ac.critic.clone(), &dir.file("checkpoint_critic.bpk"))?;
            save_optim(&optim_actor, &dir.file("optim_actor.bpk"))?;
            save_optim(&optim_critic, &dir.file("optim_critic.bpk"))?;
            metrics.flush()?;
            dir.set_progress(&Progress {
                iteration: done_it,
                done: false,
                checkpoint: None,
            })?;
        }
        if interrupted {
            bar.finish_and_clear();
            return Ok(ac.actor.valid());
        }
    }
    bar.finish_and_clear();
    save_module(ac.actor.clone(), &dir.file("actor.bpk"))?;
    save_module(ac.critic.clone(), &dir.file("critic.bpk"))?;
    dir.set_progress(&Progress {
        iteration: total,
        done: true,
        checkpoint: None,
    })?;
    Ok(ac.actor.valid())
}
