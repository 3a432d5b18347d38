//! ψθ trained and evaluated across one setting: L (Table 2), the request cost (Figure 3) and
//! the time limit H.

use std::path::Path;

use crate::agents::AgentName;
use crate::agents::learned::Decoding;
use crate::eval::{EvalRow, table, write_csv};
use crate::han::tasks::Split;

use super::evaluator::{Agent, Evaluator};
use super::pipeline::Pipeline;
use super::report::{PaperLine, SeedCountRow, SeedSummaryRow, SweepRow, csv_text, csv_text_named};
use super::seeds::{PSI_SEEDS, mean_se};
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
        let mut mine = Vec::new();
        for s in Split::VAL {
            mine.push(ev.row(
                &format!("learned_rl_L{l}"),
                &v,
                s,
                Agent::Learned(&actor, Decoding::Sample),
            )?);
        }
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
            for (k, s) in Split::VAL.into_iter().enumerate() {
                let r = ev.row(
                    AgentName::LEARNED_RL.name(),
                    &v,
                    s,
                    Agent::Learned(&actor, Decoding::Sample),
                )?;
                per_split[k].push(r.success);
            }
        }
        for (k, s) in Split::VAL.into_iter().enumerate() {
            let (m, e) = mean_se(&per_split[k]);
            mean[k].push(m);
            se[k].push(e);
            lines.push(SeedSummaryRow {
                x,
                split: s.name().to_string(),
                per_seed: per_split[k].clone(),
                mean: m,
                se: e,
            });
        }
    }
    let text = csv_text(&lines)?.replacen("x,", "stack_size,", 1);
    write_text(&out.join("table2_val_stack_size_seeds.csv"), &text)?;
    stack_bars(
        &out.join("table2_val_stack_size_seeds.png"),
        &format!(
            "Table 2, ψθ seeds {}–{}: mean success by L (val, ±1 s.e.)",
            PSI_SEEDS[0],
            PSI_SEEDS[PSI_SEEDS.len() - 1]
        ),
        &mean,
        &se,
    )
}

/// The costs of Figure 3.
pub const COSTS: [f64; 6] = [0.0, 0.01, 0.05, 0.1, 0.2, 0.5];

/// The time limits of §6 ("similar patterns are observed with various time limits").
pub const HORIZONS: [usize; 3] = [10, 20, 30];

/// Figure 3: one cost for Cur, Goal, Sub and Do, varied (validation).
pub fn cost_experiment(p: &Pipeline, out: &Path) -> anyhow::Result<Vec<EvalRow>> {
    sweep(
        p,
        out,
        &Sweep {
            name: "cost",
            agent: "learned_rl_cost",
            x_label: "cost of each Cur/Goal/Sub/Do",
            files: [
                "figure3a_cost_vs_success.png",
                "figure3b_cost_vs_actions.png",
                "figure3_cost.csv",
                "figure3_config.txt",
            ],
        },
        Study::Cost.sweep(&p.preset),
    )
}

