//! Procedural world: determinism, validity, shape, vocabulary and the category-mapping reader.

use std::collections::HashMap;
use std::path::PathBuf;

use hari::han::generator::{
    GeneratorConfig, Orientation, StairPlacement, generate_house, generate_houses,
};
use hari::han::house::{House, UNREACHABLE};
use hari::han::stats::world_stats;
use hari::han::vocabulary::{CAMERA_HEIGHT, Vocabulary, room_name_for_code};

const N: usize = 72;

fn world(seed: u64) -> Vec<House> {
    houses(&GeneratorConfig::new(), seed)
}

fn houses(cfg: &GeneratorConfig, seed: u64) -> Vec<House> {
    let vocab = Vocabulary::builtin();
    generate_houses(cfg, &vocab, N, seed)
        .into_iter()
        .map(|s| House::new(s).expect("generated house is valid"))
        .collect()
}

/// The default generator with every house facing the same way (the layout's own frame).
fn aligned() -> GeneratorConfig {
    GeneratorConfig {
        orientation: Orientation::Aligned,
        ..GeneratorConfig::new()
    }
}

fn shared(rel: &str) -> PathBuf {
    let local = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared")
        .join(rel);
    if local.exists() {
        local
    } else {
        PathBuf::from("/work/shared").join(rel)
    }
}

#[test]
fn deterministic_by_seed() {
    let cfg = GeneratorConfig::new();
    let vocab = Vocabulary::builtin();
    let a = generate_houses(&cfg, &vocab, 8, 7);
    let b = generate_houses(&cfg, &vocab, 8, 7);
    assert_eq!(a, b);
    assert_eq!(a[3], generate_house(&cfg, &vocab, 7, 3));
    assert_eq!(a[5].id, "proc-7-5");
    let c = generate_houses(&cfg, &vocab, 8, 8);
    assert_ne!(a, c);
    for (x, y) in a.iter().zip(&c) {
        assert_ne!(x.pos, y.pos, "{} vs {}", x.id, y.id);
    }
    // Houses of one world differ from each other.
    assert_ne!(a[0].pos, a[1].pos);
}

#[test]
fn houses_valid_connected_and_sized() {
    for seed in [0, 1, 2] {
        for h in world(seed) {
            let n = h.len();
            assert!((40..=250).contains(&n), "{}: {n} viewpoints", h.id());
            for b in 0..n as u16 {
                assert_ne!(
                    h.dist(0, b),
                    UNREACHABLE,
                    "{}: viewpoint {b} unreachable",
                    h.id()
                );
            }
            // Every room holds a viewpoint and every object lies in a room.
            let mut seen = vec![false; h.spec.rooms.len()];
            for &r in &h.spec.node_room {
                seen[r as usize] = true;
            }
            assert!(
                seen.iter().all(|&s| s),
                "{}: a room without viewpoints",
                h.id()
            );
            assert!(h.spec.objects.iter().all(|o| o.room.is_some()));
            // Plausible programme.
            let count = |name: &str| h.spec.rooms.iter().filter(|r| r.name == name).count();
            assert_eq!(count("kitchen"), 1, "{}", h.id());
            assert_eq!(count("living room"), 1, "{}", h.id());
            assert!(
                count("bedroom") >= 1 && count("bathroom") >= 1 && count("hallway") >= 1,
                "{}",
                h.id()
            );
        }
    }
}

/// Stairs viewpoints of a house grouped by flight (room), bottom first.
fn flights(h: &House) -> Vec<Vec<u16>> {
    let mut by_room: HashMap<u32, Vec<u16>> = HashMap::new();
    for (v, &r) in h.spec.node_room.iter().enumerate() {
        if h.spec.rooms[r as usize].name == "stairs" {
            by_room.entry(r).or_default().push(v as u16);
        }
    }
    let mut out: Vec<Vec<u16>> = by_room.into_values().collect();
    out.sort();
    out
}

