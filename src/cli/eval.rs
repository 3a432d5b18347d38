//! `hari eval`: agents by name on splits, through the library's evaluation (one executor for
//! every run, each (agent, split) on its own random stream).

use anyhow::Context;

use super::agents::{Learned, Loaded, load, make_agent, privileged_exec};
use super::choices::AgentArg;
use super::{EvalArgs, trace};
use crate::agents::AgentName;
use crate::agents::FirstIntention;
use crate::agents::exec::Exec;
use crate::atomic::write_atomic;
use crate::config::Preset;
use crate::eval::{
    EvalRow, csv_string, run_agent, split_rng, table, trace_episodes, write_csv, write_trace,
};
use crate::experiment::Variant;
use crate::framework::{ExecutionPolicy, IntentionPolicy};
use crate::han::assistant::HanAssistant;
use crate::han::description::SparseState;
use crate::han::tasks::{Dataset, Split};
use crate::han::world::World;
use crate::probe::{BeliefRecorder, ProbeInput, ProbeResult, ProbeTarget, probes};

pub fn eval(a: EvalArgs) -> anyhow::Result<()> {
    let splits = a.split.splits();
    let agents: Vec<AgentName> = match a.agent {
        AgentArg::All => AgentName::RULES.to_vec(),
        AgentArg::One(name) => vec![name],
    };
    let mut preset = a.world.preset()?;
    let variant = a.variant.apply(&mut preset)?;
    for &name in agents.iter().filter(|n| n.decoding().is_none()) {
        make_agent(name, &preset)?;
    }
    let wants_psi = agents.iter().any(|n| n.decoding().is_some());
    anyhow::ensure!(
        !a.probe_belief || a.exec.is_learned(),
        "--probe-belief reads the learned π̂'s belief b^s, so it needs --exec learned (got --exec {})",
        a.exec
    );
    if wants_psi && !a.exec.is_learned() {
        anyhow::bail!(
            "--agent {}: ψθ reads the trained π̂'s outputs, so it needs --exec learned (got --exec {})",
            a.agent,
            a.exec
        );
    }
    // π̂ (and ψθ, when asked for) for this preset, pre-trained / trained first if needed.
    let mut loaded = load(
        &a.world,
        &a.run,
        &preset,
        a.exec,
        wants_psi.then_some(&variant),
    )?;
    // Before any executor exists, so that π̂ encodes only the rebuilt descriptions.
    if let Some(what) = a.sparse_state {
        loaded.world.set_sparse_state(what);
    }
    let all = eval_datasets(&a, &loaded, &splits)?;
    let mut runner = Runner::new(&a, &preset, &variant, &loaded)?;
    let mut rows = Vec::new();
    for &name in &agents {
        for d in &all {
            rows.push(runner.run(name, d)?);
        }
    }
    println!(
        "preset {} · world {} · seed {} · exec {} · L = {} · H = {} · assistant {} · costs {:?}",
        preset.name,
        loaded.source.name(),
        preset.seed,
        a.exec,
        preset.env.stack_size,
        preset.env.horizon,
        super::choices::name(&a.variant.assistant),
        preset.env.costs
    );
    print!("{}", table(&rows));
    println!();
    print!("{}", csv_string(&rows));
    if let Some(path) = &a.csv {
        write_csv(path, &rows)?;
    }
    if let Some(path) = &a.trace {
        write_atomic(path, |f| f.write_all(&runner.trace))?;
    }
    if a.probe_belief {
        println!();
        print!("{}", probe_table(&runner.probes));
    }
    Ok(())
}

/// The `--probe-belief` table: one line per (agent, split, target, input).
fn probe_table(probes: &[(String, Split, Vec<ProbeResult>)]) -> String {
    let mut s = String::from(
        "linear probes of π̂'s b^s (held out: two folds by viewpoint), accuracy % beside \
         always answering the most frequent class\n\
         agent                                    split             target  from         samples classes accuracy majority\n",
    );
    for (agent, split, results) in probes {
        for r in results {
            s.push_str(&format!(
                "{agent:<40} {:<17} {:<7} {:<12} {:>7} {:>7} {:>8.1} {:>8.1}\n",
                split.name(),
                match r.target {
                    ProbeTarget::Room => "room",
                    ProbeTarget::House => "house",
                },
                match r.input {
                    ProbeInput::Belief => "belief b^s",
                    ProbeInput::Description => "d^s names",
                },
                r.samples,
                r.classes,
                100.0 * r.accuracy,
                100.0 * r.majority
            ));
        }
    }
    s
}

