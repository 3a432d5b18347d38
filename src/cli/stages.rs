//! `hari pretrain`, `hari train` and `hari experiment`: the training stages and the §6 runs.

use super::choices::ExperimentName;
use super::{ExperimentArgs, PretrainArgs, TrainArgs, pipeline, side_by_side};
use crate::agents::AgentName;
use crate::agents::learned::Decoding;
use crate::config::Preset;
use crate::eval::table;
use crate::experiment::{Agent, Evaluator, Study, variant_name};
use crate::han::tasks::Split;

/// π̂'s pre-training; under `mpirun -np N` (a build with `--features mpi`), data-parallel over
/// N ranks, one DAgger shard each, rank 0 writing the run directory.
pub fn pretrain(a: PretrainArgs) -> anyhow::Result<()> {
    let collective = crate::train::collective::of_process()?;
    let rank = collective.rank();
    let preset = a.world.preset()?;
    let mut p = pipeline(&a.world, &a.run, preset)?;
    p.quiet |= rank > 0;
    p.collective = collective.clone();
    // Rank 0 opens (creates, or fills from a committed stage) the run directory before any
    // other rank reads it.
    if rank == 0 {
        p.pretrain_dir()?;
    }
    collective.barrier();
    p.pretrained()?;
    if rank == 0 {
        println!("π̂ ready: {}", p.pretrain_dir()?.path.display());
    }
    Ok(())
}

/// ψθ for one variant, then (unless `--no-table`) its validation table, sampled and greedy.
/// Under `mpirun -np N` (a build with `--features mpi`, `a2c.shards = N`), data-parallel over N
/// ranks, one A2C shard each, rank 0 writing the run directory and the table; π̂ must be
/// finished first.
pub fn train(a: TrainArgs) -> anyhow::Result<()> {
    let collective = crate::train::collective::of_process()?;
    let rank = collective.rank();
    let mut preset = a.world.preset()?;
    let v = a.variant.apply(&mut preset)?;
    let mut p = pipeline(&a.world, &a.run, preset)?;
    p.quiet |= rank > 0;
    if collective.size() > 1 {
        // Rank 0 opens (or fills from a committed stage) both run directories first.
        if rank == 0 {
            p.pretrain_dir()?;
            p.train_dir(&v)?;
        }
        collective.barrier();
        let pre = p.pretrain_dir()?;
        anyhow::ensure!(
            pre.progress()?.done,
            "{}: π̂ is not pre-trained: data-parallel `hari train` runs ψθ's A2C on a finished π̂ \
             (run `hari pretrain` with the same preset first)",
            pre.path.display()
        );
        p.collective = collective.clone();
    }
    let exec = p.pretrained()?;
    let actor = p.trained(&exec, &v)?;
    if rank > 0 {
        return Ok(());
    }
    if a.no_table {
        println!("ψθ ready: {}", p.train_dir(&v)?.path.display());
        return Ok(());
    }
    let mut ev = Evaluator::new(&p, &exec);
    let mut rows = Vec::new();
    for s in Split::VAL {
        for decoding in [Decoding::Sample, Decoding::Greedy] {
            let name = AgentName::Learned(decoding).name();
            rows.push(ev.row(name, &v, s, Agent::Learned(&actor, decoding))?);
        }
    }
    println!("{}", variant_name(&v));
    print!("{}", table(&rows));
    Ok(())
}

fn cpu_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// ψθ stages trained side by side (`--jobs`, 0 = one per core). With more than one, π̂ (trained
/// first, alone) and the evaluation get every core.
pub(super) fn experiment_jobs(a: &ExperimentArgs) -> usize {
    if a.jobs == 0 { cpu_cores() } else { a.jobs }
}

