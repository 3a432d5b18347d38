//! Evaluation (§6): success rate and mean intention counts per split and agent, and episode
//! traces as JSON lines.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};

use crate::atomic::write_atomic;
use crate::framework::{
    EpisodeEnd, EpisodeResult, ExecutionPolicy, Intention, IntentionEnvConfig, IntentionPolicy,
    Rng, Rollout, Task,
};
use crate::han::assistant::HanAssistant;
use crate::han::tasks::{Dataset, Split};
use crate::han::world::World;

/// Aggregates of one agent on one split.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalRow {
    pub agent: String,
    pub split: String,
    pub episodes: usize,
    /// Success rate in % (ended exactly at g₁).
    pub success: f64,
    /// Mean number of each intention asked per episode.
    pub cur: f64,
    pub goal: f64,
    pub sub: f64,
    pub r#do: f64,
    pub done: f64,
    /// Mean task error d(s_final, g₁) in hops.
    pub task_error: f64,
    /// Mean Σ c̄_t.
    pub total_cost: f64,
}

impl EvalRow {
    pub fn from_results(agent: &str, split: Split, results: &[EpisodeResult<World>]) -> Self {
        let summaries: Vec<EpisodeSummary> = results.iter().map(EpisodeSummary::of).collect();
        EvalRow::from_summaries(agent, split.name(), &summaries)
    }

    /// The one place where episodes become a row: `hari eval` (through
    /// [`EvalRow::from_results`]) and `hari score` (from a trace) both aggregate here, in
    /// episode order, so their rows are equal to the last bit.
    pub fn from_summaries(agent: &str, split: &str, episodes: &[EpisodeSummary]) -> Self {
        let n = episodes.len().max(1) as f64;
        let mean = |f: &dyn Fn(&EpisodeSummary) -> f64| episodes.iter().map(f).sum::<f64>() / n;
        let count = |i: Intention| mean(&|e| e.counts[i.index()] as f64);
        EvalRow {
            agent: agent.to_string(),
            split: split.to_string(),
            episodes: episodes.len(),
            success: 100.0 * mean(&|e| f64::from(u8::from(e.success))),
            cur: count(Intention::Cur),
            goal: count(Intention::Goal),
            sub: count(Intention::Sub),
            r#do: count(Intention::Do),
            done: count(Intention::Done),
            task_error: mean(&|e| f64::from(e.task_error)),
            total_cost: mean(&|e| f64::from(e.total_cost)),
        }
    }

    /// One standard error of [`EvalRow::success`], in percentage points.
    pub fn success_se(&self) -> f64 {
        100.0 * binomial_se(self.success / 100.0, self.episodes)
    }
}

/// One standard error of a success rate `p` (a fraction in [0, 1]) measured on `n` independent
/// tasks: sqrt(p (1 − p) / n), the binomial standard error; 0 when `n` is 0.
pub fn binomial_se(p: f64, n: usize) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let p = p.clamp(0.0, 1.0);
    (p * (1.0 - p) / n as f64).sqrt()
}

/// What an [`EvalRow`] reads of one episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeSummary {
    pub success: bool,
    /// Intentions asked, by [`Intention::index`].
    pub counts: [u32; Intention::COUNT],
    pub task_error: f32,
    /// Σ c̄_t, summed in f32 in step order (as the rollout does).
    pub total_cost: f32,
}

impl EpisodeSummary {
    pub fn of(r: &EpisodeResult<World>) -> Self {
        EpisodeSummary {
            success: r.success,
            counts: r.counts,
            task_error: r.task_error,
            total_cost: r.total_cost,
        }
    }
}

/// The random stream of every evaluation run on split `s`: each (agent, split) pair draws from
/// its own, so adding an agent or a split changes no other row.
pub fn split_rng(seed: u64, s: Split) -> Rng {
    crate::streams::Stream::Evaluation(s as u64).rng(seed)
}

/// Runs one agent (π̂ and ψ) on `tasks` in batches of `batch` episodes.
#[allow(clippy::too_many_arguments)]
pub fn run_agent<P: ExecutionPolicy<World> + ?Sized, Q: IntentionPolicy + ?Sized>(
    world: &World,
    assistant: &HanAssistant,
    cfg: &IntentionEnvConfig,
    tasks: &[Task<World>],
    exec: &mut P,
    policy: &mut Q,
    rng: &mut Rng,
    batch: usize,
    record_steps: bool,
) -> Vec<EpisodeResult<World>> {
    let mut rollout = Rollout::default();
    let mut out = Vec::with_capacity(tasks.len());
    for chunk in tasks.chunks(batch.max(1)) {
        let (mut e, mut p) = (&mut *exec, &mut *policy);
        out.extend(rollout.run(
            world,
            assistant,
            cfg,
            chunk,
            &mut e,
            &mut p,
            rng,
            record_steps,
        ));
    }
    out
}

