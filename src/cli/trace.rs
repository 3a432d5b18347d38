//! The commands that read episode traces: `hari render` (the map of one episode) and
//! `hari score` (eval's table from a trace), and `hari eval --render`'s pictures.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;

use super::WorldArgs;
use crate::eval::{TraceEpisode, csv_string, read_trace, score_grouped, table, write_csv};
use crate::han::world::World;
use crate::plot::episode::{EpisodeMap, draw_in};

#[derive(Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub world: WorldArgs,
    /// A trace written by `hari eval --trace`.
    #[arg(long)]
    pub trace: PathBuf,
    /// The episode's position in the trace, counting from 0 (default 0 unless --task-id is given).
    #[arg(long, conflicts_with = "task_id")]
    pub episode: Option<usize>,
    /// The episode's task id (with --agent when the trace holds several agents, --split when
    /// the task id occurs in several splits).
    #[arg(long)]
    pub task_id: Option<u32>,
    /// Agent of the episode to draw (with --task-id).
    #[arg(long, requires = "task_id")]
    pub agent: Option<String>,
    /// Split of the episode to draw (with --task-id).
    #[arg(long, requires = "task_id")]
    pub split: Option<String>,
    /// The PNG to write.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct ScoreArgs {
    /// A trace written by `hari eval --trace`.
    pub trace: PathBuf,
    /// Also write the table as CSV (the columns of `hari eval --csv`).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// One row per (agent, split, house); the split column reads `<split>/<house>`.
    #[arg(long)]
    pub by_house: bool,
}

/// The distinct values of `f` over `eps`, in order of first appearance.
fn distinct<'a>(eps: &[&'a TraceEpisode], f: impl Fn(&'a TraceEpisode) -> &'a str) -> Vec<&'a str> {
    let mut out: Vec<&str> = Vec::new();
    for e in eps {
        let v = f(e);
        if !out.contains(&v) {
            out.push(v);
        }
    }
    out
}

/// The episode that `a` names.
pub fn select<'t>(a: &RenderArgs, eps: &'t [TraceEpisode]) -> anyhow::Result<&'t TraceEpisode> {
    let file = a.trace.display();
    let Some(id) = a.task_id else {
        let k = a.episode.unwrap_or(0);
        return eps.get(k).with_context(|| {
            format!(
                "--episode {k}: {file} holds {} episodes (0..{})",
                eps.len(),
                eps.len()
            )
        });
    };
    let all: Vec<&TraceEpisode> = eps.iter().collect();
    let agents = distinct(&all, |e| e.agent.as_str());
    let mine: Vec<&TraceEpisode> = match &a.agent {
        Some(name) => eps.iter().filter(|e| &e.agent == name).collect(),
        None if agents.len() > 1 => bail!(
            "--task-id {id}: {file} holds several agents ({}): add --agent NAME",
            agents.join(", ")
        ),
        None => all,
    };
    if mine.is_empty() {
        bail!(
            "no episode of agent '{}' in {file}; its agents: {}",
            a.agent.as_deref().unwrap_or_default(),
            agents.join(", ")
        );
    }
    let splits = distinct(&mine, |e| e.split.as_str());
    let hits: Vec<&TraceEpisode> = mine
        .iter()
        .copied()
        .filter(|e| e.task_id == id && a.split.as_ref().is_none_or(|s| *s == e.split))
        .collect();
    match hits.as_slice() {
        [one] => Ok(one),
        [] => bail!(
            "no episode with task id {id}{} of agent {} in {file} (its agents: {}; this agent's splits: {})",
            a.split
                .as_ref()
                .map_or(String::new(), |s| format!(" on split {s}")),
            mine[0].agent,
            agents.join(", "),
            splits.join(", ")
        ),
        many => bail!(
            "task id {id} of agent {} occurs in several splits of {file} ({}): add --split NAME",
            mine[0].agent,
            distinct(many, |e| e.split.as_str()).join(", ")
        ),
    }
}

pub fn render(a: RenderArgs) -> anyhow::Result<()> {
    let eps = read_trace(&a.trace)?;
    let ep = select(&a, &eps)?;
    let (_, w) = a.world.load()?;
    let map = draw_in(&a.out, &w.world, ep).with_context(|| {
        format!(
            "{} task {} on {} (preset {}, world {})",
            ep.agent,
            ep.task_id,
            ep.split,
            a.world.preset,
            w.source.name()
        )
    })?;
    println!(
        "{}: {} task {} on {} ({}), {} floor(s)",
        a.out.display(),
        ep.agent,
        ep.task_id,
        ep.split,
        if ep.success { "success" } else { "failure" },
        map.floors
    );
    Ok(())
}

pub fn score_cmd(a: ScoreArgs) -> anyhow::Result<()> {
    let eps = read_trace(&a.trace)?;
    let rows = score_grouped(&eps, a.by_house)
        .with_context(|| format!("scoring {}", a.trace.display()))?;
    print!("{}", table(&rows));
    println!();
    print!("{}", csv_string(&rows));
    if let Some(path) = &a.csv {
        write_csv(path, &rows)?;
    }
    Ok(())
}

/// File name of an episode's picture in `hari eval --render DIR`.
pub fn picture_name(ep: &TraceEpisode) -> String {
    let clean = |s: &str| {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect::<String>()
    };
    format!(
        "{}-{}-task{}-{}.png",
        clean(&ep.agent),
        clean(&ep.split),
        ep.task_id,
        if ep.success { "success" } else { "failure" }
    )
}

/// Draws the first `count` of `eps` into `dir` (`hari eval --render`).
pub fn render_first(
    dir: &Path,
    count: usize,
    world: &World,
    eps: &[TraceEpisode],
) -> anyhow::Result<Vec<(PathBuf, EpisodeMap)>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    eps.iter()
        .take(count)
        .map(|ep| {
            let path = dir.join(picture_name(ep));
            let map = draw_in(&path, world, ep)?;
            Ok((path, map))
        })
        .collect()
}
