//! The experiments of §6: pre-train π̂, train ψθ in each setting, evaluate every agent, and
//! write the tables and figures.
//!
//! * `main`  — Table 1 (test splits, all agents) and Figure 2 (ψθ's requests per split and over
//!   time, on validation).
//! * `stack` — Table 2 (stack sizes L = 1, 2, 3, validation).
//! * `cost`  — Figure 3 (one cost for Cur, Goal, Sub and Do, varied; validation).
//!
//! Every stage lives in a run directory named by its configuration ([`crate::train::run`]), so a
//! stage that already finished is loaded instead of retrained, and an interrupted one resumes.

use std::path::{Path, PathBuf};

use anyhow::Context;
use rand::SeedableRng;

use crate::agents::learned::{Decoding, LearnedExec, LearnedIntention};
use crate::agents::rules::{Budgets, RandomBudgets, RuleAgent, RuleKind};
use crate::agents::uncertainty::{Signal, ThresholdAgent};
use crate::config::Preset;
use crate::eval::{EvalRow, run_agent, table, write_csv};
use crate::framework::{
    Costs, EpisodeResult, Intention, IntentionEnvConfig, IntentionPolicy, Rng, Task,
};
use crate::han::assistant::HanAssistant;
use crate::han::source::{LoadedWorld, WorldSource, datasets, load_world};
use crate::han::tasks::{Dataset, HanTask, Split, write_atomic};
use crate::han::world::World;
use crate::model::{BackendKind, ExecutionPolicy as ExecModel, IntentionActor};
use crate::train::a2c::{Exec, TrainSpec, train};
use crate::train::dagger::{PretrainSpec, pretrain};
use crate::train::run::RunDir;

/// A setting ψθ is trained and evaluated in.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    pub uncooperative: bool,
    /// π̂ fulfils subgoals perfectly.
    pub skyline: bool,
    pub stack_size: usize,
    pub horizon: usize,
    pub costs: Costs,
}

impl Variant {
    pub fn of(preset: &Preset) -> Self {
        Variant {
            uncooperative: preset.env.uncooperative,
            skyline: false,
            stack_size: preset.env.stack_size,
            horizon: preset.env.horizon,
            costs: preset.env.costs.clone(),
        }
    }

    pub fn env(&self, preset: &Preset) -> IntentionEnvConfig {
        let mut env = preset.env.clone();
        env.uncooperative = self.uncooperative;
        env.stack_size = self.stack_size;
        env.horizon = self.horizon;
        env.costs = self.costs.clone();
        env
    }
}

/// A world, its datasets and where runs go.
pub struct Pipeline {
    pub preset: Preset,
    pub world: LoadedWorld,
    pub datasets: Vec<Dataset>,
    pub runs: PathBuf,
    pub backend: BackendKind,
    pub quiet: bool,
    /// Trainers show burn-train's live dashboard (`--tui`).
    pub tui: bool,
    /// Finished stages to reuse before training anything (committed results ship theirs in
    /// `results/<preset>/stages/`); `None` trains whatever `runs` lacks.
    pub stages: Option<PathBuf>,
    /// Refuse to train: every stage must already be finished in `runs` or `stages` (CI's
    /// regression check re-evaluates committed stages and must never retrain one silently).
    pub reuse_only: bool,
    /// Every stage directory this pipeline opened, for [`Pipeline::export_stages`].
    used: std::cell::RefCell<Vec<RunDir>>,
}

impl Pipeline {
    pub fn new(
        preset: Preset,
        source: &WorldSource,
        runs: PathBuf,
        backend: BackendKind,
        quiet: bool,
    ) -> anyhow::Result<Self> {
        let world = load_world(&preset, source)?;
        let datasets = datasets(&preset, &world)?;
        Ok(Pipeline {
            preset,
            world,
            datasets,
            runs,
            backend,
            quiet,
            tui: false,
            stages: None,
            reuse_only: false,
            used: Default::default(),
        })
    }

