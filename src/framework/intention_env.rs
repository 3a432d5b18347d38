//! The intention environment Ē of §4.1–§4.4: states (s, d^s, G), the five intentions with their
//! legality mask, the transitions of §4.3 and the cost function with shaping of §4.4.
//!
//! One [`IntentionEpisode`] is one episode; a batch is a slice of them stepped together by
//! [`crate::framework::rollout`], each ending on its own. `Do` needs a^do from π̂, so the caller
//! runs π̂ first (one batched forward) and hands each episode its move.

use burn::config::Config;
use rand::Rng as _;
use serde::{Deserialize, Serialize};

use super::InvalidValue;
use super::cost::{Costs, shaped_cost};
use super::goal_stack::GoalStack;
use super::pomdp::{Assistant, ExecInput, ExecutionEnv, Rng, Task};

/// The intention space Ā = {Cur, Goal, Sub, Do, Done}.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Intention {
    /// Request a new description of the current state.
    Cur = 0,
    /// Request a new description of the current goal.
    Goal = 1,
    /// Request a subgoal (legal only while the stack is not full).
    Sub = 2,
    /// Execute π̂'s most probable action a^do = argmax_a π̂(a | b^s_t, d^g_t) (§4.2): a move, or
    /// a_done, which terminates the top goal as `Done` does.
    Do = 3,
    /// Declare the top goal reached and pop it.
    Done = 4,
}

impl Intention {
    /// |Ā|: the number of intentions (the width of every per-intention count and logit row).
    pub const COUNT: usize = 5;
    pub const ALL: [Intention; Intention::COUNT] = [
        Intention::Cur,
        Intention::Goal,
        Intention::Sub,
        Intention::Do,
        Intention::Done,
    ];
    /// The three requests answered by the assistant.
    pub const REQUESTS: [Intention; 3] = [Intention::Cur, Intention::Goal, Intention::Sub];

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn from_index(i: usize) -> Option<Intention> {
        Intention::ALL.get(i).copied()
    }

    /// Lower-case name as used in traces and tables.
    pub fn name(self) -> &'static str {
        match self {
            Intention::Cur => "cur",
            Intention::Goal => "goal",
            Intention::Sub => "sub",
            Intention::Do => "do",
            Intention::Done => "done",
        }
    }

    pub fn is_request(self) -> bool {
        matches!(self, Intention::Cur | Intention::Goal | Intention::Sub)
    }
}

impl std::str::FromStr for Intention {
    type Err = String;

    /// An intention by its [`Intention::name`].
    fn from_str(s: &str) -> Result<Self, String> {
        Intention::ALL
            .into_iter()
            .find(|i| i.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Intention::ALL.iter().map(|i| i.name()).collect();
                format!("'{s}': expected one of {}", names.join(", "))
            })
    }
}

/// The set of legal intentions at a step, one bit per intention.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Default)]
pub struct Mask(pub u8);

impl Mask {
    pub const ALL: Mask = Mask(0b11111);

    pub fn contains(self, a: Intention) -> bool {
        self.0 & (1 << a.index()) != 0
    }

    pub fn with(self, a: Intention) -> Mask {
        Mask(self.0 | (1 << a.index()))
    }

    pub fn without(self, a: Intention) -> Mask {
        Mask(self.0 & !(1 << a.index()))
    }

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    pub fn count(self) -> u32 {
        self.0.count_ones()
    }

    pub fn iter(self) -> impl Iterator<Item = Intention> {
        Intention::ALL
            .into_iter()
            .filter(move |a| self.contains(*a))
    }
}

/// How reaching step H counts (§3: "it must reach the goal state g₁ within H steps"; the paper
/// does not say whether running into H is a termination or a failure).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HorizonEnd {
    /// H terminates the main goal as Done would: its task error is charged and the episode
    /// succeeds when it stands on g₁.
    LikeDone,
    /// As `LikeDone`, but an episode succeeds only when the agent itself terminated g₁; one
    /// that runs into H fails wherever it stands. Costs are unchanged, so ψθ trains the same.
    Failure,
}

