//! Matterport3D readers: the official layout on fixture files written here in its format, the
//! public reconstruction on the real files of `../shared/data/mp3d` (required when `CI=true`),
//! and clear errors or counted repairs for malformed input.

use std::path::Path;

mod common;

use common::data_dir;
use hari::han::mp3d::*;
use hari::han::world::World;

fn pose(x: f64, y: f64, z: f64) -> Vec<f64> {
    vec![
        1.0, 0.0, 0.0, x, 0.0, 1.0, 0.0, y, 0.0, 0.0, 1.0, z, 0.0, 0.0, 0.0, 1.0,
    ]
}

/// A 4-viewpoint connectivity file: a–b–c in a line, d excluded (linked to c).
fn connectivity_json() -> serde_json::Value {
    let ids = ["vpa", "vpb", "vpc", "vpd"];
    let adj = [
        [false, true, false, false],
        [true, false, true, false],
        [false, true, false, true],
        [false, false, true, false],
    ];
    let included = [true, true, true, false];
    let entries: Vec<serde_json::Value> = (0..4)
        .map(|i| {
            serde_json::json!({
                "image_id": ids[i],
                "pose": pose(2.0 * i as f64, 0.0, 1.5),
                "included": included[i],
                "visible": adj[i],
                "unobstructed": adj[i],
                "height": 1.5,
            })
        })
        .collect();
    serde_json::Value::Array(entries)
}

const HOUSE: &str = "ASCII 1.1
H fixture house 0 4 0 0 0 2 2 2 0 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
L 0 2 0 0 0 0 0 0 0 0 0 0 0
R 0 0 0 0 k 0.5 0 1 0 0 0 0 0 0 0 0
R 1 0 0 0 b 4 0 1 0 0 0 0 0 0 0 0
P vpa 0 0 0 0 0 1.5 0 0 0 0 0
P vpb 1 0 0 2 0 1.5 0 0 0 0 0
P vpc 2 1 0 4 0 1.5 0 0 0 0 0
P vpd 3 1 0 6 0 1.5 0 0 0 0 0
C 0 1 stove 2 appliances 0 0 0 0
C 1 2 bed 3 furniture 0 0 0 0
O 0 0 0 0.5 1.0 1.0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
O 1 1 1 4.0 1.0 0.5 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
";

fn write(dir: &Path, rel: &str, text: &str) {
    let p = dir.join(rel);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, text).unwrap();
}

fn official_fixture() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "connectivity/fix1_connectivity.json",
        &connectivity_json().to_string(),
    );
    write(dir.path(), "house_segmentations/fix1.house", HOUSE);
    dir
}

#[test]
fn official_house_file_becomes_a_house() {
    let dir = official_fixture();
    let (specs, report) = load_official_with_report(dir.path(), None).unwrap();
    assert_eq!(specs.len(), 1);
    let h = &specs[0];
    assert_eq!(h.pos.len(), 3, "the excluded viewpoint is dropped");
    assert_eq!(report.repairs.excluded_viewpoints, 1);
    assert_eq!(report.repairs.edges_to_excluded, 1);
    let names: Vec<&str> = h.rooms.iter().map(|r| r.name.as_str()).collect();
    assert!(
        names.contains(&"kitchen") && names.contains(&"bedroom"),
        "rooms from region codes: {names:?}"
    );
    let room_of = |v: usize| h.rooms[h.node_room[v] as usize].name.as_str();
    assert_eq!(room_of(0), "kitchen");
    assert_eq!(room_of(2), "bedroom");
    let objects: Vec<&str> = h.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(objects, vec!["stove", "bed"]);
    assert_eq!(h.edges.len(), 2, "the unobstructed graph a–b–c");
    let world = World::build(specs).unwrap();
    assert_eq!(world.house(0).dist(0, 2), 2);
}

#[test]
fn official_reader_errors_name_file_and_line() {
    let dir = official_fixture();
    // Unknown region code.
    write(
        dir.path(),
        "house_segmentations/fix1.house",
        &HOUSE.replace("R 1 0 0 0 b", "R 1 0 0 0 Q"),
    );
    let e = load_official(dir.path(), None).unwrap_err().to_string();
    assert!(
        e.contains("fix1.house:5") && e.contains("unknown label code `Q`"),
        "{e}"
    );
    // Truncated file.
    let cut: String = HOUSE.lines().take(9).map(|l| format!("{l}\n")).collect();
    write(dir.path(), "house_segmentations/fix1.house", &cut);
    let e = load_official(dir.path(), None).unwrap_err().to_string();
    assert!(e.contains("fix1.house") && e.contains("truncated"), "{e}");
    // Missing `.house` file.
    std::fs::remove_file(dir.path().join("house_segmentations/fix1.house")).unwrap();
    let e = load_official(dir.path(), None).unwrap_err().to_string();
    assert!(e.contains("fix1.house") && e.contains("cannot read"), "{e}");
}