#[test]
fn stairwell_along_the_hallway_joins_the_floors_anywhere_along_it() {
    assert_eq!(GeneratorConfig::new().stairs, StairPlacement::AlongHallway);
    let mut west_x = Vec::new();
    for h in houses(&aligned(), 5) {
        let n = h.len();
        assert!((40..=250).contains(&n), "{}: {n} viewpoints", h.id());
        assert!(
            (0..n as u16).all(|b| h.dist(0, b) != UNREACHABLE),
            "{}",
            h.id()
        );
        for flight in flights(&h) {
            assert_eq!(flight.len(), 4, "{}: a flight has four viewpoints", h.id());
            let (bottom, top) = (h.pos(flight[0]), h.pos(flight[3]));
            // It rises one storey, and each end meets a hallway viewpoint of its own floor.
            assert!(top[2] - bottom[2] > 2.5, "{}: {bottom:?} → {top:?}", h.id());
            for (end, z) in [(flight[0], bottom[2]), (flight[3], top[2])] {
                assert!(
                    h.neighbours(end).iter().any(|&u| {
                        let room = &h.spec.rooms[h.spec.node_room[u as usize] as usize].name;
                        room == "hallway" && (h.pos(u)[2] - z).abs() < 0.2
                    }),
                    "{}: stairs viewpoint {end} has no hallway beside it",
                    h.id()
                );
            }
            // The stairwell is off the hallway (side 1, y < 0), not beyond its west end.
            assert!(flight.iter().all(|&v| h.pos(v)[1] < 0.0), "{}", h.id());
            west_x.push(h.pos(flight[0])[0]);
        }
    }
    // Its place along the hallway differs from house to house: from the west end to over 8 m in.
    assert!(west_x.len() > N / 3, "{} flights", west_x.len());
    let (lo, hi) = west_x
        .iter()
        .fold((f32::INFINITY, 0.0f32), |(l, h), &x| (l.min(x), h.max(x)));
    assert!(lo < 2.0 && hi > 8.0, "stairwell x from {lo} to {hi}");
    let far = west_x.iter().filter(|&&x| x > 4.0).count();
    assert!(
        far > west_x.len() / 3,
        "{far} of {} flights beyond 4 m",
        west_x.len()
    );
}

#[test]
fn west_end_stairs_stand_beyond_the_hallway_and_stay_out_of_the_stamp() {
    let west = GeneratorConfig {
        stairs: StairPlacement::WestEnd,
        ..aligned()
    };
    // Stages trained on the west-end layout, before the option existed, keep their run hashes.
    assert!(west.stamp().get("stairs").is_none());
    assert!(west.stamp().get("spacing").is_some());
    assert_eq!(GeneratorConfig::new().stamp()["stairs"], "along_hallway");
    let vocab = Vocabulary::builtin();
    let mut flights_seen = 0;
    for spec in generate_houses(&west, &vocab, N, 0) {
        let h = House::new(spec).expect("generated house is valid");
        assert!(
            (0..h.len() as u16).all(|b| h.dist(0, b) != UNREACHABLE),
            "{}",
            h.id()
        );
        for flight in flights(&h) {
            assert!(flight.iter().all(|&v| h.pos(v)[0] < 0.0), "{}", h.id());
            flights_seen += 1;
        }
    }
    assert!(flights_seen > N / 3, "{flights_seen} flights");
}

/// A map of the ground plane onto itself, (x, y) ↦ (x′, y′).
type PlaneMap = fn(f32, f32) -> (f32, f32);

