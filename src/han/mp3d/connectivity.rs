//! Matterport3DSimulator navigation graphs: `connectivity/<scan>_connectivity.json`.

use std::collections::HashMap;
use std::path::Path;

use serde::Deserialize;

use super::{Mp3dError, Repairs};

#[derive(Deserialize)]
struct RawViewpoint {
    image_id: String,
    pose: Vec<f64>,
    included: bool,
    unobstructed: Vec<bool>,
    #[serde(default)]
    height: Option<f64>,
}

/// The included viewpoints of one scan and their navigable edges.
#[derive(Clone, Debug, PartialEq)]
pub struct Graph {
    pub scan: String,
    /// Image ids of the included viewpoints, in file order.
    pub ids: Vec<String>,
    /// Camera positions (pose translation), metres, z up.
    pub pos: Vec<[f32; 3]>,
    /// Camera height above the floor (`height`), when the file gives it.
    pub height: Vec<Option<f32>>,
    /// Undirected edges between included viewpoints, `a < b`, sorted, unique.
    pub edges: Vec<[u32; 2]>,
    /// Image id → index into `ids`.
    pub index: HashMap<String, u32>,
}

impl Graph {
    /// The house of this graph, its viewpoints labelled with `node_room` (indices into `rooms`).
    pub fn into_house(
        self,
        node_room: Vec<u32>,
        rooms: Vec<crate::han::house::Room>,
        objects: Vec<crate::han::house::Object>,
    ) -> crate::han::house::HouseSpec {
        crate::han::house::HouseSpec {
            id: self.scan,
            pos: self.pos,
            node_room,
            edges: self.edges,
            rooms,
            objects,
            node_names: self.ids,
        }
    }

    /// Adjacency lists (sorted).
    pub fn neighbours(&self) -> Vec<Vec<u32>> {
        let mut n = vec![Vec::new(); self.ids.len()];
        for &[a, b] in &self.edges {
            n[a as usize].push(b);
            n[b as usize].push(a);
        }
        for l in &mut n {
            l.sort_unstable();
        }
        n
    }
}

/// Parses one connectivity file.
///
/// Errors (naming `file`, the scan, the viewpoint and the field): malformed or truncated JSON, a
/// `pose` that is not 16 finite numbers, an `unobstructed` list whose length is not the number of
/// viewpoints, a repeated `image_id`, no included viewpoint.
///
/// Counted repairs (in `repairs`): excluded viewpoints are dropped (`excluded_viewpoints`) along
/// with the edges that touch them (`edges_to_excluded`); an edge listed by only one of its two
/// ends is kept as an undirected edge (`asymmetric_edges`): the simulator treats `unobstructed`
/// as symmetric and the released files are (no asymmetric entry in the 90 public scans), so a
/// one-sided entry is taken as a lost half rather than a one-way door.
pub fn parse_connectivity(
    text: &str,
    file: &Path,
    scan: &str,
    repairs: &mut Repairs,
) -> Result<Graph, Mp3dError> {
    let raw: Vec<RawViewpoint> = serde_json::from_str(text).map_err(|source| Mp3dError::Json {
        file: file.to_path_buf(),
        source,
        expected: "a JSON list of viewpoints {image_id, pose: [16 numbers], included, unobstructed: [bools], ...}",
    })?;
    let (mut g, new_index) = included_viewpoints(&raw, Source { file, scan }, repairs)?;
    if g.ids.is_empty() {
        return Err(Mp3dError::NoViewpoints {
            file: file.to_path_buf(),
            scan: scan.to_string(),
        });
    }
    add_edges(&raw, &new_index, &mut g, repairs);
    Ok(g)
}

/// The connectivity file being parsed, for errors.
#[derive(Clone, Copy)]
struct Source<'a> {
    file: &'a Path,
    scan: &'a str,
}

impl Source<'_> {
    /// A malformed `field` of viewpoint #`index` (`id`).
    fn field(
        &self,
        index: usize,
        id: &str,
        field: &'static str,
        problem: String,
        expected: String,
    ) -> Mp3dError {
        Mp3dError::Field {
            file: self.file.to_path_buf(),
            scan: self.scan.to_string(),
            index,
            id: id.to_string(),
            field,
            problem,
            expected,
        }
    }
}

/// Checks every viewpoint and keeps the included ones: a graph without edges yet, and each
/// file entry's index in it (`u32::MAX` for an excluded one).
fn included_viewpoints(
    raw: &[RawViewpoint],
    src: Source,
    repairs: &mut Repairs,
) -> Result<(Graph, Vec<u32>), Mp3dError> {
    let n = raw.len();
    let mut seen: HashMap<&str, usize> = HashMap::with_capacity(n);
    let mut new_index = vec![u32::MAX; n];
    let mut g = Graph {
        scan: src.scan.to_string(),
        ids: Vec::new(),
        pos: Vec::new(),
        height: Vec::new(),
        edges: Vec::new(),
        index: HashMap::new(),
    };
    for (i, v) in raw.iter().enumerate() {
        if let Some(&first) = seen.get(v.image_id.as_str()) {
            return Err(Mp3dError::DuplicateViewpoint {
                file: src.file.to_path_buf(),
                scan: src.scan.to_string(),
                id: v.image_id.clone(),
                first,
                second: i,
            });
        }
        seen.insert(&v.image_id, i);
        if v.pose.len() != 16 {
            return Err(src.field(
                i,
                &v.image_id,
                "pose",
                format!("has {} numbers", v.pose.len()),
                "16 numbers (4x4 row-major matrix, translation at 3, 7, 11)".into(),
            ));
        }
        if v.unobstructed.len() != n {
            return Err(src.field(
                i,
                &v.image_id,
                "unobstructed",
                format!("has {} entries", v.unobstructed.len()),
                format!("one per viewpoint in the file ({n})"),
            ));
        }
        if !v.included {
            repairs.excluded_viewpoints += 1;
            continue;
        }
        let p = [v.pose[3], v.pose[7], v.pose[11]];
        if p.iter().any(|x| !x.is_finite() || x.abs() > 1e5) {
            return Err(src.field(
                i,
                &v.image_id,
                "pose",
                format!("has translation {p:?}"),
                "finite metres".into(),
            ));
        }
        new_index[i] = g.ids.len() as u32;
        g.index.insert(v.image_id.clone(), g.ids.len() as u32);
        g.ids.push(v.image_id.clone());
        g.pos.push([p[0] as f32, p[1] as f32, p[2] as f32]);
        g.height
            .push(v.height.filter(|h| h.is_finite()).map(|h| h as f32));
    }
    Ok((g, new_index))
}

/// The symmetrised `unobstructed` edges between included viewpoints (see [`parse_connectivity`]
/// for the repairs), sorted and unique.
fn add_edges(raw: &[RawViewpoint], new_index: &[u32], g: &mut Graph, repairs: &mut Repairs) {
    for (i, v) in raw.iter().enumerate() {
        for (j, &u) in v.unobstructed.iter().enumerate() {
            if !u || j == i {
                continue;
            }
            let back = raw[j].unobstructed[i];
            if j < i && back {
                continue; // counted from the other end
            }
            if new_index[i] == u32::MAX || new_index[j] == u32::MAX {
                repairs.edges_to_excluded += 1;
                continue;
            }
            if !back {
                repairs.asymmetric_edges += 1;
            }
            let (a, b) = (
                new_index[i].min(new_index[j]),
                new_index[i].max(new_index[j]),
            );
            g.edges.push([a, b]);
        }
    }
    g.edges.sort_unstable();
    g.edges.dedup();
}
