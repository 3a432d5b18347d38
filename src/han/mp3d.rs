// Errors are built once, on the failure path, and carry the paths their messages name.
#![allow(clippy::result_large_err)]

//! Real houses from Matterport3D (§5 "Environment", appendix "Data").
//!
//! Two readers produce [`HouseSpec`]s, validated by [`House::new`]:
//!
//! * [`load_official`] (`--world mp3d --mp3d-dir DIR`) reads the licensed layout:
//!   `DIR/connectivity/<scan>_connectivity.json` (Matterport3DSimulator navigation graph) and
//!   `DIR/house_segmentations/<scan>.house` (regions, panoramas, categories, objects; format of
//!   Matterport's `data_organization.md`). Rooms are the regions, named by their label code
//!   ([`REGION_LABELS`]); a viewpoint's room is its panorama's region; objects are the `O` lines,
//!   named by their category (`C` line `category_mapping_name`, `#` read as a space).
//! * [`load_public`] (`--world mp3d-public --mp3d-dir DIR`) reads only public files:
//!   the connectivity graphs and REVERIE's per-viewpoint object sightings `DIR/objects/<scan>.json`.
//!   Object positions are triangulated from viewing rays; room labels are inferred from the objects
//!   seen around each viewpoint, smoothed over the graph and cut into connected rooms
//!   (see [`PublicReport`] and [`public::LABEL_RULES`]).
//!
//! In both, excluded viewpoints (`included: false`) are dropped and the graph is the symmetrised
//! `unobstructed` relation. Malformed input is an [`Mp3dError`] naming the file and what was
//! expected; the few documented repairs are counted in [`Repairs`]. Nothing here panics on input.
//!
//! [`paper_partition`] splits the paper's 72 houses (Matterport train + val scenes).

mod connectivity;
mod error;
mod house_file;
mod partition;
pub mod public;

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

pub use connectivity::{Graph, parse_connectivity};
pub use error::Mp3dError;
pub use house_file::{Category, HouseFile, HouseObject, Panorama, Region, parse_house_file};
pub use partition::{
    MATTERPORT_TEST_SCENES, MATTERPORT_TRAIN_SCENES, MATTERPORT_VAL_SCENES, Partition,
    paper_partition,
};

use crate::han::house::{House, HouseSpec, Object, Room};

/// Matterport3D region label codes and the room names this crate gives them, exactly the list of
/// Matterport's `data_organization.md`.
pub const REGION_LABELS: [(&str, &str); 31] = [
    ("a", "bathroom"),
    ("b", "bedroom"),
    ("c", "closet"),
    ("d", "dining room"),
    ("e", "entryway/foyer/lobby"),
    ("f", "familyroom"),
    ("g", "garage"),
    ("h", "hallway"),
    ("i", "library"),
    ("j", "laundryroom/mudroom"),
    ("k", "kitchen"),
    ("l", "living room"),
    ("m", "meetingroom/conferenceroom"),
    ("n", "lounge"),
    ("o", "office"),
    ("p", "porch/terrace/deck/driveway"),
    ("r", "rec/game"),
    ("s", "stairs"),
    ("t", "toilet"),
    ("u", "utilityroom/toolroom"),
    ("v", "tv"),
    ("w", "workout/gym/exercise"),
    ("x", "outdoor"),
    ("y", "balcony"),
    ("z", "other room"),
    ("B", "bar"),
    ("C", "classroom"),
    ("D", "dining booth"),
    ("S", "spa/sauna"),
    ("Z", "junk"),
    ("-", "no label"),
];

/// Room name of a region label code, `None` for an unknown code.
pub fn region_label_name(code: &str) -> Option<&'static str> {
    REGION_LABELS
        .iter()
        .find(|(c, _)| *c == code)
        .map(|(_, n)| *n)
}

