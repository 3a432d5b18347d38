//! What the baselines take from validation: the random baseline's budgets X_a (tuned until its
//! realised mean counts equal learned RL's) and the uncertainty agents' thresholds (the lowest
//! mean cost on a grid).

use crate::agents::rules::{Budgets, RandomBudgets};
use crate::agents::uncertainty::{Signal, ThresholdAgent};
use crate::framework::{EpisodeResult, Intention};
use crate::han::tasks::Split;
use crate::han::world::World;

use super::Variant;
use super::evaluator::{Agent, Evaluator};

/// Mean counts of Cur, Goal, Sub, Do per episode over results.
pub fn mean_budgets(results: &[EpisodeResult<World>]) -> Budgets {
    let n = results.len().max(1) as f32;
    let m = |i: Intention| {
        results
            .iter()
            .map(|r| r.counts[i.index()] as f32)
            .sum::<f32>()
            / n
    };
    Budgets {
        cur: m(Intention::Cur),
        goal: m(Intention::Goal),
        sub: m(Intention::Sub),
        r#do: m(Intention::Do),
    }
}

/// How closely the random baseline's realised mean counts must match their targets on
/// validation: 2 %, so that the test splits (other tasks, same agent) stay within 5 %.
pub const BUDGET_TOLERANCE: f32 = 0.02;
/// Tuning rounds at most per phase (each runs the random baseline on every validation split).
pub const BUDGET_ROUNDS: usize = 12;
/// A phase stops after this many rounds without a smaller worst miss.
const STALL_ROUNDS: usize = 3;

/// The random baseline's X_a as tuned on validation (§6: "X_a is a constant tuned on the
/// validation set so that the policy has the same average count of each action as the learned-RL
/// policy").
#[derive(Clone, Debug)]
pub struct BudgetFit {
    /// Learned RL's mean counts on validation; Goal at least 1, since the baseline always asks
    /// Goal first.
    pub target: Budgets,
    /// The counts the last phase aimed at: [`BudgetFit::target`], or its Cur, Sub and Do scaled
    /// by one factor where the horizon leaves no room for all of them.
    pub aimed: Budgets,
    /// The tuned X_a.
    pub budgets: Budgets,
    /// The baseline's mean counts on validation with [`BudgetFit::budgets`].
    pub realised: Budgets,
    /// Rounds run, both phases.
    pub rounds: usize,
    /// The largest relative miss of a realised count against [`BudgetFit::target`].
    pub worst_miss: f32,
}

impl BudgetFit {
    /// One line for a table's `*_config.txt`.
    pub fn describe(&self) -> String {
        let f = |b: &Budgets| {
            format!(
                "Cur {:.3} Goal {:.3} Sub {:.3} Do {:.3}",
                b.cur, b.goal, b.sub, b.r#do
            )
        };
        format!(
            "target (learned_rl on validation, Goal ≥ 1) {}; aimed at {}; X_a {}; realised on \
             validation {}; {} rounds; largest miss {:.1} %",
            f(&self.target),
            f(&self.aimed),
            f(&self.budgets),
            f(&self.realised),
            self.rounds,
            100.0 * self.worst_miss
        )
    }
}

