//! Table 1's two comparisons over ψθ seeds (test splits): learned RL against a random baseline
//! tuned to *that* ψθ's counts (F2: learned RL − random), and ψθ trained with the uncooperative
//! assistant against the cooperative one (F3: uncooperative − cooperative), per seed and as the
//! mean with its standard error. World, datasets, π̂ and the evaluation episodes keep the preset's
//! seed, so the seeds are compared on the same tasks.

use std::path::Path;

use anyhow::Context;

use crate::agents::AgentName;
use crate::agents::learned::Decoding;
use crate::agents::rules::{Budgets, RandomBudgets, RuleAgent, RuleKind};
use crate::eval::{EvalRow, write_csv};
use crate::han::tasks::Split;
use crate::model::{ExecutionModel, IntentionActor};

use super::evaluator::{Agent, Evaluator, RowJob};
use super::pipeline::Pipeline;
use super::report::{FindingRow, PiFindingRow, csv_text, values_text};
use super::tuning::{BudgetFit, mean_budgets, tune_budgets};
use super::{Variant, stamp, write_text};

/// The ψθ seeds compared (the first is the preset's: Table 1's ψθ).
pub const PSI_SEEDS: [u64; 3] = [1, 2, 3];

/// The π̂ seeds `experiment pi_seeds` compares (`dagger.seed`; the first is the preset's seed,
/// every other table's π̂).
pub const PI_SEEDS: [u64; 3] = [1, 2, 3];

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

/// One finding over π̂ seeds, from its values on each of [`PI_SEEDS`] (`per_pi`, in that order;
/// one per ψθ seed, or one): per π̂ seed its label, values and (mean, standard error), then
/// `all`: every value, the mean of the π̂ seeds' means and its standard error over them (the ψθ
/// seeds of one π̂ share it, so they are not independent samples of the finding).
pub(super) fn over_pi_seeds(per_pi: Vec<Vec<f64>>) -> Vec<(String, Vec<f64>, (f64, f64))> {
    let means: Vec<f64> = per_pi.iter().map(|v| mean_se(v).0).collect();
    let all: Vec<f64> = per_pi.iter().flatten().copied().collect();
    let mut out: Vec<_> = PI_SEEDS
        .iter()
        .zip(per_pi)
        .map(|(pi, values)| {
            let m = mean_se(&values);
            (pi.to_string(), values, m)
        })
        .collect();
    out.push(("all".into(), all, mean_se(&means)));
    out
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
        rows.extend(seed_rows(&mut ev, &exec, seed, None, &mut notes)?);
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

/// ψθ seed `seed`'s test rows on the evaluator's π̂: learned RL, the random baseline tuned on
/// validation to *its* counts, and the uncooperative ψθ, named `<agent>@seed<S>` (on π̂ seed
/// `pi`: `<agent>@pi<P>.seed<S>`); the tuning goes to `notes`.
fn seed_rows(
    ev: &mut Evaluator,
    exec: &ExecutionModel,
    seed: u64,
    pi: Option<u64>,
    notes: &mut String,
) -> anyhow::Result<Vec<EvalRow>> {
    let p = ev.p;
    let [coop, unco] = seed_variants(&p.preset, seed);
    let ours = p.trained(exec, &coop)?;
    let unco_actor = p.trained(exec, &unco)?;
    let label = pi.map_or(String::new(), |pi| format!("π̂ seed {pi}, "));
    // Per decoding of ψθ, the random baseline tuned on validation to that decoding's counts.
    let mut fits = Vec::new();
    for decoding in [Decoding::Sample, Decoding::Greedy] {
        let fit = tuned_random(ev, &coop, &ours, decoding)?;
        notes.push_str(&format!(
            "# {label}ψθ seed {seed} {}: {}\n",
            random_for(decoding),
            fit.describe()
        ));
        fits.push((decoding, fit.budgets));
    }
    let name = |a: &str| seed_agent(a, pi, seed);
    let ours = &ours;
    let mut jobs = Vec::new();
    for s in Split::TEST {
        for &(decoding, budgets) in &fits {
            let names = [AgentName::Learned(decoding).name(), random_for(decoding)].map(name);
            jobs.extend(versus_random(&coop, s, ours, decoding, budgets, names));
        }
        jobs.push(RowJob::new(
            name("learned_rl_uncooperative"),
            &unco,
            s,
            || Ok(Agent::Learned(&unco_actor, Decoding::Sample)),
        ));
    }
    ev.rows(&jobs)
}

/// The random baseline tuned on validation (§6) to the mean counts of ψθ (`actor`, trained in
/// `v`) under `decoding` on the validation splits.
pub(super) fn tuned_random(
    ev: &mut Evaluator,
    v: &Variant,
    actor: &IntentionActor,
    decoding: Decoding,
) -> anyhow::Result<BudgetFit> {
    let learned = || Ok(Agent::Learned(actor, decoding));
    let val = ev.run_splits(v, &Split::VAL, learned, false)?.concat();
    tune_budgets(ev, v, mean_budgets(&val))
}

/// The two test runs behind F2 on split `s`: ψθ (`actor`, trained in `v`) under `decoding`,
/// then the random baseline with X_a `budgets`, named `names` in that order.
pub(super) fn versus_random<'a>(
    v: &'a Variant,
    s: Split,
    actor: &'a IntentionActor,
    decoding: Decoding,
    budgets: Budgets,
    [ours, random]: [String; 2],
) -> [RowJob<'a>; 2] {
    [
        RowJob::new(ours, v, s, move || Ok(Agent::Learned(actor, decoding))),
        RowJob::new(random, v, s, move || {
            Ok(Agent::Policy(Box::new(RandomBudgets::new(budgets)?)))
        }),
    ]
}