/// Documented repairs, counted over all loaded houses.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Repairs {
    /// Viewpoints with `included: false`, dropped.
    pub excluded_viewpoints: usize,
    /// `unobstructed` edges touching an excluded viewpoint, dropped.
    pub edges_to_excluded: usize,
    /// Edges listed by one end only, kept as undirected edges.
    pub asymmetric_edges: usize,
    /// Official: viewpoints whose panorama has no region (`-1`), given the room of the nearest
    /// viewpoint (3D distance) that has one, or a `no label` room when none has.
    pub viewpoints_without_region: usize,
    /// Official: `O` objects with no category (`-1`), dropped.
    pub objects_without_category: usize,
    /// Public: sightings listed under an excluded viewpoint, ignored.
    pub sightings_at_excluded_viewpoints: usize,
    /// Public: sightings with no usable view (empty `visible_pos`, or views cancelling out), ignored.
    pub empty_sightings: usize,
    /// Public: objects whose id carries different names at different viewpoints; the most
    /// frequent name is kept.
    pub inconsistent_object_names: usize,
}

/// What [`load_official_with_report`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OfficialReport {
    pub houses: usize,
    pub viewpoints: usize,
    pub rooms: usize,
    pub objects: usize,
    pub repairs: Repairs,
}

/// Knobs of the public reconstruction; [`Default`] is what [`load_public`] uses.
#[derive(Clone, Debug, PartialEq)]
pub struct PublicOptions {
    /// 1: Matterport3DSimulator headings, clockwise from +y (direction (sin h, cos h)). −1 turns
    /// them the other way (only to check the convention against the data).
    pub heading_sign: f64,
    /// Distance (m) along the ray at which an object seen from one viewpoint only is placed; also
    /// the target of the weak prior that regularises triangulation. 2.5 m is the middle of
    /// distance bin 2 ([2, 3) m): at a bin edge (2 m) float rounding picked the bin, so a
    /// recomputation could move the object to bin 1.
    pub single_sighting_distance: f64,
    /// Rounds of neighbour majority voting on the labels.
    pub smoothing_rounds: usize,
}

impl Default for PublicOptions {
    fn default() -> Self {
        PublicOptions {
            heading_sign: 1.0,
            single_sighting_distance: 2.5,
            smoothing_rounds: 3,
        }
    }
}

/// What [`load_public`] did, summed over all loaded houses.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PublicReport {
    pub houses: usize,
    pub viewpoints: usize,
    /// Viewpoints per inferred room label.
    pub label_counts: BTreeMap<String, usize>,
    /// Viewpoints labelled from their own sightings.
    pub from_evidence: usize,
    /// Label changes by smoothing: unlabelled viewpoints filled, labelled ones relabelled.
    pub smoothing_filled: usize,
    pub smoothing_relabelled: usize,
    /// Viewpoints left unlabelled, set to hallway or other room.
    pub defaulted: usize,
    pub rooms: usize,
    pub objects: usize,
    /// Objects seen from at least two viewpoints (triangulated) and from one (placed at the
    /// default distance).
    pub multi_sighting_objects: usize,
    pub single_sighting_objects: usize,
    /// Triangulated objects that lie behind (not in front of) one of their cameras.
    pub objects_behind_a_camera: usize,
    /// Sum over triangulated objects of the weighted mean ray-to-point distance (m).
    pub residual_sum: f64,
    pub repairs: Repairs,
}

impl PublicReport {
    /// Mean over triangulated objects of the weighted mean distance from the point to its rays (m).
    pub fn mean_ray_residual(&self) -> f64 {
        if self.multi_sighting_objects == 0 {
            0.0
        } else {
            self.residual_sum / self.multi_sighting_objects as f64
        }
    }
}

