//! The execution POMDP E = (S, A, T, c, D, ρ) of §2 and the two parties of §3 that act on it:
//! the execution policy π̂ and the assistant (ρ_A, ω_A).
//!
//! States, actions and descriptions are small `Copy` handles: a problem precomputes whatever it
//! can (per-state descriptions, shortest paths) and the intention environment only moves handles,
//! which keeps its step allocation-free.

use rand_pcg::Pcg64Mcg;

/// Random source used throughout the framework (fast, seedable, reproducible).
pub type Rng = Pcg64Mcg;

/// A goal-reaching task (s₁, g₁, d^g₁) of §2.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Task<E: ExecutionEnv + ?Sized> {
    /// Start state s₁.
    pub start: E::State,
    /// Goal state g₁ (hidden from the agent).
    pub goal: E::State,
    /// Limited goal description d^g₁.
    pub goal_desc: E::Desc,
}

/// The execution environment E (§2). `a_done` is not an action of `Action`: terminating is the
/// intention environment's `Done`, and its task error is [`ExecutionEnv::task_error`].
pub trait ExecutionEnv {
    /// An execution state s ∈ S.
    type State: Copy + PartialEq + std::fmt::Debug;
    /// A move a ∈ A (other than a_done).
    type Action: Copy + PartialEq + std::fmt::Debug;
    /// A description d ∈ D (a handle; the problem knows how to expand it).
    type Desc: Copy + PartialEq + std::fmt::Debug;

    /// ρ(s): the description the agent perceives by itself at `s`.
    fn perceive(&self, s: Self::State, rng: &mut Rng) -> Self::Desc;
    /// T(s, a): the next state after move `a`.
    fn transition(&self, s: Self::State, a: Self::Action, rng: &mut Rng) -> Self::State;
    /// c(s, g, a_done): the task error of terminating at `s` when the goal is `g`; also the
    /// shaping potential Φ(s, g) of §4.4.
    fn task_error(&self, s: Self::State, g: Self::State) -> f32;
}

/// The assistant of §3: knows s, g and π*, describes states (ρ_A) and proposes subgoals (ω_A).
pub trait Assistant<E: ExecutionEnv> {
    /// ρ_A(· | s, d^s): a new description of the agent's current state (answer to `Cur`).
    fn describe_state(&self, env: &E, s: E::State, current: E::Desc, rng: &mut Rng) -> E::Desc;
    /// ρ_A(· | g, d^g): a new description of the current goal (answer to `Goal`).
    fn describe_goal(&self, env: &E, g: E::State, current: E::Desc, rng: &mut Rng) -> E::Desc;
    /// ω_A(· | s, g) followed by ρ_A(· | g', ∅): a subgoal g' and its description (answer to `Sub`).
    /// `s` is passed to the description too, since an answer may be phrased relative to the agent.
    fn propose_subgoal(
        &self,
        env: &E,
        s: E::State,
        g: E::State,
        rng: &mut Rng,
    ) -> (E::State, E::Desc);
}

/// What the intention policy sees of π̂ at one step: its most probable move, whether a_done is
/// its most probable action overall, and a fixed-size summary of p_t. `Do` executes
/// a^do_t = argmax_a π̂(a | b^s_t, d^g_t): a_done when `wants_stop` (or there is no move), else
/// `best_move`.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct ExecView<A> {
    /// argmax over moves of π̂(a | b^s_t, d^g_t); `None` when there is no move.
    pub best_move: Option<A>,
    /// π̂'s most probable action overall is a_done.
    pub wants_stop: bool,
    /// Largest action probability.
    pub top_prob: f32,
    /// Entropy of p_t in nats.
    pub entropy: f32,
    /// p_t(a_done): how sure π̂ is that it has reached its (top) goal.
    pub stop_prob: f32,
}

impl<A> Default for ExecView<A> {
    /// A placeholder for buffers the execution policy fills: no move, nothing known.
    fn default() -> Self {
        ExecView {
            best_move: None,
            wants_stop: false,
            top_prob: 0.0,
            entropy: 0.0,
            stop_prob: 0.0,
        }
    }
}

impl<A: Copy> ExecView<A> {
    /// The view of a certain executor, whose p_t is one-hot: on a_done when `stop`, else on
    /// `best_move`.
    #[inline]
    pub fn certain(best_move: Option<A>, stop: bool) -> Self {
        ExecView {
            best_move,
            wants_stop: stop,
            top_prob: 1.0,
            entropy: 0.0,
            stop_prob: if stop { 1.0 } else { 0.0 },
        }
    }

    /// a^do_t, what `Do` executes: `Some(move)`, or `None` for a_done (π̂'s most probable action
    /// is to stop, or there is no move).
    #[inline]
    pub fn a_do(&self) -> Option<A> {
        if self.wants_stop {
            None
        } else {
            self.best_move
        }
    }
}

/// What an execution policy may read about one episode when it updates its belief. Learned
/// policies read only the descriptions; oracles are privileged and also read the true states.
#[derive(Copy, Clone, Debug)]
pub struct ExecInput<E: ExecutionEnv> {
    /// Index of the episode in its batch (the policy keeps its belief b^s per index).
    pub episode: usize,
    /// Current-state description d^s_t.
    pub state_desc: E::Desc,
    /// Description d^g_t of the goal on top of the stack.
    pub goal_desc: E::Desc,
    /// True state s_t (privileged).
    pub state: E::State,
    /// True top goal g_t (privileged).
    pub goal: E::State,
    /// The goal changed since the last update of this episode (push, pop, or new description).
    pub goal_changed: bool,
    /// |G_t|: 1 while the main goal is on top, more while a subgoal is (privileged; used by the
    /// skyline whose π̂ fulfils subgoals perfectly).
    pub depth: usize,
    /// This step replaces the episode's last one instead of following it (`belief_advances =
    /// new_state` and no new d^s since): b^s is recomputed from the belief the last step started
    /// from. Always false under the default reading.
    pub replaces_last: bool,
}

/// The execution policy π̂: B × D → Δ(A) of §2, run over a batch of episodes. Each call updates
/// b^s_t ← f(b^s_{t−1}, d^s_t, d^g_t) for the listed episodes and writes their views.
pub trait ExecutionPolicy<E: ExecutionEnv> {
    /// Forgets all beliefs and prepares for `n` episodes.
    fn reset(&mut self, n: usize);
    /// Belief update and action distribution for each input; `out[i]` answers `inputs[i]`.
    fn step(
        &mut self,
        env: &E,
        inputs: &[ExecInput<E>],
        rng: &mut Rng,
        out: &mut [ExecView<E::Action>],
    );
}

impl<E: ExecutionEnv, P: ExecutionPolicy<E> + ?Sized> ExecutionPolicy<E> for Box<P> {
    fn reset(&mut self, n: usize) {
        (**self).reset(n)
    }

    fn step(
        &mut self,
        env: &E,
        inputs: &[ExecInput<E>],
        rng: &mut Rng,
        out: &mut [ExecView<E::Action>],
    ) {
        (**self).step(env, inputs, rng, out)
    }
}

impl<E: ExecutionEnv, P: ExecutionPolicy<E> + ?Sized> ExecutionPolicy<E> for &mut P {
    fn reset(&mut self, n: usize) {
        (**self).reset(n)
    }

    fn step(
        &mut self,
        env: &E,
        inputs: &[ExecInput<E>],
        rng: &mut Rng,
        out: &mut [ExecView<E::Action>],
    ) {
        (**self).step(env, inputs, rng, out)
    }
}