    /// Opens the run directory of a stage, filled from [`Pipeline::stages`] when that holds it
    /// finished.
    fn stage_dir(&self, stage: &str, cfg: serde_json::Value) -> anyhow::Result<RunDir> {
        let dir = RunDir::open(&self.runs, stage, &self.preset.name, cfg)?;
        if let Some(stages) = &self.stages
            && dir.seed_from(stages)?
            && !self.quiet
        {
            eprintln!(
                "reusing the committed stage {}",
                stages.join(dir.path.file_name().unwrap()).display()
            );
        }
        if self.reuse_only && !dir.progress()?.done {
            anyhow::bail!(
                "--reuse-only: the {stage} stage {} is not finished in {} nor in {} (its config: {})",
                dir.path.file_name().unwrap().to_string_lossy(),
                self.runs.display(),
                self.stages
                    .as_ref()
                    .map_or("(no --stages)".into(), |s| s.display().to_string()),
                dir.file("config.json").display()
            );
        }
        let mut used = self.used.borrow_mut();
        if !used.iter().any(|d| d.path == dir.path) {
            used.push(dir.clone());
        }
        Ok(dir)
    }

    /// Copies every finished stage this pipeline used to `out` (what `stages` reads back).
    pub fn export_stages(&self, out: &Path) -> anyhow::Result<()> {
        for d in self.used.borrow().iter() {
            if d.progress()?.done {
                d.export_to(out)?;
            }
        }
        Ok(())
    }

    pub fn dataset(&self, s: Split) -> &Dataset {
        self.datasets
            .iter()
            .find(|d| d.header.split == s)
            .expect("all nine splits are built")
    }

    fn resolved(&self, s: Split) -> anyhow::Result<Vec<(u16, &HanTask)>> {
        let w = &self.world.world;
        self.dataset(s)
            .tasks
            .iter()
            .map(|t| {
                Ok((
                    w.house_index(&t.house).with_context(|| {
                        format!("task {} names unknown house {}", t.id, t.house)
                    })?,
                    t,
                ))
            })
            .collect()
    }

    pub fn tasks(&self, s: Split) -> anyhow::Result<Vec<Task<World>>> {
        self.dataset(s).framework_tasks(&self.world.world)
    }

    fn exec_config(&self) -> crate::model::ExecutionPolicyConfig {
        let mut c = self.preset.exec_model.clone();
        if c.vocab_size == 0 {
            c.vocab_size = self.world.world.tokens.len();
        }
        c
    }

    /// The run directory of π̂'s pre-training.
    pub fn pretrain_dir(&self) -> anyhow::Result<RunDir> {
        let cfg = serde_json::json!({
            "stage": "pretrain",
            "semantics": crate::train::dagger::PRETRAIN_SEMANTICS,
            "world": self.world.stamp,
            "data": self.preset.data,
            "exec_model": self.exec_config(),
            "dagger": self.preset.dagger,
            "seed": self.preset.seed,
            "backend": self.backend.name(),
        });
        self.stage_dir("pretrain", cfg)
    }

    /// π̂, pre-trained with DAgger (or loaded when that stage finished before).
    pub fn pretrained(&self) -> anyhow::Result<ExecModel> {
        let dir = self.pretrain_dir()?;
        let spec = PretrainSpec {
            world: &self.world.world,
            assistant: HanAssistant::new(self.preset.l_max).map_err(anyhow::Error::msg)?,
            env: self.preset.env.clone(),
            train: self.resolved(Split::Pretrain)?,
            val: self.resolved(Split::PretrainVal)?,
            model: self.exec_config(),
            dagger: self.preset.dagger.clone(),
            seed: self.preset.seed,
            device: self.backend.device(),
            top_k: self.preset.intent_model.top_k,
            quiet: self.quiet,
            stop_after: None,
            tui: self.tui,
            interrupter: None,
        };
        if !self.quiet {
            eprintln!("π̂ (trained here unless finished): {}", dir.path.display());
        }
        pretrain(&spec, &dir)
    }

    pub fn learned_exec(&self, model: &ExecModel) -> LearnedExec {
        LearnedExec::new(
            model.clone(),
            self.backend.device(),
            self.preset.intent_model.top_k,
        )
        .with_stack_context(self.preset.intent_model.stack_context)
    }

