//! ψθ trained and evaluated across one setting: L (Table 2), the request cost (Figure 3) and
//! the time limit H.

use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::agents::AgentName;
use crate::agents::learned::Decoding;
use crate::eval::{EvalRow, table, write_csv};
use crate::han::tasks::Split;
use crate::model::IntentionActor;

use super::evaluator::{Agent, Evaluator, RowJob};
use super::pipeline::Pipeline;
use super::report::{
    CostFindingRow, PaperLine, PiCostRow, SeedCountRow, SeedSummaryRow, SweepRow, csv_text,
    csv_text_named, values_text,
};
use super::seeds::{
    PI_SEEDS, PSI_SEEDS, mean_se, over_pi_seeds, random_for, tuned_random, versus_random,
};
use super::{Study, Variant, stamp, write_text};

/// Table 2: ψθ trained and evaluated with L = 1, 2, 3 (validation).
pub fn stack_experiment(p: &Pipeline, out: &Path) -> anyhow::Result<Vec<EvalRow>> {
    std::fs::create_dir_all(out)?;
    let exec = p.pretrained()?;
    let mut ev = Evaluator::new(p, &exec);
    let mut rows = Vec::new();
    let mut table2 = Vec::new();
    // Success per split (series) and L (group), with one standard error.
    let mut success = vec![Vec::new(); Split::VAL.len()];
    let mut se = vec![Vec::new(); Split::VAL.len()];
    for (x, v) in Study::Stack.sweep(&p.preset) {
        let l = x as usize;
        let actor = p.trained(&exec, &v)?;
        let mine = val_rows(&mut ev, &v, &actor, &format!("learned_rl_L{l}"))?;
        table2.push(PaperLine::of(l, &mine.iter().collect::<Vec<_>>()));
        for (k, r) in mine.iter().enumerate() {
            success[k].push(r.success);
            se[k].push(r.success_se());
        }
        rows.extend(mine);
    }
    write_text(
        &out.join("table2_val_stack_size.csv"),
        &csv_text_named("stack_size", &table2)?,
    )?;
    stack_bars(
        &out.join("table2_val_stack_size.png"),
        "Table 2: success by goal-stack size L (validation, ±1 s.e.)",
        &success,
        &se,
    )?;
    write_csv(&out.join("table2_val_stack_size_long.csv"), &rows)?;
    stack_over_seeds(p, &mut ev, &exec, &success, out)?;
    write_text(&out.join("table2_config.txt"), &stamp(p, "stack"))?;
    if !p.quiet {
        print!("{}", table(&rows));
    }
    Ok(rows)
}

/// Table 2's chart: success per validation split (series) and L (group), ±`se`.
fn stack_bars(
    path: &Path,
    title: &str,
    success: &[Vec<f64>],
    se: &[Vec<f64>],
) -> anyhow::Result<()> {
    crate::plot::grouped_bars(
        path,
        title,
        "success rate (%)",
        &["L = 1".to_string(), "L = 2".into(), "L = 3".into()],
        &Split::VAL
            .iter()
            .map(|s| s.name().to_string())
            .collect::<Vec<_>>(),
        success,
        Some(se),
    )
}

