//! Houses from public annotations only: connectivity graphs plus REVERIE per-viewpoint object
//! sightings (`objects/<scan>.json`). Object positions are triangulated from the viewing rays;
//! room labels, which are not public, are inferred from the objects around each viewpoint.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use serde::Deserialize;

use super::connectivity::Graph;
use super::{Mp3dError, PublicOptions, PublicReport};
use crate::han::house::{HouseSpec, Object, Room};

/// Image size and vertical field of view of the REVERIE views.
pub const IMAGE_WIDTH: f64 = 640.0;
pub const IMAGE_HEIGHT: f64 = 480.0;
pub const VFOV_DEG: f64 = 60.0;
/// Number of discretised views per viewpoint (3 elevations × 12 headings).
pub const VIEWS: usize = 36;

#[derive(Deserialize)]
struct RawSighting {
    name: String,
    visible_pos: Vec<i64>,
    bbox2d: Vec<Vec<f64>>,
}

type RawObjects = BTreeMap<String, BTreeMap<String, RawSighting>>;

/// Unit viewing direction (x, y, z; z up) through the centre of `bbox` (x, y, w, h in pixels of a
/// 640×480 image, origin top left) in discretised view `view` (elevation index × 12 + heading
/// index; heading `30°·i`, elevation `30°·(e − 1)`). Headings are clockwise from +y when
/// `heading_sign` is 1 (Matterport3DSimulator), so heading h looks along (sin h, cos h).
pub fn view_ray(view: usize, bbox: [f64; 4], heading_sign: f64) -> [f64; 3] {
    let h = heading_sign * ((view % 12) as f64).to_radians() * 30.0;
    let e = ((view / 12) as f64 - 1.0) * 30f64.to_radians();
    let f = (IMAGE_HEIGHT / 2.0) / (VFOV_DEG.to_radians() / 2.0).tan();
    let dx = bbox[0] + bbox[2] / 2.0 - IMAGE_WIDTH / 2.0;
    let dy = bbox[1] + bbox[3] / 2.0 - IMAGE_HEIGHT / 2.0;
    let (sh, ch, se, ce) = (h.sin(), h.cos(), e.sin(), e.cos());
    let fwd = [sh * ce, ch * ce, se];
    // Camera right is forward × world up, whichever way the headings turn.
    let right = [ch, -sh, 0.0];
    let up = [-sh * se, -ch * se, ce];
    let d = [0, 1, 2].map(|k| f * fwd[k] + dx * right[k] - dy * up[k]);
    normalise(d)
}