/// What Sub does when the assistant's subgoal is the agent's own state (k = 0: at the top goal,
/// where the path p has one viewpoint and "p_k" is s_t itself).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EmptySubgoal {
    /// Push s_t as the subgoal (§4.3 read literally: k = min(⌊|p|/2⌋, l_max) = 0).
    Push,
    /// Push nothing (there is no subgoal "halfway" to a goal already reached); γ_Sub is charged.
    Skip,
}

/// Which steps count against a subgoal's budget (Table 4: "max. number of time steps for
/// executing a subgoal: 3× shortest distance to the subgoal").
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SubgoalSteps {
    /// Only Do steps: the steps that execute it.
    Do,
    /// Every step taken while it is the top goal (Cur, Goal, Do, and a Sub that pushes nothing).
    Every,
}

/// What the uncooperative assistant answers instead of the request (Table 1: "change a request
/// randomly to Cur, Goal or Sub").
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UncooperativeDraw {
    /// A uniformly random *legal* request (Cur or Goal on a full stack).
    Legal,
    /// A uniformly random one of the three; a Sub drawn on a full stack does nothing.
    Any,
}

/// What ψθ reads as ā_{t−1} (appendix: "the embedding of the previously taken action").
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PrevIntention {
    /// The intention carried out (the uncooperative assistant's substitute).
    Answered,
    /// ψθ's own choice.
    Asked,
}

/// When π̂'s belief b^s advances (§4.2: a new d^s "the agent appends to its history to compute a
/// new belief state"; a new d^g "the agent simply replaces the current goal description").
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BeliefAdvance {
    /// π̂'s recurrence runs at every intention step (the decoder "in every step"), so b^s also
    /// advances on Goal, Sub and the pops.
    EveryStep,
    /// b^s advances only on a new d^s (a move or Cur's answer). After any other intention the
    /// next step replaces the last one: π̂ recomputes it from the belief the last step started
    /// from, with the new d^g.
    NewState,
}

/// Settings of the intention environment (§4, appendix Table 4).
#[derive(Config, Debug, PartialEq)]
pub struct IntentionEnvConfig {
    /// L: the goal stack's capacity (main goal included).
    #[config(default = 2)]
    pub stack_size: usize,
    /// H: the most intention steps of an episode.
    #[config(default = 30)]
    pub horizon: usize,
    /// γ_a for each request and the cost of a move.
    #[config(default = "Costs::new()")]
    pub costs: Costs,
    /// A subgoal is popped automatically after factor × max(1, d(push state, subgoal)) `Do` steps.
    #[config(default = 3.0)]
    pub subgoal_budget_factor: f32,
    /// Uncooperative assistant: answers a uniformly random legal request instead of the one asked.
    #[config(default = false)]
    pub uncooperative: bool,
    /// How reaching H counts: `like_done` or `failure` (docs/deviations: the paper is silent).
    #[config(default = "HorizonEnd::LikeDone")]
    pub horizon_end: HorizonEnd,
    /// Sub at the agent's own state: `push` (the paper's k = 0) or `skip`.
    #[config(default = "EmptySubgoal::Push")]
    pub empty_subgoal: EmptySubgoal,
    /// The steps a subgoal's budget counts: `do` or `every`.
    #[config(default = "SubgoalSteps::Do")]
    pub subgoal_steps: SubgoalSteps,
    /// The uncooperative assistant's draw: `legal` or `any`.
    #[config(default = "UncooperativeDraw::Legal")]
    pub uncooperative_draw: UncooperativeDraw,
    /// ā_{t−1}: the `answered` intention or the `asked` one.
    #[config(default = "PrevIntention::Answered")]
    pub prev_intention: PrevIntention,
    /// When π̂'s belief advances: `every_step` or `new_state`.
    #[config(default = "BeliefAdvance::EveryStep")]
    pub belief_advances: BeliefAdvance,
}

impl IntentionEnvConfig {
    /// The keys of the readings options (`docs/deviations.md`).
    pub const READINGS: [&str; 6] = [
        "horizon_end",
        "empty_subgoal",
        "subgoal_steps",
        "uncooperative_draw",
        "prev_intention",
        "belief_advances",
    ];

