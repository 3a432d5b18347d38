//! Training throughput on this machine's CPU (default: `paper` model sizes, batch 32): DAgger
//! update samples/s (one sample = one labelled (state, oracle action) pair), the same updates'
//! tensor work replayed in burn and in PyTorch (the reference), A2C environment steps/s
//! including π̂ inference and the ψθ/V_φ update, and peak memory.
//!
//! Usage: `cargo bench --bench training [-- PRESET [ITERS [THREADS]]]` (default `paper`, 3
//! iterations of each, the first a warm-up that is not counted; THREADS sizes burn-flex's pool
//! and PyTorch's, default 0 = one per core).
//!
//! The PyTorch reference: the timed DAgger iterations are recorded
//! ([`hari::train::dagger::trace::DaggerTrace`]), replayed by burn without the rollout, and written as
//! JSON for `benches/torch_dagger.py`, which runs the same π̂ on the same shapes in PyTorch
//! (`python3` with `torch`; skipped with a note when it is missing).

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use burn::module::Module as _;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::Device;
use burn::train::Learner;
use hari::agents::exec::Exec;
use hari::config::Preset;
use hari::experiment::{Pipeline, Variant};
use hari::han::source::WorldSource;
use hari::han::tasks::Split;
use hari::model::features::EXTRA_ROWS;
use hari::model::{BackendKind, ExecutionModel};
use hari::train::a2c::{A2c, ActorCritic, TrainSpec};
use hari::train::collective::Single;
use hari::train::dagger::trace::{DaggerTrace, TraceFile, trace_loss};
use hari::train::dagger::{dagger_grads, dagger_loss};
use hari::train::stage::update;
use rand::{Rng as _, SeedableRng};

fn peak_rss_mib() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|k| k.parse::<f64>().ok())
        .unwrap_or(0.0)
        / 1024.0
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let preset_name = args.first().cloned().unwrap_or_else(|| "paper".into());
    let iters: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3).max(2);
    let threads: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    hari::model::backend::set_cpu_threads(threads);
    // On a pool worker, as the CLI runs its commands (see `hari::cli::run`).
    rayon::scope(|_| bench(&preset_name, iters, threads));
}

