//! The paper's size, measured and projected: what one rank of a data-parallel run computes per
//! update, what summing the gradients across ranks costs, and the wall time of a preset on N
//! ranks that follows from them.
//!
//! Usage: `cargo bench --features mpi --bench scale [-- PRESET…]` (default `small paper`; Open
//! MPI from `bash tests/mpi/install.sh`).
//!
//! Measured on this machine, one thread per process:
//! * compute per update of one rank: π̂'s DAgger update (rollout with the β-mixture, loss,
//!   backward, Adam) and ψθ's A2C iteration (rollout with the frozen π̂, losses, backward, Adam)
//!   on its shard of the batch: 32 / N episodes for N = 1, 8, 32 ranks (the batch is Table 4's
//!   32; untrained models, whose episodes run to the step limit);
//! * the all-reduce of those gradients across 2 ranks (`mpirun -np 2` of this bench, which runs
//!   the stage runner's `sum_gradients` over `MPI_Allreduce` on loopback), median of 20.
//!
//! Projected from them (printed as such): the time per update on N ranks, the shard's compute
//! plus the all-reduce (its cost measured here, plus a ring's transfers over an interconnect of
//! [`LINK_BYTES_PER_S`] and [`LINK_LATENCY_S`] per hop: assumed, not measured), and the
//! preset's training on N ranks (validation and evaluation left out). The batch stays Table 4's
//! 32, so more than 32 ranks have nothing to roll out.

use std::process::Command;
use std::time::Instant;

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::Tensor;
use burn::train::Learner;
use hari::agents::exec::Exec;
use hari::config::Preset;
use hari::experiment::{Pipeline, Variant};
use hari::han::source::WorldSource;
use hari::han::tasks::Split;
use hari::model::BackendKind;
use hari::train::a2c::{A2c, ActorCritic, TrainSpec};
use hari::train::collective::{Collective, Mpi, Single, sum_gradients};
use hari::train::dagger::dagger_loss;
use hari::train::stage::update;
use rand::{Rng as _, SeedableRng};

/// Assumed interconnect for the projection: 100 Gb/s per link (InfiniBand EDR class).
const LINK_BYTES_PER_S: f64 = 12.5e9;
/// Assumed per-hop latency of that interconnect.
const LINK_LATENCY_S: f64 = 5e-6;
/// Ranks of the projection.
const RANKS: [usize; 4] = [1, 8, 32, 128];

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let presets = if args.is_empty() {
        vec!["small".to_string(), "paper".to_string()]
    } else {
        args
    };
    hari::model::backend::set_cpu_threads(1);
    if hari::train::collective::launched_ranks() > 1 {
        rayon::scope(|_| all_reduce_rank(&presets));
    } else {
        rayon::scope(|_| measure(&presets));
    }
}

/// The pipeline of `name` on the smallest procedural world (the sizes are the preset's models').
fn pipeline(name: &str) -> Pipeline {
    let mut preset = Preset::load(name).unwrap();
    preset.data = Preset::load("tiny").unwrap().data;
    Pipeline::new(
        preset,
        &WorldSource::Procedural,
        std::env::temp_dir().join("hari-bench-scale-runs"),
        BackendKind::Flex,
        true,
    )
    .unwrap()
}

