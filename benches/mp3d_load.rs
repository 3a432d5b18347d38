//! Loading the public Matterport3D data: all houses of `../shared/data/mp3d` (connectivity +
//! REVERIE sightings → triangulated objects, inferred rooms) and building their descriptions.
//! Target (issue "Real houses"): under 5 s for all 90 houses on 2 cores.

use std::path::PathBuf;
use std::time::Instant;

use hari::han::mp3d::load_public;
use hari::han::world::World;

fn main() {
    let dir = std::env::var_os("HARI_MP3D_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/mp3d"));
    if !dir.join("connectivity").is_dir() {
        eprintln!(
            "mp3d_load: no Matterport3D data at {} (set HARI_MP3D_DIR)",
            dir.display()
        );
        return;
    }
    let mut times = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        let (specs, report) = load_public(&dir, None).expect("public data loads");
        let load = t.elapsed();
        let world = World::build(specs).expect("houses are valid");
        let total = t.elapsed();
        times.push((load, total, world.houses.len(), report.viewpoints));
    }
    times.sort_by_key(|t| t.1);
    let (load, total, houses, viewpoints) = times[times.len() / 2];
    println!(
        "mp3d_load: {houses} houses, {viewpoints} viewpoints: load + reconstruct {:.3} s, + descriptions {:.3} s (median of 5)",
        load.as_secs_f64(),
        total.as_secs_f64()
    );
}
