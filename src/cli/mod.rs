//! The `hari` command line: one subcommand per verb, each a thin call into the library.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, Parser, Subcommand};
use rand::SeedableRng;

use crate::agents::learned::{Decoding, LearnedExec, LearnedIntention, SkylineExec};
use crate::agents::{NoisyOracle, Oracle, RandomBudgets, RuleAgent, RuleKind};
use crate::config::Preset;
use crate::eval::{EvalRow, csv_string, run_agent, table, write_csv, write_trace};
use crate::framework::{ExecutionPolicy, IntentionPolicy, Rng};
use crate::han::assistant::HanAssistant;
use crate::han::description::{DescKind, HanDesc};
use crate::han::source::{LoadedWorld, WorldSource, datasets, load_world};
use crate::han::stats::world_stats;
use crate::han::tasks::{Dataset, Split, write_atomic};
use crate::han::world::World;
use crate::train::a2c::Exec;

#[derive(Parser, Debug)]
#[command(
    name = "hari",
    version,
    about = "HARI: learning when and what to ask a human (Nguyen, Bisk, Daumé III, ICML 2022)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Evaluate agents: success rate and mean Cur/Goal/Sub/Do counts per split.
    Eval(EvalArgs),
    /// Inspect the world: `stats` or `export`.
    World {
        #[command(subcommand)]
        command: WorldCommand,
    },
    /// Print one description of one viewpoint as JSON feature sets.
    Describe(DescribeArgs),
    /// Write the nine datasets and the vocabulary to disk (JSON lines, stamped with seed and config).
    Data(DataArgs),
    /// Pre-train the execution policy π̂ with DAgger (reused when already done; resumes).
    Pretrain(PretrainArgs),
    /// Train ψθ with critic pre-training + A2C on top of the pre-trained π̂.
    Train(TrainArgs),
    /// Serve a local web page where a person assists the trained agent or plays the agent.
    Play(PlayArgs),
    /// Run an experiment of §6 end to end: main (Table 1, Figure 2), stack (Table 2), cost (Figure 3), horizon or all.
    Experiment(ExperimentArgs),
}

/// Where runs go and which backend runs the models.
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// Backend: flex (default) or ndarray; wgpu / cuda in a build with that cargo feature.
    #[arg(long, default_value = "flex")]
    pub backend: String,
    /// Folder of run directories (checkpoints, metrics).
    #[arg(long, default_value = "runs")]
    pub runs: PathBuf,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
    /// Show burn-train's live dashboard while a stage trains (a build with the `tui` feature).
    #[arg(long, conflicts_with = "quiet")]
    pub tui: bool,
    /// Finished stages to reuse instead of training them (default: `results/<preset>/stages`,
    /// where `hari experiment` leaves the stages behind its tables, when that folder exists).
    #[arg(long)]
    pub stages: Option<PathBuf>,
    /// Train every stage that `--runs` lacks, ignoring committed stages.
    #[arg(long)]
    pub retrain: bool,
    /// Never train: fail, naming the stage, when one is neither in `--runs` nor in the stages.
    #[arg(long, conflicts_with = "retrain")]
    pub reuse_only: bool,
}

#[derive(Args, Debug)]
pub struct PretrainArgs {
    #[command(flatten)]
    pub world: WorldArgs,
    #[command(flatten)]
    pub run: RunArgs,
}

/// Overrides of the intention environment that define a training variant.
#[derive(Args, Debug, Clone)]
pub struct VariantArgs {
    /// cooperative or uncooperative (answers a random request instead of the one asked).
    #[arg(long, default_value = "cooperative")]
    pub assistant: String,
    /// π̂ fulfils subgoals perfectly (the skyline of Table 1).
    #[arg(long)]
    pub skyline: bool,
    /// Goal stack size L.
    #[arg(long)]
    pub stack_size: Option<usize>,
    /// Cost of each Cur, Goal, Sub and Do.
    #[arg(long)]
    pub cost: Option<f32>,
    /// Horizon H.
    #[arg(long)]
    pub horizon: Option<usize>,
}