/// Scan ids with a `connectivity/<scan>_connectivity.json` file in `dir`, sorted.
pub fn list_scans(dir: &Path) -> Result<Vec<String>, Mp3dError> {
    let cdir = dir.join("connectivity");
    let rd = std::fs::read_dir(&cdir).map_err(|source| Mp3dError::Io {
        file: cdir.clone(),
        source,
    })?;
    let mut scans: Vec<String> = rd
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_suffix("_connectivity.json"))
                .map(str::to_string)
        })
        .collect();
    scans.sort();
    if scans.is_empty() {
        return Err(Mp3dError::NoScans { dir: cdir });
    }
    Ok(scans)
}

fn read(file: &Path) -> Result<String, Mp3dError> {
    std::fs::read_to_string(file).map_err(|source| Mp3dError::Io {
        file: file.to_path_buf(),
        source,
    })
}

fn connectivity_file(dir: &Path, scan: &str) -> PathBuf {
    dir.join("connectivity")
        .join(format!("{scan}_connectivity.json"))
}

fn scan_list(dir: &Path, scans: Option<&[&str]>) -> Result<Vec<String>, Mp3dError> {
    match scans {
        Some(s) => Ok(s.iter().map(|s| s.to_string()).collect()),
        None => list_scans(dir),
    }
}

fn validate(spec: HouseSpec, file: &Path) -> Result<HouseSpec, Mp3dError> {
    let scan = spec.id.clone();
    // House::new also deduplicates edges; keep its normalised spec.
    House::new(spec)
        .map(|h| h.spec)
        .map_err(|source| Mp3dError::House {
            file: file.to_path_buf(),
            scan,
            source,
        })
}

/// Image ids of the excluded viewpoints of a connectivity file (public reader: sightings there
/// are a counted repair, unknown ids an error). Cheap second pass over already valid JSON.
fn excluded_ids(text: &str) -> Vec<String> {
    #[derive(serde::Deserialize)]
    struct V {
        image_id: String,
        included: bool,
    }
    serde_json::from_str::<Vec<V>>(text)
        .map(|v| {
            v.into_iter()
                .filter(|v| !v.included)
                .map(|v| v.image_id)
                .collect()
        })
        .unwrap_or_default()
}

/// Loads houses from the official layout (see the module docs); `scans = None` loads every scan
/// with a connectivity file, sorted.
pub fn load_official(dir: &Path, scans: Option<&[&str]>) -> anyhow::Result<Vec<HouseSpec>> {
    Ok(load_official_with_report(dir, scans)?.0)
}

/// [`load_official`] plus counts and repairs.
pub fn load_official_with_report(
    dir: &Path,
    scans: Option<&[&str]>,
) -> Result<(Vec<HouseSpec>, OfficialReport), Mp3dError> {
    let mut report = OfficialReport::default();
    let mut out = Vec::new();
    for scan in scan_list(dir, scans)? {
        let cfile = connectivity_file(dir, &scan);
        let graph = parse_connectivity(&read(&cfile)?, &cfile, &scan, &mut report.repairs)?;
        let hfile = dir
            .join("house_segmentations")
            .join(format!("{scan}.house"));
        let house = parse_house_file(&read(&hfile)?, &hfile)?;
        let spec = official_house(graph, &house, &cfile, &hfile, &mut report.repairs)?;
        report.houses += 1;
        report.viewpoints += spec.pos.len();
        report.rooms += spec.rooms.len();
        report.objects += spec.objects.len();
        out.push(validate(spec, &hfile)?);
    }
    Ok((out, report))
}

/// Combines a connectivity graph with its `.house` file.
pub fn official_house(
    graph: Graph,
    house: &HouseFile,
    graph_file: &Path,
    house_file: &Path,
    repairs: &mut Repairs,
) -> Result<HouseSpec, Mp3dError> {
    let mut rooms: Vec<Room> = house
        .regions
        .iter()
        .map(|r| Room {
            name: r.name.to_string(),
        })
        .collect();
    let regions = panorama_regions(&graph, house, graph_file, house_file)?;
    let node_room = fill_missing_regions(&graph, regions, &mut rooms, repairs);
    let objects = official_objects(house, repairs);
    Ok(graph.into_house(node_room, rooms, objects))
}

