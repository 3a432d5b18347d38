//! The `hari` command line: one subcommand per verb, each a thin call into the library.

mod agents;
pub mod choices;
mod eval;
mod play;
mod side_by_side;
mod slurm;
mod stages;
pub mod trace;
mod world;

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, Parser, Subcommand};

use choices::{
    AgentArg, AssistantKind, Backend, Density, ExecChoice, ExperimentName, SplitChoice, View,
    WorldKind,
};

use crate::config::Preset;
use crate::han::source::{LoadedWorld, WorldSource, load_world};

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
    /// CPU threads of the flex backend, overriding the preset's `threads` (0 = one per core).
    /// Changes speed, never numbers.
    #[arg(long)]
    pub threads: Option<usize>,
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
    /// Seed of ψθ's training alone (default: the preset's seed); world, datasets, π̂ and the
    /// evaluation episodes keep the preset's, so seeds compare on the same tasks.
    #[arg(long)]
    pub psi_seed: Option<u64>,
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
        v.psi_seed = self.psi_seed;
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
    /// Train (or find) the stage and print its run directory, without the validation table.
    #[arg(long)]
    pub no_table: bool,
}

#[derive(Args, Debug)]
pub struct ExperimentArgs {
    /// Which experiments, run in the order given on one π̂ (e.g. `main stack`).
    #[arg(value_enum, required = true, num_args = 1..)]
    pub names: Vec<ExperimentName>,
    #[command(flatten)]
    pub world: WorldArgs,
    #[command(flatten)]
    pub run: RunArgs,
    /// Folder for tables and figures (a subfolder per preset).
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// ψθ stages trained side by side, each by its own `hari train` process, once π̂ is
    /// pre-trained (on every core); 0 = one per core, 1 = one after another in this process.
    /// Every stage's numbers are the same either way.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Write a Slurm job-array script to this file instead of running: π̂, then every ψθ stage as
    /// one array task (the `hari train` a `--jobs` run starts), then the tables; `bash FILE`
    /// submits it with sbatch.
    #[arg(long)]
    pub slurm: Option<PathBuf>,
}

fn pipeline(
    world: &WorldArgs,
    run: &RunArgs,
    preset: Preset,
) -> anyhow::Result<crate::experiment::Pipeline> {
    let backend = run.backend.kind()?;
    let source = world.source()?;
    let default_stages = crate::experiment::stages_dir(Path::new("results"), &preset, &source);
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
    /// Seed of π̂'s pre-training alone (its initialisation and DAgger's streams; default: the
    /// preset's seed, the committed π̂). World, datasets, ψθ's seed and the evaluation episodes
    /// keep the preset's, so π̂ samples compare on the same tasks; an experiment on another π̂
    /// writes to `results/<preset>/pi_seed<S>/`.
    #[arg(long)]
    pub pi_seed: Option<u64>,
}

impl WorldArgs {
    fn source(&self) -> anyhow::Result<WorldSource> {
        WorldSource::parse(&choices::name(&self.world), self.mp3d_dir.clone())
    }

    /// The preset `--preset` names, with `--pi-seed` applied.
    fn preset(&self) -> anyhow::Result<Preset> {
        let preset = Preset::load(&self.preset)?;
        match self.pi_seed {
            Some(s) => preset.with_pi_seed(s),
            None => Ok(preset),
        }
    }

