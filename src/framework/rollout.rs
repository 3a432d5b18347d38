//! Running a batch of intention episodes together: each time step runs π̂ once over all live
//! episodes, then ψθ once, then steps every live episode; finished episodes drop out.

use super::intention_env::{
    EpisodeEnd, HorizonEnd, Intention, IntentionEnvConfig, IntentionEpisode, Mask, StepOutcome,
};
use super::pomdp::{Assistant, ExecInput, ExecView, ExecutionEnv, ExecutionPolicy, Rng, Task};

/// What the intention policy ψθ observes for one live episode at one step: π̂'s outputs, the
/// legality mask and the goal-description stack's shape (never the true states).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct IntentionObs {
    pub episode: usize,
    /// Steps taken so far (t − 1).
    pub t: u32,
    /// Legal intentions.
    pub mask: Mask,
    /// π̂'s most probable action is a_done.
    pub wants_stop: bool,
    /// π̂'s largest action probability and entropy.
    pub top_prob: f32,
    pub entropy: f32,
    /// |G_t| and L.
    pub stack_len: usize,
    pub stack_capacity: usize,
    /// ā_{t−1}.
    pub prev: Option<Intention>,
    /// Intentions asked so far, by [`Intention::index`].
    pub counts: [u32; Intention::COUNT],
}

impl IntentionObs {
    /// What ψθ observes of episode `ep` (index `episode` in its batch) given π̂'s view of it.
    pub fn new<E: ExecutionEnv>(
        episode: usize,
        ep: &IntentionEpisode<E>,
        v: &ExecView<E::Action>,
    ) -> Self {
        IntentionObs {
            episode,
            t: ep.t,
            mask: ep.mask(),
            wants_stop: v.wants_stop,
            top_prob: v.top_prob,
            entropy: v.entropy,
            stack_len: ep.stack.len(),
            stack_capacity: ep.stack.capacity(),
            prev: ep.prev,
            counts: ep.counts,
        }
    }
}

/// The intention policy ψθ: B̄ → Δ(Ā), run over the live episodes of a batch.
pub trait IntentionPolicy {
    /// Prepares for `n` new episodes (indices 0..n).
    fn reset(&mut self, n: usize, rng: &mut Rng);
    /// Chooses a legal intention for each observation; `out[i]` answers `obs[i]`.
    fn act(&mut self, obs: &[IntentionObs], rng: &mut Rng, out: &mut [Intention]);
    /// What decides this policy's choices from the same observations and draws (its kind and
    /// parameters), so that an evaluation already run of the same policy can be reused; `None`
    /// (the default): never reused.
    fn identity(&self) -> Option<String> {
        None
    }
}

/// One recorded step (kept only when a rollout records steps).
#[derive(Clone, Debug, PartialEq)]
pub struct StepRecord<E: ExecutionEnv> {
    pub t: u32,
    pub state: E::State,
    pub next_state: E::State,
    /// Goal states bottom to top, before and after the step.
    pub stack: Vec<E::State>,
    pub next_stack: Vec<E::State>,
    pub outcome: StepOutcome,
}

/// The result of one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeResult<E: ExecutionEnv> {
    pub end: EpisodeEnd,
    pub final_state: E::State,
    /// d(s_final, g₁): the task error.
    pub task_error: f32,
    /// The agent ended exactly at g₁ (task error 0).
    pub success: bool,
    /// Intentions asked, by [`Intention::index`].
    pub counts: [u32; Intention::COUNT],
    /// Σ c̄_t and Σ c̃_t.
    pub total_cost: f32,
    pub total_shaped_cost: f32,
    pub steps: Vec<StepRecord<E>>,
}

impl<E: ExecutionEnv> StepRecord<E> {
    /// The record of the step `ep` just took from `state`, its goals then being `stack`.
    pub fn after(
        ep: &IntentionEpisode<E>,
        state: E::State,
        stack: Vec<E::State>,
        outcome: StepOutcome,
    ) -> Self {
        StepRecord {
            t: ep.t - 1,
            state,
            next_state: ep.state,
            stack,
            next_stack: ep.stack.entries().iter().map(|g| g.goal).collect(),
            outcome,
        }
    }
}

impl<E: ExecutionEnv> EpisodeResult<E> {
    /// The result of `ep`, which has just ended with `end`; `totals` = (Σ c̄_t, Σ c̃_t). It
    /// succeeds when it ended on g₁ (and, with [`HorizonEnd::Failure`], by terminating g₁).
    pub fn of(
        env: &E,
        cfg: &IntentionEnvConfig,
        ep: &IntentionEpisode<E>,
        end: EpisodeEnd,
        totals: (f32, f32),
        steps: Vec<StepRecord<E>>,
    ) -> Self {
        let task_error = env.task_error(ep.state, ep.main_goal);
        let ran_out = end == EpisodeEnd::Horizon && cfg.horizon_end == HorizonEnd::Failure;
        EpisodeResult {
            end,
            final_state: ep.state,
            task_error,
            success: task_error == 0.0 && !ran_out,
            counts: ep.counts,
            total_cost: totals.0,
            total_shaped_cost: totals.1,
            steps,
        }
    }
}

/// What the episodes of one rollout have gathered: costs (true, shaped), step records, results.
struct Ends<E: ExecutionEnv> {
    results: Vec<Option<EpisodeResult<E>>>,
    totals: Vec<(f32, f32)>,
    steps: Vec<Vec<StepRecord<E>>>,
}

impl<E: ExecutionEnv> Ends<E> {
    fn new(n: usize) -> Self {
        Ends {
            results: (0..n).map(|_| None).collect(),
            totals: vec![(0.0, 0.0); n],
            steps: (0..n).map(|_| Vec::new()).collect(),
        }
    }
}