impl VariantArgs {
    fn apply(&self, preset: &mut Preset) -> anyhow::Result<crate::experiment::Variant> {
        if let Some(l) = self.stack_size {
            preset.env.stack_size = l;
        }
        if let Some(h) = self.horizon {
            preset.env.horizon = h;
        }
        if let Some(c) = self.cost {
            preset.env.costs = crate::framework::Costs::uniform(c);
        }
        preset.env.uncooperative = match self.assistant.as_str() {
            "cooperative" => false,
            "uncooperative" => true,
            s => bail!("--assistant {s}: expected cooperative or uncooperative"),
        };
        preset.validate().context("command-line overrides")?;
        let mut v = crate::experiment::Variant::of(preset);
        v.skyline = self.skyline;
        Ok(v)
    }
}

#[derive(Args, Debug)]
pub struct TrainArgs {
    #[command(flatten)]
    pub world: WorldArgs,
    #[command(flatten)]
    pub run: RunArgs,
    #[command(flatten)]
    pub variant: VariantArgs,
}

#[derive(Args, Debug)]
pub struct ExperimentArgs {
    /// main (Table 1, Figure 2), stack / stack_size (Table 2), cost / cost_sweep (Figure 3),
    /// horizon (the cost figure's time limits H = 10, 20, 30) or all.
    pub name: String,
    #[command(flatten)]
    pub world: WorldArgs,
    #[command(flatten)]
    pub run: RunArgs,
    /// Folder for tables and figures (a subfolder per preset).
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
}

fn pipeline(
    world: &WorldArgs,
    run: &RunArgs,
    preset: Preset,
) -> anyhow::Result<crate::experiment::Pipeline> {
    let backend: crate::model::BackendKind = run.backend.parse()?;
    let source = WorldSource::parse(&world.world, world.mp3d_dir.clone())?;
    let default_stages =
        crate::experiment::results_dir(Path::new("results"), &preset, &source).join("stages");
    let mut p =
        crate::experiment::Pipeline::new(preset, &source, run.runs.clone(), backend, run.quiet)?;
    p.stages = match (&run.stages, run.retrain) {
        (_, true) => None,
        (Some(dir), _) => {
            anyhow::ensure!(dir.is_dir(), "--stages {}: no such folder", dir.display());
            Some(dir.clone())
        }
        (None, _) => default_stages.is_dir().then_some(default_stages),
    };
    p.reuse_only = run.reuse_only;
    anyhow::ensure!(
        !run.tui || cfg!(feature = "tui"),
        "--tui: this build has no dashboard (build with `--features tui`)"
    );
    p.tui = run.tui;
    Ok(p)
}

/// Options shared by every command that builds a world.
#[derive(Args, Debug, Clone)]
pub struct WorldArgs {
    /// Preset name (tiny, small, paper) or a path to a preset TOML file.
    #[arg(long, default_value = "tiny")]
    pub preset: String,
    /// Where houses come from: procedural, mp3d or mp3d-public.
    #[arg(long, default_value = "procedural")]
    pub world: String,
    /// Matterport3D folder (for --world mp3d / mp3d-public).
    #[arg(long)]
    pub mp3d_dir: Option<PathBuf>,
}

impl WorldArgs {
    fn load(&self) -> anyhow::Result<(Preset, LoadedWorld)> {
        let preset = load_preset(&self.preset)?;
        let source = WorldSource::parse(&self.world, self.mp3d_dir.clone())?;
        let world = load_world(&preset, &source)?;
        Ok((preset, world))
    }
}