/// Table 2 over ψθ seeds: success per L and validation split for each of [`PSI_SEEDS`], their
/// mean and its standard error (`table2_val_stack_size_seeds.csv` and `.png`). `seed1` is
/// Table 2's own success per split and L, reused when its seed is [`PSI_SEEDS`]' first.
fn stack_over_seeds(
    p: &Pipeline,
    ev: &mut Evaluator,
    exec: &crate::model::ExecutionModel,
    seed1: &[Vec<f64>],
    out: &Path,
) -> anyhow::Result<()> {
    let mut lines = Vec::new();
    let mut mean = vec![Vec::new(); Split::VAL.len()];
    let mut se = vec![Vec::new(); Split::VAL.len()];
    for (i, (x, v)) in Study::Stack.sweep(&p.preset).into_iter().enumerate() {
        // Table 2's own ψθ is PSI_SEEDS[0]'s when the preset's seed is that seed.
        let reuse = p.preset.seed == PSI_SEEDS[0];
        let mut per_split: Vec<Vec<f64>> = seed1
            .iter()
            .map(|row| if reuse { vec![row[i]] } else { Vec::new() })
            .collect();
        for &seed in &PSI_SEEDS[usize::from(reuse)..] {
            let v = Variant {
                psi_seed: Some(seed),
                ..v.clone()
            };
            let actor = p.trained(exec, &v)?;
            let mine = val_rows(ev, &v, &actor, AgentName::LEARNED_RL.name())?;
            for (k, r) in mine.iter().enumerate() {
                per_split[k].push(r.success);
            }
        }
        summarise_seeds(x, per_split, &mut lines, &mut mean, &mut se);
    }
    let text = csv_text(&lines)?.replacen("x,", "stack_size,", 1);
    write_text(&out.join("table2_val_stack_size_seeds.csv"), &text)?;
    stack_bars(
        &out.join("table2_val_stack_size_seeds.png"),
        &format!(
            "Table 2, {}: mean success by L (val, ±1 s.e.)",
            psi_seeds_label()
        ),
        &mean,
        &se,
    )
}

/// The costs of Figure 3.
pub const COSTS: [f64; 6] = [0.0, 0.01, 0.05, 0.1, 0.2, 0.5];

/// The time limits of §6 ("similar patterns are observed with various time limits").
pub const HORIZONS: [usize; 3] = [10, 20, 30];

/// Figure 3's sweep.
const COST: Sweep = Sweep {
    name: "cost",
    agent: "learned_rl_cost",
    x_label: "cost of each Cur/Goal/Sub/Do",
    files: [
        "figure3a_cost_vs_success.png",
        "figure3b_cost_vs_actions.png",
        "figure3_cost.csv",
        "figure3_config.txt",
    ],
};

/// Figure 3: one cost for Cur, Goal, Sub and Do, varied (validation).
pub fn cost_experiment(p: &Pipeline, out: &Path) -> anyhow::Result<Vec<EvalRow>> {
    sweep(p, out, &COST, Study::Cost.sweep(&p.preset))
}

/// Figure 3 over ψθ seeds: ψθ trained at every cost of [`COSTS`] with each of [`PSI_SEEDS`] and
/// evaluated on validation. Writes success per cost and split for each seed with the mean over
/// seeds and its standard error (`figure3_cost_seeds.csv`), the mean counts with their standard
/// errors (`figure3_cost_seeds_actions.csv`), every evaluation row
/// (`figure3_cost_seeds_long.csv`, agents `learned_rl_cost<x>.seed<S>`) and both charts of
/// Figure 3 drawn from the means (±1 s.e. over seeds). Beside them, Table 1's F2 at every cost:
/// each ψθ against the random baseline tuned on validation to its counts (the tunings in the
/// config), on the test splits (`figure3_cost_seeds_f2.csv`, its rows in
/// `figure3_cost_seeds_f2_long.csv`, its chart `figure3c_cost_vs_f2_seeds.png`), so that
/// whether ψθ's requests beat random ones can be read where requests are scarce, as in the
/// paper's Table 1 (2.1 Cur and 1.7 Sub per episode). Not part of `all`: its twelve stages
/// beyond `cost`'s would break `all --retrain`'s hour on 2 cores.
pub fn cost_seeds_experiment(p: &Pipeline, out: &Path) -> anyhow::Result<Vec<EvalRow>> {
    Ok(cost_seeds(p, out)?.0)
}

/// What one π̂'s cost sweep over ψθ seeds measured, per cost and split, one value per ψθ seed:
/// success on validation (Figure 3) and F2 on test.
struct CostSeeds {
    success: Vec<SeedSummaryRow>,
    f2: Vec<CostFindingRow>,
}

