//! Table 1's two comparisons over ψθ seeds (test splits): learned RL against a random baseline
//! tuned to *that* ψθ's counts (F2: learned RL − random), and ψθ trained with the uncooperative
//! assistant against the cooperative one (F3: uncooperative − cooperative), per seed and as the
//! mean with its standard error. World, datasets, π̂ and the evaluation episodes keep the preset's
//! seed, so the seeds are compared on the same tasks.

use std::path::Path;

use anyhow::Context;

use crate::agents::AgentName;
use crate::agents::learned::Decoding;
use crate::agents::rules::RandomBudgets;
use crate::eval::{EvalRow, write_csv};
use crate::han::tasks::Split;

use super::evaluator::{Agent, Evaluator};
use super::pipeline::Pipeline;
use super::report::{FindingRow, csv_text};
use super::tuning::{mean_budgets, tune_budgets};
use super::{Variant, stamp, write_text};

/// The ψθ seeds compared (the first is the preset's: Table 1's ψθ).
pub const PSI_SEEDS: [u64; 3] = [1, 2, 3];

/// The cooperative and the uncooperative ψθ variant of one seed.
pub fn seed_variants(preset: &crate::config::Preset, seed: u64) -> [Variant; 2] {
    let coop = Variant {
        psi_seed: Some(seed),
        ..Variant::of(preset)
    };
    let unco = Variant {
        uncooperative: true,
        ..coop.clone()
    };
    [coop, unco]
}

/// Mean and standard error of the mean.
pub fn mean_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n.max(1.0);
    if xs.len() < 2 {
        return (mean, 0.0);
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Per seed: learned RL, its own tuned random baseline and the uncooperative ψθ on every test
/// split (`seeds_test_long.csv`, the agent named `<agent>@seed<S>`), the differences
/// (`seeds_findings.csv`) and each seed's tuning (`seeds_config.txt`).
pub fn seeds_experiment(p: &Pipeline, out: &Path) -> anyhow::Result<Vec<EvalRow>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let exec = p.pretrained()?;
    let mut ev = Evaluator::new(p, &exec);
    let mut rows = Vec::new();
    let mut notes = stamp(p, "seeds");
    for seed in PSI_SEEDS {
        let [coop, unco] = seed_variants(&p.preset, seed);
        let ours = p.trained(&exec, &coop)?;
        let unco_actor = p.trained(&exec, &unco)?;
        let mut val = Vec::new();
        for s in Split::VAL {
            val.extend(ev.run(&coop, s, Agent::Learned(&ours, Decoding::Sample), false)?);
        }
        let fit = tune_budgets(&mut ev, &coop, mean_budgets(&val))?;
        notes.push_str(&format!(
            "# ψθ seed {seed} random_matched: {}\n",
            fit.describe()
        ));
        for s in Split::TEST {
            let name = |a: &str| format!("{a}@seed{seed}");
            let learned = Agent::Learned(&ours, Decoding::Sample);
            rows.push(ev.row(&name(AgentName::LEARNED_RL.name()), &coop, s, learned)?);
            let random = Agent::Policy(Box::new(RandomBudgets::new(fit.budgets)?));
            rows.push(ev.row(&name(AgentName::RandomMatched.name()), &coop, s, random)?);
            let u = Agent::Learned(&unco_actor, Decoding::Sample);
            rows.push(ev.row(&name("learned_rl_uncooperative"), &unco, s, u)?);
        }
    }
    write_csv(&out.join("seeds_test_long.csv"), &rows)?;
    let findings = findings(&rows);
    write_text(&out.join("seeds_findings.csv"), &csv_text(&findings)?)?;
    write_text(&out.join("seeds_config.txt"), &notes)?;
    if !p.quiet {
        println!(
            "Table 1 over ψθ seeds {PSI_SEEDS:?} (test, percentage points; per seed, mean, s.e.):"
        );
        for f in &findings {
            println!(
                "{:<36} {:<17} {:<18} mean {:+.1} (s.e. {:.1})",
                f.finding,
                f.split,
                f.per_seed
                    .iter()
                    .map(|v| format!("{v:+.1}"))
                    .collect::<Vec<_>>()
                    .join(" "),
                f.mean,
                f.se
            );
        }
    }
    Ok(rows)
}

/// F2 and F3 per test split.
fn findings(rows: &[EvalRow]) -> Vec<FindingRow> {
    let success = |agent: &str, seed: u64, s: Split| {
        let name = format!("{agent}@seed{seed}");
        rows.iter()
            .find(|r| r.agent == name && r.split == s.name())
            .map_or(f64::NAN, |r| r.success)
    };
    let mut out = Vec::new();
    for (finding, a, b) in [
        (
            "learned_rl - random_matched",
            "learned_rl",
            "random_matched",
        ),
        (
            "uncooperative - cooperative",
            "learned_rl_uncooperative",
            "learned_rl",
        ),
    ] {
        for s in Split::TEST {
            let per_seed: Vec<f64> = PSI_SEEDS
                .iter()
                .map(|&seed| success(a, seed, s) - success(b, seed, s))
                .collect();
            let (mean, se) = mean_se(&per_seed);
            out.push(FindingRow {
                finding,
                split: s.name(),
                per_seed,
                mean,
                se,
            });
        }
    }
    out
}