    /// ψθ trained in `v` (or loaded).
    pub fn trained(&self, exec_model: &ExecModel, v: &Variant) -> anyhow::Result<IntentionActor> {
        let pre = self.pretrain_dir()?;
        let env = v.env(&self.preset);
        let cfg = serde_json::json!({
            "stage": "train",
            "pretrain": pre.path.file_name().map(|s| s.to_string_lossy().to_string()),
            "env": env,
            "l_max": self.preset.l_max,
            "sparse_goal": self.preset.sparse_goal,
            "skyline": v.skyline,
            "semantics": crate::agents::learned::TRAINING_SEMANTICS,
            "intent_model": self.preset.intent_model,
            "a2c": self.preset.a2c,
            "seed": self.preset.seed,
            "backend": self.backend.name(),
        });
        let dir = self.stage_dir("train", cfg)?;
        if !self.quiet {
            eprintln!(
                "ψθ, {} (trained here unless finished): {}",
                variant_name(v),
                dir.path.display()
            );
        }
        let spec = TrainSpec {
            world: &self.world.world,
            assistant: HanAssistant::new(self.preset.l_max).map_err(anyhow::Error::msg)?,
            env,
            train: self.tasks(Split::Train)?,
            val: Split::VAL
                .iter()
                .map(|&s| Ok((s, self.tasks(s)?)))
                .collect::<anyhow::Result<_>>()?,
            model: self.preset.intent_model.clone(),
            a2c: self.preset.a2c.clone(),
            skyline: v.skyline,
            seed: self.preset.seed,
            device: self.backend.device(),
            quiet: self.quiet,
            stop_after: None,
            tui: self.tui,
            interrupter: None,
        };
        let exec = Exec::new(self.learned_exec(exec_model), v.skyline);
        train(&spec, exec, &dir)
    }
}

/// An intention policy to evaluate: a ready-made one, or the learned ψθ with its decoding, which
/// reads π̂'s shared outputs and is therefore built per run.
pub enum Agent<'a> {
    Policy(Box<dyn IntentionPolicy>),
    Learned(&'a IntentionActor, Decoding),
}

/// Runs agents on the frozen π̂. It keeps one π̂ executor per kind (plain and skyline) for all
/// its runs, so each description is encoded once per experiment, not once per (agent, split).
pub struct Evaluator<'p> {
    pub p: &'p Pipeline,
    plain: Exec,
    skyline: Exec,
}

impl<'p> Evaluator<'p> {
    pub fn new(p: &'p Pipeline, exec_model: &ExecModel) -> Self {
        Evaluator {
            p,
            plain: Exec::new(p.learned_exec(exec_model), false),
            skyline: Exec::new(p.learned_exec(exec_model), true),
        }
    }

    /// Runs `agent` on split `s` in variant `v`.
    pub fn run(
        &mut self,
        v: &Variant,
        s: Split,
        agent: Agent,
        record: bool,
    ) -> anyhow::Result<Vec<EpisodeResult<World>>> {
        let p = self.p;
        let env = v.env(&p.preset);
        let assistant = HanAssistant::new(p.preset.l_max).map_err(anyhow::Error::msg)?;
        let tasks = p.tasks(s)?;
        let exec = if v.skyline {
            &mut self.skyline
        } else {
            &mut self.plain
        };
        let mut psi: Box<dyn IntentionPolicy> = match agent {
            Agent::Policy(psi) => psi,
            Agent::Learned(actor, decoding) => Box::new(LearnedIntention::new(
                actor.clone(),
                p.backend.device(),
                exec.features(),
                decoding,
            )),
        };
        // Every (agent, split) pair draws from its own stream.
        let mut rng = Rng::seed_from_u64(p.preset.seed ^ ((s as u64) << 8));
        Ok(run_agent(
            &p.world.world,
            &assistant,
            &env,
            &tasks,
            exec,
            &mut *psi,
            &mut rng,
            p.preset.eval_batch,
            record,
        ))
    }

    /// [`Evaluator::run`] aggregated into one table row named `name`.
    pub fn row(
        &mut self,
        name: &str,
        v: &Variant,
        s: Split,
        agent: Agent,
    ) -> anyhow::Result<EvalRow> {
        Ok(EvalRow::from_results(
            name,
            s,
            &self.run(v, s, agent, false)?,
        ))
    }
}

pub fn variant_name(v: &Variant) -> String {
    let mut s = format!("L={} H={} cost={:?}", v.stack_size, v.horizon, v.costs);
    if v.uncooperative {
        s.push_str(" uncooperative");
    }
    if v.skyline {
        s.push_str(" skyline");
    }
    s
}

