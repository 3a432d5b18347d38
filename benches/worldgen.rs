//! Procedural world generation: the `paper` preset's 72 houses, their all-pairs shortest paths
//! and every precomputed description.

use criterion::{Criterion, criterion_group, criterion_main};
use hari::config::Preset;
use hari::han::generator::generate_houses;
use hari::han::vocabulary::Vocabulary;
use hari::han::world::World;

fn bench(c: &mut Criterion) {
    let preset = Preset::load("paper").unwrap();
    let vocab = Vocabulary::builtin();
    let n = preset.data.houses();
    let mut g = c.benchmark_group("worldgen");
    g.sample_size(10);
    g.bench_function("generate_72_houses", |b| {
        b.iter(|| generate_houses(&preset.generator, &vocab, n, preset.seed).len())
    });
    let specs = generate_houses(&preset.generator, &vocab, n, preset.seed);
    g.bench_function("build_world_72_houses", |b| {
        b.iter(|| World::build(specs.clone()).unwrap().houses.len())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