/// Figure 3 over ψθ seeds: ψθ trained at every cost of [`COSTS`] with each of [`PSI_SEEDS`] and
/// evaluated on validation. Writes success per cost and split for each seed with the mean over
/// seeds and its standard error (`figure3_cost_seeds.csv`), the mean counts with their standard
/// errors (`figure3_cost_seeds_actions.csv`), every evaluation row
/// (`figure3_cost_seeds_long.csv`, agents `learned_rl_cost<x>.seed<S>`) and both charts of
/// Figure 3 drawn from the means (±1 s.e. over seeds). Not part of `all`: its twelve stages
/// beyond `cost`'s would break `all --retrain`'s hour on 2 cores.
pub fn cost_seeds_experiment(p: &Pipeline, out: &Path) -> anyhow::Result<Vec<EvalRow>> {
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
    for (x, v) in points {
        // per_seed[k][i]: split k, seed i; counts[j][i]: request j over the splits, seed i.
        let mut per_seed = vec![Vec::new(); Split::VAL.len()];
        let mut counts = vec![Vec::new(); 4];
        let mut split_counts = vec![vec![Vec::new(); 4]; Split::VAL.len()];
        for seed in PSI_SEEDS {
            let v = Variant {
                psi_seed: Some(seed),
                ..v.clone()
            };
            let actor = p.trained(&exec, &v)?;
            let mut mine = Vec::new();
            for (k, s) in Split::VAL.into_iter().enumerate() {
                let r = ev.row(
                    &format!("learned_rl_cost{x}.seed{seed}"),
                    &v,
                    s,
                    Agent::Learned(&actor, Decoding::Sample),
                )?;
                per_seed[k].push(r.success);
                for (j, c) in split_counts[k].iter_mut().enumerate() {
                    c.push(request_count(&r, j));
                }
                mine.push(r);
            }
            let n = mine.len() as f64;
            for (j, c) in counts.iter_mut().enumerate() {
                c.push(mine.iter().map(|r| request_count(r, j)).sum::<f64>() / n);
            }
            rows.extend(mine);
        }
        for (k, s) in Split::VAL.into_iter().enumerate() {
            let (m, e) = mean_se(&per_seed[k]);
            success[k].push(m);
            success_se[k].push(e);
            lines.push(SeedSummaryRow {
                x,
                split: s.name().to_string(),
                per_seed: per_seed[k].clone(),
                mean: m,
                se: e,
            });
            let [cur, goal, sub, r#do] = [0, 1, 2, 3].map(|j| mean_se(&split_counts[k][j]));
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
        for j in 0..4 {
            let (m, e) = mean_se(&counts[j]);
            actions[j].push(m);
            actions_se[j].push(e);
        }
    }
    let seeds = format!(
        "ψθ seeds {}–{}",
        PSI_SEEDS[0],
        PSI_SEEDS[PSI_SEEDS.len() - 1]
    );
    let split_names: Vec<String> = Split::VAL.iter().map(|s| s.name().to_string()).collect();
    crate::plot::lines(
        &out.join("figure3a_cost_vs_success_seeds.png"),
        &format!("Effect of cost on success, {seeds} (val, mean ±1 s.e.)"),
        "cost of each Cur/Goal/Sub/Do",
        "success rate (%)",
        &xs,
        &split_names,
        &success,
        Some(&success_se),
    )?;
    crate::plot::lines(
        &out.join("figure3b_cost_vs_actions_seeds.png"),
        &format!("Effect of cost on actions, {seeds} (val, mean ±1 s.e.)"),
        "cost of each Cur/Goal/Sub/Do",
        "mean count per episode",
        &xs,
        &["Cur", "Goal", "Sub", "Do"].map(String::from),
        &actions,
        Some(&actions_se),
    )?;
    let text = csv_text(&lines)?.replacen("x,", "cost,", 1);
    write_text(&out.join("figure3_cost_seeds.csv"), &text)?;
    let text = csv_text(&count_lines)?.replacen("x,", "cost,", 1);
    write_text(&out.join("figure3_cost_seeds_actions.csv"), &text)?;
    write_csv(&out.join("figure3_cost_seeds_long.csv"), &rows)?;
    write_text(
        &out.join("figure3_cost_seeds_config.txt"),
        &stamp(p, "cost_seeds"),
    )?;
    if !p.quiet {
        print!("{}", csv_text(&lines)?);
    }
    Ok(rows)
}

/// Cur, Goal, Sub or Do (j = 0..4) of a row: the order of Figure 3b's series.
fn request_count(r: &EvalRow, j: usize) -> f64 {
    [r.cur, r.goal, r.sub, r.r#do][j]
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
        let mut mine = Vec::new();
        for (k, s) in Split::VAL.into_iter().enumerate() {
            let row = ev.row(
                &format!("{}{x}", sw.agent),
                &v,
                s,
                Agent::Learned(&actor, Decoding::Sample),
            )?;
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
            mine.push(row);
        }
        let n = mine.len() as f64;
        for (a, f) in actions.iter_mut().zip([
            |r: &EvalRow| r.cur,
            |r: &EvalRow| r.goal,
            |r: &EvalRow| r.sub,
            |r: &EvalRow| r.r#do,
        ]) {
            a.push(mine.iter().map(f).sum::<f64>() / n);
        }
        rows.extend(mine);
    }
    draw_sweep(out, sw, &xs, (&success, &success_se), &actions)?;
    let csv = csv_text_named(sw.name, &lines)?;
    write_text(&out.join(sw.files[2]), &csv)?;
    write_text(&out.join(sw.files[3]), &stamp(p, sw.name))?;
    if !p.quiet {
        print!("{csv}");
    }
    Ok(rows)
}

/// A sweep's two charts: success per split (with one standard error) and mean counts, against x.
fn draw_sweep(
    out: &Path,
    sw: &Sweep,
    xs: &[f64],
    (success, success_se): (&[Vec<f64>], &[Vec<f64>]),
    actions: &[Vec<f64>],
) -> anyhow::Result<()> {
    let split_names: Vec<String> = Split::VAL.iter().map(|s| s.name().to_string()).collect();
    crate::plot::lines(
        &out.join(sw.files[0]),
        &format!("Effect of {} on success (validation, ±1 s.e.)", sw.name),
        sw.x_label,
        "success rate (%)",
        xs,
        &split_names,
        success,
        Some(success_se),
    )?;
    crate::plot::lines(
        &out.join(sw.files[1]),
        &format!("Effect of {} on actions (validation)", sw.name),
        sw.x_label,
        "mean count per episode",
        xs,
        &["Cur", "Goal", "Sub", "Do"].map(String::from),
        actions,
        None,
    )
}