/// The region of every viewpoint's panorama (`None`: the panorama has none); an error when a
/// viewpoint has no panorama.
fn panorama_regions(
    graph: &Graph,
    house: &HouseFile,
    graph_file: &Path,
    house_file: &Path,
) -> Result<Vec<Option<u32>>, Mp3dError> {
    let pano: HashMap<&str, Option<u32>> = house
        .panoramas
        .iter()
        .map(|p| (p.name.as_str(), p.region))
        .collect();
    let mut node_room: Vec<Option<u32>> = Vec::with_capacity(graph.ids.len());
    for id in &graph.ids {
        match pano.get(id.as_str()) {
            Some(r) => node_room.push(*r),
            None => {
                return Err(Mp3dError::MissingPanorama {
                    file: graph_file.to_path_buf(),
                    scan: graph.scan.clone(),
                    viewpoint: id.clone(),
                    house_file: house_file.to_path_buf(),
                });
            }
        }
    }
    Ok(node_room)
}

/// Gives each viewpoint without a region the room of the nearest viewpoint (3D) that has one,
/// or a `no label` room (added to `rooms`) when none has; returns every viewpoint's room.
fn fill_missing_regions(
    graph: &Graph,
    mut node_room: Vec<Option<u32>>,
    rooms: &mut Vec<Room>,
    repairs: &mut Repairs,
) -> Vec<u32> {
    let missing: Vec<usize> = (0..node_room.len())
        .filter(|&v| node_room[v].is_none())
        .collect();
    repairs.viewpoints_without_region += missing.len();
    let placed: Vec<usize> = (0..node_room.len())
        .filter(|&v| node_room[v].is_some())
        .collect();
    let mut fallback = None;
    for v in missing {
        let d2 = |u: usize| {
            (0..3)
                .map(|k| (graph.pos[u][k] - graph.pos[v][k]).powi(2))
                .sum::<f32>()
        };
        let nearest = placed
            .iter()
            .copied()
            .min_by(|&a, &b| d2(a).total_cmp(&d2(b)));
        node_room[v] = Some(match nearest {
            Some(u) => node_room[u].expect("placed viewpoints have a room"),
            None => *fallback.get_or_insert_with(|| {
                rooms.push(Room {
                    name: "no label".into(),
                });
                rooms.len() as u32 - 1
            }),
        });
    }
    node_room
        .into_iter()
        .map(|r| r.expect("every viewpoint has a room"))
        .collect()
}

/// The `O` objects named by their category; those without one are dropped (counted).
fn official_objects(house: &HouseFile, repairs: &mut Repairs) -> Vec<Object> {
    let mut objects = Vec::with_capacity(house.objects.len());
    for o in &house.objects {
        let Some(c) = o.category else {
            repairs.objects_without_category += 1;
            continue;
        };
        objects.push(Object {
            name: house.categories[c as usize].name.clone(),
            pos: o.pos,
            room: o.region,
        });
    }
    objects
}

/// Loads houses from the public files only (see the module docs); `scans = None` loads every scan
/// with a connectivity file, sorted.
pub fn load_public(
    dir: &Path,
    scans: Option<&[&str]>,
) -> anyhow::Result<(Vec<HouseSpec>, PublicReport)> {
    Ok(load_public_with(dir, scans, &PublicOptions::default())?)
}