fn bench(preset_name: &str, iters: usize, threads: usize) {
    let mut preset = Preset::load(preset_name).unwrap();
    // The world and datasets only need to exist; the smallest procedural world is enough.
    preset.data = Preset::load("tiny").unwrap().data;
    let p = Pipeline::new(
        preset,
        &WorldSource::Procedural,
        std::env::temp_dir().join("hari-bench-runs"),
        BackendKind::Flex,
        true,
    )
    .unwrap();
    let world = &p.world.world;
    let device = p.backend.device();
    let ad = device.clone().autodiff();
    let mut cfg = p.preset.exec_model.clone();
    cfg.vocab_size = world.tokens.len();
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
    let (mut samples, mut secs) = (0usize, 0.0f64);
    let mut traces = Vec::new();
    for i in 0..iters {
        let batch: Vec<_> = (0..dcfg.batch_size)
            .map(|_| pre[rng.random_range(0..pre.len())])
            .collect();
        let mut trace = DaggerTrace::default();
        let t = Instant::now();
        let at = p.dagger_problem(&dcfg, &assistant, &ad);
        let (loss, s) = dagger_loss(&model, at, &batch, 0.5, &mut rng, Some(&mut trace));
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optim.step(dcfg.learning_rate, model, grads);
        if i > 0 {
            samples += s.states;
            secs += t.elapsed().as_secs_f64();
            traces.push(trace);
        }
    }
    let dagger_rate = samples as f64 / secs;
    println!(
        "dagger[{preset_name}]: hidden {} × {} layers, batch {}: {:.3} s/update, {:.1} samples/s; projected {} updates: {:.1} h",
        cfg.hidden,
        cfg.layers,
        dcfg.batch_size,
        secs / (iters - 1) as f64,
        dagger_rate,
        dcfg.iterations,
        secs / (iters - 1) as f64 * dcfg.iterations as f64 / 3600.0
    );
    let per_update = secs / (iters - 1) as f64;
    let (model, sharded) = sharded_updates(model, &mut optim, &p, &pre, iters, &mut rng);
    println!(
        "dagger[{preset_name}], 2 shards side by side (dagger.shards = 2, {} pool thread(s)): {sharded:.3} s/update, {:.2}× the single rollout's speed",
        rayon::current_num_threads(),
        per_update / sharded
    );
    let (model, burn_replay) = replay_in_burn(model, &traces, dcfg.learning_rate, &ad);
    let file = TraceFile {
        model: &cfg,
        embedding_rows: cfg.vocab_size + EXTRA_ROWS,
        learning_rate: dcfg.learning_rate,
        iterations: &traces,
    };
    let states: usize = traces.iter().map(DaggerTrace::states).sum();
    println!(
        "dagger replay (tensor work only, same shapes), burn-flex: {:.3} s/update, {:.1} states/s",
        burn_replay,
        states as f64 / (burn_replay * traces.len() as f64)
    );
    match torch_reference(&file, threads) {
        Ok((line, torch_s)) => println!(
            "dagger replay, PyTorch reference: {line}\n  → burn-flex / PyTorch speed: {:.2}× (PyTorch {:.3} s, burn {:.3} s per update)",
            torch_s / burn_replay,
            torch_s,
            burn_replay
        ),
        Err(why) => println!("dagger replay, PyTorch reference: skipped ({why})"),
    }

    let exec_model = model.valid();
    let v = Variant::of(&p.preset);
    let spec = |shards: usize| TrainSpec {
        val: Vec::new(),
        a2c: p.preset.a2c.clone().with_shards(shards),
        ..p.train_spec(&v).unwrap()
    };
    // The production iteration (rollout, losses, one Adam over ψθ and V_φ, on burn-train's
    // learner), in the joint phase, beside the same iterations with π̂'s training step (`step`:
    // every state and goal token projected at every step instead of gathered from the
    // per-description bank, the feed-forward at the batch's padding rows too): the same rows
    // (asserted), so the ratio is what `step_with_memory` gains.
    // Runs compared go iteration by iteration in turn, which one first rotating, so that none
    // gains from its place (measured: two identical configurations run one after the other
    // differed by 12 %).
    let base = spec(1);
    let make = |shards: usize, memory: bool, lr: f64| {
        let s = spec(shards);
        let exec = || {
            let e = p.learned_exec(&exec_model);
            Exec::new(if memory { e } else { e.without_memory() }, false)
        };
        let trainer = A2c::new(&s, &exec, ad.clone());
        let ac = ActorCritic::fresh(&s.model, s.seed, &ad);
        (trainer, Learner::new(ac, AdamConfig::new().init(), lr))
    };
    // Per run: its rows, environment steps and seconds over the timed iterations (the first is
    // a warm-up).
    let interleaved = |runs: &mut [(A2c, Learner<ActorCritic>)]| {
        let n = runs.len();
        let mut out = vec![(Vec::new(), 0.0f64, 0.0f64); n];
        for i in 0..iters {
            let it = base.a2c.critic_pretrain_iterations + i;
            for j in 0..n {
                let k = (i + j) % n;
                let (trainer, learner) = &mut runs[k];
                let t = Instant::now();
                let o = update(trainer, learner, it, &Single, &device);
                if i > 0 {
                    out[k].1 += f64::from(o.row.intentions()) * base.a2c.batch_size as f64;
                    out[k].2 += t.elapsed().as_secs_f64();
                }
                out[k].0.push(o.row);
            }
        }
        out
    };
    let lr = base.a2c.learning_rate;
    let memory = interleaved(&mut [make(1, true, lr), make(1, false, lr)]);
    assert_eq!(
        memory[0].0, memory[1].0,
        "step_with_memory changed an A2C iteration"
    );
    let per_of = |r: &(Vec<_>, f64, f64)| r.2 / (iters - 1) as f64;
    let (per, rate) = (per_of(&memory[0]), memory[0].1 / memory[0].2);
    let (per_all, rate_all) = (per_of(&memory[1]), memory[1].1 / memory[1].2);
    let total_it = base.a2c.critic_pretrain_iterations + base.a2c.iterations;
    println!(
        "a2c[{preset_name}]: LSTM {} , batch {}: {:.3} s/iteration, {:.1} env steps/s (π̂ + ψθ + V_φ); projected {} iterations: {:.2} h",
        base.model.hidden,
        base.a2c.batch_size,
        per,
        rate,
        total_it,
        per * total_it as f64 / 3600.0
    );
    println!(
        "a2c[{preset_name}], π̂ by its training step (no key/value bank, no row packing): {per_all:.3} s/iteration, {rate_all:.1} env steps/s; step_with_memory's speed-up {:.2}×",
        per_all / per
    );
    // One shard against two side by side (`a2c.shards = 2`: other streams). At learning rate 0
    // both keep ψθ's initial policy, so they roll out the same work in distribution (with
    // learning, two samples' episode lengths part within a few iterations); the updates'
    // arithmetic is the same as with learning.
    let shards = interleaved(&mut [make(1, true, 0.0), make(2, true, 0.0)]);
    let rates: Vec<f64> = shards.iter().map(|r| r.1 / r.2).collect();
    println!(
        "a2c[{preset_name}], ψθ held at its initial policy (learning rate 0): one shard {:.3} s/iteration, {:.1} env steps/s; a2c.shards = 2 side by side on {} pool thread(s) {:.3} s/iteration, {:.1} env steps/s: {:.2}× the steps/s",
        per_of(&shards[0]),
        rates[0],
        rayon::current_num_threads(),
        per_of(&shards[1]),
        rates[1],
        rates[1] / rates[0]
    );
    println!("peak memory: {:.0} MiB", peak_rss_mib());
}