    /// The configuration as run hashes see it: the readings options left at their defaults are
    /// left out, so that stages trained before they existed keep their names.
    pub fn stamp(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).expect("the config serialises");
        let d = IntentionEnvConfig::new();
        let defaults = serde_json::to_value(&d).expect("the config serialises");
        if let (Some(m), Some(dm)) = (v.as_object_mut(), defaults.as_object()) {
            for key in Self::READINGS {
                if m.get(key) == dm.get(key) {
                    m.remove(key);
                }
            }
        }
        v
    }

    /// `Do` steps before a subgoal pushed at distance `d` is popped automatically:
    /// ⌈factor × max(1, d)⌉.
    pub fn subgoal_budget(&self, d: f32) -> u32 {
        (self.subgoal_budget_factor * d.max(1.0)).ceil() as u32
    }

    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        if self.stack_size == 0 {
            return Err(InvalidValue::new(
                "stack_size",
                0,
                "L ≥ 1 (the main goal needs a slot)",
            ));
        }
        if self.stack_size > 64 {
            return Err(InvalidValue::new("stack_size", self.stack_size, "L ≤ 64"));
        }
        if self.horizon == 0 {
            return Err(InvalidValue::new("horizon", 0, "H ≥ 1"));
        }
        if !(self.subgoal_budget_factor.is_finite() && self.subgoal_budget_factor > 0.0) {
            return Err(InvalidValue::new(
                "subgoal_budget_factor",
                self.subgoal_budget_factor,
                "a number > 0",
            ));
        }
        self.costs.validate()
    }
}

/// How an episode ended.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EpisodeEnd {
    /// `Done` popped the main goal.
    Done,
    /// Step H ended with the main goal still on the stack (truncated; task error added).
    Horizon,
}

/// What one intention step did.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct StepOutcome {
    /// The intention the agent chose.
    pub asked: Intention,
    /// The intention carried out. It differs from `asked` in two cases only: the uncooperative
    /// assistant answered another request, or `Do` executed π̂'s a_done, which terminates the
    /// top goal as `Done` does (then `Done`). So a trace says `asked` = what ψ chose and
    /// `intention` = what happened, whichever agent made the choice.
    pub intention: Intention,
    /// c̄_t (including the task error when the episode ends at this step).
    pub cost: f32,
    /// c̃_t = c̄_t + Φ(s_{t+1}, g_{t+1}) − Φ(s_t, g_t).
    pub shaped_cost: f32,
    /// A subgoal was popped because its `Do` budget ran out.
    pub auto_pop: bool,
    /// Set when this step ended the episode.
    pub end: Option<EpisodeEnd>,
}

/// One episode of the intention environment: the state s̄ = (s, d^s, G) plus bookkeeping.
#[derive(Clone, Debug)]
pub struct IntentionEpisode<E: ExecutionEnv> {
    /// Execution state s_t (hidden from the agent).
    pub state: E::State,
    /// Current-state description d^s_t.
    pub state_desc: E::Desc,
    /// Goal stack G_t.
    pub stack: GoalStack<E::State, E::Desc>,
    /// Main goal g₁.
    pub main_goal: E::State,
    /// Steps taken so far (t − 1).
    pub t: u32,
    /// Set once the episode has ended.
    pub end: Option<EpisodeEnd>,
    /// ā_{t−1}, what ψθ reads of its last step: the intention executed in ψθ's action space
    /// (the uncooperative assistant's substitute; `Do` even when its a^do was a_done); `None`
    /// at t = 1.
    pub prev: Option<Intention>,
    /// How many times each intention was asked.
    pub counts: [u32; Intention::COUNT],
    goal_changed: bool,
    /// A d^s π̂ has not read yet: set at t = 1, by a move and by Cur's answer.
    new_state: bool,
}

impl<E: ExecutionEnv> IntentionEpisode<E> {
    /// s̄₁ = (s₁, ρ(s₁), {(g₁, d^g₁)}).
    pub fn new(env: &E, cfg: &IntentionEnvConfig, task: &Task<E>, rng: &mut Rng) -> Self {
        IntentionEpisode {
            state: task.start,
            state_desc: env.perceive(task.start, rng),
            stack: GoalStack::new(cfg.stack_size, task.goal, task.goal_desc),
            main_goal: task.goal,
            t: 0,
            end: None,
            prev: None,
            counts: [0; Intention::COUNT],
            goal_changed: true,
            new_state: true,
        }
    }