/// [`seeds_experiment`] on every π̂ seed of [`PI_SEEDS`], one pipeline each (`pipes`, in that
/// order; each preset's `dagger.seed` names its π̂): the rule agents without ψθ (named
/// `<agent>@pi<P>`) and every ψθ seed's rows (`<agent>@pi<P>.seed<S>`) on the test splits
/// (`pi_seeds_test_long.csv`), Table 1's comparisons and dense state − no assistance per π̂ seed
/// and over all of them (`pi_seeds_findings.csv`), and the tunings (`pi_seeds_config.txt`).
pub fn pi_seeds_experiment(pipes: &[Pipeline], out: &Path) -> anyhow::Result<Vec<EvalRow>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let pis: Vec<u64> = pipes.iter().map(|p| p.preset.pi_seed()).collect();
    anyhow::ensure!(
        pis == PI_SEEDS,
        "pi_seeds: one pipeline per π̂ seed {PI_SEEDS:?}, got {pis:?}"
    );
    let mut rows = Vec::new();
    let mut notes = stamp(&pipes[0], "pi_seeds");
    for (p, &pi) in pipes.iter().zip(&pis) {
        let exec = p.pretrained()?;
        let mut ev = Evaluator::new(p, &exec);
        let base = Variant::of(&p.preset);
        let mut jobs = Vec::new();
        for s in Split::TEST {
            for kind in RuleKind::ALL {
                jobs.push(RowJob::new(
                    format!("{}@pi{pi}", kind.name()),
                    &base,
                    s,
                    move || Ok(Agent::Policy(Box::new(RuleAgent { kind }))),
                ));
            }
        }
        rows.extend(ev.rows(&jobs)?);
        for seed in PSI_SEEDS {
            rows.extend(seed_rows(&mut ev, &exec, seed, Some(pi), &mut notes)?);
        }
    }
    write_csv(&out.join("pi_seeds_test_long.csv"), &rows)?;
    let findings = pi_findings(&rows);
    write_text(&out.join("pi_seeds_findings.csv"), &csv_text(&findings)?)?;
    write_text(&out.join("pi_seeds_config.txt"), &notes)?;
    if !pipes[0].quiet {
        println!(
            "over π̂ seeds {PI_SEEDS:?} × ψθ seeds {PSI_SEEDS:?} (test, percentage points; \
             `all`: mean of the π̂ seeds' means, s.e. over them):"
        );
        for f in &findings {
            println!(
                "{:<32} {:<17} π̂ {:<4} {:<34} mean {:+.1} (s.e. {:.1})",
                f.finding, f.split, f.pi_seed, f.values, f.mean, f.se
            );
        }
    }
    Ok(rows)
}

/// A row's agent name for ψθ seed `seed`: `<agent>@seed<S>`, on π̂ seed `pi` `<agent>@pi<P>.seed<S>`.
fn seed_agent(agent: &str, pi: Option<u64>, seed: u64) -> String {
    match pi {
        Some(pi) => format!("{agent}@pi{pi}.seed{seed}"),
        None => format!("{agent}@seed{seed}"),
    }
}