pub fn experiment(a: ExperimentArgs) -> anyhow::Result<()> {
    use ExperimentName::*;
    let cores = cpu_cores();
    let jobs = experiment_jobs(&a);
    let preset = a.world.preset()?;
    for (name, study) in [(PiSeeds, Study::Seeds), (CostPiSeeds, Study::CostSeeds)] {
        if a.names.contains(&name) {
            return over_pi_seeds(&a, preset, (name, study), jobs, cores);
        }
    }
    let mut studies: Vec<Study> = Vec::new();
    for name in &a.names {
        let these: &[Study] = match name {
            All => &[
                Study::Main,
                Study::Seeds,
                Study::Stack,
                Study::Cost,
                Study::Horizon,
            ],
            Main => &[Study::Main],
            Stack => &[Study::Stack],
            Cost => &[Study::Cost],
            Horizon => &[Study::Horizon],
            Seeds => &[Study::Seeds],
            CostSeeds => &[Study::CostSeeds],
            PiSeeds | CostPiSeeds => unreachable!("handled above"),
        };
        for &st in these {
            if !studies.contains(&st) {
                studies.push(st);
            }
        }
    }
    let p = pipeline(&a.world, &a.run, preset)?;
    if let Some(file) = &a.slurm {
        super::slurm::write_script(&a, &p, &studies, file)?;
        println!(
            "wrote {}: `bash {}` submits it (sbatch), `bash {} pretrain | task K | tables` runs a part here",
            file.display(),
            file.display(),
            file.display()
        );
        return Ok(());
    }
    let out = crate::experiment::results_dir(&a.out, &p.preset, &p.world.source);
    if jobs > 1 && !p.reuse_only {
        side_by_side::train(&a, &p, &studies, jobs, (cores / jobs).max(1))?;
    }
    for st in studies {
        match st {
            Study::Main => crate::experiment::main_experiment(&p, &out)?,
            Study::Stack => crate::experiment::stack_experiment(&p, &out)?,
            Study::Cost => crate::experiment::cost_experiment(&p, &out)?,
            Study::Horizon => crate::experiment::horizon_experiment(&p, &out)?,
            Study::Seeds => crate::experiment::seeds_experiment(&p, &out)?,
            Study::CostSeeds => crate::experiment::cost_seeds_experiment(&p, &out)?,
        };
        println!("experiment {}: results in {}", st.name(), out.display());
    }
    if !p.quiet && p.memo.reused() > 0 {
        eprintln!(
            "{} evaluation runs were reused from the experiments before them",
            p.memo.reused()
        );
    }
    // The trained stages behind the tables, so that they can be re-evaluated (and checked)
    // without retraining.
    p.export_stages(&crate::experiment::stages_dir(
        &a.out,
        &p.preset,
        &p.world.source,
    ))
}

/// `experiment pi_seeds` ([`Study::Seeds`]) and `experiment cost_pi_seeds`
/// ([`Study::CostSeeds`]), the name and its study: π̂ pre-trained from each of [`crate::experiment::PI_SEEDS`] (the
/// preset's own first), the study's ψθ stages trained on each (side by side with `--jobs`),
/// then the study on each π̂ and over all of them. Runs outside `all`: each π̂ is a full
/// pre-training (29 min at `small` on 2 cores, results/small/README.md).
fn over_pi_seeds(
    a: &ExperimentArgs,
    preset: Preset,
    (name, study): (ExperimentName, Study),
    jobs: usize,
    cores: usize,
) -> anyhow::Result<()> {
    let name = super::choices::name(&name);
    let one = study.name();
    anyhow::ensure!(
        a.names.len() == 1,
        "{name} runs alone (it opens one π̂ per seed): run the other experiments separately"
    );
    anyhow::ensure!(
        a.world.pi_seed.is_none(),
        "--pi-seed: {name} pre-trains π̂ seeds {:?} itself; `experiment {one} --pi-seed S` runs one",
        crate::experiment::PI_SEEDS
    );
    anyhow::ensure!(
        a.slurm.is_none(),
        "--slurm: write one script per π̂ seed (`experiment {one} --pi-seed S --slurm FILE`), then \
         run `experiment {name}`, which finds every stage finished"
    );
    let mut pipes = Vec::new();
    for s in crate::experiment::PI_SEEDS {
        let p = pipeline(&a.world, &a.run, preset.clone().with_pi_seed(s)?)?;
        if jobs > 1 && !p.reuse_only {
            side_by_side::train(a, &p, &[study], jobs, (cores / jobs).max(1))?;
        }
        pipes.push(p);
    }
    let out = crate::experiment::results_dir(&a.out, &preset, &pipes[0].world.source);
    match study {
        Study::Seeds => {
            crate::experiment::pi_seeds_experiment(&pipes, &out)?;
        }
        _ => {
            let runs: Vec<_> = pipes
                .iter()
                .map(|p| {
                    let dir = crate::experiment::results_dir(&a.out, &p.preset, &p.world.source);
                    (p, dir)
                })
                .collect();
            crate::experiment::cost_pi_seeds_experiment(&runs, &out)?;
        }
    }
    println!("experiment {name}: results in {}", out.display());
    let stages = crate::experiment::stages_dir(&a.out, &preset, &pipes[0].world.source);
    for p in &pipes {
        p.export_stages(&stages)?;
    }
    Ok(())
}
