//! The `hari` command line: one subcommand per verb, each a thin call into the library.

mod agents;
pub mod choices;
mod eval;
mod play;
pub mod trace;

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, Parser, Subcommand};

use choices::{
    AssistantKind, Backend, Density, ExecChoice, ExperimentName, SplitChoice, View, WorldKind,
};

use crate::atomic::write_atomic;
use crate::config::Preset;
use crate::eval::table;
use crate::han::description::{DescKind, HanDesc};
use crate::han::source::{LoadedWorld, WorldSource, datasets, load_world};
use crate::han::stats::world_stats;
use crate::han::tasks::Split;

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
    /// Draw one episode of a trace (`hari eval --trace`) as a top-down map of its house (PNG).
    Render(trace::RenderArgs),
    /// Score a trace: eval's table (success %, mean counts, task error, cost) per agent and split.
    Score(trace::ScoreArgs),
}

/// Where runs go and which backend runs the models.
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// burn backend: wgpu / cuda only in a build with that cargo feature.
    #[arg(long, value_enum, default_value_t = Backend::Flex)]
    pub backend: Backend,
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
    /// The uncooperative assistant answers a random request instead of the one asked.
    #[arg(long, value_enum, default_value_t = AssistantKind::Cooperative)]
    pub assistant: AssistantKind,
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
        preset.env.uncooperative = self.assistant == AssistantKind::Uncooperative;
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
    /// Which experiment.
    #[arg(value_enum)]
    pub name: ExperimentName,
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
    let backend = run.backend.kind()?;
    let source = world.source()?;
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
    /// Where houses come from.
    #[arg(long, value_enum, default_value_t = WorldKind::Procedural)]
    pub world: WorldKind,
    /// Matterport3D folder (for --world mp3d / mp3d-public).
    #[arg(long)]
    pub mp3d_dir: Option<PathBuf>,
}

impl WorldArgs {
    fn source(&self) -> anyhow::Result<WorldSource> {
        WorldSource::parse(&choices::name(&self.world), self.mp3d_dir.clone())
    }

    fn load(&self) -> anyhow::Result<(Preset, LoadedWorld)> {
        let preset = load_preset(&self.preset)?;
        let source = self.source()?;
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
    /// The agent's viewpoint (d^s, 5 m) or a goal (d^g, 3 m).
    #[arg(long, value_enum, default_value_t = View::State)]
    pub view: View,
    #[arg(long, value_enum, default_value_t = Density::Dense)]
    pub density: Density,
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
    #[arg(long, default_value = "learned", value_parser = choices::parse_exec_choice)]
    pub exec: ExecChoice,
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
    /// The three test splits, the three validation ones, all six, or one split by name.
    #[arg(long, value_enum, default_value = "test")]
    pub split: SplitChoice,
    /// An agent (no_assistance, dense_goal, dense_state, dense_goal_and_state, random_matched;
    /// learned_rl or learned_rl_greedy: the trained ψθ, sampled or greedy, trained first if
    /// needed) or `all` (the rule-based agents).
    #[arg(long, default_value = "all")]
    pub agent: String,
    /// Execution policy: learned (π̂ pre-trained with DAgger for this preset; trained first if
    /// needed), oracle, or noisy:p (optimal move with probability p).
    #[arg(long, default_value = "learned", value_parser = choices::parse_exec_choice)]
    pub exec: ExecChoice,
    #[command(flatten)]
    pub variant: VariantArgs,
    /// Write every episode as a JSON line here.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Write the table as CSV here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Draw the first --render-count episodes of every (agent, split) into this folder as
    /// PNG maps (as `hari render` does).
    #[arg(long)]
    pub render: Option<PathBuf>,
    /// Episodes per (agent, split) that --render draws.
    #[arg(long, default_value_t = 3, requires = "render")]
    pub render_count: usize,
    /// Read datasets from this folder (written by `hari data`) instead of building them.
    #[arg(long)]
    pub data: Option<PathBuf>,
    #[command(flatten)]
    pub run: RunArgs,
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Eval(a) => eval::eval(a),
        Command::Play(a) => play::play(a),
        Command::Render(a) => trace::render(a),
        Command::Score(a) => trace::score_cmd(a),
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
                for (name, decoding) in agents::LEARNED {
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
            use ExperimentName::*;
            let names = match a.name {
                All => vec![Main, Stack, Cost, Horizon],
                n => vec![n],
            };
            let p = pipeline(&a.world, &a.run, preset)?;
            let out = crate::experiment::results_dir(&a.out, &p.preset, &p.world.source);
            for n in names {
                match n {
                    Main => crate::experiment::main_experiment(&p, &out)?,
                    Stack => crate::experiment::stack_experiment(&p, &out)?,
                    Cost => crate::experiment::cost_experiment(&p, &out)?,
                    Horizon | All => crate::experiment::horizon_experiment(&p, &out)?,
                };
                println!(
                    "experiment {}: results in {}",
                    choices::name(&n),
                    out.display()
                );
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
    let kind = match (a.view, a.density) {
        (View::State, Density::Dense) => DescKind::StateDense,
        (View::State, Density::Sparse) => DescKind::StateSparse,
        (View::Goal, Density::Dense) => DescKind::GoalDense,
        (View::Goal, Density::Sparse) => DescKind::GoalSparse,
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

/// Loads a preset and sizes the CPU thread pool as it says.
fn load_preset(name: &str) -> anyhow::Result<Preset> {
    let preset = Preset::load(name)?;
    crate::model::backend::set_cpu_threads(preset.threads);
    Ok(preset)
}