/// [`load_public`] with explicit options.
pub fn load_public_with(
    dir: &Path,
    scans: Option<&[&str]>,
    opts: &PublicOptions,
) -> Result<(Vec<HouseSpec>, PublicReport), Mp3dError> {
    let scans = scan_list(dir, scans)?;
    // Two workers (the target machine has 2 cores); results are merged in scan order.
    let workers = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .clamp(1, 4)
        .min(scans.len());
    let mut results: Vec<Option<Result<(HouseSpec, PublicReport), Mp3dError>>> = Vec::new();
    results.resize_with(scans.len(), || None);
    if workers <= 1 {
        for (i, s) in scans.iter().enumerate() {
            results[i] = Some(load_public_scan(dir, s, opts));
        }
    } else {
        let next = std::sync::atomic::AtomicUsize::new(0);
        let slots: Vec<std::sync::Mutex<Option<_>>> = (0..scans.len())
            .map(|_| std::sync::Mutex::new(None))
            .collect();
        std::thread::scope(|sc| {
            for _ in 0..workers {
                sc.spawn(|| {
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        if i >= scans.len() {
                            break;
                        }
                        let r = load_public_scan(dir, &scans[i], opts);
                        if let Ok(mut slot) = slots[i].lock() {
                            *slot = Some(r);
                        }
                    }
                });
            }
        });
        for (i, s) in slots.into_iter().enumerate() {
            results[i] = s.into_inner().ok().flatten();
        }
    }
    let mut total = PublicReport::default();
    let mut out = Vec::with_capacity(scans.len());
    for (i, r) in results.into_iter().enumerate() {
        // A worker that died would leave its slot empty: redo that scan here.
        let (spec, rep) = match r {
            Some(r) => r?,
            None => load_public_scan(dir, &scans[i], opts)?,
        };
        merge(&mut total, rep);
        out.push(spec);
    }
    Ok((out, total))
}

fn merge(t: &mut PublicReport, r: PublicReport) {
    t.houses += r.houses;
    t.viewpoints += r.viewpoints;
    for (k, v) in r.label_counts {
        *t.label_counts.entry(k).or_default() += v;
    }
    t.from_evidence += r.from_evidence;
    t.smoothing_filled += r.smoothing_filled;
    t.smoothing_relabelled += r.smoothing_relabelled;
    t.defaulted += r.defaulted;
    t.rooms += r.rooms;
    t.objects += r.objects;
    t.multi_sighting_objects += r.multi_sighting_objects;
    t.single_sighting_objects += r.single_sighting_objects;
    t.objects_behind_a_camera += r.objects_behind_a_camera;
    t.residual_sum += r.residual_sum;
    let (a, b) = (&mut t.repairs, r.repairs);
    a.excluded_viewpoints += b.excluded_viewpoints;
    a.edges_to_excluded += b.edges_to_excluded;
    a.asymmetric_edges += b.asymmetric_edges;
    a.viewpoints_without_region += b.viewpoints_without_region;
    a.objects_without_category += b.objects_without_category;
    a.sightings_at_excluded_viewpoints += b.sightings_at_excluded_viewpoints;
    a.empty_sightings += b.empty_sightings;
    a.inconsistent_object_names += b.inconsistent_object_names;
}

/// Loads one public house: its connectivity graph and object sightings.
pub fn load_public_scan(
    dir: &Path,
    scan: &str,
    opts: &PublicOptions,
) -> Result<(HouseSpec, PublicReport), Mp3dError> {
    let mut report = PublicReport::default();
    let cfile = connectivity_file(dir, scan);
    let ctext = read(&cfile)?;
    let graph = parse_connectivity(&ctext, &cfile, scan, &mut report.repairs)?;
    let excluded = if report.repairs.excluded_viewpoints > 0 {
        excluded_ids(&ctext)
    } else {
        Vec::new()
    };
    let ofile = dir.join("objects").join(format!("{scan}.json"));
    let src = public::ObjectFile {
        file: &ofile,
        graph_file: &cfile,
        graph: &graph,
        excluded: &excluded,
    };
    let objects = public::reconstruct(&read(&ofile)?, &src, opts, &mut report)?;
    report.houses = 1;
    report.viewpoints = graph.ids.len();
    report.objects = objects.len();
    let spec = public::build(graph, &objects, opts, &mut report);
    Ok((validate(spec, &ofile)?, report))
}