/// Reusable buffers for [`Rollout::run`], so that repeated rollouts do not allocate per step.
pub struct Rollout<E: ExecutionEnv> {
    pub episodes: Vec<IntentionEpisode<E>>,
    live: Vec<usize>,
    inputs: Vec<ExecInput<E>>,
    views: Vec<ExecView<E::Action>>,
    obs: Vec<IntentionObs>,
    chosen: Vec<Intention>,
}

impl<E: ExecutionEnv> Default for Rollout<E> {
    fn default() -> Self {
        Rollout {
            episodes: Vec::new(),
            live: Vec::new(),
            inputs: Vec::new(),
            views: Vec::new(),
            obs: Vec::new(),
            chosen: Vec::new(),
        }
    }
}

impl<E: ExecutionEnv> Rollout<E> {
    /// Runs every task to its end, all in one batch. `record_steps` keeps per-step records.
    #[allow(clippy::too_many_arguments)]
    pub fn run<A, P, Q>(
        &mut self,
        env: &E,
        assistant: &A,
        cfg: &IntentionEnvConfig,
        tasks: &[Task<E>],
        exec: &mut P,
        policy: &mut Q,
        rng: &mut Rng,
        record_steps: bool,
    ) -> Vec<EpisodeResult<E>>
    where
        A: Assistant<E>,
        P: ExecutionPolicy<E>,
        Q: IntentionPolicy,
    {
        let n = tasks.len();
        self.start(env, cfg, tasks, rng);
        exec.reset(n);
        policy.reset(n, rng);
        let mut ends = Ends::new(n);
        self.live.clear();
        self.live.extend(0..n);
        while !self.live.is_empty() {
            self.inputs.clear();
            for &i in &self.live {
                self.inputs
                    .push(self.episodes[i].exec_input(i, cfg.belief_advances));
            }
            let m = self.live.len();
            self.views.resize(m, ExecView::default());
            exec.step(env, &self.inputs, rng, &mut self.views[..m]);
            self.obs.clear();
            for (k, &i) in self.live.iter().enumerate() {
                self.obs
                    .push(IntentionObs::new(i, &self.episodes[i], &self.views[k]));
            }
            self.chosen.resize(m, Intention::Done);
            policy.act(&self.obs, rng, &mut self.chosen[..m]);
            self.carry_out(env, assistant, cfg, rng, record_steps, &mut ends);
            let episodes = &self.episodes;
            self.live.retain(|&i| !episodes[i].is_over());
        }
        ends.results
            .into_iter()
            .map(|r| r.expect("every episode ends by the horizon"))
            .collect()
    }

    /// One episode per task, reset (or built: an episode built for another L is rebuilt).
    fn start(&mut self, env: &E, cfg: &IntentionEnvConfig, tasks: &[Task<E>], rng: &mut Rng) {
        self.episodes.truncate(tasks.len());
        for (i, task) in tasks.iter().enumerate() {
            if i < self.episodes.len() {
                self.episodes[i].reset(env, task, rng);
            } else {
                self.episodes
                    .push(IntentionEpisode::new(env, cfg, task, rng));
            }
        }
        for (ep, task) in self.episodes.iter_mut().zip(tasks) {
            if ep.stack.capacity() != cfg.stack_size {
                *ep = IntentionEpisode::new(env, cfg, task, rng);
            }
        }
    }

    /// Steps every live episode with its chosen intention; records the ones that end.
    fn carry_out<A: Assistant<E>>(
        &mut self,
        env: &E,
        assistant: &A,
        cfg: &IntentionEnvConfig,
        rng: &mut Rng,
        record_steps: bool,
        ends: &mut Ends<E>,
    ) {
        for k in 0..self.live.len() {
            let i = self.live[k];
            let ep = &mut self.episodes[i];
            let before = record_steps.then(|| {
                (
                    ep.state,
                    ep.stack
                        .entries()
                        .iter()
                        .map(|g| g.goal)
                        .collect::<Vec<_>>(),
                )
            });
            let out = ep.step(
                env,
                assistant,
                cfg,
                self.chosen[k],
                self.views[k].a_do(),
                rng,
            );
            ends.totals[i].0 += out.cost;
            ends.totals[i].1 += out.shaped_cost;
            if let Some((state, stack)) = before {
                ends.steps[i].push(StepRecord::after(ep, state, stack, out));
            }
            if let Some(end) = out.end {
                let recorded = std::mem::take(&mut ends.steps[i]);
                ends.results[i] = Some(EpisodeResult::of(
                    env,
                    cfg,
                    ep,
                    end,
                    ends.totals[i],
                    recorded,
                ));
            }
        }
    }
}

impl<Q: IntentionPolicy + ?Sized> IntentionPolicy for Box<Q> {
    fn reset(&mut self, n: usize, rng: &mut Rng) {
        (**self).reset(n, rng)
    }

    fn act(&mut self, obs: &[IntentionObs], rng: &mut Rng, out: &mut [Intention]) {
        (**self).act(obs, rng, out)
    }
    fn identity(&self) -> Option<String> {
        (**self).identity()
    }
}

impl<Q: IntentionPolicy + ?Sized> IntentionPolicy for &mut Q {
    fn reset(&mut self, n: usize, rng: &mut Rng) {
        (**self).reset(n, rng)
    }

    fn act(&mut self, obs: &[IntentionObs], rng: &mut Rng, out: &mut [Intention]) {
        (**self).act(obs, rng, out)
    }
    fn identity(&self) -> Option<String> {
        (**self).identity()
    }
}