#[test]
fn malformed_connectivity_is_a_clear_error_or_a_counted_repair() {
    let dir = official_fixture();
    let base = connectivity_json();
    let path = "connectivity/fix1_connectivity.json";
    let check = |v: &serde_json::Value, needle: &[&str]| {
        write(dir.path(), path, &v.to_string());
        let e = load_official(dir.path(), None).unwrap_err().to_string();
        for n in needle {
            assert!(e.contains(n), "expected {n:?} in: {e}");
        }
    };
    // Truncated JSON.
    write(dir.path(), path, &base.to_string()[..40]);
    let e = load_official(dir.path(), None).unwrap_err().to_string();
    assert!(
        e.contains("fix1_connectivity.json") && e.contains("malformed JSON"),
        "{e}"
    );
    // A pose that is not 16 numbers.
    let mut v = base.clone();
    v[1]["pose"] = serde_json::json!([1.0, 2.0, 3.0]);
    check(&v, &["fix1_connectivity.json", "vpb", "pose"]);
    // An edge list of the wrong length.
    let mut v = base.clone();
    v[2]["unobstructed"] = serde_json::json!([true, false]);
    check(&v, &["vpc", "unobstructed"]);
    // An asymmetric edge is repaired (kept undirected) and counted.
    let mut v = base.clone();
    v[0]["unobstructed"] = serde_json::json!([false, false, true, false]);
    write(dir.path(), path, &v.to_string());
    let (specs, report) = load_official_with_report(dir.path(), None).unwrap();
    assert!(report.repairs.asymmetric_edges >= 1, "{:?}", report.repairs);
    assert_eq!(specs[0].edges.len(), 3);
}

/// A public-data fixture: the connectivity file plus a REVERIE-style object file.
fn public_fixture(objects: &serde_json::Value) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "connectivity/fix1_connectivity.json",
        &connectivity_json().to_string(),
    );
    write(dir.path(), "objects/fix1.json", &objects.to_string());
    dir
}

fn toilet_objects() -> serde_json::Value {
    // A toilet seen by vpa (heading 90°, level) and vpb (heading 270°): it lies between them.
    serde_json::json!({
        "vpa": {"7": {"name": "toilet", "visible_pos": [15], "bbox2d": [[300, 220, 40, 40]]}},
        "vpb": {"7": {"name": "toilet", "visible_pos": [21], "bbox2d": [[300, 220, 40, 40]]}},
        // Strong bedroom evidence at vpc (seen from close by), so smoothing keeps it.
        "vpc": {
            "9": {"name": "bed", "visible_pos": [12], "bbox2d": [[300, 220, 40, 40]]},
            "10": {"name": "bed", "visible_pos": [13], "bbox2d": [[300, 220, 40, 40]]},
            "11": {"name": "bed", "visible_pos": [11], "bbox2d": [[300, 220, 40, 40]]},
            "12": {"name": "bed", "visible_pos": [14], "bbox2d": [[300, 220, 40, 40]]},
            "13": {"name": "bed", "visible_pos": [10], "bbox2d": [[300, 220, 40, 40]]},
            "14": {"name": "bed", "visible_pos": [16], "bbox2d": [[300, 220, 40, 40]]}
        },
    })
}

#[test]
fn public_reconstruction_triangulates_and_infers_rooms() {
    let dir = public_fixture(&toilet_objects());
    let (specs, report) = load_public(dir.path(), None).unwrap();
    let h = &specs[0];
    assert_eq!(report.multi_sighting_objects, 1);
    assert_eq!(report.single_sighting_objects, 6);
    let toilet = h.objects.iter().find(|o| o.name == "toilet").unwrap();
    assert!(
        (toilet.pos[0] - 1.0).abs() < 0.3,
        "triangulated between the two viewpoints: {:?}",
        toilet.pos
    );
    // An object seen from one viewpoint lies in the middle of distance bin 2 from it, never on
    // a bin edge where float rounding would pick the bin.
    for bed in h.objects.iter().filter(|o| o.name == "bed") {
        let p = h.pos[2];
        let d = (0..3)
            .map(|k| (bed.pos[k] - p[k]).powi(2))
            .sum::<f32>()
            .sqrt();
        assert!((d - 2.5).abs() < 1e-3, "single sighting at {d} m");
        assert_eq!(hari::han::description::dist_bin(d), 2);
    }
    let room_of = |v: usize| h.rooms[h.node_room[v] as usize].name.as_str();
    assert_eq!(room_of(0), "bathroom", "a toilet makes a bathroom");
    assert_eq!(room_of(2), "bedroom", "a bed makes a bedroom");
    assert!(report.label_counts.values().sum::<usize>() == h.pos.len());
}