    fn load(&self) -> anyhow::Result<(Preset, LoadedWorld)> {
        let preset = self.preset()?;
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
    /// Output folder (default runs/PRESET-WORLD/data).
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
    pub agent: crate::agents::AgentName,
    /// Its execution policy: learned (the pre-trained π̂), oracle or noisy:p.
    #[arg(long, default_value = "learned")]
    pub exec: ExecChoice,
    /// Exchange log, JSON lines: appended and synced per exchange, replayed on restart
    /// (default runs/play/PRESET-WORLD/exchanges.jsonl).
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
    pub agent: AgentArg,
    /// Execution policy: learned (π̂ pre-trained with DAgger for this preset; trained first if
    /// needed), oracle, or noisy:p (optimal move with probability p).
    #[arg(long, default_value = "learned")]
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
    /// Carry out this intention at t = 1 (where legal) whatever the agent chose, then let the
    /// agent go on; its rows are named `<agent>+first_<intention>`.
    #[arg(long)]
    pub first_intention: Option<crate::framework::Intention>,
    /// Diagnosis, not the paper's setting: what the agent's own sparse d^s holds
    /// (frequent_objects = §5, the default; frequent_objects_and_room; all_objects; dense), so a
    /// trained π̂ can be measured with the room name or the infrequent objects put back. The
    /// stages are the default's; rows are named `<agent>+sparse_state_<value>`.
    #[arg(long)]
    pub sparse_state: Option<crate::han::description::SparseState>,
    /// Diagnosis, not the paper's setting: after each (agent, split) run on the learned π̂, fit
    /// linear probes of π̂'s belief b^s (and of the d^s it read) for the room the agent stands
    /// in and the house, on held-out viewpoints, and print their accuracy.
    #[arg(long)]
    pub probe_belief: bool,
    #[command(flatten)]
    pub run: RunArgs,
}

/// Runs a command on a worker of burn-flex's rayon pool, sized first (see
/// `Command::cpu_threads`). From a thread outside the pool every parallel tensor op is handed
/// to a worker and waited for, a cross-thread wake-up per op; on a worker, a one-thread pool runs
/// each op inline (measured: 1.33× the A2C iterations per minute at `small`, same numbers).
pub fn run(cli: Cli) -> anyhow::Result<()> {
    let ranks = crate::train::collective::launched_ranks();
    anyhow::ensure!(
        ranks <= 1 || matches!(cli.command, Command::Pretrain(_) | Command::Train(_)),
        "started as one of {ranks} MPI ranks: only `hari pretrain` and `hari train` run \
         data-parallel (the other commands would run {ranks} times over the same files)"
    );
    let threads = cli.command.cpu_threads()?;
    crate::model::backend::set_cpu_threads(threads);
    rayon::scope(|_| dispatch(cli))
}

impl Command {
    /// burn-flex's CPU threads for this command: `--threads`, else the preset's `threads`
    /// (side by side, `experiment` gives π̂ and the evaluation every core); 0 = one per core.
    fn cpu_threads(&self) -> anyhow::Result<usize> {
        let of = |world: &WorldArgs, run: &RunArgs| -> anyhow::Result<usize> {
            Ok(match run.threads {
                Some(t) => t,
                None => world.preset()?.threads,
            })
        };
        match self {
            Command::Eval(a) => of(&a.world, &a.run),
            Command::Play(a) => of(&a.world, &a.run),
            Command::Pretrain(a) => of(&a.world, &a.run),
            Command::Train(a) => of(&a.world, &a.run),
            Command::Experiment(a) if stages::experiment_jobs(a) > 1 => {
                Ok(a.run.threads.unwrap_or(0))
            }
            Command::Experiment(a) => of(&a.world, &a.run),
            _ => Ok(0),
        }
    }
}

fn dispatch(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Eval(a) => eval::eval(a),
        Command::Play(a) => play::play(a),
        Command::Render(a) => trace::render(a),
        Command::Score(a) => trace::score_cmd(a),
        Command::Pretrain(a) => stages::pretrain(a),
        Command::Train(a) => stages::train(a),
        Command::Experiment(a) => stages::experiment(a),
        Command::World {
            command: WorldCommand::Stats { world, csv },
        } => world::stats(world, csv),
        Command::World {
            command: WorldCommand::Export { world, out },
        } => world::export(world, out),
        Command::Describe(a) => world::describe(a),
        Command::Data(a) => world::data(a),
    }
}