/// A gradient for every float parameter of `m` (its own values: the size is what counts).
fn grads_like<M: Module>(m: &M) -> GradientsParams {
    struct Like(GradientsParams);
    impl ModuleVisitor for Like {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            self.0.register(p.id, p.val());
        }
    }
    let mut like = Like(GradientsParams::new());
    m.visit(&mut like);
    like.0
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One rank of `mpirun -np N` of this bench: times `sum_gradients` of π̂'s and ψθ + V_φ's
/// gradients; rank 0 prints `allreduce <preset> <model> <params> <ranks> <seconds>`.
fn all_reduce_rank(presets: &[String]) {
    let c = Mpi::init().unwrap();
    for name in presets {
        let p = pipeline(name);
        let device = p.backend.device();
        let mut cfg = p.preset.exec_model.clone();
        cfg.vocab_size = p.world.world.tokens.len();
        let exec = cfg.init(&device);
        let ac = ActorCritic::fresh(&p.preset.intent_model, 1, &device);
        let time = |model: &str, run: &dyn Fn()| {
            let mut secs = Vec::new();
            for i in 0..22 {
                c.barrier();
                let t = Instant::now();
                run();
                if i >= 2 {
                    secs.push(t.elapsed().as_secs_f64());
                }
            }
            let params = match model {
                "pi" => exec.num_params(),
                _ => ac.num_params(),
            };
            if c.rank() == 0 {
                println!(
                    "allreduce {name} {model} {params} {} {:.6}",
                    c.size(),
                    median(secs)
                );
            }
        };
        time("pi", &|| {
            let _ = sum_gradients(grads_like(&exec), &exec, &device, &c);
        });
        time("psi", &|| {
            let _ = sum_gradients(grads_like(&ac), &ac, &device, &c);
        });
    }
}

/// Seconds per DAgger update and per A2C iteration of one rank's shard of `episodes`.
fn compute(p: &Pipeline, episodes: usize, iters: usize) -> (f64, f64) {
    let world = &p.world.world;
    let device = p.backend.device();
    let ad = device.clone().autodiff();
    let mut cfg = p.preset.exec_model.clone();
    cfg.vocab_size = world.tokens.len();
    ad.seed(1);
    let mut model = cfg.init(&ad);
    let mut optim = AdamConfig::new().init();
    let pre: Vec<(u16, &hari::han::tasks::HanTask)> = p
        .dataset(Split::Pretrain)
        .tasks
        .iter()
        .map(|t| (world.house_index(&t.house).unwrap(), t))
        .collect();
    let mut rng = hari::framework::Rng::seed_from_u64(1);
    let dcfg = p.preset.dagger.clone();
    let assistant = hari::han::assistant::HanAssistant::new(p.preset.l_max).unwrap();
    let mut dagger = Vec::new();
    for i in 0..iters {
        let batch: Vec<_> = (0..episodes)
            .map(|_| pre[rng.random_range(0..pre.len())])
            .collect();
        let t = Instant::now();
        let at = p.dagger_problem(&dcfg, &assistant, &ad);
        let (loss, _) = dagger_loss(&model, at, &batch, 0.5, &mut rng, None);
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optim.step(dcfg.learning_rate, model, grads);
        if i > 0 {
            dagger.push(t.elapsed().as_secs_f64());
        }
    }
    let v = Variant::of(&p.preset);
    let spec = TrainSpec {
        val: Vec::new(),
        a2c: p.preset.a2c.clone().with_batch_size(episodes),
        ..p.train_spec(&v).unwrap()
    };
    let exec_model = model.valid();
    let exec = || Exec::new(p.learned_exec(&exec_model), false);
    let trainer = A2c::new(&spec, &exec, ad.clone());
    let ac = ActorCritic::fresh(&spec.model, spec.seed, &ad);
    let mut learner = Learner::new(ac, AdamConfig::new().init(), spec.a2c.learning_rate);
    let mut a2c = Vec::new();
    for i in 0..iters {
        let it = spec.a2c.critic_pretrain_iterations + i;
        let t = Instant::now();
        update(&trainer, &mut learner, it, &Single, &device);
        if i > 0 {
            a2c.push(t.elapsed().as_secs_f64());
        }
    }
    (median(dagger), median(a2c))
}

/// The all-reduce of `params` f32 over a ring of `n` ranks on the assumed interconnect.
fn ring(params: usize, n: usize) -> f64 {
    if n == 1 {
        return 0.0;
    }
    let bytes = 4.0 * params as f64;
    let steps = 2.0 * (n as f64 - 1.0);
    steps / n as f64 * bytes / LINK_BYTES_PER_S + steps * LINK_LATENCY_S
}

