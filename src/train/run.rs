//! Run directories: one per (stage, configuration), named by a hash of everything that
//! determines the stage's result, so that a finished stage is found and reused, and an
//! interrupted one resumes from its last checkpoint.

use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::{Deserialize, Serialize};

use crate::atomic::write_atomic;

/// FNV-1a 64 of `bytes` (stable across platforms and releases, unlike `DefaultHasher`).
pub fn stable_hash(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// A stage's directory: `<root>/<stage>-<preset>-<hash>/`.
#[derive(Clone, Debug)]
pub struct RunDir {
    pub path: PathBuf,
    /// The configuration the hash was taken of.
    pub config: serde_json::Value,
}

/// The files of a finished stage that reusing it needs (π̂: `model.bpk`; ψθ: `actor.bpk`),
/// besides `progress.json`.
const STAGE_FILES: [&str; 4] = ["config.json", "metrics.csv", "model.bpk", "actor.bpk"];

/// Copies the files `names` that exist in `from` to `to`, each atomically.
fn copy_files(from: &Path, to: &Path, names: &[&str]) -> anyhow::Result<()> {
    for f in names {
        let src = from.join(f);
        if src.exists() {
            let bytes =
                std::fs::read(&src).with_context(|| format!("cannot read {}", src.display()))?;
            write_atomic(&to.join(f), |w| w.write_all(&bytes))?;
        }
    }
    Ok(())
}

/// The file stems of burn-train's checkpointers, one per part of a checkpoint: π̂'s or ψθ's
/// parameters, Adam's state, the learning-rate scheduler's.
pub(crate) const CHECKPOINT_MODEL: &str = "model";
pub(crate) const CHECKPOINT_OPTIM: &str = "optim";
pub(crate) const CHECKPOINT_SCHEDULER: &str = "scheduler";
/// The records of one burn-train checkpoint `k`: `<part>-<k>.bpk` under `checkpoint/`.
const CHECKPOINT_PARTS: [&str; 3] = [CHECKPOINT_MODEL, CHECKPOINT_OPTIM, CHECKPOINT_SCHEDULER];

/// Where burn-train's checkpointer writes in a run directory.
pub fn checkpoint_dir(run: &Path) -> PathBuf {
    run.join("checkpoint")
}

/// The highest checkpoint number under `run`'s `checkpoint/`, if any.
fn last_checkpoint(run: &Path) -> Option<usize> {
    std::fs::read_dir(checkpoint_dir(run))
        .ok()?
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            name.strip_prefix(CHECKPOINT_MODEL)?
                .strip_prefix('-')?
                .strip_suffix(".bpk")?
                .parse()
                .ok()
        })
        .max()
}

/// Progress of a stage, written with every checkpoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Iterations completed.
    pub iteration: usize,
    /// The stage finished (its final model is `model.bpk`).
    pub done: bool,
    /// Number of burn-train's checkpoint holding iteration `iteration` (absent once done).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint: Option<usize>,
}

impl RunDir {
    /// The directory of `stage` for `config` under `root` (created, with `config.json`).
    pub fn open(
        root: &Path,
        stage: &str,
        preset: &str,
        config: serde_json::Value,
    ) -> anyhow::Result<Self> {
        let text = serde_json::to_string(&config)?;
        let hash = stable_hash(text.as_bytes());
        let path = root.join(format!("{stage}-{preset}-{hash:016x}"));
        std::fs::create_dir_all(&path)
            .with_context(|| format!("cannot create run directory {}", path.display()))?;
        let cfg_path = path.join("config.json");
        if !cfg_path.exists() {
            write_atomic(&cfg_path, |f| {
                f.write_all(serde_json::to_string_pretty(&config).unwrap().as_bytes())
            })?;
        }
        Ok(RunDir { path, config })
    }