#[test]
fn houses_are_turned_and_mirrored_per_house_without_changing_their_layout() {
    assert_eq!(GeneratorConfig::new().orientation, Orientation::Random);
    // Stages trained before the option existed (every house aligned) keep their run hashes.
    assert!(aligned().stamp().get("orientation").is_none());
    assert_eq!(GeneratorConfig::new().stamp()["orientation"], "random");
    let vocab = Vocabulary::builtin();
    let straight = generate_houses(&aligned(), &vocab, N, 3);
    let turned = generate_houses(&GeneratorConfig::new(), &vocab, N, 3);
    // Each of the 8 turns of the square (4 rotations, mirrored or not) maps (x, y) to this.
    let maps: [PlaneMap; 8] = [
        |x, y| (x, y),
        |x, y| (-y, x),
        |x, y| (-x, -y),
        |x, y| (y, -x),
        |x, y| (-x, y),
        |x, y| (y, x),
        |x, y| (x, -y),
        |x, y| (-y, -x),
    ];
    let mut used = [0usize; 8];
    // Where the entrance (entryway or porch) lies from the house's centre: +x when aligned.
    let mut entrance_sides = [0usize; 4];
    for (a, b) in straight.iter().zip(&turned) {
        // The same graph, rooms and objects: only positions move.
        assert_eq!(
            (&a.edges, &a.node_room, &a.rooms),
            (&b.edges, &b.node_room, &b.rooms)
        );
        assert_eq!(a.objects.len(), b.objects.len());
        let fits = |m: &fn(f32, f32) -> (f32, f32)| {
            let pts = a.pos.iter().zip(&b.pos);
            let objs = a
                .objects
                .iter()
                .map(|o| &o.pos)
                .zip(b.objects.iter().map(|o| &o.pos));
            pts.chain(objs).all(|(p, q)| {
                let (x, y) = m(p[0], p[1]);
                (x, y, p[2]) == (q[0], q[1], q[2])
            })
        };
        let k = maps
            .iter()
            .position(fits)
            .unwrap_or_else(|| panic!("{}: not a turn", a.id));
        used[k] += 1;
        let at = |spec: &hari::han::house::HouseSpec, v: usize| (spec.pos[v][0], spec.pos[v][1]);
        let n = b.pos.len() as f32;
        let centre = b
            .pos
            .iter()
            .fold((0.0, 0.0), |(x, y), p| (x + p[0] / n, y + p[1] / n));
        if let Some(v) = (0..b.pos.len()).find(|&v| {
            let r = &b.rooms[b.node_room[v] as usize].name;
            r == "entryway" || r == "porch"
        }) {
            let (x, y) = at(b, v);
            let (dx, dy) = (x - centre.0, y - centre.1);
            let side = if dx.abs() > dy.abs() {
                usize::from(dx < 0.0)
            } else {
                2 + usize::from(dy < 0.0)
            };
            entrance_sides[side] += 1;
        }
    }
    assert!(used.iter().all(|&u| u > 0), "turns used: {used:?}");
    // No direction holds the entrance in most houses any more.
    let total: usize = entrance_sides.iter().sum();
    assert!(total > N / 2, "{total} houses with an entrance");
    assert!(
        entrance_sides.iter().all(|&s| s > 0 && s < total / 2),
        "entrance east / west / north / south: {entrance_sides:?}"
    );
}

#[test]
fn graph_shape_like_matterport() {
    let houses = world(0);
    let s = world_stats(&houses);
    println!("{}", s.table());
    // Matterport3D (90 scans): degree median 4, diameter median 24, path median 11, edge ≈ 2 m.
    assert!((3.0..=6.0).contains(&s.degree.median), "{:?}", s.degree);
    assert!(
        (12.0..=36.0).contains(&s.diameter.median),
        "{:?}",
        s.diameter
    );
    assert!(
        (6.0..=16.0).contains(&s.path_len.median),
        "{:?}",
        s.path_len
    );
    assert!((1.5..=2.7).contains(&s.edge_len.median), "{:?}", s.edge_len);
    assert!((70.0..=140.0).contains(&s.nodes.median), "{:?}", s.nodes);
    assert_eq!(s.components.max, 1.0);
    let multi = houses
        .iter()
        .filter(|h| h.spec.rooms.iter().any(|r| r.name == "stairs"))
        .count();
    assert!(multi > N / 3 && multi < N, "{multi} multi-floor houses");
}