fn normalise(d: [f64; 3]) -> [f64; 3] {
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if n > 0.0 { d.map(|v| v / n) } else { d }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// One viewpoint's sighting of an object, reduced to one ray.
#[derive(Clone, Copy, Debug)]
struct Ray {
    node: u32,
    origin: [f64; 3],
    dir: [f64; 3],
    weight: f64,
}

/// Perpendicular distance from `x` to the ray's line.
fn ray_distance(r: &Ray, x: [f64; 3]) -> f64 {
    let v = [x[0] - r.origin[0], x[1] - r.origin[1], x[2] - r.origin[2]];
    let t = dot(v, r.dir);
    (dot(v, v) - t * t).max(0.0).sqrt()
}

/// Least-squares closest point to the rays: minimises Σ wᵢ·|(I − dᵢdᵢᵀ)(x − cᵢ)|² + λ·Σ wᵢ·|x − (cᵢ +
/// D·dᵢ)|² where the small prior (λ = [`RAY_PRIOR`], D = the default distance) keeps the system
/// well conditioned for near-parallel rays and places a single sighting exactly at D along its
/// ray.
fn triangulate(rays: &[Ray], default_distance: f64) -> [f64; 3] {
    let mut a = [[0.0f64; 3]; 3];
    let mut b = [0.0f64; 3];
    for r in rays {
        let prior = [0, 1, 2].map(|k| r.origin[k] + default_distance * r.dir[k]);
        #[allow(clippy::needless_range_loop)] // the 3×3 normal equations read best indexed
        for i in 0..3 {
            for j in 0..3 {
                let p = if i == j { 1.0 } else { 0.0 } - r.dir[i] * r.dir[j];
                a[i][j] += r.weight * (p + if i == j { RAY_PRIOR } else { 0.0 });
                b[i] += r.weight * p * r.origin[j];
            }
            b[i] += r.weight * RAY_PRIOR * prior[i];
        }
    }
    solve3(a, b).unwrap_or_else(|| {
        // Only reachable with zero total weight; fall back to the mean prior point.
        let n = rays.len().max(1) as f64;
        [0, 1, 2].map(|k| {
            rays.iter()
                .map(|r| r.origin[k] + default_distance * r.dir[k])
                .sum::<f64>()
                / n
        })
    })
}

/// Weight of the distance prior relative to the ray terms.
pub const RAY_PRIOR: f64 = 0.01;

fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    if !d.is_finite() || d.abs() < 1e-12 {
        return None;
    }
    let mut x = [0.0; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut m = a;
        for i in 0..3 {
            m[i][k] = b[i];
        }
        *xk = det(m) / d;
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// A reconstructed object of one scan.
#[derive(Clone, Debug)]
pub(super) struct Reconstructed {
    pub name: String,
    pub pos: [f64; 3],
    /// Viewpoints that see it, nearest first.
    pub seen_from: Vec<u32>,
}

/// A scan's object file and the connectivity graph its sightings refer to.
pub(super) struct ObjectFile<'a> {
    /// The object file (for errors).
    pub file: &'a Path,
    /// The connectivity file `graph` was read from (for errors).
    pub graph_file: &'a Path,
    pub graph: &'a Graph,
    /// Viewpoints the connectivity file lists but excludes: their sightings are dropped.
    pub excluded: &'a [String],
}

/// Parses the object file `text` of `graph`'s scan and triangulates every object.
pub(super) fn reconstruct(
    text: &str,
    src: &ObjectFile,
    opts: &PublicOptions,
    report: &mut PublicReport,
) -> Result<Vec<Reconstructed>, Mp3dError> {
    let raw: RawObjects = serde_json::from_str(text).map_err(|source| Mp3dError::Json {
        file: src.file.to_path_buf(),
        source,
        expected: "a JSON object: viewpoint id -> object id -> {name, visible_pos: [view indices], bbox2d: [[x, y, w, h]]}",
    })?;
    let objects = collect_sightings(&raw, src, opts, report)?;
    let mut out = Vec::with_capacity(objects.len());
    for (names, rays) in objects.into_values() {
        out.push(place_object(names, &rays, opts, report));
    }
    Ok(out)
}

/// The sightings of one object: name votes and viewing rays.
type Sightings = (HashMap<String, usize>, Vec<Ray>);

/// Groups the usable sightings of `raw` by object, keyed (numeric id, id) so that numeric ids
/// come in numeric order.
fn collect_sightings(
    raw: &RawObjects,
    src: &ObjectFile,
    opts: &PublicOptions,
    report: &mut PublicReport,
) -> Result<BTreeMap<(u64, String), Sightings>, Mp3dError> {
    let ObjectFile {
        file,
        graph_file,
        graph,
        excluded,
    } = *src;
    let mut objects: BTreeMap<(u64, String), Sightings> = BTreeMap::new();
    for (vp, sightings) in raw {
        let Some(&node) = graph.index.get(vp) else {
            if excluded.iter().any(|e| e == vp) {
                report.repairs.sightings_at_excluded_viewpoints += sightings.len();
                continue;
            }
            return Err(Mp3dError::UnknownViewpoint {
                file: file.to_path_buf(),
                scan: graph.scan.clone(),
                viewpoint: vp.clone(),
                graph: graph_file.to_path_buf(),
            });
        };
        let origin = graph.pos[node as usize].map(f64::from);
        for (oid, s) in sightings {
            let at = SightingAt {
                file,
                scan: &graph.scan,
                viewpoint: vp,
                object: oid,
            };
            let Some((dir, weight)) = sighting_direction(s, &at, opts.heading_sign)? else {
                report.repairs.empty_sightings += 1;
                continue;
            };
            let key = (oid.parse::<u64>().unwrap_or(u64::MAX), oid.clone());
            let e = objects.entry(key).or_default();
            *e.0.entry(s.name.clone()).or_default() += 1;
            e.1.push(Ray {
                node,
                origin,
                dir,
                weight,
            });
        }
    }
    Ok(objects)
}

/// Where a sighting is listed, for errors.
struct SightingAt<'a> {
    file: &'a Path,
    scan: &'a str,
    viewpoint: &'a str,
    object: &'a str,
}

