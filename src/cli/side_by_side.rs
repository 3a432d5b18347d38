//! `hari experiment --jobs N`: the ψθ stages an experiment needs, trained side by side before
//! it runs, each by its own `hari train --no-table` process.
//!
//! Processes rather than threads, because burn's CPU backends draw from one process-wide RNG
//! (parameter initialisation and the per-iteration reseeding would interleave between
//! threads). Each child opens the same run directory as this process would (same preset,
//! world, backend, runs and stages, and the variant as command-line overrides), so the stage is
//! exactly the one the experiment then finds finished and loads; that is checked afterwards.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;

use super::ExperimentArgs;
use super::choices::{self, AssistantKind};
use crate::experiment::{Pipeline, Study, Variant, variant_name};

/// A stage still to train: its run directory and variant.
struct Todo {
    dir: PathBuf,
    variant: Variant,
}

/// Trains every unfinished ψθ stage of `studies`, at most `jobs` at once, each child on
/// `threads` threads. π̂ is pre-trained here first (the children load it).
pub fn train(
    a: &ExperimentArgs,
    p: &Pipeline,
    studies: &[Study],
    jobs: usize,
    threads: usize,
) -> anyhow::Result<()> {
    let mut todo: Vec<Todo> = Vec::new();
    for st in studies {
        for variant in st.variants(&p.preset) {
            let dir = p.train_dir(&variant)?;
            if !dir.progress()?.done && !todo.iter().any(|t| t.dir == dir.path) {
                todo.push(Todo {
                    dir: dir.path,
                    variant,
                });
            }
        }
    }
    if todo.len() < 2 {
        return Ok(()); // nothing to gain: the experiment trains it in this process
    }
    p.pretrained()?;
    let jobs = jobs.min(todo.len());
    if !p.quiet {
        eprintln!(
            "training {} ψθ stages, {jobs} side by side ({threads} thread(s) each)",
            todo.len()
        );
    }
    run_pool(a, p, &todo, jobs, threads)?;
    for t in &todo {
        anyhow::ensure!(
            p.train_dir(&t.variant)?.progress()?.done,
            "the side-by-side training of ψθ ({}) did not finish {}",
            variant_name(&t.variant),
            t.dir.display()
        );
    }
    Ok(())
}

/// Keeps `jobs` children busy until every stage of `todo` has been trained; stops the others
/// and fails when one fails.
fn run_pool(
    a: &ExperimentArgs,
    p: &Pipeline,
    todo: &[Todo],
    jobs: usize,
    threads: usize,
) -> anyhow::Result<()> {
    let mut queue = todo.iter();
    let mut running: Vec<(Child, &Todo, Instant)> = Vec::new();
    loop {
        while running.len() < jobs {
            let Some(t) = queue.next() else { break };
            let args = child_args(a, p, &t.variant, threads)?;
            let exe = this_program()?;
            let mut cmd = Command::new(&exe);
            // `ps` shows `hari train …`, not `/proc/self/exe train …`.
            #[cfg(unix)]
            std::os::unix::process::CommandExt::arg0(&mut cmd, "hari");
            let child = cmd
                .args(&args)
                .stdout(Stdio::null())
                .spawn()
                .with_context(|| format!("starting {} {args:?}", exe.display()))?;
            running.push((child, t, Instant::now()));
        }
        if running.is_empty() {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(200));
        let mut k = 0;
        while k < running.len() {
            let Some(status) = running[k].0.try_wait()? else {
                k += 1;
                continue;
            };
            let (_, t, started) = running.swap_remove(k);
            if !status.success() {
                for (mut c, ..) in running.drain(..) {
                    let _ = c.kill();
                    let _ = c.wait();
                }
                anyhow::bail!(
                    "training ψθ ({}) in {} failed ({status}); run the same `hari experiment` again to resume",
                    variant_name(&t.variant),
                    t.dir.display()
                );
            }
            if !p.quiet {
                eprintln!(
                    "ψθ ({}) trained in {:.1} min",
                    variant_name(&t.variant),
                    started.elapsed().as_secs_f64() / 60.0
                );
            }
        }
    }
}

/// The program the children run: this very one. On Linux `/proc/self/exe` names it even after
/// a rebuild replaced the file on disk (`current_exe` then names a deleted file, and a new binary
/// there could differ from the one that built this pipeline).
fn this_program() -> anyhow::Result<std::path::PathBuf> {
    let proc_exe = std::path::Path::new("/proc/self/exe");
    if proc_exe.exists() {
        return Ok(proc_exe.to_path_buf());
    }
    std::env::current_exe().context("finding this program to run `hari train`")
}

/// `hari train` arguments that open the run directory this process would for `v`.
pub(super) fn child_args(
    a: &ExperimentArgs,
    p: &Pipeline,
    v: &Variant,
    threads: usize,
) -> anyhow::Result<Vec<OsString>> {
    let mut args: Vec<OsString> = vec!["train".into(), "--no-table".into(), "--quiet".into()];
    args.extend(world_run_args(a));
    args.extend([
        "--threads".into(),
        threads.to_string().into(),
        "--stack-size".into(),
        v.stack_size.to_string().into(),
        "--horizon".into(),
        v.horizon.to_string().into(),
        "--assistant".into(),
        choices::name(if v.uncooperative {
            &AssistantKind::Uncooperative
        } else {
            &AssistantKind::Cooperative
        })
        .into(),
    ]);
    args.extend(stages_args(p));
    args.extend(pi_seed_args(p));
    if v.skyline {
        args.push("--skyline".into());
    }
    if let Some(seed) = v.psi_seed {
        args.extend(["--psi-seed".into(), seed.to_string().into()]);
    }
    if v.costs != p.preset.env.costs {
        let c = v.costs.cur;
        anyhow::ensure!(
            crate::framework::Costs::uniform(c) == v.costs,
            "a variant's costs differ from the preset's and are not one cost: {:?}",
            v.costs
        );
        args.extend(["--cost".into(), c.to_string().into()]);
    }
    Ok(args)
}

/// The preset, world, backend and runs folder of `a`, as command-line arguments.
pub(super) fn world_run_args(a: &ExperimentArgs) -> Vec<OsString> {
    let mut args: Vec<OsString> = vec![
        "--preset".into(),
        a.world.preset.clone().into(),
        "--world".into(),
        choices::name(&a.world.world).into(),
        "--backend".into(),
        choices::name(&a.run.backend).into(),
        "--runs".into(),
        a.run.runs.clone().into(),
    ];
    if let Some(d) = &a.world.mp3d_dir {
        args.extend(["--mp3d-dir".into(), d.clone().into()]);
    }
    args
}

/// The π̂ the pipeline pre-trains, when it is not the preset's own (`experiment pi_seeds` opens
/// one pipeline per π̂ seed, whatever `--pi-seed` said).
pub(super) fn pi_seed_args(p: &Pipeline) -> Vec<OsString> {
    match p.preset.dagger.seed {
        0 => Vec::new(),
        s => vec!["--pi-seed".into(), s.to_string().into()],
    }
}

/// Where a child finds finished stages: the pipeline's stages folder, or none (`--retrain`).
pub(super) fn stages_args(p: &Pipeline) -> Vec<OsString> {
    match &p.stages {
        Some(d) => vec!["--stages".into(), d.clone().into()],
        None => vec!["--retrain".into()],
    }
}