/// DAgger updates (rollout, loss, backward, Adam) of the same batch size in two shards side by
/// side ([`dagger_grads`] with `dagger.shards = 2`): the mean seconds per update, the first of
/// `iters` a warm-up.
fn sharded_updates(
    mut model: ExecutionModel,
    optim: &mut burn::optim::ModuleOptimizer,
    p: &Pipeline,
    pre: &[(u16, &hari::han::tasks::HanTask)],
    iters: usize,
    rng: &mut hari::framework::Rng,
) -> (ExecutionModel, f64) {
    let cfg = p.preset.dagger.clone().with_shards(2);
    let assistant = hari::han::assistant::HanAssistant::new(p.preset.l_max).unwrap();
    let ad = p.backend.device().autodiff();
    let mut secs = 0.0;
    for i in 0..iters {
        let batch: Vec<_> = (0..cfg.batch_size)
            .map(|_| pre[rng.random_range(0..pre.len())])
            .collect();
        let t = Instant::now();
        let (grads, _, _) = dagger_grads(
            &model,
            p.dagger_problem(&cfg, &assistant, &ad),
            &batch,
            0.5,
            rng,
        );
        model = optim.step(cfg.learning_rate, model, grads);
        if i > 0 {
            secs += t.elapsed().as_secs_f64();
        }
    }
    (model, secs / (iters - 1) as f64)
}

/// Burn's replay of the recorded iterations: the median seconds of one update (loss, backward,
/// Adam step) over three passes.
fn replay_in_burn(
    mut model: ExecutionModel,
    traces: &[DaggerTrace],
    lr: f64,
    ad: &Device,
) -> (ExecutionModel, f64) {
    let mut optim = AdamConfig::new().init();
    let mut times = Vec::new();
    for pass in 0..4 {
        for trace in traces {
            let t = Instant::now();
            let loss = trace_loss(&model, trace, ad);
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(lr, model, grads);
            if pass > 0 {
                times.push(t.elapsed().as_secs_f64());
            }
        }
    }
    times.sort_by(f64::total_cmp);
    (model, times[times.len() / 2])
}

/// Runs `benches/torch_dagger.py` on the recorded iterations; its line and median s/update.
fn torch_reference(file: &TraceFile, threads: usize) -> Result<(String, f64), String> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/torch_dagger.py");
    let json = std::env::temp_dir().join("hari-bench-dagger-trace.json");
    std::fs::write(&json, serde_json::to_vec(file).map_err(|e| e.to_string())?)
        .map_err(|e| format!("writing {}: {e}", json.display()))?;
    let python = std::env::var("HARI_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = Command::new(&python)
        .arg(&script)
        .arg(&json)
        .arg(threads.to_string())
        .arg("3")
        .output()
        .map_err(|e| format!("{python} not runnable: {e}"))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let last = err.lines().last().unwrap_or("").to_string();
        return Err(format!(
            "{} failed: {last}; `pip install torch` for the reference",
            script.display()
        ));
    }
    let line = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let secs = line
        .split_whitespace()
        .zip(line.split_whitespace().skip(1))
        .find(|(_, unit)| *unit == "s/update")
        .and_then(|(v, _)| v.parse().ok())
        .ok_or_else(|| format!("unexpected output {line:?}"))?;
    Ok((line, secs))
}