/// Vertical-angle bin of an object seen from a viewpoint: −1, 0, +1 (−30°, 0°, +30°).
fn vbin(v: [f32; 3], o: [f32; 3]) -> i32 {
    let h = ((o[0] - v[0]).powi(2) + (o[1] - v[1]).powi(2)).sqrt();
    let e = (o[2] - v[2]).atan2(h).to_degrees();
    ((e / 30.0).round() as i32).clamp(-1, 1)
}

#[test]
fn every_vertical_bin_occurs() {
    let houses = world(3);
    let mut bins = [0usize; 3];
    for h in &houses {
        for a in 0..h.len() as u16 {
            let v = h.pos(a);
            for o in &h.spec.objects {
                let d2: f32 = (0..3).map(|k| (o.pos[k] - v[k]).powi(2)).sum();
                if d2 <= 25.0 {
                    bins[(vbin(v, o.pos) + 1) as usize] += 1;
                }
            }
        }
    }
    let total: usize = bins.iter().sum();
    for (k, &c) in bins.iter().enumerate() {
        assert!(
            c as f64 > 0.05 * total as f64,
            "bin {k}: {c} of {total} ({bins:?})"
        );
    }
    // Viewpoints sit at camera height above their floor.
    assert!((CAMERA_HEIGHT - 1.5).abs() < 1e-6);
}

#[test]
fn long_tail_beyond_top_100() {
    let houses = world(4);
    let mut count: HashMap<&str, usize> = HashMap::new();
    for h in &houses {
        for o in &h.spec.objects {
            *count.entry(o.name.as_str()).or_default() += 1;
        }
    }
    let mut c: Vec<usize> = count.values().copied().collect();
    c.sort_unstable_by(|a, b| b.cmp(a));
    let total: usize = c.iter().sum();
    let tail: usize = c.iter().skip(100).sum();
    let share = tail as f64 / total as f64;
    println!(
        "{} categories used, {total} objects, tail share {share:.3}",
        c.len()
    );
    assert!(c.len() >= 300, "only {} categories used", c.len());
    // In the 90 REVERIE houses of ../shared/data/mp3d, 19.4% of the 21,863 objects belong to
    // categories outside the 100 most frequent (1,325 categories).
    assert!((0.15..=0.35).contains(&share), "tail share {share}");
}

#[test]
fn room_affinity_honoured() {
    let houses = world(5);
    let mut tally: HashMap<(&str, &str), usize> = HashMap::new();
    for h in &houses {
        for o in &h.spec.objects {
            let room = &h.spec.rooms[o.room.unwrap() as usize].name;
            *tally.entry((o.name.as_str(), room.as_str())).or_default() += 1;
        }
    }
    let share = |obj: &str, rooms: &[&str]| {
        let all: usize = tally
            .iter()
            .filter(|((o, _), _)| *o == obj)
            .map(|(_, c)| c)
            .sum();
        let in_rooms: usize = tally
            .iter()
            .filter(|((o, r), _)| *o == obj && rooms.contains(r))
            .map(|(_, c)| c)
            .sum();
        assert!(all > 10, "{obj}: only {all}");
        in_rooms as f64 / all as f64
    };
    assert!(share("stove", &["kitchen"]) > 0.8);
    assert!(share("toilet", &["bathroom", "toilet"]) > 0.8);
    assert!(share("bed", &["bedroom"]) > 0.8);
    assert!(share("refrigerator", &["kitchen"]) > 0.8);
    // A stove in a kitchen is far likelier than in a bathroom.
    let k = tally.get(&("stove", "kitchen")).copied().unwrap_or(0);
    let b = tally.get(&("stove", "bathroom")).copied().unwrap_or(0);
    assert!(k > 20 * b.max(1) || b == 0, "kitchen {k} bathroom {b}");
}