#[derive(Subcommand, Debug)]
pub enum WorldCommand {
    /// Node count, degree, diameter, path lengths, rooms per house, objects per viewpoint.
    Stats {
        #[command(flatten)]
        world: WorldArgs,
        /// Also write the table as CSV.
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Write the houses as JSON.
    Export {
        #[command(flatten)]
        world: WorldArgs,
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Args, Debug)]
pub struct DescribeArgs {
    #[command(flatten)]
    pub world: WorldArgs,
    /// House id or index.
    #[arg(long)]
    pub house: String,
    /// Viewpoint index.
    #[arg(long)]
    pub node: u16,
    /// state (d^s, 5 m) or goal (d^g, 3 m).
    #[arg(long, default_value = "state")]
    pub view: String,
    /// dense or sparse.
    #[arg(long, default_value = "dense")]
    pub density: String,
}

#[derive(Args, Debug)]
pub struct DataArgs {
    #[command(flatten)]
    pub world: WorldArgs,
    /// Output folder (default runs/<preset>-<world>/data).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct PlayArgs {
    #[command(flatten)]
    pub world: WorldArgs,
    #[command(flatten)]
    pub run: RunArgs,
    /// Port on 127.0.0.1 (0: any free port); the address is printed once the server listens.
    #[arg(long, default_value_t = 8765)]
    pub port: u16,
    /// The agent a person assists: learned_rl (the trained π̂ + ψθ, sampled), learned_rl_greedy
    /// or a rule-based agent of `hari eval`.
    #[arg(long, default_value = "learned_rl")]
    pub agent: String,
    /// Its execution policy: learned (the pre-trained π̂), oracle or noisy:p.
    #[arg(long, default_value = "learned")]
    pub exec: String,
    /// Exchange log, JSON lines: appended and synced per exchange, replayed on restart
    /// (default runs/play/<preset>-<world>/exchanges.jsonl).
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Finished episodes in `hari eval --trace` format (default: trace.jsonl beside the log).
    #[arg(long)]
    pub trace: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct EvalArgs {
    #[command(flatten)]
    pub world: WorldArgs,
    /// A split name, `val`, `test` (default) or `all`.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// An agent (no_assistance, dense_goal, dense_state, dense_goal_and_state, random_matched;
    /// learned_rl or learned_rl_greedy: the trained ψθ, sampled or greedy, trained first if
    /// needed) or `all` (the rule-based agents).
    #[arg(long, default_value = "all")]
    pub agent: String,
    /// Execution policy: learned (π̂ pre-trained with DAgger for this preset; trained first if
    /// needed), oracle, or noisy:p (optimal move with probability p).
    #[arg(long, default_value = "learned")]
    pub exec: String,
    #[command(flatten)]
    pub variant: VariantArgs,
    /// Write every episode as a JSON line here.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Write the table as CSV here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Read datasets from this folder (written by `hari data`) instead of building them.
    #[arg(long)]
    pub data: Option<PathBuf>,
    #[command(flatten)]
    pub run: RunArgs,
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Eval(a) => eval(a),
        Command::Play(a) => play(a),
        Command::Pretrain(a) => {
            let preset = load_preset(&a.world.preset)?;
            let p = pipeline(&a.world, &a.run, preset)?;
            p.pretrained()?;
            println!("π̂ ready: {}", p.pretrain_dir()?.path.display());
            Ok(())
        }
        Command::Train(a) => {
            let mut preset = load_preset(&a.world.preset)?;
            let v = a.variant.apply(&mut preset)?;
            let p = pipeline(&a.world, &a.run, preset)?;
            let exec = p.pretrained()?;
            let actor = p.trained(&exec, &v)?;
            let mut ev = crate::experiment::Evaluator::new(&p, &exec);
            let mut rows = Vec::new();
            for s in Split::VAL {
                for (name, decoding) in [
                    ("learned_rl", Decoding::Sample),
                    ("learned_rl_greedy", Decoding::Greedy),
                ] {
                    rows.push(ev.row(
                        name,
                        &v,
                        s,
                        crate::experiment::Agent::Learned(&actor, decoding),
                    )?);
                }
            }
            println!("{}", crate::experiment::variant_name(&v));
            print!("{}", table(&rows));
            Ok(())
        }
        Command::Experiment(a) => {
            let preset = load_preset(&a.world.preset)?;
            let names: Vec<&str> = match a.name.as_str() {
                "all" => vec!["main", "stack", "cost", "horizon"],
                "stack_size" => vec!["stack"],
                "cost_sweep" => vec!["cost"],
                n @ ("main" | "stack" | "cost" | "horizon") => vec![n],
                n => bail!(
                    "unknown experiment '{n}': expected main, stack (stack_size), cost (cost_sweep), horizon or all"
                ),
            };
            let p = pipeline(&a.world, &a.run, preset)?;
            let out = crate::experiment::results_dir(&a.out, &p.preset, &p.world.source);
            for n in names {
                match n {
                    "main" => crate::experiment::main_experiment(&p, &out)?,
                    "stack" => crate::experiment::stack_experiment(&p, &out)?,
                    "cost" => crate::experiment::cost_experiment(&p, &out)?,
                    _ => crate::experiment::horizon_experiment(&p, &out)?,
                };
                println!("experiment {n}: results in {}", out.display());
            }
            // The trained stages behind the tables, so that they can be re-evaluated (and
            // checked) without retraining.
            p.export_stages(&out.join("stages"))?;
            Ok(())
        }
        Command::World {
            command: WorldCommand::Stats { world, csv },
        } => {
            let (_, w) = world.load()?;
            let stats = world_stats(&w.world.houses);
            println!(
                "world {} ({} houses)",
                w.source.name(),
                w.world.houses.len()
            );
            print!("{}", stats.table());
            if let Some(report) = w.stamp.get("report") {
                // Matterport3D worlds: what the loader inferred and repaired.
                println!("loader report: {}", serde_json::to_string_pretty(report)?);
            }
            if let Some(path) = csv {
                write_atomic(&path, |f| {
                    writeln!(f, "statistic,min,median,max")?;
                    for (name, s) in stats.rows() {
                        writeln!(f, "{name},{},{},{}", s.min, s.median, s.max)?;
                    }
                    Ok(())
                })?;
            }
            Ok(())
        }
        Command::World {
            command: WorldCommand::Export { world, out },
        } => {
            let (_, w) = world.load()?;
            export(&w, &out)
        }
        Command::Describe(a) => describe(a),
        Command::Data(a) => {
            let (preset, w) = a.world.load()?;
            let dir = a.out.unwrap_or_else(|| {
                PathBuf::from(format!("runs/{}-{}/data", preset.name, w.source.name()))
            });
            for d in datasets(&preset, &w)? {
                let path = dir.join(format!("{}.jsonl", d.header.split.name()));
                d.save(&path)?;
                println!(
                    "{:<16} {:>6} tasks  {}",
                    d.header.split.name(),
                    d.tasks.len(),
                    path.display()
                );
            }
            let vocab = serde_json::json!({"tokens": w.world.tokens.names, "frequent_objects": w.world.frequent, "world": w.stamp});
            write_atomic(&dir.join("vocab.json"), |f| {
                serde_json::to_writer_pretty(f, &vocab).map_err(std::io::Error::other)
            })?;
            write_atomic(&dir.join("preset.toml"), |f| {
                f.write_all(preset.to_toml().as_bytes())
            })?;
            Ok(())
        }
    }
}

fn export(w: &LoadedWorld, out: &Path) -> anyhow::Result<()> {
    let houses: Vec<serde_json::Value> = w
        .world
        .houses
        .iter()
        .map(|h| {
            let s = &h.spec;
            serde_json::json!({
                "id": s.id,
                "nodes": (0..h.len()).map(|i| serde_json::json!({"id": i, "pos": s.pos[i], "room": s.node_room[i]})).collect::<Vec<_>>(),
                "edges": s.edges,
                "rooms": s.rooms.iter().enumerate().map(|(i, r)| serde_json::json!({"id": i, "name": r.name})).collect::<Vec<_>>(),
                "objects": s.objects.iter().enumerate().map(|(i, o)| serde_json::json!({"id": i, "name": o.name, "pos": o.pos})).collect::<Vec<_>>(),
            })
        })
        .collect();
    let doc = serde_json::json!({"houses": houses, "frequent_objects": w.world.frequent});
    write_atomic(out, |f| {
        serde_json::to_writer(f, &doc).map_err(std::io::Error::other)
    })?;
    println!("wrote {} houses to {}", w.world.houses.len(), out.display());
    Ok(())
}

fn describe(a: DescribeArgs) -> anyhow::Result<()> {
    let (_, w) = a.world.load()?;
    let world = &w.world;
    let house = match world.house_index(&a.house) {
        Some(h) => h,
        None => match a.house.parse::<u16>() {
            Ok(i) if (i as usize) < world.houses.len() => i,
            _ => bail!(
                "--house {}: no such house id, and not an index below {}",
                a.house,
                world.houses.len()
            ),
        },
    };
    let n = world.house(house).len();
    if a.node as usize >= n {
        bail!(
            "--node {}: house {} has viewpoints 0..{}",
            a.node,
            world.house(house).id(),
            n
        );
    }
    let kind = match (a.view.as_str(), a.density.as_str()) {
        ("state", "dense") => DescKind::StateDense,
        ("state", "sparse") => DescKind::StateSparse,
        ("goal", "dense") => DescKind::GoalDense,
        ("goal", "sparse") => DescKind::GoalSparse,
        ("state" | "goal", d) => bail!("--density {d}: expected dense or sparse"),
        (v, _) => bail!("--view {v}: expected state or goal"),
    };
    let mut feats = Vec::new();
    world.features(
        HanDesc {
            house,
            node: a.node,
            kind,
            extra: u32::MAX,
        },
        &mut feats,
    );
    let json: Vec<serde_json::Value> = feats
        .iter()
        .map(|f| {
            serde_json::json!({"name": world.tokens.name(f.name), "type": format!("{:?}", f.kind), "horz": f.horz, "vert": f.vert, "dist": f.dist})
        })
        .collect();
    println!("{}", serde_json::to_string_pretty(&json)?);
    Ok(())
}

/// The rule-based agents of Table 1 by name.
const AGENTS: [&str; 5] = [
    "no_assistance",
    "dense_goal",
    "dense_state",
    "dense_goal_and_state",
    "random_matched",
];

fn parse_exec(s: &str) -> anyhow::Result<Box<dyn ExecutionPolicy<World>>> {
    if s == "oracle" {
        return Ok(Box::new(Oracle));
    }
    if let Some(p) = s.strip_prefix("noisy:") {
        let p: f32 = p
            .parse()
            .with_context(|| format!("--exec {s}: p must be a number in [0, 1]"))?;
        return Ok(Box::new(NoisyOracle::new(p).map_err(anyhow::Error::msg)?));
    }
    bail!("--exec {s}: expected learned, oracle or noisy:p")
}

/// The learned ψθ's names in `hari eval`, with their decoding.
const LEARNED: [(&str, Decoding); 2] = [
    ("learned_rl", Decoding::Sample),
    ("learned_rl_greedy", Decoding::Greedy),
];

fn learned_decoding(name: &str) -> Option<Decoding> {
    LEARNED.iter().find(|(n, _)| *n == name).map(|&(_, d)| d)
}

fn make_agent(name: &str, preset: &Preset) -> anyhow::Result<Box<dyn IntentionPolicy>> {
    if let Some(k) = RuleKind::ALL.into_iter().find(|k| k.name() == name) {
        return Ok(Box::new(RuleAgent { kind: k }));
    }
    if name == "random_matched" {
        return Ok(Box::new(
            RandomBudgets::new(preset.random_budgets).map_err(anyhow::Error::msg)?,
        ));
    }
    bail!(
        "unknown agent '{name}': expected one of {}, learned_rl, learned_rl_greedy or all",
        AGENTS.join(", ")
    )
}

fn eval(a: EvalArgs) -> anyhow::Result<()> {
    let splits: Vec<Split> = match a.split.as_str() {
        "test" => Split::TEST.to_vec(),
        "val" => Split::VAL.to_vec(),
        "all" => Split::VAL.iter().chain(&Split::TEST).copied().collect(),
        s => vec![Split::parse(s).map_err(anyhow::Error::msg)?],
    };
    let agents: Vec<String> = if a.agent == "all" {
        AGENTS.iter().map(|s| s.to_string()).collect()
    } else {
        vec![a.agent.clone()]
    };
    let mut preset = load_preset(&a.world.preset)?;
    let variant = a.variant.apply(&mut preset)?;
    let wants_psi = agents.iter().any(|n| learned_decoding(n).is_some());
    for name in &agents {
        if learned_decoding(name).is_none() {
            make_agent(name, &preset)?;
        }
    }
    if wants_psi && a.exec != "learned" {
        bail!(
            "--agent {}: ψθ reads the trained π̂'s outputs, so it needs --exec learned (got --exec {})",
            a.agent,
            a.exec
        );
    }
    let source = WorldSource::parse(&a.world.world, a.world.mp3d_dir.clone())?;
    // π̂ (and ψθ, when asked for) for this preset, pre-trained / trained first if needed.
    let learned = if a.exec == "learned" {
        let p = pipeline(&a.world, &a.run, preset.clone())?;
        let model = p.pretrained()?;
        let actor = if wants_psi {
            Some(p.trained(&model, &variant)?)
        } else {
            None
        };
        Some((model, p.backend.device(), actor))
    } else {
        parse_exec(&a.exec)?;
        None
    };
    let w = load_world(&preset, &source)?;
    let all: Vec<Dataset> = match &a.data {
        Some(dir) => splits
            .iter()
            .map(|s| {
                let path = dir.join(format!("{}.jsonl", s.name()));
                let d = Dataset::load(&path)?;
                d.check(&w.world, &path)?;
                Ok(d)
            })
            .collect::<anyhow::Result<_>>()?,
        None => datasets(&preset, &w)?
            .into_iter()
            .filter(|d| splits.contains(&d.header.split))
            .collect(),
    };
    let assistant = HanAssistant::new(preset.l_max).map_err(anyhow::Error::msg)?;
    let mut trace = a.trace.as_ref().map(|p| (p.clone(), Vec::<u8>::new()));
    // One executor for every (agent, split) run, so π̂ encodes each fixed description once; with
    // π̂, also the outputs it shares with ψθ.
    let (mut exec, features): (Box<dyn ExecutionPolicy<World>>, _) = match &learned {
        Some((model, device, _)) => {
            let k = preset.intent_model.top_k;
            let exec = Exec::new(
                LearnedExec::new(model.clone(), device.clone(), k)
                    .with_stack_context(preset.intent_model.stack_context),
                variant.skyline,
            );
            let features = exec.features();
            (Box::new(exec), Some(features))
        }
        None if variant.skyline => (Box::new(SkylineExec::new(parse_exec(&a.exec)?)), None),
        None => (parse_exec(&a.exec)?, None),
    };
    let mut rows: Vec<EvalRow> = Vec::new();
    for name in &agents {
        for d in &all {
            let tasks = d.framework_tasks(&w.world)?;
            let mut policy: Box<dyn IntentionPolicy> = match (learned_decoding(name), &learned) {
                (Some(decoding), Some((_, device, Some(actor)))) => {
                    Box::new(LearnedIntention::new(
                        actor.clone(),
                        device.clone(),
                        features.clone().expect("π̂ shares its outputs"),
                        decoding,
                    ))
                }
                _ => make_agent(name, &preset)?,
            };
            // Every (agent, split) pair draws from its own stream, so adding agents changes nothing else.
            let mut rng = Rng::seed_from_u64(preset.seed ^ (d.header.split as u64) << 8);
            let results = run_agent(
                &w.world,
                &assistant,
                &preset.env,
                &tasks,
                &mut exec,
                &mut *policy,
                &mut rng,
                preset.eval_batch,
                trace.is_some(),
            );
            if let Some((_, buf)) = trace.as_mut() {
                write_trace(buf, name, d, &results, &preset.env, preset.l_max)?;
            }
            rows.push(EvalRow::from_results(name, d.header.split, &results));
        }
    }
    println!(
        "preset {} · world {} · seed {} · exec {} · L = {} · H = {} · assistant {} · costs {:?}",
        preset.name,
        w.source.name(),
        preset.seed,
        a.exec,
        preset.env.stack_size,
        preset.env.horizon,
        a.variant.assistant,
        preset.env.costs
    );
    print!("{}", table(&rows));
    println!();
    print!("{}", csv_string(&rows));
    if let Some(path) = &a.csv {
        write_csv(path, &rows)?;
    }
    if let Some((path, buf)) = trace {
        write_atomic(&path, |f| f.write_all(&buf))?;
    }
    Ok(())
}

fn play(a: PlayArgs) -> anyhow::Result<()> {
    let preset = load_preset(&a.world.preset)?;
    let source = WorldSource::parse(&a.world.world, a.world.mp3d_dir.clone())?;
    let decoding = learned_decoding(&a.agent);
    if decoding.is_none() {
        make_agent(&a.agent, &preset)?;
    }
    let log = a.log.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "runs/play/{}-{}/exchanges.jsonl",
            preset.name,
            source.name()
        ))
    });
    let trace = a
        .trace
        .clone()
        .unwrap_or_else(|| log.with_file_name("trace.jsonl"));
    let (world, datasets, make) = play_agent(&a, &preset, &source, decoding)?;
    let served: Vec<Split> = Split::VAL.iter().chain(&Split::TEST).copied().collect();
    let setup = crate::play::PlaySetup {
        world,
        datasets: datasets
            .into_iter()
            .filter(|d| served.contains(&d.header.split))
            .collect(),
        env: preset.env.clone(),
        assistant: HanAssistant::new(preset.l_max).map_err(anyhow::Error::msg)?,
        seed: preset.seed,
        l_max: preset.l_max,
        agent_name: a.agent.clone(),
        signature: format!(
            "preset {} · world {} · agent {} · exec {}",
            preset.name,
            source.name(),
            a.agent,
            a.exec
        ),
        log,
        trace,
        make_agent: make,
    };
    let play = crate::play::Play::new(setup)?;
    let resumed = play.running();
    crate::play::serve(play, a.port, |addr| {
        println!(
            "hari play: serving http://{addr}/ ({resumed} unfinished episodes resumed from the log)"
        );
        use std::io::Write;
        let _ = std::io::stdout().flush();
    })
}

