//! Training throughput at the `paper` model sizes on this machine's CPU (batch 32):
//! DAgger update samples/s (one sample = one labelled (state, oracle action) pair), A2C
//! environment steps/s including π̂ inference and the ψθ/V_φ update, and peak memory.
//!
//! Usage: `cargo bench --bench training [-- PRESET [ITERS]]` (default `paper`, 3 iterations of
//! each; the first of each is warm-up and is not counted).

use std::time::Instant;

use burn::optim::AdamConfig;
use hari::config::Preset;
use hari::experiment::{Pipeline, Variant};
use hari::han::source::WorldSource;
use hari::han::tasks::Split;
use hari::model::BackendKind;
use hari::train::a2c::{A2cStats, ActorCritic, Exec, TrainSpec, a2c_step};
use hari::train::dagger::dagger_step;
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
    let mut preset = Preset::load(&preset_name).unwrap();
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
    for i in 0..iters {
        let batch: Vec<_> = (0..dcfg.batch_size)
            .map(|_| pre[rng.random_range(0..pre.len())])
            .collect();
        let t = Instant::now();
        let (m, s) = dagger_step(
            model,
            &mut optim,
            &dcfg,
            world,
            &assistant,
            &p.preset.env,
            &batch,
            0.5,
            &ad,
            &mut rng,
        );
        model = m;
        if i > 0 {
            samples += s.states;
            secs += t.elapsed().as_secs_f64();
        }
    }
    let dagger_rate = samples as f64 / secs;
    println!(
        "dagger[{preset_name}]: hidden {} × {} layers, batch {}: {:.2} s/update, {:.1} samples/s; projected {} updates: {:.1} h",
        cfg.hidden,
        cfg.layers,
        dcfg.batch_size,
        secs / (iters - 1) as f64,
        dagger_rate,
        dcfg.iterations,
        secs / (iters - 1) as f64 * dcfg.iterations as f64 / 3600.0
    );

    let exec_model = burn::module::Module::valid(&model);
    let v = Variant::of(&p.preset);
    let spec = TrainSpec {
        world,
        assistant: hari::han::assistant::HanAssistant::new(p.preset.l_max).unwrap(),
        env: v.env(&p.preset),
        train: p.tasks(Split::Train).unwrap(),
        val: Vec::new(),
        model: p.preset.intent_model.clone(),
        a2c: p.preset.a2c.clone(),
        skyline: false,
        seed: 1,
        device: device.clone(),
        quiet: true,
        tui: false,
        stop_after: None,
        interrupter: None,
    };
    let mut exec = Exec::new(p.learned_exec(&exec_model), false);
    let mut ac = ActorCritic {
        actor: spec.model.init_actor(&ad),
        critic: spec.model.init_critic(&ad),
    };
    let (mut oa, mut oc) = (AdamConfig::new().init(), AdamConfig::new().init());
    let (mut steps, mut secs) = (0.0f64, 0.0f64);
    for i in 0..iters {
        let batch: Vec<_> = (0..spec.a2c.batch_size)
            .map(|_| spec.train[rng.random_range(0..spec.train.len())].clone())
            .collect();
        let t = Instant::now();
        let (next, s): (ActorCritic, A2cStats) = a2c_step(
            ac, &mut oa, &mut oc, false, &spec, &mut exec, &batch, &ad, &mut rng,
        );
        ac = next;
        if i > 0 {
            steps += s.counts.iter().map(|&c| f64::from(c)).sum::<f64>() * batch.len() as f64;
            secs += t.elapsed().as_secs_f64();
        }
    }
    let per = secs / (iters - 1) as f64;
    let total_it = spec.a2c.critic_pretrain_iterations + spec.a2c.iterations;
    println!(
        "a2c[{preset_name}]: LSTM {} , batch {}: {:.2} s/iteration, {:.1} env steps/s (π̂ + ψθ + V_φ); projected {} iterations: {:.1} h",
        spec.model.hidden,
        spec.a2c.batch_size,
        per,
        steps / secs,
        total_it,
        per * total_it as f64 / 3600.0
    );
    println!("peak memory: {:.0} MiB", peak_rss_mib());
}
