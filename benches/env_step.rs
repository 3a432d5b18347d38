//! Intention-environment throughput with the oracle execution policy (no network), and the cost
//! of building a world. Target (issue "HARI core"): ≥ 10,000,000 intention steps/s on one core.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hari::agents::{Oracle, RuleAgent, RuleKind};
use hari::config::Preset;
use hari::framework::{Intention, IntentionEpisode, Rng, Rollout};
use hari::han::assistant::HanAssistant;
use hari::han::source::{WorldSource, datasets, load_world};
use hari::han::tasks::Split;
use rand::SeedableRng;

fn bench(c: &mut Criterion) {
    let preset = Preset::load("small").unwrap();
    let w = load_world(&preset, &WorldSource::Procedural).unwrap();
    let ds = datasets(&preset, &w).unwrap();
    let train = ds.iter().find(|d| d.header.split == Split::Train).unwrap();
    let tasks = train.framework_tasks(&w.world).unwrap();
    let world = &w.world;
    let assistant = HanAssistant::new(3).unwrap();
    let cfg = preset.env.clone();

    // (a) The step alone: a fixed cycle of intentions, a^do from the precomputed next hops.
    let cycle = [
        Intention::Goal,
        Intention::Cur,
        Intention::Do,
        Intention::Sub,
        Intention::Do,
        Intention::Do,
        Intention::Cur,
        Intention::Do,
    ];
    let steps_per_iter = 1_000_000u64;
    let mut g = c.benchmark_group("intention_env");
    g.throughput(Throughput::Elements(steps_per_iter));
    g.sample_size(20);
    g.bench_function("step", |b| {
        let mut rng = Rng::seed_from_u64(1);
        let mut ep = IntentionEpisode::new(world, &cfg, &tasks[0], &mut rng);
        let mut k = 0usize;
        let mut task = 0usize;
        b.iter(|| {
            let mut done = 0u64;
            while done < steps_per_iter {
                if ep.is_over() {
                    task = (task + 1) % tasks.len();
                    ep.reset(world, &tasks[task], &mut rng);
                }
                let top = ep.stack.top().unwrap().goal;
                let h = world.house(ep.state.house);
                let a_do =
                    Some(h.next_hop(ep.state.node, top.node)).filter(|&m| m != ep.state.node);
                let mut it = if ep.state == top {
                    Intention::Done
                } else {
                    cycle[k % cycle.len()]
                };
                if !ep.mask().contains(it) {
                    it = Intention::Do;
                }
                k += 1;
                std::hint::black_box(ep.step(world, &assistant, &cfg, it, a_do, &mut rng));
                done += 1;
            }
        })
    });
    // (b) Whole batched rollouts: oracle π̂ + dense-d^g-and-d^s rule, 256 episodes per batch.
    let batch: Vec<_> = tasks.iter().take(256).cloned().collect();
    let mut rollout = Rollout::default();
    let mut rng = Rng::seed_from_u64(2);
    let probe = rollout.run(
        world,
        &assistant,
        &cfg,
        &batch,
        &mut Oracle,
        &mut RuleAgent {
            kind: RuleKind::DenseGoalAndState,
        },
        &mut rng,
        false,
    );
    let steps: u64 = probe
        .iter()
        .map(|r| r.counts.iter().sum::<u32>() as u64)
        .sum();
    g.throughput(Throughput::Elements(steps));
    g.bench_function("batched_rollout_256", |b| {
        b.iter(|| {
            rollout.run(
                world,
                &assistant,
                &cfg,
                &batch,
                &mut Oracle,
                &mut RuleAgent {
                    kind: RuleKind::DenseGoalAndState,
                },
                &mut rng,
                false,
            )
        })
    });
    g.finish();
    let mut g = c.benchmark_group("world");
    g.sample_size(10);
    g.bench_function("build_small_world_and_datasets", |b| {
        b.iter(|| {
            let w = load_world(&preset, &WorldSource::Procedural).unwrap();
            datasets(&preset, &w).unwrap().len()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