impl SightingAt<'_> {
    fn bad(&self, field: &'static str, problem: String, expected: &str) -> Mp3dError {
        Mp3dError::Sighting {
            file: self.file.to_path_buf(),
            scan: self.scan.to_string(),
            viewpoint: self.viewpoint.to_string(),
            object: self.object.to_string(),
            field,
            problem,
            expected: expected.to_string(),
        }
    }
}

/// One sighting reduced to one ray: the unit mean of its views' directions and, as weight,
/// the length of that mean; `None` when no view is usable.
fn sighting_direction(
    s: &RawSighting,
    at: &SightingAt,
    heading_sign: f64,
) -> Result<Option<([f64; 3], f64)>, Mp3dError> {
    if s.visible_pos.len() != s.bbox2d.len() {
        return Err(at.bad(
            "bbox2d",
            format!(
                "has {} boxes for {} visible views",
                s.bbox2d.len(),
                s.visible_pos.len()
            ),
            "one box per entry of visible_pos",
        ));
    }
    let mut sum = [0.0f64; 3];
    let mut total = 0.0;
    for (&view, bbox) in s.visible_pos.iter().zip(&s.bbox2d) {
        if !(0..VIEWS as i64).contains(&view) {
            return Err(at.bad(
                "visible_pos",
                format!("holds view {view}"),
                "view indices 0..35",
            ));
        }
        if bbox.len() != 4 || bbox.iter().any(|v| !v.is_finite()) {
            return Err(at.bad(
                "bbox2d",
                format!("holds {bbox:?}"),
                "[x, y, w, h] (4 finite numbers)",
            ));
        }
        let bb = [bbox[0], bbox[1], bbox[2], bbox[3]];
        let d = view_ray(view as usize, bb, heading_sign);
        // A box cut by the image border has a biased centre: trust it less.
        let clipped = bb[0] <= 0.0
            || bb[1] <= 0.0
            || bb[0] + bb[2] >= IMAGE_WIDTH
            || bb[1] + bb[3] >= IMAGE_HEIGHT;
        let w = if clipped { CLIPPED_WEIGHT } else { 1.0 };
        total += w;
        for k in 0..3 {
            sum[k] += w * d[k];
        }
    }
    if total == 0.0 {
        return Ok(None);
    }
    let mean = sum.map(|v| v / total);
    let len = dot(mean, mean).sqrt();
    if len < 1e-6 {
        return Ok(None);
    }
    // Views spread around the viewer (a large or enclosing object) give a short mean: its
    // length is the ray's confidence.
    Ok(Some((normalise(mean), len)))
}

/// One object from its sightings: the most voted name, the triangulated position and the
/// viewpoints that see it, nearest first.
fn place_object(
    names: HashMap<String, usize>,
    rays: &[Ray],
    opts: &PublicOptions,
    report: &mut PublicReport,
) -> Reconstructed {
    if names.len() > 1 {
        report.repairs.inconsistent_object_names += 1;
    }
    // Most frequent name; ties broken by the name itself.
    let name = names
        .into_iter()
        .max_by(|a, b| a.1.cmp(&b.1).then_with(|| b.0.cmp(&a.0)))
        .map(|(n, _)| n.replace('#', " "))
        .unwrap_or_default();
    let pos = triangulate(rays, opts.single_sighting_distance);
    if rays.len() >= 2 {
        record_triangulation(rays, pos, report);
    } else {
        report.single_sighting_objects += 1;
    }
    let mut seen: Vec<(f64, u32)> = rays
        .iter()
        .map(|r| {
            let v = [
                pos[0] - r.origin[0],
                pos[1] - r.origin[1],
                pos[2] - r.origin[2],
            ];
            (dot(v, v), r.node)
        })
        .collect();
    seen.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    Reconstructed {
        name,
        pos,
        seen_from: seen.into_iter().map(|(_, n)| n).collect(),
    }
}