/// Mean counts of Cur, Goal, Sub, Do over results (the random baseline's budgets).
pub fn mean_budgets(results: &[EpisodeResult<World>]) -> Budgets {
    let n = results.len().max(1) as f32;
    let m = |i: Intention| {
        results
            .iter()
            .map(|r| r.counts[i.index()] as f32)
            .sum::<f32>()
            / n
    };
    Budgets {
        cur: m(Intention::Cur),
        goal: m(Intention::Goal),
        sub: m(Intention::Sub),
        r#do: m(Intention::Do),
    }
}

fn mean_cost(results: &[EpisodeResult<World>]) -> f64 {
    results.iter().map(|r| f64::from(r.total_cost)).sum::<f64>() / results.len().max(1) as f64
}

/// Where an experiment writes: `results/<preset>[-<world>]/`.
pub fn results_dir(root: &Path, preset: &Preset, source: &WorldSource) -> PathBuf {
    match source {
        WorldSource::Procedural => root.join(&preset.name),
        s => root.join(format!("{}-{}", preset.name, s.name())),
    }
}

fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    write_atomic(path, |f| f.write_all(text.as_bytes()))
}

fn stamp(p: &Pipeline, experiment: &str) -> String {
    format!(
        "# experiment {experiment} · preset {} · world {} · seed {} · backend {}\n{}",
        p.preset.name,
        p.world.source.name(),
        p.preset.seed,
        p.backend.name(),
        p.preset.to_toml()
    )
}

