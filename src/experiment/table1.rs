//! Table 1 (every agent on the test splits) and Figure 2 (ψθ's requests per split and over time).

use std::path::Path;

use anyhow::Context;

use crate::agents::AgentName;
use crate::agents::learned::Decoding;
use crate::agents::rules::{RandomBudgets, RuleAgent, RuleKind};
use crate::agents::uncertainty::ThresholdAgent;
use crate::eval::{EvalRow, write_csv};
use crate::framework::{EpisodeResult, Intention};
use crate::han::tasks::Split;
use crate::han::world::World;
use crate::model::IntentionActor;

use super::evaluator::{Agent, Evaluator, RowJob};
use super::pipeline::Pipeline;
use super::report::{ShareRow, csv_text, paper_shape, paper_table};
use super::tuning::{BudgetFit, mean_budgets, tune_budgets, tune_thresholds};
use super::{Study, Variant, stamp, write_text};

/// The three trained ψθ of Table 1, with their settings.
struct Trained {
    base: Variant,
    ours: IntentionActor,
    unco: Variant,
    unco_actor: IntentionActor,
    sky: Variant,
    sky_actor: IntentionActor,
}

/// What validation gives Table 1 and Figure 2: the baselines' tuning and ψθ's own rows.
struct Validation {
    random: BudgetFit,
    thresholds: Vec<(ThresholdAgent, f64)>,
    /// learned RL per validation split (Figure 2a).
    rows: Vec<EvalRow>,
    /// learned RL's episodes on each validation split, with their steps (Figure 2b).
    results: Vec<(Split, Vec<EpisodeResult<World>>)>,
}

/// Table 1 and Figure 2.
pub fn main_experiment(p: &Pipeline, out: &Path) -> anyhow::Result<Vec<EvalRow>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let exec = p.pretrained()?;
    let t = train_all(p, &exec)?;
    let mut ev = Evaluator::new(p, &exec);
    let val = validate(&mut ev, &t)?;
    let rows = table1_rows(&mut ev, &t, &val)?;
    write_table1(p, out, &rows, &val)?;
    figure2a(out, &val.rows)?;
    let h = t.base.env(&p.preset).horizon;
    for (s, results) in &val.results {
        // UnseenEnv is the paper's Figure 2b and keeps the plain name.
        let stem = match s {
            Split::ValUnseenEnv => "figure2b_actions_over_time".to_string(),
            s => format!("figure2b_actions_over_time_{}", s.name()),
        };
        figure2b(out, &stem, *s, results, h)?;
    }
    Ok(rows)
}

fn train_all(p: &Pipeline, exec: &crate::model::ExecutionModel) -> anyhow::Result<Trained> {
    let [base, unco, sky]: [Variant; 3] = Study::Main
        .variants(&p.preset)
        .try_into()
        .map_err(|_| anyhow::anyhow!("the main experiment trains three variants"))?;
    Ok(Trained {
        ours: p.trained(exec, &base)?,
        unco_actor: p.trained(exec, &unco)?,
        sky_actor: p.trained(exec, &sky)?,
        base,
        unco,
        sky,
    })
}

/// Tuning on validation: the random baseline's X_a until its mean counts are learned RL's, the
/// uncertainty thresholds those of the lowest mean cost.
fn validate(ev: &mut Evaluator, t: &Trained) -> anyhow::Result<Validation> {
    let mut all: Vec<EpisodeResult<World>> = Vec::new();
    let mut rows = Vec::new();
    let mut results = Vec::new();
    let learned = || Ok(Agent::Learned(&t.ours, Decoding::Sample));
    let runs = ev.run_splits(&t.base, &Split::VAL, learned, true)?;
    for (s, r) in Split::VAL.into_iter().zip(runs) {
        rows.push(EvalRow::from_results(AgentName::LEARNED_RL.name(), s, &r));
        all.extend(r.iter().cloned());
        results.push((s, r));
    }
    Ok(Validation {
        random: tune_budgets(ev, &t.base, mean_budgets(&all))?,
        thresholds: tune_thresholds(ev, &t.base)?,
        rows,
        results,
    })
}

/// Every agent of Table 1 on every test split.
fn table1_rows(ev: &mut Evaluator, t: &Trained, val: &Validation) -> anyhow::Result<Vec<EvalRow>> {
    let base = &t.base;
    let mut jobs: Vec<RowJob> = Vec::new();
    for s in Split::TEST {
        for kind in RuleKind::ALL {
            jobs.push(RowJob::new(kind.name(), base, s, move || {
                Ok(Agent::Policy(Box::new(RuleAgent { kind })))
            }));
        }
        let budgets = val.random.budgets;
        jobs.push(RowJob::new(
            AgentName::RandomMatched.name(),
            base,
            s,
            move || Ok(Agent::Policy(Box::new(RandomBudgets::new(budgets)?))),
        ));
        for &(agent, _) in &val.thresholds {
            let name = ThresholdAgent::name(agent.signal, agent.request);
            jobs.push(RowJob::new(name, base, s, move || {
                Ok(Agent::Policy(Box::new(agent)))
            }));
        }
        for decoding in [Decoding::Sample, Decoding::Greedy] {
            let name = AgentName::Learned(decoding).name();
            jobs.push(RowJob::new(name, base, s, move || {
                Ok(Agent::Learned(&t.ours, decoding))
            }));
        }
        jobs.push(RowJob::new("learned_rl_uncooperative", &t.unco, s, || {
            Ok(Agent::Learned(&t.unco_actor, Decoding::Sample))
        }));
        jobs.push(RowJob::new("skyline_perfect_subgoals", &t.sky, s, || {
            Ok(Agent::Learned(&t.sky_actor, Decoding::Sample))
        }));
    }
    ev.rows(&jobs)
}