    /// Fills this directory from the finished stage of the same name under `stages` (committed
    /// results ship their trained stages, so a fresh clone re-evaluates them instead of
    /// retraining). Does nothing when this directory already finished or `stages` holds no
    /// finished copy. Returns whether it copied.
    pub fn seed_from(&self, stages: &Path) -> anyhow::Result<bool> {
        let name = self.path.file_name().expect("a run directory has a name");
        let src = stages.join(name);
        let finished = |d: &Path| {
            std::fs::read_to_string(d.join("progress.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<Progress>(&t).ok())
                .is_some_and(|p| p.done)
        };
        if finished(&self.path) || !finished(&src) {
            return Ok(false);
        }
        // Progress last: a copy interrupted before it is an unfinished stage, not a broken one.
        copy_files(&src, &self.path, &STAGE_FILES)?;
        copy_files(&src, &self.path, &["progress.json"])?;
        Ok(true)
    }

    /// Copies what a finished stage needs to be reused (its final parameters, config, metrics
    /// and progress; no checkpoints or optimiser state) to `stages/<name>/`.
    pub fn export_to(&self, stages: &Path) -> anyhow::Result<()> {
        let name = self.path.file_name().expect("a run directory has a name");
        let dst = stages.join(name);
        copy_files(&self.path, &dst, &STAGE_FILES)?;
        copy_files(&self.path, &dst, &["progress.json"])
    }

    /// Starts this unstarted stage from the last checkpoint of a run of the same `stage` under
    /// `root` whose recorded configuration and checkpoint iteration `usable` accepts (the one
    /// furthest on): its checkpoint, its `metrics.csv` (cut to that iteration on launch) and
    /// then the progress are copied, so an interrupted copy leaves this stage unstarted. Returns
    /// the run continued and its iteration; `None` when this stage has started or no run fits.
    pub fn continue_from(
        &self,
        root: &Path,
        stage: &str,
        usable: impl Fn(&serde_json::Value, usize) -> bool,
    ) -> anyhow::Result<Option<(PathBuf, usize)>> {
        let own = self.progress()?;
        if own.done || own.iteration > 0 {
            return Ok(None);
        }
        let mut best: Option<(PathBuf, usize, usize)> = None;
        let entries =
            std::fs::read_dir(root).with_context(|| format!("cannot read {}", root.display()))?;
        let prefix = format!("{stage}-");
        for e in entries.flatten() {
            let path = e.path();
            let named = |n: &str| n.starts_with(&prefix);
            if path == self.path || !path.file_name().and_then(|n| n.to_str()).is_some_and(named) {
                continue;
            }
            let read = |f: &str| std::fs::read_to_string(path.join(f)).ok();
            let Some(config) = read("config.json").and_then(|t| serde_json::from_str(&t).ok())
            else {
                continue;
            };
            let Some(p) =
                read("progress.json").and_then(|t| serde_json::from_str::<Progress>(&t).ok())
            else {
                continue;
            };
            // A finished stage's last checkpoint is its final iteration's.
            let Some(k) = p
                .checkpoint
                .or_else(|| p.done.then(|| last_checkpoint(&path)).flatten())
            else {
                continue;
            };
            let ckpt = checkpoint_dir(&path);
            let complete = CHECKPOINT_PARTS
                .iter()
                .all(|part| ckpt.join(format!("{part}-{k}.bpk")).exists());
            if complete
                && usable(&config, p.iteration)
                && best.as_ref().is_none_or(|b| p.iteration > b.1)
            {
                best = Some((path, p.iteration, k));
            }
        }
        let Some((src, iteration, k)) = best else {
            return Ok(None);
        };
        let (from, to) = (checkpoint_dir(&src), checkpoint_dir(&self.path));
        std::fs::create_dir_all(&to).with_context(|| format!("cannot create {}", to.display()))?;
        let parts: Vec<String> = CHECKPOINT_PARTS
            .iter()
            .map(|p| format!("{p}-{k}.bpk"))
            .collect();
        copy_files(
            &from,
            &to,
            &parts.iter().map(String::as_str).collect::<Vec<_>>(),
        )?;
        copy_files(&src, &self.path, &["metrics.csv"])?;
        self.set_progress(&Progress {
            iteration,
            done: false,
            checkpoint: Some(k),
        })?;
        Ok(Some((src, iteration)))
    }

    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Progress of the last checkpoint (default when there is none).
    pub fn progress(&self) -> anyhow::Result<Progress> {
        let p = self.file("progress.json");
        if !p.exists() {
            return Ok(Progress::default());
        }
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
        serde_json::from_str(&text).with_context(|| {
            format!(
                "{}: not a progress record (delete the run directory to restart)",
                p.display()
            )
        })
    }

    pub fn set_progress(&self, p: &Progress) -> anyhow::Result<()> {
        write_atomic(&self.file("progress.json"), |f| {
            f.write_all(serde_json::to_string(p).unwrap().as_bytes())
        })
    }
}

/// Saves a module to `path` through a temporary file and a rename (burnpack keeps the
/// temporary's `.tmp` extension as given).
pub fn save_module<M: burn::module::Module>(module: M, path: &Path) -> anyhow::Result<()> {
    let tmp = crate::atomic::temporary(path);
    module
        .save_file(&tmp)
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e:?}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot rename {} into place", tmp.display()))
}

/// Loads a module's parameters from `path` into `module`.
pub fn load_module<M: burn::module::Module>(module: M, path: &Path) -> anyhow::Result<M> {
    module
        .try_load_file(path)
        .map_err(|e| anyhow::anyhow!("{}: cannot load checkpoint: {e:?}", path.display()))
}

/// A progress bar for a training stage resumed at `start` of `total` iterations (hidden when
/// `quiet`).
pub fn progress_bar(
    quiet: bool,
    label: &str,
    total: usize,
    start: usize,
) -> indicatif::ProgressBar {
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(total as u64)
    };
    let template =
        format!("{label} {{bar:30}} {{pos}}/{{len}} {{msg}} [{{elapsed_precise}}<{{eta_precise}}]");
    bar.set_style(indicatif::ProgressStyle::with_template(&template).expect("a valid template"));
    bar.set_position(start as u64);
    bar
}

/// A metrics CSV that survives resumption: rows past the checkpoint are dropped on reopen.
pub struct MetricsCsv {
    path: PathBuf,
    header: String,
    rows: Vec<String>,
}

impl MetricsCsv {
    /// Opens `path` keeping rows whose first column (the iteration) is ≤ `upto`.
    pub fn open(path: PathBuf, columns: &[String], upto: usize) -> anyhow::Result<Self> {
        let header = columns.join(",");
        let mut rows = Vec::new();
        if path.exists() {
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            for line in text.lines().skip(1) {
                let it: usize = line
                    .split(',')
                    .next()
                    .and_then(|x| x.parse().ok())
                    .unwrap_or(usize::MAX);
                if it <= upto {
                    rows.push(line.to_string());
                }
            }
        }
        Ok(MetricsCsv { path, header, rows })
    }

    pub fn push(&mut self, values: &[String]) {
        self.rows.push(values.join(","));
    }

    /// Rewrites the file atomically.
    pub fn flush(&self) -> anyhow::Result<()> {
        write_atomic(&self.path, |f| {
            writeln!(f, "{}", self.header)?;
            for r in &self.rows {
                writeln!(f, "{r}")?;
            }
            Ok(())
        })
    }
}