    /// Starts a new task, reusing the stack's storage.
    pub fn reset(&mut self, env: &E, task: &Task<E>, rng: &mut Rng) {
        self.state = task.start;
        self.state_desc = env.perceive(task.start, rng);
        self.stack.reset(task.goal, task.goal_desc);
        self.main_goal = task.goal;
        self.t = 0;
        self.end = None;
        self.prev = None;
        self.counts = [0; Intention::COUNT];
        self.goal_changed = true;
        self.new_state = true;
    }

    pub fn is_over(&self) -> bool {
        self.end.is_some()
    }

    /// Legal intentions now: all five while the episode runs, except `Sub` on a full stack.
    #[inline]
    pub fn mask(&self) -> Mask {
        if self.end.is_some() {
            return Mask(0);
        }
        if self.stack.is_full() {
            Mask::ALL.without(Intention::Sub)
        } else {
            Mask::ALL
        }
    }

    /// Terminates the top goal (`Done`, or `Do` when π̂'s a^do is a_done): pops it; on the main
    /// goal the episode ends and the task error c(s_t, a_done) is returned.
    fn terminate_top(&mut self, env: &E) -> f32 {
        let mut cost = 0.0;
        if self.stack.len() == 1 {
            cost = env.task_error(self.state, self.main_goal);
            self.end = Some(EpisodeEnd::Done);
        }
        self.stack.pop();
        self.goal_changed = true;
        cost
    }

    /// Φ(s_t, g_t): task error for terminating now with the top goal; 0 after the episode.
    #[inline]
    pub fn potential(&self, env: &E) -> f32 {
        match (self.end, self.stack.top()) {
            (None, Some(top)) => env.task_error(self.state, top.goal),
            _ => 0.0,
        }
    }

    /// The input π̂ reads for this episode under `advances`; clears the goal-changed and
    /// new-state flags.
    #[inline]
    pub fn exec_input(&mut self, episode: usize, advances: BeliefAdvance) -> ExecInput<E> {
        let top = self.stack.top().expect("a running episode has a goal");
        let input = ExecInput {
            episode,
            state_desc: self.state_desc,
            goal_desc: top.desc,
            state: self.state,
            goal: top.goal,
            goal_changed: self.goal_changed,
            depth: self.stack.len(),
            replaces_last: advances == BeliefAdvance::NewState && !self.new_state,
        };
        self.goal_changed = false;
        self.new_state = false;
        input
    }

    /// One step of Ē with intention `asked`; `a_do` is π̂'s a^do (used only by `Do`): `Some`
    /// move, or `None` for a_done.
    ///
    /// Panics if the episode is over or `asked` is not legal (callers mask their choice).
    pub fn step<A: Assistant<E>>(
        &mut self,
        env: &E,
        assistant: &A,
        cfg: &IntentionEnvConfig,
        asked: Intention,
        a_do: Option<E::Action>,
        rng: &mut Rng,
    ) -> StepOutcome {
        assert!(
            self.end.is_none(),
            "step called on an episode that has ended"
        );
        assert!(
            self.mask().contains(asked),
            "intention {asked:?} is not legal here"
        );
        let phi_before = self.potential(env);
        let intention = if cfg.uncooperative && asked.is_request() {
            self.random_request(cfg.uncooperative_draw, rng)
        } else {
            asked
        };
        let costs = &cfg.costs;
        let mut cost = match asked {
            Intention::Cur => costs.cur,
            Intention::Goal => costs.goal,
            Intention::Sub => costs.sub,
            Intention::Do => costs.do_,
            Intention::Done => 0.0,
        };
        let auto_pop = self.carry_out(env, assistant, cfg, intention, a_do, &mut cost, rng);
        self.counts[asked.index()] += 1;
        self.prev = Some(match cfg.prev_intention {
            PrevIntention::Answered => intention,
            PrevIntention::Asked => asked,
        });
        self.t += 1;
        if self.end.is_none() && self.t as usize >= cfg.horizon {
            cost += env.task_error(self.state, self.main_goal);
            self.end = Some(EpisodeEnd::Horizon);
        }
        let phi_after = self.potential(env);
        let carried = match (intention, a_do) {
            (Intention::Do, None) => Intention::Done,
            _ => intention,
        };
        StepOutcome {
            asked,
            intention: carried,
            cost,
            shaped_cost: shaped_cost(cost, phi_before, phi_after),
            auto_pop,
            end: self.end,
        }
    }