/// Counts a triangulated object in `report`: its weighted mean ray residual and whether it
/// lies behind one of its cameras.
fn record_triangulation(rays: &[Ray], pos: [f64; 3], report: &mut PublicReport) {
    let wsum: f64 = rays.iter().map(|r| r.weight).sum();
    let res: f64 = rays
        .iter()
        .map(|r| r.weight * ray_distance(r, pos))
        .sum::<f64>()
        / wsum;
    report.multi_sighting_objects += 1;
    report.residual_sum += res;
    let behind = rays.iter().any(|r| {
        dot(
            [
                pos[0] - r.origin[0],
                pos[1] - r.origin[1],
                pos[2] - r.origin[2],
            ],
            r.dir,
        ) <= 0.0
    });
    if behind {
        report.objects_behind_a_camera += 1;
    }
}

/// Weight of a view whose box touches the image border.
pub const CLIPPED_WEIGHT: f64 = 0.3;

/// Room labels the public reader can infer (official Matterport region names).
pub const BATHROOM: &str = "bathroom";
pub const HALLWAY: &str = "hallway";
pub const OTHER_ROOM: &str = "other room";

/// Keyword rules: (room label, phrase of object-name words, weight). A phrase matches an object
/// whose name (lower case, `#` and punctuation read as spaces) holds its words consecutively.
pub const LABEL_RULES: &[(&str, &str, f64)] = &[
    ("bathroom", "toilet", 3.0),
    ("bathroom", "shower", 3.0),
    ("bathroom", "bathtub", 3.0),
    ("bathroom", "tub", 2.0),
    ("bathroom", "bath", 2.0),
    ("bathroom", "bathroom", 2.0),
    ("bathroom", "washbasin", 1.0),
    ("bathroom", "towel", 0.5),
    ("bathroom", "toiletry", 0.5),
    ("bedroom", "bed", 3.0),
    ("bedroom", "headboard", 2.0),
    ("bedroom", "nightstand", 1.0),
    ("bedroom", "night stand", 1.0),
    ("bedroom", "wardrobe", 0.5),
    ("bedroom", "dresser", 0.5),
    ("kitchen", "stove", 3.0),
    ("kitchen", "oven", 3.0),
    ("kitchen", "refrigerator", 3.0),
    ("kitchen", "fridge", 3.0),
    ("kitchen", "kitchen", 2.0),
    ("kitchen", "microwave", 2.0),
    ("kitchen", "dishwasher", 2.0),
    ("kitchen", "range hood", 2.0),
    ("kitchen", "cooktop", 2.0),
    ("living room", "sofa", 2.0),
    ("living room", "couch", 2.0),
    ("living room", "tv", 1.0),
    ("living room", "television", 1.0),
    ("living room", "coffee table", 1.0),
    ("living room", "fireplace", 1.0),
    ("living room", "armchair", 0.5),
    ("dining room", "dining table", 3.0),
    ("dining room", "dining chair", 1.0),
    ("dining room", "dining", 1.0),
    ("laundryroom/mudroom", "washing machine", 3.0),
    ("laundryroom/mudroom", "washer", 3.0),
    ("laundryroom/mudroom", "dryer", 2.0),
    ("laundryroom/mudroom", "laundry", 2.0),
    ("office", "desk", 2.0),
    ("office", "office chair", 2.0),
    ("office", "desk chair", 1.0),
    ("office", "computer", 1.0),
    ("office", "keyboard", 1.0),
    ("office", "printer", 1.0),
    ("stairs", "stair", 3.0),
    ("stairs", "stairs", 3.0),
    ("stairs", "staircase", 3.0),
    ("stairs", "stairway", 3.0),
    ("stairs", "banister", 1.0),
    ("stairs", "step", 1.0),
    ("stairs", "steps", 1.0),
    ("garage", "car", 3.0),
    ("garage", "garage", 2.0),
    ("workout/gym/exercise", "treadmill", 3.0),
    ("workout/gym/exercise", "exercise", 2.0),
    ("workout/gym/exercise", "elliptical", 2.0),
    ("rec/game", "pool table", 3.0),
    ("rec/game", "ping pong", 3.0),
    ("rec/game", "foosball", 3.0),
    ("outdoor", "tree", 1.0),
    ("outdoor", "bush", 1.0),
    ("outdoor", "grass", 1.0),
    ("outdoor", "hedge", 1.0),
];

