//! `hari experiment … --slurm FILE`: the experiment as a Slurm job array instead of a local run.
//!
//! The script has four parts, each the command a local `--jobs` run uses: π̂'s pre-training
//! (`hari pretrain`), every ψθ stage as one task of an `--array` that depends on it (`hari train
//! --no-table`, the very arguments of [`super::side_by_side`]), and the tables (the same `hari
//! experiment`, which then finds every stage finished). `bash FILE` submits the three jobs with
//! `sbatch`; `bash FILE pretrain`, `bash FILE task K` and `bash FILE tables` run one part where
//! they are called, so the stages and tables are those of a local run (thread counts change speed,
//! never numbers).

use std::ffi::OsString;
use std::path::Path;

use anyhow::Context;

use super::ExperimentArgs;
use super::choices;
use crate::atomic::write_atomic;
use crate::experiment::{Pipeline, Study, variant_name};

/// Stands for the thread count in the generated commands: Slurm's CPUs per task.
const THREADS: &str = "\u{0}THREADS";

/// Writes the job-array script of `studies` to `file`.
pub fn write_script(
    a: &ExperimentArgs,
    p: &Pipeline,
    studies: &[Study],
    file: &Path,
) -> anyhow::Result<()> {
    let mut dirs = Vec::new();
    let mut tasks = Vec::new();
    for st in studies {
        for v in st.variants(&p.preset) {
            let dir = p.train_dir(&v)?.path;
            if !dirs.contains(&dir) {
                let args = super::side_by_side::child_args(a, p, &v, 1)?;
                tasks.push((variant_name(&v), with_threads(args)));
                dirs.push(dir);
            }
        }
    }
    anyhow::ensure!(
        !tasks.is_empty(),
        "--slurm: these experiments train no ψθ stage"
    );
    let cwd = std::env::current_dir().context("--slurm: the current folder")?;
    let exe = std::env::current_exe().context("--slurm: finding this program")?;
    let names: Vec<String> = a.names.iter().map(choices::name).collect();
    let mut s = String::new();
    s.push_str("#!/usr/bin/env bash\n");
    s.push_str(&format!(
        "# `hari experiment {}` (preset {}) as a Slurm job array, written by `--slurm`.\n",
        names.join(" "),
        p.preset.name
    ));
    s.push_str(
        "# `bash THIS_FILE` submits π̂ (one job), the ψθ stages (an array depending on it) and the\n\
         # tables (depending on the array); `bash THIS_FILE pretrain | task K | tables` runs one\n\
         # part here. CPUS (default 2) sets --cpus-per-task, SBATCH_ARGS adds sbatch options,\n\
         # HARI names the hari binary.\n",
    );
    s.push_str("set -euo pipefail\n");
    s.push_str(&format!("HARI=\"${{HARI:-{}}}\"\n", sh(exe.as_os_str())));
    s.push_str(&format!("cd {}\n", sh(cwd.as_os_str())));
    s.push_str("THREADS=\"${SLURM_CPUS_PER_TASK:-${CPUS:-2}}\"\n");
    s.push_str(&format!("TASKS={}\n", tasks.len()));
    s.push_str("case \"${1:-submit}\" in\n");
    s.push_str(&format!(
        "  pretrain) exec \"$HARI\" {} ;;\n",
        command(&with_threads(pretrain_args(a, p)))
    ));
    s.push_str("  task)\n    k=\"${2:-${SLURM_ARRAY_TASK_ID:?task K or SLURM_ARRAY_TASK_ID}}\"\n");
    s.push_str("    case \"$k\" in\n");
    for (k, (name, args)) in tasks.iter().enumerate() {
        s.push_str(&format!("      {k}) # ψθ {name}\n"));
        s.push_str(&format!("        exec \"$HARI\" {} ;;\n", command(args)));
    }
    s.push_str(
        "      *) echo \"task $k: this array has tasks 0..$((TASKS - 1))\" >&2; exit 2 ;;\n    esac ;;\n",
    );
    s.push_str(&format!(
        "  tables) exec \"$HARI\" {} ;;\n",
        command(&tables_args(a))
    ));
    s.push_str(
        "  submit)\n\
         \x20   command -v sbatch >/dev/null || { echo \"sbatch is missing: run this on a Slurm login node, or run its parts with 'pretrain', 'task K' and 'tables'\" >&2; exit 1; }\n\
         \x20   self=\"$(cd \"$(dirname \"$0\")\" && pwd)/$(basename \"$0\")\"\n\
         \x20   opts=(--parsable --cpus-per-task \"${CPUS:-2}\" ${SBATCH_ARGS:-})\n\
         \x20   pi=$(sbatch \"${opts[@]}\" --job-name hari-pretrain --wrap \"bash '$self' pretrain\")\n\
         \x20   psi=$(sbatch \"${opts[@]}\" --job-name hari-psi --array \"0-$((TASKS - 1))\" --dependency \"afterok:$pi\" --wrap \"bash '$self' task\")\n\
         \x20   tables=$(sbatch \"${opts[@]}\" --job-name hari-tables --dependency \"afterok:$psi\" --wrap \"bash '$self' tables\")\n\
         \x20   echo \"submitted: π̂ $pi, ψθ array $psi ($TASKS tasks), tables $tables\" ;;\n\
         \x20 *) echo \"usage: bash $0 [submit | pretrain | task K | tables]\" >&2; exit 2 ;;\n\
         esac\n",
    );
    write_atomic(file, |w| w.write_all(s.as_bytes()))
        .with_context(|| format!("--slurm {}", file.display()))?;
    Ok(())
}