#[test]
fn builtin_vocabulary() {
    let v = Vocabulary::builtin();
    let mut names: Vec<&str> = v.categories.iter().map(|c| c.name.as_str()).collect();
    names.sort_unstable();
    names.dedup();
    assert!(names.len() >= 400, "{} names", names.len());
    assert_eq!(names.len(), v.categories.len(), "duplicate names");
    for c in &v.categories {
        assert_eq!(c.room_affinity.len(), v.room_types.len());
        assert!(
            c.weight > 0.0 && c.height[0] <= c.height[1] && c.height[0] >= 0.0,
            "{c:?}"
        );
        assert!(c.room_affinity.iter().any(|&a| a > 0.0), "{}", c.name);
    }
    // Zipf-like: weights never increase along the table.
    assert!(v.categories.windows(2).all(|w| w[0].weight >= w[1].weight));
    let stove = &v.categories[v.category("stove").unwrap()];
    let (k, a) = (
        v.room_type("kitchen").unwrap(),
        v.room_type("bathroom").unwrap(),
    );
    assert!(stove.room_affinity[k] > 50.0 * stove.room_affinity[a]);
    // Room names follow the Matterport3D region codes.
    assert_eq!(room_name_for_code('k'), Some("kitchen"));
    assert_eq!(room_name_for_code('l'), Some("living room"));
    assert_eq!(room_name_for_code('j'), Some("laundryroom"));
    assert_eq!(room_name_for_code('-'), None);
    for t in &v.room_types {
        assert_eq!(room_name_for_code(t.code), Some(t.name.as_str()));
    }
}

#[test]
fn reads_category_mapping() {
    let path = shared("data/mp3d/category_mapping.tsv");
    if !path.exists() {
        eprintln!("skipping: {} not found", path.display());
        return;
    }
    let v = Vocabulary::from_category_mapping(&path).expect("reads the shared mapping");
    assert!(v.categories.len() > 1000, "{}", v.categories.len());
    let by = v.by_frequency();
    assert_eq!(v.categories[by[0]].name, "wall");
    let chair = &v.categories[v.category("chair").unwrap()];
    assert!(chair.weight > 1000.0);
    let toilet = &v.categories[v.category("toilet").unwrap()];
    let (a, k) = (
        v.room_type("bathroom").unwrap(),
        v.room_type("kitchen").unwrap(),
    );
    assert!(toilet.room_affinity[a] > toilet.room_affinity[k]);
    // A world built on it is valid too.
    let h = generate_house(&GeneratorConfig::new(), &v, 1, 0);
    House::new(h).unwrap();
}

#[test]
fn rejects_malformed_mapping() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("category_mapping.tsv");
    std::fs::write(
        &bad,
        "index\traw_category\tcount\tmpcat40\n1\twall\t7667\twall\n2\tdoor\tmany\tdoor\n",
    )
    .unwrap();
    let e = format!("{:#}", Vocabulary::from_category_mapping(&bad).unwrap_err());
    assert!(
        e.contains("line 3") && e.contains("count") && e.contains("category_mapping.tsv"),
        "{e}"
    );

    let short = dir.path().join("short.tsv");
    std::fs::write(&short, "index\traw_category\tcount\tmpcat40\n1\twall\n").unwrap();
    let e = format!(
        "{:#}",
        Vocabulary::from_category_mapping(&short).unwrap_err()
    );
    assert!(e.contains("line 2") && e.contains("count"), "{e}");

    let header = dir.path().join("header.tsv");
    std::fs::write(&header, "index\tname\tcount\n1\twall\t3\n").unwrap();
    let e = format!(
        "{:#}",
        Vocabulary::from_category_mapping(&header).unwrap_err()
    );
    assert!(e.contains("line 1") && e.contains("raw_category"), "{e}");

    let missing = dir.path().join("missing.tsv");
    let e = format!(
        "{:#}",
        Vocabulary::from_category_mapping(&missing).unwrap_err()
    );
    assert!(e.contains("missing.tsv"), "{e}");
}

#[test]
fn a_world_holds_the_houses_asked_for_named_by_seed_and_index() {
    // Generation speed lives in `cargo bench --bench worldgen`, not in a test.
    let houses = generate_houses(&GeneratorConfig::new(), &Vocabulary::builtin(), N, 9);
    assert_eq!(houses.len(), N);
    for (i, h) in houses.iter().enumerate() {
        assert_eq!(h.id, format!("proc-9-{i}"));
    }
}