/// Evidence needed for a viewpoint to take a label from its own sightings.
pub const EVIDENCE_THRESHOLD: f64 = 1.0;
/// Own evidence at or above which smoothing never relabels a viewpoint.
pub const STRONG_EVIDENCE: f64 = 3.0;
/// Unlabelled viewpoints that see fewer non-structural objects than this become hallway,
/// otherwise "other room".
pub const HALLWAY_MAX_OBJECTS: usize = 3;
/// Object names that say nothing about the room (structure, fixtures).
const STRUCTURAL: &[&str] = &[
    "wall",
    "floor",
    "ceiling",
    "door",
    "doorway",
    "doorframe",
    "window",
    "light",
    "lamp",
    "picture",
    "painting",
    "frame",
    "column",
    "pillar",
    "beam",
    "vent",
    "railing",
    "switch",
    "curtain",
    "blinds",
    "molding",
    "trim",
    "outlet",
    "unknown",
    "object",
    "decoration",
    "decor",
    "arch",
    "skylight",
    "chandelier",
    "smoke",
    "alarm",
];

fn words(name: &str) -> Vec<String> {
    name.to_lowercase()
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_string)
        .collect()
}

/// Label evidence of one object name: (label index into `labels`, weight).
fn name_evidence(name: &str, labels: &[&'static str]) -> Vec<(usize, f64)> {
    let w = words(name);
    let mut out: Vec<(usize, f64)> = Vec::new();
    for &(label, phrase, weight) in LABEL_RULES {
        let p: Vec<&str> = phrase.split(' ').collect();
        if w.windows(p.len())
            .any(|win| win.iter().zip(&p).all(|(a, b)| a == b))
        {
            let li = labels
                .iter()
                .position(|l| *l == label)
                .expect("rule labels are in the label list");
            // One object counts once per label, with its strongest matching rule.
            match out.iter_mut().find(|(l, _)| *l == li) {
                Some(e) => e.1 = e.1.max(weight),
                None => out.push((li, weight)),
            }
        }
    }
    out
}

fn structural(name: &str) -> bool {
    let w = words(name);
    w.is_empty() || w.iter().any(|x| STRUCTURAL.contains(&x.as_str()))
}

/// Labels every viewpoint, cuts rooms and assigns objects; returns (node_room, rooms, objects).
pub(super) fn label_rooms(
    graph: &Graph,
    objects: &[Reconstructed],
    opts: &PublicOptions,
    report: &mut PublicReport,
) -> (Vec<u32>, Vec<Room>, Vec<Object>) {
    let n = graph.ids.len();
    let labels = rule_labels();
    let nl = labels.len();
    let (evidence, furniture) = viewpoint_evidence(graph, objects, &labels);
    let own: Vec<(Option<usize>, f64)> = (0..n)
        .map(|v| own_label(&evidence[v * nl..(v + 1) * nl]))
        .collect();
    let label: Vec<Option<usize>> = own.iter().map(|o| o.0).collect();
    report.from_evidence += label.iter().filter(|l| l.is_some()).count();
    let neigh = graph.neighbours();
    let label = smooth_labels(&neigh, &own, label, nl, opts.smoothing_rounds, report);
    let names: Vec<&'static str> = (0..n)
        .map(|v| match label[v] {
            Some(l) => labels[l],
            None => {
                report.defaulted += 1;
                if furniture[v] < HALLWAY_MAX_OBJECTS {
                    HALLWAY
                } else {
                    OTHER_ROOM
                }
            }
        })
        .collect();
    for name in &names {
        *report.label_counts.entry(name.to_string()).or_default() += 1;
    }
    let (node_room, rooms) = cut_rooms(&neigh, &names);
    report.rooms += rooms.len();
    let objects = objects
        .iter()
        .map(|o| Object {
            name: o.name.clone(),
            pos: o.pos.map(|v| v as f32),
            room: o.seen_from.first().map(|&v| node_room[v as usize]),
        })
        .collect();
    (node_room, rooms, objects)
}

/// The labels of [`LABEL_RULES`], each once, in rule order.
fn rule_labels() -> Vec<&'static str> {
    let mut labels: Vec<&'static str> = Vec::new();
    for &(l, _, _) in LABEL_RULES {
        if !labels.contains(&l) {
            labels.push(l);
        }
    }
    labels
}