/// The world, its datasets and the factory of the agent `hari play` lets a person assist.
fn play_agent(
    a: &PlayArgs,
    preset: &Preset,
    source: &WorldSource,
    decoding: Option<Decoding>,
) -> anyhow::Result<(World, Vec<Dataset>, crate::play::MakeAgent)> {
    use crate::play::episode::AgentPair;
    Ok(if a.exec == "learned" {
        let p = pipeline(&a.world, &a.run, preset.clone())?;
        let model = p.pretrained()?;
        let actor = match decoding {
            Some(_) => Some(p.trained(&model, &crate::experiment::Variant::of(preset))?),
            None => None,
        };
        let (device, k, ctx) = (
            p.backend.device(),
            preset.intent_model.top_k,
            preset.intent_model.stack_context,
        );
        let (name, rules) = (a.agent.clone(), preset.clone());
        let make = move || {
            let exec = Exec::new(
                LearnedExec::new(model.clone(), device.clone(), k).with_stack_context(ctx),
                false,
            );
            let policy: Box<dyn IntentionPolicy> = match (&actor, decoding) {
                (Some(actor), Some(d)) => Box::new(LearnedIntention::new(
                    actor.clone(),
                    device.clone(),
                    exec.features(),
                    d,
                )),
                _ => make_agent(&name, &rules)?,
            };
            Ok(AgentPair {
                exec: Box::new(exec),
                policy,
            })
        };
        (p.world.world, p.datasets, Box::new(make))
    } else {
        anyhow::ensure!(
            decoding.is_none(),
            "--agent {}: ψθ reads the trained π̂'s outputs, so it needs --exec learned",
            a.agent
        );
        parse_exec(&a.exec)?;
        let w = load_world(preset, source)?;
        let ds = datasets(preset, &w)?;
        let (name, rules, exec) = (a.agent.clone(), preset.clone(), a.exec.clone());
        let make = move || {
            Ok(AgentPair {
                exec: parse_exec(&exec)?,
                policy: make_agent(&name, &rules)?,
            })
        };
        (w.world, ds, Box::new(make))
    })
}

/// Loads a preset and sizes the CPU thread pool as it says.
fn load_preset(name: &str) -> anyhow::Result<Preset> {
    let preset = Preset::load(name)?;
    crate::model::backend::set_cpu_threads(preset.threads);
    Ok(preset)
}