fn hours(s: f64) -> String {
    if s >= 3600.0 {
        format!("{:.1} h", s / 3600.0)
    } else {
        format!("{:.1} min", s / 60.0)
    }
}

fn measure(presets: &[String]) {
    // The all-reduce, measured by two ranks of this very bench.
    let exe = std::env::current_exe().unwrap();
    let mut mpirun = Command::new("mpirun");
    let uid = Command::new("id").arg("-u").output().map(|o| o.stdout);
    if uid.is_ok_and(|u| u.trim_ascii() == b"0") {
        mpirun.arg("--allow-run-as-root");
    }
    let out = mpirun
        .args(["--oversubscribe", "-np", "2"])
        .arg(&exe)
        .args(presets)
        .output()
        .expect("mpirun (bash tests/mpi/install.sh)");
    assert!(
        out.status.success(),
        "mpirun -np 2 failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let reduced = |preset: &str, model: &str| -> (usize, f64) {
        text.lines()
            .filter_map(|l| {
                let f: Vec<&str> = l.split_whitespace().collect();
                (f.len() == 6 && f[0] == "allreduce" && f[1] == preset && f[2] == model)
                    .then(|| (f[3].parse().unwrap(), f[5].parse().unwrap()))
            })
            .next()
            .unwrap_or_else(|| panic!("no all-reduce line for {preset} {model}: {text}"))
    };
    for name in presets {
        let p = pipeline(name);
        let (pi_params, pi_reduce) = reduced(name, "pi");
        let (psi_params, psi_reduce) = reduced(name, "psi");
        let iters = if name == "paper" { 3 } else { 6 };
        let shards: Vec<(usize, (f64, f64))> = [32usize, 4, 1]
            .iter()
            .map(|&e| (e, compute(&p, e, iters)))
            .collect();
        let at = |e: usize| shards.iter().find(|s| s.0 == e).unwrap().1;
        println!("\n{name}: π̂ {pi_params} parameters, ψθ + V_φ {psi_params}");
        println!(
            "  measured, 2 ranks on loopback MPI: all-reduce of π̂'s gradients {:.2} ms, ψθ + V_φ's {:.3} ms",
            pi_reduce * 1e3,
            psi_reduce * 1e3
        );
        for (e, (d, a)) in &shards {
            println!(
                "  measured, one thread, a shard of {e} episode(s): DAgger update {d:.3} s, A2C iteration {a:.4} s"
            );
        }
        let dagger_updates = p.preset.dagger.iterations as f64;
        let a2c_iterations =
            (p.preset.a2c.critic_pretrain_iterations + p.preset.a2c.iterations) as f64;
        println!(
            "  projected ({} DAgger updates, {} A2C iterations, batch 32; all-reduce: the cost measured here plus an assumed {:.0} Gb/s ring, {:.0} µs per hop):",
            dagger_updates,
            a2c_iterations,
            LINK_BYTES_PER_S * 8.0 / 1e9,
            LINK_LATENCY_S * 1e6
        );
        println!(
            "  | ranks | episodes per rank | DAgger s/update | A2C s/iteration | π̂ | ψθ | both |"
        );
        for n in RANKS {
            if 32 % n != 0 || n > 32 {
                println!("  | {n} | – | – | – | batch 32 has fewer episodes than {n} ranks | | |");
                continue;
            }
            let e = 32 / n;
            let (d, a) = at(e);
            // The all-reduce on N ranks: what it costs here (flattening, copies, loopback MPI)
            // plus the ring's transfers over the assumed interconnect.
            let reduce = |here: f64, params: usize| {
                if n == 1 { 0.0 } else { here + ring(params, n) }
            };
            let (d, a) = (
                d + reduce(pi_reduce, pi_params),
                a + reduce(psi_reduce, psi_params),
            );
            println!(
                "  | {n} | {e} | {d:.3} | {a:.4} | {} | {} | {} |",
                hours(d * dagger_updates),
                hours(a * a2c_iterations),
                hours(d * dagger_updates + a * a2c_iterations)
            );
        }
    }
}