/// Table 1 long and in the paper's shape, and what the baselines were tuned to.
fn write_table1(
    p: &Pipeline,
    out: &Path,
    rows: &[EvalRow],
    val: &Validation,
) -> anyhow::Result<()> {
    write_csv(&out.join("table1_test_long.csv"), rows)?;
    write_text(&out.join("table1_test.csv"), &paper_shape(rows))?;
    let mut notes = stamp(p, "main");
    notes.push_str(&format!("\n# random_matched: {}\n", val.random.describe()));
    for (agent, cost) in &val.thresholds {
        notes.push_str(&format!(
            "# {}: threshold {} (validation mean cost {cost:.3})\n",
            ThresholdAgent::name(agent.signal, agent.request),
            agent.threshold
        ));
    }
    write_text(&out.join("table1_config.txt"), &notes)?;
    if !p.quiet {
        println!(
            "Table 1 (test success %, mean counts per episode; preset {}):",
            p.preset.name
        );
        print!("{}", paper_table(rows));
        println!(
            "preset, seed, thresholds and budgets: {}",
            out.join("table1_config.txt").display()
        );
    }
    Ok(())
}

/// The four intentions Figure 2 counts.
const FIGURE2: [Intention; 4] = [
    Intention::Cur,
    Intention::Goal,
    Intention::Sub,
    Intention::Do,
];

fn figure2_groups() -> Vec<String> {
    ["Cur", "Goal", "Sub", "Do"].map(String::from).to_vec()
}

/// Figure 2a: requests per episode on each validation split.
fn figure2a(out: &Path, rows: &[EvalRow]) -> anyhow::Result<()> {
    let series: Vec<String> = rows.iter().map(|r| r.split.clone()).collect();
    let values: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| vec![r.cur, r.goal, r.sub, r.r#do])
        .collect();
    crate::plot::grouped_bars(
        &out.join("figure2a_actions_per_split.png"),
        "learned-RL ψθ: requests per episode (validation)",
        "mean count per episode",
        &figure2_groups(),
        &series,
        &values,
        None,
    )?;
    write_csv(&out.join("figure2a_actions_per_split.csv"), rows)
}

/// The paper's name of a validation or test split (UnseenStr, UnseenObj, UnseenEnv).
fn paper_split(s: Split) -> &'static str {
    match s {
        Split::ValUnseenStr | Split::TestUnseenStr => "UnseenStr",
        Split::ValUnseenObj | Split::TestUnseenObj => "UnseenObj",
        Split::ValUnseenEnv | Split::TestUnseenEnv => "UnseenEnv",
        other => other.name(),
    }
}

/// Figure 2b: the share of live episodes asking each intention at each step on validation split
/// `split` (the paper's is UnseenEnv), up to the last step at least 5 episodes reach, as
/// `<stem>.png` and `<stem>.csv`.
fn figure2b(
    out: &Path,
    stem: &str,
    split: Split,
    results: &[EpisodeResult<World>],
    h: usize,
) -> anyhow::Result<()> {
    let mut share = vec![vec![0.0f64; h]; FIGURE2.len()];
    let mut totals = vec![0.0f64; h];
    for st in results.iter().flat_map(|e| &e.steps) {
        let t = st.t as usize;
        if t < h {
            totals[t] += 1.0;
            if let Some(k) = FIGURE2.iter().position(|&a| a == st.outcome.asked) {
                share[k][t] += 1.0;
            }
        }
    }
    let last = totals.iter().rposition(|&n| n >= 5.0).map_or(1, |t| t + 1);
    let ys: Vec<Vec<f64>> = share
        .iter()
        .map(|row| {
            (0..last)
                .map(|t| {
                    if totals[t] > 0.0 {
                        row[t] / totals[t]
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    crate::plot::lines(
        &out.join(format!("{stem}.png")),
        &format!(
            "learned-RL ψθ on val {}: intention share by step",
            paper_split(split)
        ),
        "time step t",
        "share of live episodes",
        &(1..=last).map(|t| t as f64).collect::<Vec<_>>(),
        &figure2_groups(),
        &ys,
        None,
    )?;
    let lines: Vec<ShareRow> = (0..last)
        .map(|t| ShareRow {
            t: t + 1,
            cur: ys[0][t],
            goal: ys[1][t],
            sub: ys[2][t],
            r#do: ys[3][t],
            live_episodes: totals[t],
        })
        .collect();
    write_text(&out.join(format!("{stem}.csv")), &csv_text(&lines)?)
}