/// The request costs of a trace's episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceCosts {
    pub cur: f32,
    pub goal: f32,
    pub sub: f32,
    pub r#do: f32,
}

/// One step of a trace (the `--trace` format in docs/episodes.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceStep {
    pub t: u32,
    /// The intention the agent chose ([`Intention::name`]).
    pub asked: String,
    /// The intention carried out (differs from `asked` only with the uncooperative assistant).
    pub intention: String,
    pub node: u16,
    pub next_node: u16,
    /// Goal viewpoints bottom → top, before and after the step.
    pub stack: Vec<u16>,
    pub next_stack: Vec<u16>,
    pub cost: f32,
    pub shaped_cost: f32,
    /// A subgoal was popped because its `Do` budget ran out.
    pub auto_pop: bool,
}

/// One episode of a trace: one JSON line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceEpisode {
    pub agent: String,
    pub house: String,
    pub split: String,
    pub task_id: u32,
    pub start: u16,
    pub goal: u16,
    pub target_object: String,
    /// Index of the target instance among the house's objects (absent in older traces).
    #[serde(default)]
    pub target: Option<u32>,
    pub goal_room: String,
    pub stack_size: usize,
    pub horizon: usize,
    pub l_max: u32,
    pub costs: TraceCosts,
    pub steps: Vec<TraceStep>,
    pub end: EpisodeEnd,
    pub final_node: u16,
    pub task_error: f32,
    pub success: bool,
}

/// An intention by its trace name ([`Intention::name`]).
pub fn intention_named(name: &str) -> Option<Intention> {
    Intention::ALL.into_iter().find(|i| i.name() == name)
}

impl TraceEpisode {
    /// What an [`EvalRow`] reads of this episode: the counts of the intentions asked and Σ c̄_t
    /// summed in f32 in step order, as the rollout sums them, so that the row equals eval's.
    pub fn summary(&self) -> anyhow::Result<EpisodeSummary> {
        let mut counts = [0u32; Intention::COUNT];
        let mut total_cost = 0.0f32;
        for s in &self.steps {
            let i = intention_named(&s.asked).with_context(|| {
                format!(
                    "step {}: unknown intention '{}' (expected cur, goal, sub, do or done)",
                    s.t, s.asked
                )
            })?;
            counts[i.index()] += 1;
            total_cost += s.cost;
        }
        Ok(EpisodeSummary {
            success: self.success,
            counts,
            task_error: self.task_error,
            total_cost,
        })
    }
}

/// The episodes of `results` (run on `dataset`'s tasks, in order) in the trace format.
pub fn trace_episodes(
    agent: &str,
    dataset: &Dataset,
    results: &[EpisodeResult<World>],
    cfg: &IntentionEnvConfig,
    l_max: u32,
) -> Vec<TraceEpisode> {
    dataset
        .tasks
        .iter()
        .zip(results)
        .map(|(task, r)| TraceEpisode {
            agent: agent.to_string(),
            house: task.house.clone(),
            split: dataset.header.split.name().to_string(),
            task_id: task.id,
            start: task.start,
            goal: task.goal,
            target_object: task.target_object.clone(),
            target: Some(task.target),
            goal_room: task.goal_room.clone(),
            stack_size: cfg.stack_size,
            horizon: cfg.horizon,
            l_max,
            costs: TraceCosts {
                cur: cfg.costs.cur,
                goal: cfg.costs.goal,
                sub: cfg.costs.sub,
                r#do: cfg.costs.do_,
            },
            steps: r
                .steps
                .iter()
                .map(|s| TraceStep {
                    t: s.t,
                    asked: s.outcome.asked.name().to_string(),
                    intention: s.outcome.intention.name().to_string(),
                    node: s.state.node,
                    next_node: s.next_state.node,
                    stack: s.stack.iter().map(|g| g.node).collect(),
                    next_stack: s.next_stack.iter().map(|g| g.node).collect(),
                    cost: s.outcome.cost,
                    shaped_cost: s.outcome.shaped_cost,
                    auto_pop: s.outcome.auto_pop,
                })
                .collect(),
            end: r.end,
            final_node: r.final_state.node,
            task_error: r.task_error,
            success: r.success,
        })
        .collect()
}

/// Appends one JSON line per episode to `w` (the `--trace` format in docs/episodes.md).
pub fn write_trace(w: &mut dyn Write, episodes: &[TraceEpisode]) -> std::io::Result<()> {
    for ep in episodes {
        serde_json::to_writer(&mut *w, ep)?;
        w.write_all(b"\n")?;
    }
    Ok(())
}