    /// Carries out `intention` (what the assistant answered, or Do / Done); a termination adds
    /// its task error to `cost` (a_done's replaces Do's cost). Returns whether a subgoal's Do
    /// budget ran out (its automatic pop).
    #[allow(clippy::too_many_arguments)]
    fn carry_out<A: Assistant<E>>(
        &mut self,
        env: &E,
        assistant: &A,
        cfg: &IntentionEnvConfig,
        intention: Intention,
        a_do: Option<E::Action>,
        cost: &mut f32,
        rng: &mut Rng,
    ) -> bool {
        let mut auto_pop = false;
        match intention {
            Intention::Cur => {
                self.state_desc = assistant.describe_state(env, self.state, self.state_desc, rng);
                self.new_state = true;
                auto_pop = self.spend_budget(cfg, SubgoalSteps::Every);
            }
            Intention::Goal => {
                let top = self.stack.top().expect("running episode");
                let desc = assistant.describe_goal(env, top.goal, top.desc, rng);
                self.stack.replace_top_desc(desc);
                self.goal_changed = true;
                auto_pop = self.spend_budget(cfg, SubgoalSteps::Every);
            }
            // The uncooperative assistant's `any` draw may answer Sub on a full stack: nothing.
            Intention::Sub if self.stack.is_full() => {
                auto_pop = self.spend_budget(cfg, SubgoalSteps::Every);
            }
            Intention::Sub => {
                let g = self.stack.top().expect("running episode").goal;
                let (sub, desc) = assistant.propose_subgoal(env, self.state, g, rng);
                if sub == self.state && cfg.empty_subgoal == EmptySubgoal::Skip {
                    auto_pop = self.spend_budget(cfg, SubgoalSteps::Every);
                } else {
                    let budget = cfg.subgoal_budget(env.task_error(self.state, sub));
                    self.stack.push(sub, desc, budget);
                    self.goal_changed = true;
                }
            }
            Intention::Do => match a_do {
                Some(a) => {
                    self.state = env.transition(self.state, a, rng);
                    self.state_desc = env.perceive(self.state, rng);
                    self.new_state = true;
                    auto_pop = self.spend_budget(cfg, SubgoalSteps::Do);
                }
                // a^do = a_done: executing it costs c(s_t, a_done), the task error (on g₁ only).
                None => *cost = self.terminate_top(env),
            },
            Intention::Done => *cost += self.terminate_top(env),
        }
        auto_pop
    }

    /// One step against the top subgoal's budget, when `steps` is one that the configuration
    /// counts (Do steps always count); pops the subgoal when its budget is spent.
    fn spend_budget(&mut self, cfg: &IntentionEnvConfig, steps: SubgoalSteps) -> bool {
        if steps == SubgoalSteps::Every && cfg.subgoal_steps != SubgoalSteps::Every {
            return false;
        }
        let top = self.stack.top_mut().expect("running episode");
        if top.do_budget.is_none() {
            return false;
        }
        top.do_taken += 1;
        if top.do_budget.is_some_and(|b| top.do_taken >= b) {
            self.stack.pop();
            self.goal_changed = true;
            return true;
        }
        false
    }

    /// The uncooperative assistant's choice: a uniformly random request, legal ones only unless
    /// `draw` is `Any`.
    fn random_request(&self, draw: UncooperativeDraw, rng: &mut Rng) -> Intention {
        if self.stack.is_full() && draw == UncooperativeDraw::Legal {
            [Intention::Cur, Intention::Goal][rng.random_range(0..2)]
        } else {
            Intention::REQUESTS[rng.random_range(0..3)]
        }
    }
}
