//! The rule-based intention policies of Table 1. With every one of them, `Done` is called when
//! π̂'s most probable action is a_done (the "when to call Done is decided by π̂" rule).

use rand::Rng as _;
use serde::{Deserialize, Serialize};

use crate::framework::{Intention, IntentionObs, IntentionPolicy, Rng};

/// Which rule.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RuleKind {
    /// Always `Do` until π̂ stops.
    NoAssistance,
    /// `Goal`, then always `Do` until π̂ stops.
    DenseGoal,
    /// Always `Cur` then `Do` until π̂ stops.
    DenseState,
    /// `Goal`, then always `Cur` then `Do` until π̂ stops.
    DenseGoalAndState,
}

impl RuleKind {
    pub const ALL: [RuleKind; 4] = [
        RuleKind::NoAssistance,
        RuleKind::DenseGoal,
        RuleKind::DenseState,
        RuleKind::DenseGoalAndState,
    ];

    pub fn name(self) -> &'static str {
        match self {
            RuleKind::NoAssistance => "no_assistance",
            RuleKind::DenseGoal => "dense_goal",
            RuleKind::DenseState => "dense_state",
            RuleKind::DenseGoalAndState => "dense_goal_and_state",
        }
    }
}

/// A deterministic rule-based ψ.
#[derive(Copy, Clone, Debug)]
pub struct RuleAgent {
    pub kind: RuleKind,
}

/// `Do`, or `Done` when π̂ stops (or has no move).
#[inline]
fn move_or_stop(o: &IntentionObs) -> Intention {
    if o.wants_stop || !o.mask.contains(Intention::Do) {
        Intention::Done
    } else {
        Intention::Do
    }
}

impl IntentionPolicy for RuleAgent {
    fn reset(&mut self, _n: usize, _rng: &mut Rng) {}

    fn act(&mut self, obs: &[IntentionObs], _rng: &mut Rng, out: &mut [Intention]) {
        for (o, a) in obs.iter().zip(out.iter_mut()) {
            let goal_first = matches!(self.kind, RuleKind::DenseGoal | RuleKind::DenseGoalAndState);
            let cur_each = matches!(
                self.kind,
                RuleKind::DenseState | RuleKind::DenseGoalAndState
            );
            *a = if goal_first && o.t == 0 {
                Intention::Goal
            } else if cur_each && o.prev != Some(Intention::Cur) {
                Intention::Cur
            } else {
                move_or_stop(o)
            };
        }
    }

    fn identity(&self) -> Option<String> {
        Some(format!("rule {:?}", self.kind))
    }
}

/// Mean counts X_a per episode that the random baseline matches (§6 "Settings").
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Budgets {
    pub cur: f32,
    pub goal: f32,
    pub sub: f32,
    pub r#do: f32,
}

impl Budgets {
    /// Table 1's learned-RL row: Cur 2.0, Goal 1.0, Sub 1.7, Do 11.3.
    pub const PAPER: Budgets = Budgets {
        cur: 2.0,
        goal: 1.0,
        sub: 1.7,
        r#do: 11.3,
    };
}

/// The random baseline (§6): `Goal` first, always ("first takes the Goal action"; that Goal
/// counts against the Goal budget), then at most ⌊X_a⌋ + Bernoulli(X_a − ⌊X_a⌋) intentions of
/// each type a, and never more `Done` than `Sub` while the `Sub` budget lasts. Otherwise it picks
/// uniformly among the intentions with budget left; `Done` comes when π̂ stops (and the rule
/// allows it) or when every budget is spent. X_a is tuned on validation so that the realised
/// mean counts equal learned RL's ([`crate::experiment::tune_budgets`]).
#[derive(Clone, Debug)]
pub struct RandomBudgets {
    pub budgets: Budgets,
    /// Remaining [cur, goal, sub, do] per episode.
    left: Vec<[u32; 4]>,
    /// Terminations per episode: Done, and Do while π̂ wants to stop (which carries out a_done).
    ends: Vec<u32>,
}

impl RandomBudgets {
    pub fn new(budgets: Budgets) -> Result<Self, crate::framework::InvalidValue> {
        for (n, v) in [
            ("cur", budgets.cur),
            ("goal", budgets.goal),
            ("sub", budgets.sub),
            ("do", budgets.r#do),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(crate::framework::InvalidValue::new(
                    format!("random_budgets.{n}"),
                    v,
                    "a count ≥ 0",
                ));
            }
        }
        Ok(RandomBudgets {
            budgets,
            left: Vec::new(),
            ends: Vec::new(),
        })
    }
}