/// Row-major (viewpoint × label) evidence from the objects each viewpoint sees, weighted by
/// closeness, and the number of non-structural objects each sees.
fn viewpoint_evidence(
    graph: &Graph,
    objects: &[Reconstructed],
    labels: &[&'static str],
) -> (Vec<f64>, Vec<usize>) {
    let n = graph.ids.len();
    let nl = labels.len();
    let mut evidence = vec![0.0f64; n * nl];
    let mut furniture = vec![0usize; n];
    for o in objects {
        let ev = name_evidence(&o.name, labels);
        let is_structural = structural(&o.name);
        for &node in &o.seen_from {
            let c = graph.pos[node as usize].map(f64::from);
            let d =
                ((o.pos[0] - c[0]).powi(2) + (o.pos[1] - c[1]).powi(2) + (o.pos[2] - c[2]).powi(2))
                    .sqrt();
            // Nearer objects say more about the room the viewpoint is in.
            let closeness = (1.0 - d / 4.0).clamp(0.25, 1.0);
            for &(l, w) in &ev {
                evidence[node as usize * nl + l] += w * closeness;
            }
            if !is_structural {
                furniture[node as usize] += 1;
            }
        }
    }
    (evidence, furniture)
}

/// A viewpoint's label from its own evidence `row` (none below [`EVIDENCE_THRESHOLD`]) and
/// that label's evidence.
fn own_label(row: &[f64]) -> (Option<usize>, f64) {
    let (l, &s) = row
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))
        .expect("at least one label");
    if s >= EVIDENCE_THRESHOLD {
        (Some(l), s)
    } else {
        (None, s)
    }
}

/// Smooths the labels over the graph `neigh`, starting from the own labels.
fn smooth_labels(
    neigh: &[Vec<u32>],
    own: &[(Option<usize>, f64)],
    mut label: Vec<Option<usize>>,
    nl: usize,
    rounds: usize,
    report: &mut PublicReport,
) -> Vec<Option<usize>> {
    // Majority vote among neighbours, a few synchronous rounds: an unlabelled viewpoint takes the
    // label held by more than half of its neighbours (at least 2, or its only neighbour); a weakly
    // labelled one whose label no neighbour shares switches to such a majority label.
    let mut counts = vec![0usize; nl];
    for _ in 0..rounds {
        let mut next = label.clone();
        for v in 0..label.len() {
            let deg = neigh[v].len();
            if deg == 0 {
                continue;
            }
            counts.iter_mut().for_each(|c| *c = 0);
            for &u in &neigh[v] {
                if let Some(l) = label[u as usize] {
                    counts[l] += 1;
                }
            }
            let (top, &c) = counts
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))
                .expect("at least one label");
            let majority = 2 * c > deg && (c >= 2 || deg == 1);
            match label[v] {
                None if majority => {
                    next[v] = Some(top);
                    report.smoothing_filled += 1;
                }
                Some(l) if majority && l != top && counts[l] == 0 && own[v].1 < STRONG_EVIDENCE => {
                    next[v] = Some(top);
                    report.smoothing_relabelled += 1;
                }
                _ => {}
            }
        }
        if next == label {
            break;
        }
        label = next;
    }
    label
}

/// Rooms: connected components of same-label viewpoints, numbered from the lowest viewpoint;
/// returns (node_room, rooms).
fn cut_rooms(neigh: &[Vec<u32>], names: &[&'static str]) -> (Vec<u32>, Vec<Room>) {
    let n = names.len();
    let mut node_room = vec![u32::MAX; n];
    let mut rooms = Vec::new();
    let mut stack = Vec::new();
    for s in 0..n {
        if node_room[s] != u32::MAX {
            continue;
        }
        let r = rooms.len() as u32;
        rooms.push(Room {
            name: names[s].to_string(),
        });
        node_room[s] = r;
        stack.push(s);
        while let Some(v) = stack.pop() {
            for &u in &neigh[v] {
                let u = u as usize;
                if node_room[u] == u32::MAX && names[u] == names[s] {
                    node_room[u] = r;
                    stack.push(u);
                }
            }
        }
    }
    (node_room, rooms)
}

/// Assembles one public house.
pub(super) fn build(
    graph: Graph,
    objects: &[Reconstructed],
    opts: &PublicOptions,
    report: &mut PublicReport,
) -> HouseSpec {
    let (node_room, rooms, objects) = label_rooms(&graph, objects, opts, report);
    graph.into_house(node_room, rooms, objects)
}