/// [`cost_seeds_experiment`]: its validation rows, and what it measured.
fn cost_seeds(p: &Pipeline, out: &Path) -> anyhow::Result<(Vec<EvalRow>, CostSeeds)> {
    let sw = Sweep {
        files: [
            "figure3a_cost_vs_success_seeds.png",
            "figure3b_cost_vs_actions_seeds.png",
            "figure3_cost_seeds.csv",
            "figure3_cost_seeds_config.txt",
        ],
        ..COST
    };
    std::fs::create_dir_all(out)?;
    let exec = p.pretrained()?;
    let mut ev = Evaluator::new(p, &exec);
    let points = Study::Cost.sweep(&p.preset);
    let xs: Vec<f64> = points.iter().map(|(x, _)| *x).collect();
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    let mut count_lines = Vec::new();
    // Per split: the mean success over seeds at each cost, and its standard error.
    let mut success = vec![Vec::new(); Split::VAL.len()];
    let mut success_se = vec![Vec::new(); Split::VAL.len()];
    // Per request (Cur, Goal, Sub, Do): the mean over seeds of the mean over splits.
    let mut actions = vec![Vec::new(); 4];
    let mut actions_se = vec![Vec::new(); 4];
    // F2 (learned RL − random) at each cost and test split, over seeds.
    let mut f2 = Vec::new();
    let mut test_rows = Vec::new();
    let mut notes = stamp(p, "cost_seeds");
    for (x, v) in points {
        // by_seed[i][k]: ψθ seed i's row on validation split k; tests[i][k]: its and its random
        // baseline's rows on test split k.
        let mut by_seed = Vec::new();
        let mut tests = Vec::new();
        for seed in PSI_SEEDS {
            let v = Variant {
                psi_seed: Some(seed),
                ..v.clone()
            };
            let actor = p.trained(&exec, &v)?;
            let name = format!("{}{x}.seed{seed}", sw.agent);
            by_seed.push(val_rows(&mut ev, &v, &actor, &name)?);
            tests.push(against_random(&mut ev, &v, &actor, &name, &mut notes)?);
        }
        // One value per seed, of split k's row.
        let of = |k: usize, f: &dyn Fn(&EvalRow) -> f64| -> Vec<f64> {
            by_seed.iter().map(|mine| f(&mine[k])).collect()
        };
        let per_split = (0..Split::VAL.len())
            .map(|k| of(k, &|r| r.success))
            .collect();
        summarise_seeds(x, per_split, &mut lines, &mut success, &mut success_se);
        for (k, s) in Split::VAL.into_iter().enumerate() {
            let [cur, goal, sub, r#do] =
                [0, 1, 2, 3].map(|j| mean_se(&of(k, &|r| request_count(r, j))));
            count_lines.push(SeedCountRow {
                x,
                split: s.name().to_string(),
                cur: cur.0,
                cur_se: cur.1,
                goal: goal.0,
                goal_se: goal.1,
                sub: sub.0,
                sub_se: sub.1,
                r#do: r#do.0,
                do_se: r#do.1,
            });
        }
        // Figure 3b: each seed's count averaged over the splits, then over seeds.
        for (j, (a, e)) in actions.iter_mut().zip(&mut actions_se).enumerate() {
            let per_seed: Vec<f64> = by_seed.iter().map(|mine| split_mean(mine, j)).collect();
            let (m, se) = mean_se(&per_seed);
            a.push(m);
            e.push(se);
        }
        rows.extend(by_seed.into_iter().flatten());
        // F2 at this cost: per test split, learned RL − its tuned random baseline, per seed.
        for (k, s) in Split::TEST.into_iter().enumerate() {
            let of = |j: usize| -> Vec<f64> { tests.iter().map(|t| t[k][j].success).collect() };
            let (ours, random) = (of(0), of(1));
            let per_seed: Vec<f64> = ours.iter().zip(&random).map(|(a, b)| a - b).collect();
            let (mean, se) = mean_se(&per_seed);
            f2.push(CostFindingRow {
                cost: x,
                split: s.name(),
                learned_rl: mean_se(&ours).0,
                random_matched: mean_se(&random).0,
                per_seed,
                mean,
                se,
            });
        }
        test_rows.extend(tests.into_iter().flatten().flatten());
    }
    let what = format!("{}, val, mean", psi_seeds_label());
    draw_sweep(
        out,
        &sw,
        &xs,
        &what,
        (&success, &success_se),
        (&actions, Some(&actions_se)),
    )?;
    let text = csv_text(&lines)?.replacen("x,", "cost,", 1);
    write_text(&out.join(sw.files[2]), &text)?;
    let text = csv_text(&count_lines)?.replacen("x,", "cost,", 1);
    write_text(&out.join("figure3_cost_seeds_actions.csv"), &text)?;
    write_csv(&out.join("figure3_cost_seeds_long.csv"), &rows)?;
    let test_names: Vec<String> = Split::TEST.iter().map(|s| s.name().to_string()).collect();
    // The chart's series, per test split: F2's mean and standard error at each cost.
    let f2_series = |pick: fn(&CostFindingRow) -> f64| -> Vec<Vec<f64>> {
        Split::TEST
            .iter()
            .map(|s| {
                f2.iter()
                    .filter(|r| r.split == s.name())
                    .map(pick)
                    .collect()
            })
            .collect()
    };
    crate::plot::lines(
        &out.join("figure3c_cost_vs_f2_seeds.png"),
        &format!(
            "learned RL − random by cost ({}, test, mean ±1 s.e.)",
            psi_seeds_label()
        ),
        sw.x_label,
        "success difference (points)",
        &xs,
        &test_names,
        &f2_series(|r| r.mean),
        Some(&f2_series(|r| r.se)),
    )?;
    write_text(&out.join("figure3_cost_seeds_f2.csv"), &csv_text(&f2)?)?;
    write_csv(&out.join("figure3_cost_seeds_f2_long.csv"), &test_rows)?;
    write_text(&out.join(sw.files[3]), &notes)?;
    if !p.quiet {
        print!("{}", csv_text(&lines)?);
        print!("{}", csv_text(&f2)?);
    }
    let measured = CostSeeds { success: lines, f2 };
    Ok((rows, measured))
}

/// Figure 3 and F2 over π̂ seeds: [`cost_seeds_experiment`] on each π̂ of [`PI_SEEDS`] (`runs`:
/// its pipeline and the folder its own files go to, in that order), then, per cost and split,
/// success on validation and F2 on test per π̂ seed (one value per ψθ seed) and over `all` of
/// them (every value; the mean of the π̂ seeds' means and its standard error over them, as in
/// `pi_seeds_findings.csv`, since the ψθ seeds of one π̂ are not independent of each other):
/// `figure3_cost_pi_seeds.csv`, and both charts drawn from the `all` rows
/// (`figure3a_cost_vs_success_pi_seeds.png`, `figure3c_cost_vs_f2_pi_seeds.png`).
pub fn cost_pi_seeds_experiment(runs: &[(&Pipeline, PathBuf)], out: &Path) -> anyhow::Result<()> {
    let pis: Vec<u64> = runs.iter().map(|(p, _)| p.preset.pi_seed()).collect();
    anyhow::ensure!(
        pis == PI_SEEDS,
        "cost_pi_seeds: one pipeline per π̂ seed {PI_SEEDS:?}, got {pis:?}"
    );
    let mut measured = Vec::new();
    for (p, dir) in runs {
        measured.push(cost_seeds(p, dir)?.1);
    }
    std::fs::create_dir_all(out)?;
    let first = runs[0].0;
    let xs: Vec<f64> = Study::Cost
        .sweep(&first.preset)
        .iter()
        .map(|(x, _)| *x)
        .collect();
    // Each π̂'s points per finding, in its sweep's (cost, split) order, the same for every π̂.
    let success: Vec<Vec<Point>> = measured
        .iter()
        .map(|m| {
            m.success
                .iter()
                .map(|r| (r.x, r.split.as_str(), &r.per_seed[..]))
                .collect()
        })
        .collect();
    let f2: Vec<Vec<Point>> = measured
        .iter()
        .map(|m| {
            m.f2.iter()
                .map(|r| (r.cost, r.split, &r.per_seed[..]))
                .collect()
        })
        .collect();
    let mut lines = Vec::new();
    let success = over_pi_points(SUCCESS, &success, &Split::VAL, &mut lines)?;
    let f2 = over_pi_points(F2, &f2, &Split::TEST, &mut lines)?;
    // Plotters' fonts set π̂'s hat beside the π: "exec." (execution policy) instead. The
    // standard error is over the π̂ seeds' means.
    let label = format!(
        "{} exec. × {} ψθ seeds, ±1 s.e.",
        PI_SEEDS.len(),
        PSI_SEEDS.len()
    );
    let charts = [
        (
            "figure3a_cost_vs_success_pi_seeds.png",
            format!("Effect of cost on success (val, {label})"),
            "success rate (%)",
            &Split::VAL,
            &success,
        ),
        (
            "figure3c_cost_vs_f2_pi_seeds.png",
            format!("learned RL − random by cost (test, {label})"),
            "success difference (points)",
            &Split::TEST,
            &f2,
        ),
    ];
    for (file, title, y_label, splits, (means, ses)) in charts {
        let names: Vec<String> = splits.iter().map(|s| s.name().to_string()).collect();
        let (x_label, path) = (COST.x_label, out.join(file));
        crate::plot::lines(
            &path,
            &title,
            x_label,
            y_label,
            &xs,
            &names,
            means,
            Some(ses),
        )?;
    }
    let text = csv_text(&lines)?;
    write_text(&out.join("figure3_cost_pi_seeds.csv"), &text)?;
    // The preset (π̂ seed 1's), and where each π̂ seed's sweep, its tunings included, is
    // (relative to `out`, so that the file does not depend on where it was written).
    let mut notes = stamp(first, "cost_pi_seeds");
    for ((p, dir), pi) in runs.iter().zip(PI_SEEDS) {
        let stage = p.pretrain_dir()?.path;
        let stage = stage.file_name().unwrap_or_default().to_string_lossy();
        let config = dir.join("figure3_cost_seeds_config.txt");
        let config = config.strip_prefix(out).unwrap_or(&config);
        notes.push_str(&format!(
            "# π̂ seed {pi} (π̂ stage {stage}): {}\n",
            config.display()
        ));
    }
    write_text(&out.join("figure3_cost_pi_seeds_config.txt"), &notes)?;
    if !first.quiet {
        print!("{text}");
    }
    Ok(())
}

/// The findings of `figure3_cost_pi_seeds.csv`: success (validation) and F2 (test).
const SUCCESS: &str = "success";
const F2: &str = "learned_rl - random_matched";

/// A chart's series: per split, one value per cost.
type Series = Vec<Vec<f64>>;

/// One point of a π̂ seed's sweep: cost, split, and the finding's value per ψθ seed.
type Point<'a> = (f64, &'a str, &'a [f64]);

/// `finding` over π̂ seeds: `per_pi[p]` holds π̂ seed p's points, all in the same order. Adds
/// [`over_pi_seeds`]' lines for every point to `lines`, and returns the `all` means and their
/// standard errors per split of `splits`, at each cost (a chart's series).
fn over_pi_points(
    finding: &'static str,
    per_pi: &[Vec<Point>],
    splits: &[Split],
    lines: &mut Vec<PiCostRow>,
) -> anyhow::Result<(Series, Series)> {
    let mut means = vec![Vec::new(); splits.len()];
    let mut ses = vec![Vec::new(); splits.len()];
    for (i, &(cost, split, _)) in per_pi[0].iter().enumerate() {
        anyhow::ensure!(
            per_pi
                .iter()
                .all(|p| p.get(i).is_some_and(|q| (q.0, q.1) == (cost, split))),
            "cost_pi_seeds: the π̂ seeds' {finding} rows differ at cost {cost} on {split}"
        );
        let k = splits.iter().position(|s| s.name() == split);
        let k = k.with_context(|| format!("cost_pi_seeds: {split} is not a split of {finding}"))?;
        let summary = over_pi_seeds(per_pi.iter().map(|p| p[i].2.to_vec()).collect());
        // Its last line is over `all` π̂ seeds: the chart's point.
        if let Some(&(_, _, (mean, se))) = summary.last() {
            means[k].push(mean);
            ses[k].push(se);
        }
        for (pi_seed, values, (mean, se)) in summary {
            lines.push(PiCostRow {
                finding,
                cost,
                split: splits[k].name(),
                pi_seed,
                values: values_text(&values, finding != SUCCESS),
                mean,
                se,
            });
        }
    }
    Ok((means, ses))
}

/// F2 of one ψθ (`actor`, trained in `v`, its rows named `name`): the random baseline tuned on
/// validation to its counts (the tuning goes to `notes`), then both on every test split, in
/// [`Split::TEST`]'s order: per split ψθ's row and the baseline's (named `random_matched` for
/// `learned_rl` in `name`).
fn against_random(
    ev: &mut Evaluator,
    v: &Variant,
    actor: &IntentionActor,
    name: &str,
    notes: &mut String,
) -> anyhow::Result<Vec<[EvalRow; 2]>> {
    let fit = tuned_random(ev, v, actor, Decoding::Sample)?;
    let random = name.replacen(
        AgentName::Learned(Decoding::Sample).name(),
        random_for(Decoding::Sample),
        1,
    );
    notes.push_str(&format!("# {random}: {}\n", fit.describe()));
    let jobs: Vec<RowJob> = Split::TEST
        .into_iter()
        .flat_map(|s| {
            let names = [name.to_string(), random.clone()];
            versus_random(v, s, actor, Decoding::Sample, fit.budgets, names)
        })
        .collect();
    let mut rows = ev.rows(&jobs)?.into_iter();
    Ok(std::iter::from_fn(|| Some([rows.next()?, rows.next()?])).collect())
}

/// Cur, Goal, Sub or Do (j = 0..4) of a row: the order of Figure 3b's series.
fn request_count(r: &EvalRow, j: usize) -> f64 {
    [r.cur, r.goal, r.sub, r.r#do][j]
}

/// Request j's mean count over one ψθ's rows (its validation splits): a point of Figure 3b.
fn split_mean(rows: &[EvalRow], j: usize) -> f64 {
    rows.iter().map(|r| request_count(r, j)).sum::<f64>() / rows.len() as f64
}

/// ψθ (`actor`, trained in `v`) sampled on every validation split, in [`Split::VAL`]'s order,
/// its rows named `name`.
fn val_rows(
    ev: &mut Evaluator,
    v: &Variant,
    actor: &IntentionActor,
    name: &str,
) -> anyhow::Result<Vec<EvalRow>> {
    let jobs: Vec<RowJob> = Split::VAL
        .into_iter()
        .map(|s| RowJob::new(name, v, s, || Ok(Agent::Learned(actor, Decoding::Sample))))
        .collect();
    ev.rows(&jobs)
}

/// One x of a sweep over ψθ seeds: `per_split[k]` holds validation split k's success, one per
/// seed. Adds a CSV line per split and pushes the mean and its standard error onto `mean[k]` and
/// `se[k]` (the chart's series).
fn summarise_seeds(
    x: f64,
    per_split: Vec<Vec<f64>>,
    lines: &mut Vec<SeedSummaryRow>,
    mean: &mut [Vec<f64>],
    se: &mut [Vec<f64>],
) {
    for (k, (s, per_seed)) in Split::VAL.into_iter().zip(per_split).enumerate() {
        let (m, e) = mean_se(&per_seed);
        mean[k].push(m);
        se[k].push(e);
        lines.push(SeedSummaryRow {
            x,
            split: s.name().to_string(),
            per_seed,
            mean: m,
            se: e,
        });
    }
}

/// "ψθ seeds 1–3", as the charts over seeds name them.
fn psi_seeds_label() -> String {
    format!(
        "ψθ seeds {}–{}",
        PSI_SEEDS[0],
        PSI_SEEDS[PSI_SEEDS.len() - 1]
    )
}

/// The time-limit sweep of §6: H ∈ {10, 20, 30} at the preset's costs (validation).
pub fn horizon_experiment(p: &Pipeline, out: &Path) -> anyhow::Result<Vec<EvalRow>> {
    sweep(
        p,
        out,
        &Sweep {
            name: "horizon",
            agent: "learned_rl_horizon",
            x_label: "time limit H",
            files: [
                "figure3c_horizon_vs_success.png",
                "figure3d_horizon_vs_actions.png",
                "figure3_horizon.csv",
                "figure3_horizon_config.txt",
            ],
        },
        Study::Horizon.sweep(&p.preset),
    )
}

/// What a one-parameter sweep writes.
struct Sweep {
    name: &'static str,
    /// Row name prefix (the x value is appended).
    agent: &'static str,
    x_label: &'static str,
    /// Success chart, counts chart, CSV, config stamp.
    files: [&'static str; 4],
}

/// Trains and evaluates ψθ at every `x` (on validation) and draws success and mean counts
/// against it.
fn sweep(
    p: &Pipeline,
    out: &Path,
    sw: &Sweep,
    points: Vec<(f64, Variant)>,
) -> anyhow::Result<Vec<EvalRow>> {
    std::fs::create_dir_all(out)?;
    let exec = p.pretrained()?;
    let mut ev = Evaluator::new(p, &exec);
    let mut rows = Vec::new();
    let mut success = vec![Vec::new(); 3];
    let mut success_se = vec![Vec::new(); 3];
    let mut actions = vec![Vec::new(); 4];
    let mut lines = Vec::new();
    let xs: Vec<f64> = points.iter().map(|(x, _)| *x).collect();
    for (x, v) in points {
        let actor = p.trained(&exec, &v)?;
        let mine = val_rows(&mut ev, &v, &actor, &format!("{}{x}", sw.agent))?;
        for (k, row) in mine.iter().enumerate() {
            success[k].push(row.success);
            success_se[k].push(row.success_se());
            lines.push(SweepRow {
                x,
                split: row.split.clone(),
                success: row.success,
                cur: row.cur,
                goal: row.goal,
                sub: row.sub,
                r#do: row.r#do,
            });
        }
        for (j, a) in actions.iter_mut().enumerate() {
            a.push(split_mean(&mine, j));
        }
        rows.extend(mine);
    }
    draw_sweep(
        out,
        sw,
        &xs,
        "validation",
        (&success, &success_se),
        (&actions, None),
    )?;
    let csv = csv_text_named(sw.name, &lines)?;
    write_text(&out.join(sw.files[2]), &csv)?;
    write_text(&out.join(sw.files[3]), &stamp(p, sw.name))?;
    if !p.quiet {
        print!("{csv}");
    }
    Ok(rows)
}

/// A sweep's two charts: success per split and mean counts against x, each with ±1 standard
/// error where given; `what` names the data in both titles ("validation").
fn draw_sweep(
    out: &Path,
    sw: &Sweep,
    xs: &[f64],
    what: &str,
    (success, success_se): (&[Vec<f64>], &[Vec<f64>]),
    (actions, actions_se): (&[Vec<f64>], Option<&[Vec<f64>]>),
) -> anyhow::Result<()> {
    let split_names: Vec<String> = Split::VAL.iter().map(|s| s.name().to_string()).collect();
    crate::plot::lines(
        &out.join(sw.files[0]),
        &format!("Effect of {} on success ({what}, ±1 s.e.)", sw.name),
        sw.x_label,
        "success rate (%)",
        xs,
        &split_names,
        success,
        Some(success_se),
    )?;
    let bars = if actions_se.is_some() {
        ", ±1 s.e."
    } else {
        ""
    };
    crate::plot::lines(
        &out.join(sw.files[1]),
        &format!("Effect of {} on actions ({what}{bars})", sw.name),
        sw.x_label,
        "mean count per episode",
        xs,
        &["Cur", "Goal", "Sub", "Do"].map(String::from),
        actions,
        actions_se,
    )
}