/// The splits to run: built with the world, or read from `--data` (checked against it).
fn eval_datasets(a: &EvalArgs, loaded: &Loaded, splits: &[Split]) -> anyhow::Result<Vec<Dataset>> {
    match &a.data {
        Some(dir) => splits
            .iter()
            .map(|s| {
                let path = dir.join(format!("{}.jsonl", s.name()));
                let d = Dataset::load(&path)?;
                d.check(&loaded.world, &path)?;
                Ok(d)
            })
            .collect(),
        None => Ok(loaded
            .datasets
            .iter()
            .filter(|d| splits.contains(&d.header.split))
            .cloned()
            .collect()),
    }
}

/// One executor for every (agent, split) run, so π̂ encodes each fixed description once; with
/// π̂, also the outputs it shares with ψθ.
struct Runner<'a> {
    a: &'a EvalArgs,
    preset: &'a Preset,
    world: &'a World,
    learned: Option<&'a Learned>,
    exec: Executor,
    assistant: HanAssistant,
    /// The `--trace` lines so far.
    trace: Vec<u8>,
    /// `--probe-belief`'s results so far.
    probes: Vec<(String, Split, Vec<ProbeResult>)>,
}

enum Executor {
    Learned(Box<Exec>),
    Privileged(Box<dyn ExecutionPolicy<World>>),
}

impl<'a> Runner<'a> {
    fn new(
        a: &'a EvalArgs,
        preset: &'a Preset,
        variant: &Variant,
        loaded: &'a Loaded,
    ) -> anyhow::Result<Self> {
        let exec = match &loaded.learned {
            Some(l) => Executor::Learned(Box::new(l.exec(preset, variant.skyline))),
            None => Executor::Privileged(privileged_exec(a.exec, variant.skyline)?),
        };
        Ok(Runner {
            a,
            preset,
            world: &loaded.world,
            learned: loaded.learned.as_ref(),
            exec,
            assistant: HanAssistant::new(preset.l_max)?,
            trace: Vec::new(),
            probes: Vec::new(),
        })
    }

    /// Agent `name` on dataset `d`: its row, and its trace lines and pictures when asked for.
    fn run(&mut self, name: AgentName, d: &Dataset) -> anyhow::Result<EvalRow> {
        let (a, preset) = (self.a, self.preset);
        let tasks = d.framework_tasks(self.world)?;
        let record = a.trace.is_some() || a.render.is_some();
        // Every (agent, split) pair draws from its own stream, so adding agents changes nothing else.
        let mut rng = split_rng(preset.seed, d.header.split);
        // `--probe-belief` reads b^s where π̂ shares it with ψθ.
        let features = match &self.exec {
            Executor::Learned(e) if a.probe_belief => Some(e.features()),
            _ => None,
        };
        // ψθ reads the learned π̂'s outputs; every other ψ runs on whichever executor there is.
        let (mut policy, exec): (Box<dyn IntentionPolicy>, &mut dyn ExecutionPolicy<World>) =
            match &mut self.exec {
                Executor::Learned(exec) => {
                    let psi = match (name.decoding(), self.learned) {
                        (Some(decoding), Some(l)) => {
                            Box::new(l.policy(exec, decoding).context("ψθ was loaded with π̂")?)
                                as Box<dyn IntentionPolicy>
                        }
                        _ => make_agent(name, preset)?,
                    };
                    (psi, &mut **exec)
                }
                Executor::Privileged(exec) => (make_agent(name, preset)?, &mut **exec),
            };
        let label = match a.first_intention {
            Some(first) => {
                policy = Box::new(FirstIntention {
                    inner: policy,
                    first,
                });
                format!("{name}+first_{}", first.name())
            }
            None => name.to_string(),
        };
        let label = match a.sparse_state {
            Some(what) if what != SparseState::FrequentObjects => {
                format!("{label}+sparse_state_{}", what.name())
            }
            _ => label,
        };
        let name = label.as_str();
        let mut recorder = BeliefRecorder::new(exec, features);
        let results = run_agent(
            self.world,
            &self.assistant,
            &preset.env,
            &tasks,
            &mut recorder,
            &mut *policy,
            &mut rng,
            preset.eval_batch,
            record,
        );
        if recorder.features.is_some() {
            let found = probes(self.world, &recorder.samples);
            self.probes.push((name.to_string(), d.header.split, found));
        }
        if record {
            let eps = trace_episodes(name, d, &results, &preset.env, preset.l_max);
            write_trace(&mut self.trace, &eps)?;
            if let Some(dir) = &a.render {
                for (path, _) in trace::render_first(dir, a.render_count, self.world, &eps)? {
                    eprintln!("drew {}", path.display());
                }
            }
        }
        Ok(EvalRow::from_results(name, d.header.split, &results))
    }
}