/// Reads a trace written by `hari eval --trace`: one episode per non-empty line. Errors name the
/// file and the line.
pub fn read_trace(path: &Path) -> anyhow::Result<Vec<TraceEpisode>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the trace {}", path.display()))?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let at = || format!("{}:{}", path.display(), k + 1);
        let ep: TraceEpisode = serde_json::from_str(line)
            .with_context(|| format!("{}: not a trace episode (one JSON object per line)", at()))?;
        for s in &ep.steps {
            for name in [&s.asked, &s.intention] {
                if intention_named(name).is_none() {
                    bail!(
                        "{}: step {}: unknown intention '{name}' (expected cur, goal, sub, do or done)",
                        at(),
                        s.t
                    );
                }
            }
        }
        out.push(ep);
    }
    anyhow::ensure!(
        !out.is_empty(),
        "{}: the trace holds no episodes",
        path.display()
    );
    Ok(out)
}

/// [`EvalRow`]s of a trace: one per (agent, split), in order of first appearance (the order in
/// which `hari eval` runs and writes them), each aggregated by [`EvalRow::from_summaries`].
pub fn score(episodes: &[TraceEpisode]) -> anyhow::Result<Vec<EvalRow>> {
    score_grouped(episodes, false)
}

/// As [`score`], with one row per (agent, split, house) when `by_house`: such a row's split
/// reads `<split>/<house>`. A split of 4 unseen houses averages houses that differ several-fold.
pub fn score_grouped(episodes: &[TraceEpisode], by_house: bool) -> anyhow::Result<Vec<EvalRow>> {
    let mut groups: Vec<((&str, String), Vec<EpisodeSummary>)> = Vec::new();
    for ep in episodes {
        let split = if by_house {
            format!("{}/{}", ep.split, ep.house)
        } else {
            ep.split.clone()
        };
        let key = (ep.agent.as_str(), split);
        let summary = ep
            .summary()
            .with_context(|| format!("{} task {} on {}", ep.agent, ep.task_id, ep.split))?;
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(summary),
            None => groups.push((key, vec![summary])),
        }
    }
    Ok(groups
        .iter()
        .map(|((agent, split), v)| EvalRow::from_summaries(agent, split, v))
        .collect())
}

/// The rows as an aligned text table.
pub fn table(rows: &[EvalRow]) -> String {
    let w = rows
        .iter()
        .map(|r| r.split.len())
        .max()
        .unwrap_or(0)
        .max(16);
    let mut s = format!(
        "{:<26} {:<w$} {:>6} {:>8} {:>6} {:>6} {:>6} {:>6} {:>6} {:>7}\n",
        "agent", "split", "n", "success%", "cur", "goal", "sub", "do", "done", "err"
    );
    for r in rows {
        s += &format!(
            "{:<26} {:<w$} {:>6} {:>8.1} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>7.2}\n",
            r.agent,
            r.split,
            r.episodes,
            r.success,
            r.cur,
            r.goal,
            r.sub,
            r.r#do,
            r.done,
            r.task_error
        );
    }
    s
}

/// Writes the rows as CSV (atomically).
pub fn write_csv(path: &Path, rows: &[EvalRow]) -> anyhow::Result<()> {
    write_atomic(path, |w| {
        let mut c = csv::Writer::from_writer(w);
        for r in rows {
            c.serialize(r).map_err(std::io::Error::other)?;
        }
        c.flush()
    })
}

/// The rows as CSV text.
pub fn csv_string(rows: &[EvalRow]) -> String {
    let mut c = csv::Writer::from_writer(Vec::new());
    for r in rows {
        c.serialize(r).expect("in-memory CSV");
    }
    String::from_utf8(c.into_inner().expect("in-memory CSV")).expect("CSV is UTF-8")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binomial_standard_error() {
        assert_eq!(binomial_se(0.5, 100), 0.05);
        assert_eq!(binomial_se(0.0, 300), 0.0);
        assert_eq!(binomial_se(1.0, 300), 0.0);
        assert_eq!(binomial_se(0.3, 0), 0.0);
        assert!((binomial_se(0.1, 500) - (0.09f64 / 500.0).sqrt()).abs() < 1e-15);
        // results/small/README.md: about 2.2 points at 50 % on 500 tasks, 1.7 at 10 % on 300.
        let row = |success: f64, episodes: usize| EvalRow {
            agent: "a".into(),
            split: "s".into(),
            episodes,
            success,
            cur: 0.0,
            goal: 0.0,
            sub: 0.0,
            r#do: 0.0,
            done: 0.0,
            task_error: 0.0,
            total_cost: 0.0,
        };
        assert!((row(50.0, 500).success_se() - 2.236).abs() < 1e-3);
        assert!((row(10.0, 300).success_se() - 1.732).abs() < 1e-3);
    }
}
