//! `hari world stats|export`, `hari describe` and `hari data`: looking at a world.

use std::path::{Path, PathBuf};

use anyhow::bail;
use serde::Serialize;

use super::choices::{Density, View};
use super::{DataArgs, DescribeArgs, WorldArgs};
use crate::atomic::write_atomic;
use crate::han::description::{DescKind, HanDesc};
use crate::han::source::{LoadedWorld, datasets};
use crate::han::stats::world_stats;

/// One line of `hari world stats --csv`.
#[derive(Serialize)]
struct StatRow {
    statistic: String,
    min: f64,
    median: f64,
    max: f64,
}

pub fn stats(world: WorldArgs, csv: Option<PathBuf>) -> anyhow::Result<()> {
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
            let mut c = csv::Writer::from_writer(f);
            for (statistic, s) in stats.rows() {
                let row = StatRow {
                    statistic,
                    min: s.min,
                    median: s.median,
                    max: s.max,
                };
                c.serialize(row).map_err(std::io::Error::other)?;
            }
            c.flush()
        })?;
    }
    Ok(())
}

pub fn export(world: WorldArgs, out: PathBuf) -> anyhow::Result<()> {
    let (_, w) = world.load()?;
    export_houses(&w, &out)
}

/// The nine datasets, the vocabulary and the preset, as files.
pub fn data(a: DataArgs) -> anyhow::Result<()> {
    let (preset, w) = a.world.load()?;
    let dir = a
        .out
        .unwrap_or_else(|| PathBuf::from(format!("runs/{}-{}/data", preset.name, w.source.name())));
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
    })
}

fn export_houses(w: &LoadedWorld, out: &Path) -> anyhow::Result<()> {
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

pub fn describe(a: DescribeArgs) -> anyhow::Result<()> {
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