/// `hari pretrain` for the π̂ this experiment opens.
fn pretrain_args(a: &ExperimentArgs, p: &Pipeline) -> Vec<OsString> {
    let mut args: Vec<OsString> = vec!["pretrain".into(), "--quiet".into()];
    args.extend(super::side_by_side::world_run_args(a));
    args.extend(["--threads".into(), "1".into()]);
    args.extend(super::side_by_side::stages_args(p));
    args.extend(super::side_by_side::pi_seed_args(p));
    args
}

/// The experiment itself, once every stage is trained (so it trains nothing).
fn tables_args(a: &ExperimentArgs) -> Vec<OsString> {
    let mut args: Vec<OsString> = vec!["experiment".into()];
    args.extend(a.names.iter().map(|n| choices::name(n).into()));
    args.extend(super::side_by_side::world_run_args(a));
    args.extend([
        "--out".into(),
        a.out.clone().into(),
        "--jobs".into(),
        "1".into(),
    ]);
    args.extend(["--threads".into(), THREADS.into()]);
    if let Some(s) = a.world.pi_seed {
        args.extend(["--pi-seed".into(), s.to_string().into()]);
    }
    if let Some(d) = &a.run.stages {
        args.extend(["--stages".into(), d.clone().into()]);
    }
    if a.run.retrain {
        args.push("--retrain".into());
    }
    if a.run.quiet {
        args.push("--quiet".into());
    }
    args
}

/// The value after `--threads` becomes [`THREADS`].
fn with_threads(mut args: Vec<OsString>) -> Vec<OsString> {
    if let Some(i) = args.iter().position(|x| x == "--threads") {
        args[i + 1] = THREADS.into();
    }
    args
}

/// Arguments as one shell command line.
fn command(args: &[OsString]) -> String {
    let words: Vec<String> = args
        .iter()
        .map(|x| {
            if x == THREADS {
                "\"$THREADS\"".to_string()
            } else {
                sh(x)
            }
        })
        .collect();
    words.join(" ")
}

/// One shell word: single-quoted unless it needs no quoting.
fn sh(x: &std::ffi::OsStr) -> String {
    let s = x.to_string_lossy();
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./:=+,@".contains(c));
    if plain {
        s.into_owned()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}