/// Table 1 and Figure 2.
pub fn main_experiment(p: &Pipeline, out: &Path) -> anyhow::Result<Vec<EvalRow>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let exec = p.pretrained()?;
    let base = Variant::of(&p.preset);
    let ours = p.trained(&exec, &base)?;
    let unco = Variant {
        uncooperative: true,
        ..base.clone()
    };
    let unco_actor = p.trained(&exec, &unco)?;
    let sky = Variant {
        skyline: true,
        ..base.clone()
    };
    let sky_actor = p.trained(&exec, &sky)?;

    let mut ev = Evaluator::new(p, &exec);

    // Tuning on validation: the random baseline's budgets and the uncertainty thresholds.
    let mut val_results: Vec<EpisodeResult<World>> = Vec::new();
    let mut fig_rows: Vec<EvalRow> = Vec::new();
    let mut env_results: Vec<EpisodeResult<World>> = Vec::new();
    for s in Split::VAL {
        let r = ev.run(&base, s, Agent::Learned(&ours, Decoding::Sample), true)?;
        fig_rows.push(EvalRow::from_results("learned_rl", s, &r));
        val_results.extend(r.iter().cloned());
        if s == Split::ValUnseenEnv {
            env_results = r;
        }
    }
    let budgets = mean_budgets(&val_results);
    let mut thresholds: Vec<(ThresholdAgent, f64)> = Vec::new();
    for signal in [Signal::TopProb, Signal::Entropy] {
        for request in [Intention::Cur, Intention::Sub] {
            let mut best: Option<(ThresholdAgent, f64)> = None;
            for threshold in ThresholdAgent::grid(signal) {
                let agent = ThresholdAgent {
                    signal,
                    threshold,
                    request,
                };
                let mut all = Vec::new();
                for s in Split::VAL {
                    all.extend(ev.run(&base, s, Agent::Policy(Box::new(agent)), false)?);
                }
                let c = mean_cost(&all);
                if best.is_none_or(|(_, b)| c < b) {
                    best = Some((agent, c));
                }
            }
            thresholds.push(best.expect("the grid is not empty"));
        }
    }

    let mut rows: Vec<EvalRow> = Vec::new();
    for s in Split::TEST {
        for kind in RuleKind::ALL {
            rows.push(ev.row(
                kind.name(),
                &base,
                s,
                Agent::Policy(Box::new(RuleAgent { kind })),
            )?);
        }
        let random = RandomBudgets::new(budgets).expect("budgets ≥ 0");
        rows.push(ev.row("random_matched", &base, s, Agent::Policy(Box::new(random)))?);
        for &(agent, _) in &thresholds {
            rows.push(ev.row(
                &ThresholdAgent::name(agent.signal, agent.request),
                &base,
                s,
                Agent::Policy(Box::new(agent)),
            )?);
        }
        for (name, decoding) in [
            ("learned_rl", Decoding::Sample),
            ("learned_rl_greedy", Decoding::Greedy),
        ] {
            rows.push(ev.row(name, &base, s, Agent::Learned(&ours, decoding))?);
        }
        rows.push(ev.row(
            "learned_rl_uncooperative",
            &unco,
            s,
            Agent::Learned(&unco_actor, Decoding::Sample),
        )?);
        rows.push(ev.row(
            "skyline_perfect_subgoals",
            &sky,
            s,
            Agent::Learned(&sky_actor, Decoding::Sample),
        )?);
    }
    write_csv(&out.join("table1_test_long.csv"), &rows)?;
    write_text(&out.join("table1_test.csv"), &paper_shape(&rows))?;
    let mut notes = stamp(p, "main");
    notes.push_str(&format!(
        "\n# random_matched budgets (learned_rl's mean counts on validation): {budgets:?}\n"
    ));
    for (agent, cost) in &thresholds {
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
        print!("{}", paper_table(&rows));
        println!(
            "preset, seed, thresholds and budgets: {}",
            out.join("table1_config.txt").display()
        );
    }

    // Figure 2a: requests per validation split; 2b: share of each request by time step.
    let groups: Vec<String> = ["Cur", "Goal", "Sub", "Do"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let series: Vec<String> = fig_rows.iter().map(|r| r.split.clone()).collect();
    let values: Vec<Vec<f64>> = fig_rows
        .iter()
        .map(|r| vec![r.cur, r.goal, r.sub, r.r#do])
        .collect();
    crate::plot::grouped_bars(
        &out.join("figure2a_actions_per_split.png"),
        "learned-RL ψθ: requests per episode (validation)",
        "mean count per episode",
        &groups,
        &series,
        &values,
    )?;
    let env = base.env(&p.preset);
    let h = env.horizon;
    let mut share = vec![vec![0.0f64; h]; 4];
    let mut totals = vec![0.0f64; h];
    for e in &env_results {
        for st in &e.steps {
            let t = st.t as usize;
            if t < h {
                totals[t] += 1.0;
                if let Some(k) = [
                    Intention::Cur,
                    Intention::Goal,
                    Intention::Sub,
                    Intention::Do,
                ]
                .iter()
                .position(|&a| a == st.outcome.asked)
                {
                    share[k][t] += 1.0;
                }
            }
        }
    }
    let last = totals.iter().rposition(|&n| n >= 5.0).map_or(1, |t| t + 1);
    let xs: Vec<f64> = (1..=last).map(|t| t as f64).collect();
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
        &out.join("figure2b_actions_over_time.png"),
        "learned-RL ψθ on val UnseenEnv: intention share by step",
        "time step t",
        "share of live episodes",
        &xs,
        &groups,
        &ys,
    )?;
    let mut csv = String::from("t,cur,goal,sub,do,live_episodes\n");
    for t in 0..last {
        csv.push_str(&format!(
            "{},{:.4},{:.4},{:.4},{:.4},{}\n",
            t + 1,
            ys[0][t],
            ys[1][t],
            ys[2][t],
            ys[3][t],
            totals[t]
        ));
    }
    write_text(&out.join("figure2b_actions_over_time.csv"), &csv)?;
    write_csv(&out.join("figure2a_actions_per_split.csv"), &fig_rows)?;
    Ok(rows)
}

/// [`paper_shape`] as an aligned text table for the terminal.
pub fn paper_table(rows: &[EvalRow]) -> String {
    let mut out = format!(
        "{:<28} {:>9} {:>9} {:>9} {:>5} {:>5} {:>5} {:>5}\n",
        "agent", "UnseenStr", "UnseenObj", "UnseenEnv", "Cur", "Goal", "Sub", "Do"
    );
    for line in paper_shape(rows).lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        out.push_str(&format!(
            "{:<28} {:>9} {:>9} {:>9} {:>5} {:>5} {:>5} {:>5}\n",
            f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7]
        ));
    }
    out
}

/// Rows in the layout of `../shared/paper/table1_test.csv`: one line per agent, success per test
/// split, and the mean counts averaged over the three test splits.
pub fn paper_shape(rows: &[EvalRow]) -> String {
    let mut agents: Vec<&str> = Vec::new();
    for r in rows {
        if !agents.contains(&r.agent.as_str()) {
            agents.push(&r.agent);
        }
    }
    let mut out = String::from(
        "agent,success_unseen_str,success_unseen_obj,success_unseen_env,cur,goal,sub,do\n",
    );
    for a in agents {
        let mine: Vec<&EvalRow> = rows.iter().filter(|r| r.agent == a).collect();
        out.push_str(&format!("{a},{}\n", paper_columns(&mine)));
    }
    out
}

