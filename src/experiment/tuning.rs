//! What the baselines take from validation: the random baseline's budgets (learned RL's mean
//! counts) and the uncertainty agents' thresholds (the lowest mean cost on a grid).

use crate::agents::rules::Budgets;
use crate::agents::uncertainty::{Signal, ThresholdAgent};
use crate::framework::{EpisodeResult, Intention};
use crate::han::tasks::Split;
use crate::han::world::World;

use super::Variant;
use super::evaluator::{Agent, Evaluator};

/// Mean counts of Cur, Goal, Sub, Do over results (the random baseline's budgets).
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

pub(super) fn mean_cost(results: &[EpisodeResult<World>]) -> f64 {
    results.iter().map(|r| f64::from(r.total_cost)).sum::<f64>() / results.len().max(1) as f64
}

/// The uncertainty agents' thresholds: for each signal and request, the grid value of the lowest
/// mean cost over the validation splits.
pub(super) fn tune_thresholds(
    ev: &mut Evaluator,
    base: &Variant,
) -> anyhow::Result<Vec<(ThresholdAgent, f64)>> {
    let mut thresholds = Vec::new();
    for signal in [Signal::TopProb, Signal::Entropy] {
        for request in [Intention::Cur, Intention::Sub] {
            let mut best: Option<(ThresholdAgent, f64)> = None;
            for threshold in ThresholdAgent::grid(signal) {
                let agent = ThresholdAgent {
                    signal,
                    threshold,
                    request,
                };
                let mut all = Vec::new();
                for s in Split::VAL {
                    all.extend(ev.run(base, s, Agent::Policy(Box::new(agent)), false)?);
                }
                let c = mean_cost(&all);
                if best.is_none_or(|(_, b)| c < b) {
                    best = Some((agent, c));
                }
            }
            thresholds.push(best.expect("the grid is not empty"));
        }
    }
    Ok(thresholds)
}