fn draw(x: f32, rng: &mut Rng) -> u32 {
    let f = x.floor();
    f as u32 + u32::from(rng.random::<f32>() < x - f)
}

impl IntentionPolicy for RandomBudgets {
    fn reset(&mut self, n: usize, rng: &mut Rng) {
        let b = self.budgets;
        self.left = (0..n)
            .map(|_| {
                [
                    draw(b.cur, rng),
                    draw(b.goal, rng),
                    draw(b.sub, rng),
                    draw(b.r#do, rng),
                ]
            })
            .collect();
        self.ends = vec![0; n];
    }

    fn act(&mut self, obs: &[IntentionObs], rng: &mut Rng, out: &mut [Intention]) {
        for (o, a) in obs.iter().zip(out.iter_mut()) {
            let left = &mut self.left[o.episode];
            let ends = &mut self.ends[o.episode];
            let subs = o.counts[Intention::Sub.index()];
            // "cannot take more Done actions than Sub actions unless its Sub budget is
            // exhausted", Done standing for every termination.
            let done_allowed = *ends < subs || left[2] == 0;
            let choice = if o.t == 0 && o.mask.contains(Intention::Goal) {
                Intention::Goal
            } else if o.wants_stop && done_allowed {
                // π̂ decides when to stop (Table 1: "when to call Done is decided by π̂"). It is
                // carried out by Do (which executes a_done) while the Do budget lasts, as ψθ
                // does, so that both count π̂'s stops alike; then by Done.
                if left[3] > 0 && o.mask.contains(Intention::Do) {
                    Intention::Do
                } else {
                    Intention::Done
                }
            } else {
                // While π̂ wants to stop, Do carries out a_done: a termination like Done, so the
                // Done ≤ Sub rule ("to prevent early termination") rules it out too.
                let do_ok = !o.wants_stop;
                let mut avail = [Intention::Cur; 4];
                let mut n = 0;
                for (k, it) in [
                    Intention::Cur,
                    Intention::Goal,
                    Intention::Sub,
                    Intention::Do,
                ]
                .into_iter()
                .enumerate()
                {
                    if left[k] > 0 && o.mask.contains(it) && (it != Intention::Do || do_ok) {
                        avail[n] = it;
                        n += 1;
                    }
                }
                if n > 0 {
                    avail[rng.random_range(0..n)]
                } else if done_allowed || !o.mask.contains(Intention::Do) {
                    Intention::Done
                } else {
                    Intention::Do
                }
            };
            let k = match choice {
                Intention::Cur => Some(0),
                Intention::Goal => Some(1),
                Intention::Sub => Some(2),
                Intention::Do => Some(3),
                Intention::Done => None,
            };
            if let Some(k) = k {
                left[k] = left[k].saturating_sub(1);
            }
            if choice == Intention::Done || (choice == Intention::Do && o.wants_stop) {
                *ends += 1;
            }
            *a = choice;
        }
    }

    fn identity(&self) -> Option<String> {
        let b = self.budgets;
        let bits = [b.cur, b.goal, b.sub, b.r#do].map(f32::to_bits);
        Some(format!("random_budgets {bits:?}"))
    }
}

/// ψ with its first intention fixed: at t = 1 it carries out `first` where that is legal,
/// whatever `inner` chose (`hari eval --first-intention`; e.g. what Goal at t = 1, the paper's
/// Figure 2b, is worth to a ψθ that never asks it). `inner` still acts on that step, so its
/// recurrent state and its draws advance as they would; from t = 2 on it reads the forced
/// intention as ā_{t−1}.
pub struct FirstIntention<P> {
    pub inner: P,
    pub first: Intention,
}

impl<P: IntentionPolicy> IntentionPolicy for FirstIntention<P> {
    fn reset(&mut self, n: usize, rng: &mut Rng) {
        self.inner.reset(n, rng);
    }

    fn act(&mut self, obs: &[IntentionObs], rng: &mut Rng, out: &mut [Intention]) {
        self.inner.act(obs, rng, out);
        for (o, a) in obs.iter().zip(out.iter_mut()) {
            if o.t == 0 && o.mask.contains(self.first) {
                *a = self.first;
            }
        }
    }
    fn identity(&self) -> Option<String> {
        let inner = self.inner.identity()?;
        Some(format!("first {:?}, then {inner}", self.first))
    }
}
