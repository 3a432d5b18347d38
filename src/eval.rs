//! Evaluation (§6): success rate and mean intention counts per split and agent, and episode
//! traces as JSON lines.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use crate::framework::{
    EpisodeEnd, EpisodeResult, ExecutionPolicy, Intention, IntentionEnvConfig, IntentionPolicy,
    Rng, Rollout, Task,
};
use crate::han::assistant::HanAssistant;
use crate::han::tasks::{Dataset, Split, write_atomic};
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
        let n = results.len().max(1) as f64;
        let mean =
            |f: &dyn Fn(&EpisodeResult<World>) -> f64| results.iter().map(f).sum::<f64>() / n;
        let count = |i: Intention| mean(&|r| r.counts[i.index()] as f64);
        EvalRow {
            agent: agent.to_string(),
            split: split.name().to_string(),
            episodes: results.len(),
            success: 100.0 * mean(&|r| f64::from(u8::from(r.success))),
            cur: count(Intention::Cur),
            goal: count(Intention::Goal),
            sub: count(Intention::Sub),
            r#do: count(Intention::Do),
            done: count(Intention::Done),
            task_error: mean(&|r| f64::from(r.task_error)),
            total_cost: mean(&|r| f64::from(r.total_cost)),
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

#[derive(Serialize)]
struct TraceCosts {
    cur: f32,
    goal: f32,
    sub: f32,
    r#do: f32,
}

#[derive(Serialize)]
struct TraceStep {
    t: u32,
    asked: &'static str,
    intention: &'static str,
    node: u16,
    next_node: u16,
    stack: Vec<u16>,
    next_stack: Vec<u16>,
    cost: f32,
    shaped_cost: f32,
    auto_pop: bool,
}

#[derive(Serialize)]
struct TraceEpisode<'a> {
    agent: &'a str,
    house: &'a str,
    split: &'a str,
    task_id: u32,
    start: u16,
    goal: u16,
    target_object: &'a str,
    goal_room: &'a str,
    stack_size: usize,
    horizon: usize,
    l_max: u32,
    costs: TraceCosts,
    steps: Vec<TraceStep>,
    end: EpisodeEnd,
    final_node: u16,
    task_error: f32,
    success: bool,
}

/// Appends one JSON line per episode to `w` (the `--trace` format in README).
#[allow(clippy::too_many_arguments)]
pub fn write_trace(
    w: &mut dyn Write,
    agent: &str,
    dataset: &Dataset,
    results: &[EpisodeResult<World>],
    cfg: &IntentionEnvConfig,
    l_max: u32,
) -> std::io::Result<()> {
    for (task, r) in dataset.tasks.iter().zip(results) {
        let steps = r
            .steps
            .iter()
            .map(|s| TraceStep {
                t: s.t,
                asked: s.outcome.asked.name(),
                intention: s.outcome.intention.name(),
                node: s.state.node,
                next_node: s.next_state.node,
                stack: s.stack.iter().map(|g| g.node).collect(),
                next_stack: s.next_stack.iter().map(|g| g.node).collect(),
                cost: s.outcome.cost,
                shaped_cost: s.outcome.shaped_cost,
                auto_pop: s.outcome.auto_pop,
            })
            .collect();
        let ep = TraceEpisode {
            agent,
            house: &task.house,
            split: dataset.header.split.name(),
            task_id: task.id,
            start: task.start,
            goal: task.goal,
            target_object: &task.target_object,
            goal_room: &task.goal_room,
            stack_size: cfg.stack_size,
            horizon: cfg.horizon,
            l_max,
            costs: TraceCosts {
                cur: cfg.costs.cur,
                goal: cfg.costs.goal,
                sub: cfg.costs.sub,
                r#do: cfg.costs.do_,
            },
            steps,
            end: r.end,
            final_node: r.final_state.node,
            task_error: r.task_error,
            success: r.success,
        };
        serde_json::to_writer(&mut *w, &ep)?;
        w.write_all(b"\n")?;
    }
    Ok(())
}

/// The rows as an aligned text table.
pub fn table(rows: &[EvalRow]) -> String {
    let mut s = format!(
        "{:<26} {:<16} {:>6} {:>8} {:>6} {:>6} {:>6} {:>6} {:>6} {:>7}\n",
        "agent", "split", "n", "success%", "cur", "goal", "sub", "do", "done", "err"
    );
    for r in rows {
        s += &format!(
            "{:<26} {:<16} {:>6} {:>8.1} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>7.2}\n",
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
        // README: about 2.2 points at 50 % on 500 tasks, 1.7 at 10 % on 300.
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