/// The success of `agent` on split `s` (NaN when the rows lack it).
fn success(rows: &[EvalRow], agent: &str, s: Split) -> f64 {
    rows.iter()
        .find(|r| r.agent == agent && r.split == s.name())
        .map_or(f64::NAN, |r| r.success)
}

/// The random baseline tuned to ψθ's counts under `decoding` (Table 1's is sampling's).
pub(super) fn random_for(decoding: Decoding) -> &'static str {
    match decoding {
        Decoding::Sample => AgentName::RandomMatched.name(),
        Decoding::Greedy => "random_matched_greedy",
    }
}

/// Table 1's comparisons of ψθ (F2, F3), and F2 under greedy decoding (the paper does not say
/// how ψθ acts at test time): the finding and its two agents, a − b.
const PSI_FINDINGS: [(&str, &str, &str); 3] = [
    (
        "learned_rl - random_matched",
        "learned_rl",
        "random_matched",
    ),
    (
        "learned_rl_greedy - random_matched_greedy",
        "learned_rl_greedy",
        "random_matched_greedy",
    ),
    (
        "uncooperative - cooperative",
        "learned_rl_uncooperative",
        "learned_rl",
    ),
];

/// a − b per ψθ seed of [`PSI_SEEDS`] on split `s` (on π̂ seed `pi`, when given).
fn psi_differences(rows: &[EvalRow], a: &str, b: &str, pi: Option<u64>, s: Split) -> Vec<f64> {
    PSI_SEEDS
        .iter()
        .map(|&seed| {
            success(rows, &seed_agent(a, pi, seed), s) - success(rows, &seed_agent(b, pi, seed), s)
        })
        .collect()
}

/// Per test split: Table 1's comparisons of ψθ per π̂ seed (one value per ψθ seed), dense state
/// − no assistance and dense goal + state per π̂ seed (one value each), and each over all π̂
/// seeds (`all`: the mean of the π̂ seeds' means, its standard error over those means, since
/// the ψθ seeds of one π̂ are not independent of each other).
fn pi_findings(rows: &[EvalRow]) -> Vec<PiFindingRow> {
    /// What a finding compares: two ψθ agents per ψθ seed, or a rule agent's success on its π̂,
    /// less another's when given.
    enum Of {
        Psi(&'static str, &'static str),
        Rule(&'static str, Option<&'static str>),
    }
    let rule = |a: &str, pi: u64, s: Split| success(rows, &format!("{a}@pi{pi}"), s);
    let mut findings: Vec<(&str, Of)> = PSI_FINDINGS
        .iter()
        .map(|&(f, a, b)| (f, Of::Psi(a, b)))
        .collect();
    findings.push((
        "dense_state - no_assistance",
        Of::Rule("dense_state", Some("no_assistance")),
    ));
    findings.push((
        "dense_goal_and_state",
        Of::Rule("dense_goal_and_state", None),
    ));
    let values_of = |of: &Of, pi: u64, s: Split| match *of {
        Of::Psi(a, b) => psi_differences(rows, a, b, Some(pi), s),
        Of::Rule(a, b) => vec![rule(a, pi, s) - b.map_or(0.0, |b| rule(b, pi, s))],
    };
    let mut out = Vec::new();
    for (finding, of) in &findings {
        // Differences carry their sign, success rates do not.
        let difference = !matches!(of, Of::Rule(_, None));
        let list = |xs: &[f64]| values_text(xs, difference);
        for s in Split::TEST {
            let per_pi = PI_SEEDS.iter().map(|&pi| values_of(of, pi, s)).collect();
            for (pi_seed, values, (mean, se)) in over_pi_seeds(per_pi) {
                out.push(PiFindingRow {
                    finding,
                    split: s.name(),
                    pi_seed,
                    values: list(&values),
                    mean,
                    se,
                });
            }
        }
    }
    out
}

/// F2 and F3 per test split.
fn findings(rows: &[EvalRow]) -> Vec<FindingRow> {
    let mut out = Vec::new();
    for (finding, a, b) in PSI_FINDINGS {
        for s in Split::TEST {
            let per_seed = psi_differences(rows, a, b, None, s);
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