fn as_array(b: &Budgets) -> [f32; 4] {
    [b.cur, b.goal, b.sub, b.r#do]
}

fn from_array(a: [f32; 4]) -> Budgets {
    Budgets {
        cur: a[0],
        goal: a[1],
        sub: a[2],
        r#do: a[3],
    }
}

/// Relative miss of `realised` against `target`, with a floor of 0.1 counts per episode on the
/// denominator so that a near-zero target is not held to a relative 2 %.
fn miss(realised: f32, target: f32) -> f32 {
    (realised - target).abs() / target.max(0.1)
}

fn worst_miss(r: &[f32; 4], target: &[f32; 4]) -> f32 {
    (0..4).map(|k| miss(r[k], target[k])).fold(0.0, f32::max)
}

/// Tunes X_a per intention on the validation splits until every realised mean count of the
/// random baseline is within `BUDGET_TOLERANCE` of `learned`'s (learned RL's means on
/// validation; Goal's target at least 1, since Goal always comes first).
///
/// Phase 1 aims at the targets themselves. Where they do not fit in the horizon (learned RL's
/// episodes run to H, and the forced first Goal takes a step that ψθ spends otherwise), no X_a
/// reaches them all and phase 1 stalls; phase 2 then aims at Cur, Sub and Do scaled by one
/// factor, the share of their sum that phase 1's closest round realised, so that the shortfall is
/// spread evenly instead of falling on one intention. The round closest to the targets is kept.
pub fn tune_budgets(
    ev: &mut Evaluator,
    base: &Variant,
    learned: Budgets,
) -> anyhow::Result<BudgetFit> {
    let mut target = as_array(&learned);
    target[1] = target[1].max(1.0);
    let mut rounds = 0;
    let (mut x, mut r) = fit(ev, base, target, target, &mut rounds)?;
    let mut aimed = target;
    if worst_miss(&r, &target) > BUDGET_TOLERANCE {
        let moved = [0, 2, 3];
        let share = moved.iter().map(|&k| r[k]).sum::<f32>()
            / moved.iter().map(|&k| target[k]).sum::<f32>().max(1e-6);
        if share < 1.0 {
            for k in moved {
                aimed[k] = target[k] * share;
            }
            let (x2, r2) = fit(ev, base, aimed, x, &mut rounds)?;
            if worst_miss(&r2, &target) < worst_miss(&r, &target) {
                (x, r) = (x2, r2);
            }
        }
    }
    Ok(BudgetFit {
        target: from_array(target),
        aimed: from_array(aimed),
        budgets: from_array(x),
        realised: from_array(r),
        rounds,
        worst_miss: worst_miss(&r, &target),
    })
}

/// One phase of [`tune_budgets`]: from `x`, rounds that run the baseline on every validation
/// split and move each X_a whose count misses `aim` by a safeguarded secant step (the ratio step
/// X_a · aim / realised, kept inside the bracket of X_a values seen below and above the aim, else
/// the bracket's midpoint). The count of a grows with X_a (it is at most ⌊X_a⌋ + 1 per episode);
/// the four interact through the horizon. Returns the closest round's X_a and counts.
fn fit(
    ev: &mut Evaluator,
    base: &Variant,
    aim: [f32; 4],
    mut x: [f32; 4],
    rounds: &mut usize,
) -> anyhow::Result<([f32; 4], [f32; 4])> {
    let h = base.horizon as f32;
    let mut lo = [0.0f32; 4];
    let mut hi = [h; 4];
    let mut best: Option<(f32, [f32; 4], [f32; 4])> = None;
    let mut stalled = 0;
    for _ in 0..BUDGET_ROUNDS {
        *rounds += 1;
        let random = || Ok(Agent::Policy(Box::new(RandomBudgets::new(from_array(x))?)));
        let all = ev.run_splits(base, &Split::VAL, random, false)?.concat();
        let r = as_array(&mean_budgets(&all));
        let worst = worst_miss(&r, &aim);
        if !ev.p.quiet {
            eprintln!(
                "random_matched tuning, round {rounds}: X_a {x:.3?} → realised {r:.3?} (aim {aim:.3?})"
            );
        }
        if best.is_none_or(|(w, _, _)| worst < w) {
            best = Some((worst, x, r));
            stalled = 0;
        } else {
            stalled += 1;
        }
        if worst <= BUDGET_TOLERANCE || stalled >= STALL_ROUNDS {
            break;
        }
        for k in 0..4 {
            if miss(r[k], aim[k]) <= BUDGET_TOLERANCE {
                continue;
            }
            if r[k] < aim[k] {
                lo[k] = lo[k].max(x[k]);
            } else {
                hi[k] = hi[k].min(x[k]);
            }
            if lo[k] >= hi[k] {
                // Another X_b moved the root out of the bracket: search the whole range again.
                (lo[k], hi[k]) = (0.0, h);
            }
            let secant = if r[k] > 0.0 {
                x[k] * aim[k] / r[k]
            } else {
                (2.0 * x[k]).max(1.0)
            };
            x[k] = if secant > lo[k] && secant < hi[k] {
                secant
            } else {
                0.5 * (lo[k] + hi[k])
            };
        }
    }
    let (_, x, r) = best.expect("at least one round runs");
    Ok((x, r))
}

pub(super) fn mean_cost(results: &[EpisodeResult<World>]) -> f64 {
    results.iter().map(|r| f64::from(r.total_cost)).sum::<f64>() / results.len().max(1) as f64
}

/// The uncertainty agents' thresholds: for each signal and request, the grid value of the lowest
/// mean cost over the validation splits.
pub(super) fn tune_thresholds(
    ev: &mut Evaluator,
    base: &Variant,
) -> anyhow::Result<Vec<(ThresholdAgent, f64)>> {
    // Every (signal, request) grid point on every validation split, side by side.
    let mut points = Vec::new();
    for signal in [Signal::TopProb, Signal::Entropy] {
        for request in [Intention::Cur, Intention::Sub] {
            for threshold in ThresholdAgent::grid(signal) {
                points.push(ThresholdAgent {
                    signal,
                    threshold,
                    request,
                });
            }
        }
    }
    let n = Split::VAL.len();
    let runs = ev.par_map(points.len() * n, |ev, i| {
        let agent = points[i / n];
        ev.run(
            base,
            Split::VAL[i % n],
            Agent::Policy(Box::new(agent)),
            false,
        )
    })?;
    let scored: Vec<(ThresholdAgent, f64)> = points
        .into_iter()
        .zip(
            runs.chunks(n)
                .map(|per_split| mean_cost(&per_split.concat())),
        )
        .collect();
    // Per (signal, request), the lowest mean cost; the first grid value on a tie.
    let thresholds = scored
        .chunk_by(|a, b| (a.0.signal, a.0.request) == (b.0.signal, b.0.request))
        .map(|group| {
            *group
                .iter()
                .reduce(|best, c| if c.1 < best.1 { c } else { best })
                .expect("the grid is not empty")
        })
        .collect();
    Ok(thresholds)
}