#[test]
fn public_reader_rejects_unknown_viewpoints() {
    let mut objects = toilet_objects();
    objects["nowhere"] =
        serde_json::json!({"1": {"name": "chair", "visible_pos": [0], "bbox2d": [[0, 0, 10, 10]]}});
    let dir = public_fixture(&objects);
    let e = load_public(dir.path(), None).unwrap_err().to_string();
    assert!(e.contains("fix1.json") && e.contains("nowhere"), "{e}");
    let dir = public_fixture(
        &serde_json::json!({"vpa": {"1": {"name": "chair", "visible_pos": [0, 1], "bbox2d": [[0, 0, 10, 10]]}}}),
    );
    let e = load_public(dir.path(), None).unwrap_err().to_string();
    assert!(e.contains("fix1.json") && e.contains("bbox2d"), "{e}");
}

#[test]
fn every_real_public_house_loads() {
    let Some(dir) = data_dir() else {
        eprintln!("skipping: no Matterport3D public data (not CI)");
        return;
    };
    let (specs, report) = load_public(&dir, None).unwrap();
    assert_eq!(specs.len(), 90, "all 90 scans of the public data");
    assert_eq!(report.houses, 90);
    let world = World::build(specs).unwrap();
    // The smallest scan (gZ6f7yhEvPG) has 8 included viewpoints, the largest 348.
    assert!(world.houses.iter().all(|h| h.len() >= 8));
    assert!(world.houses.iter().any(|h| h.len() >= 300));
    // Inferred labels cover the usual rooms.
    for room in ["bathroom", "bedroom", "kitchen"] {
        assert!(
            report.label_counts.get(room).copied().unwrap_or(0) > 100,
            "{room}: {:?}",
            report.label_counts
        );
    }
    let p = paper_partition();
    assert_eq!(
        (
            p.pretrain.len(),
            p.train_only.len(),
            p.val_env.len(),
            p.test_env.len()
        ),
        (36, 18, 7, 11)
    );
    let all = p.all();
    let set: std::collections::HashSet<_> = all.iter().collect();
    assert_eq!(set.len(), 72, "the four house sets are disjoint");
    for scan in all {
        assert!(
            world.house_index(scan).is_some(),
            "{scan} of the paper partition is in the public data"
        );
    }
}

#[test]
fn viewpoints_without_sightings_load_and_get_a_label() {
    // vpc is in the graph but not in the object file: it has no sightings, so its label comes
    // from smoothing (its only neighbour's) or the default.
    let mut objects = toilet_objects();
    objects.as_object_mut().unwrap().remove("vpc");
    let dir = public_fixture(&objects);
    let (specs, report) = load_public(dir.path(), None).unwrap();
    let h = &specs[0];
    assert_eq!(h.pos.len(), 3);
    assert_eq!(
        report.label_counts.values().sum::<usize>(),
        3,
        "every viewpoint is labelled: {:?}",
        report.label_counts
    );
    assert!(report.smoothing_filled + report.defaulted >= 1);
}

/// The world stamp (which names every stage's run directory) depends on the files, not on the
/// folder they were read from: the committed mp3d-public stages are reusable from any copy.
#[test]
fn the_world_stamp_does_not_depend_on_the_folder() {
    let Some(dir) = data_dir() else { return };
    let copy = tempfile::tempdir().unwrap();
    let mut stack = vec![(dir.clone(), copy.path().to_path_buf())];
    while let Some((from, to)) = stack.pop() {
        std::fs::create_dir_all(&to).unwrap();
        for e in std::fs::read_dir(&from).unwrap() {
            let e = e.unwrap();
            if e.file_type().unwrap().is_dir() {
                stack.push((e.path(), to.join(e.file_name())));
            } else {
                std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
            }
        }
    }
    let preset = hari::config::Preset::load("tiny").unwrap();
    let stamp = |d: &Path| {
        let source = hari::han::source::WorldSource::Mp3dPublic(d.to_path_buf());
        hari::han::source::load_world(&preset, &source)
            .unwrap()
            .stamp
    };
    assert_eq!(stamp(&dir), stamp(copy.path()));
}