/// One agent's rows as the paper's columns: success per test/validation split, then the mean
/// Cur, Goal, Sub, Do counts over the splits.
fn paper_columns(mine: &[&EvalRow]) -> String {
    let succ = |suffix: &str| {
        mine.iter()
            .find(|r| r.split.ends_with(suffix))
            .map_or(String::new(), |r| format!("{:.1}", r.success))
    };
    let n = mine.len().max(1) as f64;
    let m = |f: fn(&EvalRow) -> f64| format!("{:.1}", mine.iter().map(|r| f(r)).sum::<f64>() / n);
    [
        succ("unseen_str"),
        succ("unseen_obj"),
        succ("unseen_env"),
        m(|r| r.cur),
        m(|r| r.goal),
        m(|r| r.sub),
        m(|r| r.r#do),
    ]
    .join(",")
}

/// Table 2: ψθ trained and evaluated with L = 1, 2, 3 (validation).
pub fn stack_experiment(p: &Pipeline, out: &Path) -> anyhow::Result<Vec<EvalRow>> {
    std::fs::create_dir_all(out)?;
    let exec = p.pretrained()?;
    let mut ev = Evaluator::new(p, &exec);
    let mut rows = Vec::new();
    let mut text = String::from(
        "stack_size,success_unseen_str,success_unseen_obj,success_unseen_env,cur,goal,sub,do\n",
    );
    for l in 1..=3 {
        let v = Variant {
            stack_size: l,
            ..Variant::of(&p.preset)
        };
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
        text.push_str(&format!(
            "{l},{}\n",
            paper_columns(&mine.iter().collect::<Vec<_>>())
        ));
        rows.extend(mine);
    }
    write_text(&out.join("table2_val_stack_size.csv"), &text)?;
    write_csv(&out.join("table2_val_stack_size_long.csv"), &rows)?;
    write_text(&out.join("table2_config.txt"), &stamp(p, "stack"))?;
    if !p.quiet {
        print!("{}", table(&rows));
    }
    Ok(rows)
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
        &COSTS,
        |x| Variant {
            costs: Costs::uniform(x as f32),
            ..Variant::of(&p.preset)
        },
    )
}

/// The time-limit sweep of §6: H ∈ {10, 20, 30} at the preset's costs (validation).
pub fn horizon_experiment(p: &Pipeline, out: &Path) -> anyhow::Result<Vec<EvalRow>> {
    let xs: Vec<f64> = HORIZONS.iter().map(|&h| h as f64).collect();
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
        &xs,
        |x| Variant {
            horizon: x as usize,
            ..Variant::of(&p.preset)
        },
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
    xs: &[f64],
    variant: impl Fn(f64) -> Variant,
) -> anyhow::Result<Vec<EvalRow>> {
    std::fs::create_dir_all(out)?;
    let exec = p.pretrained()?;
    let mut ev = Evaluator::new(p, &exec);
    let mut rows = Vec::new();
    let mut success = vec![Vec::new(); 3];
    let mut actions = vec![Vec::new(); 4];
    let mut csv = format!("{},split,success,cur,goal,sub,do\n", sw.name);
    for &x in xs {
        let v = variant(x);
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
            csv.push_str(&format!(
                "{x},{},{:.1},{:.2},{:.2},{:.2},{:.2}\n",
                row.split, row.success, row.cur, row.goal, row.sub, row.r#do
            ));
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
    let split_names: Vec<String> = Split::VAL.iter().map(|s| s.name().to_string()).collect();
    crate::plot::lines(
        &out.join(sw.files[0]),
        &format!("Effect of {} on success (validation)", sw.name),
        sw.x_label,
        "success rate (%)",
        xs,
        &split_names,
        &success,
    )?;
    let names: Vec<String> = ["Cur", "Goal", "Sub", "Do"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    crate::plot::lines(
        &out.join(sw.files[1]),
        &format!("Effect of {} on actions (validation)", sw.name),
        sw.x_label,
        "mean count per episode",
        xs,
        &names,
        &actions,
    )?;
    write_text(&out.join(sw.files[2]), &csv)?;
    write_text(&out.join(sw.files[3]), &stamp(p, sw.name))?;
    if !p.quiet {
        print!("{csv}");
    }
    Ok(rows)
}
