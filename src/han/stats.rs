//! Statistics of a world (a set of houses): graph size and shape, rooms and objects, used to
//! calibrate the procedural generator against Matterport3D.

use super::house::{House, UNREACHABLE};

/// Radius within which an object counts as seen from a viewpoint (REVERIE's 3 m).
pub const OBJECT_RADIUS: f32 = 3.0;

/// Minimum, median and maximum of a sample (all zero for an empty sample).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    pub min: f64,
    pub median: f64,
    pub max: f64,
}

impl Summary {
    /// Summary of `values` (the median of an even-sized sample is the mean of the middle two).
    pub fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Summary::default();
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Summary {
            min: v[0],
            median,
            max: v[n - 1],
        }
    }

    /// Summary of a histogram: `hist[k]` values equal to `k`.
    pub fn of_histogram(hist: &[u64]) -> Self {
        let n: u64 = hist.iter().sum();
        if n == 0 {
            return Summary::default();
        }
        let min = hist.iter().position(|&c| c > 0).unwrap_or(0) as f64;
        let max = hist.iter().rposition(|&c| c > 0).unwrap_or(0) as f64;
        // k-th smallest value (0-based).
        let kth = |k: u64| {
            let mut acc = 0;
            for (v, &c) in hist.iter().enumerate() {
                acc += c;
                if acc > k {
                    return v as f64;
                }
            }
            max
        };
        let median = if n % 2 == 1 {
            kth(n / 2)
        } else {
            0.5 * (kth(n / 2 - 1) + kth(n / 2))
        };
        Summary { min, median, max }
    }
}

/// Per-world statistics; see [`world_stats`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WorldStats {
    pub houses: usize,
    /// Viewpoints per house.
    pub nodes: Summary,
    /// Degree per viewpoint.
    pub degree: Summary,
    /// Graph diameter in hops per house (over reachable pairs).
    pub diameter: Summary,
    /// Hop length of the shortest path over all reachable ordered pairs a ≠ b.
    pub path_len: Summary,
    /// Connected components per house.
    pub components: Summary,
    /// Rooms per house.
    pub rooms: Summary,
    /// Objects per house.
    pub objects: Summary,
    /// Objects within [`OBJECT_RADIUS`] of a viewpoint, per viewpoint.
    pub objects_per_viewpoint: Summary,
    /// Objects within [`OBJECT_RADIUS`] of a viewpoint and in its room (a visibility proxy).
    pub objects_per_viewpoint_same_room: Summary,
    /// Euclidean length of an edge, metres.
    pub edge_len: Summary,
}

/// Objects within √`r2` metres of viewpoint `a`: all of them, and those in `a`'s room.
fn objects_near(h: &House, a: u16, r2: f32) -> (usize, usize) {
    let p = h.pos(a);
    let room = h.room_of(a);
    let (mut near, mut near_room) = (0usize, 0usize);
    for o in &h.spec.objects {
        let d2 = (o.pos[0] - p[0]).powi(2) + (o.pos[1] - p[1]).powi(2) + (o.pos[2] - p[2]).powi(2);
        if d2 <= r2 {
            near += 1;
            if o.room == Some(room) {
                near_room += 1;
            }
        }
    }
    (near, near_room)
}

/// Statistics over `houses`.
pub fn world_stats(houses: &[House]) -> WorldStats {
    let mut nodes = Vec::new();
    let mut degree = vec![0u64; 1];
    let mut diameter = Vec::new();
    let mut path_hist = vec![0u64; UNREACHABLE as usize];
    let mut components = Vec::new();
    let mut rooms = Vec::new();
    let mut objects = Vec::new();
    let mut opv = Vec::new();
    let mut opv_room = Vec::new();
    let mut edge_len = Vec::new();
    let r2 = OBJECT_RADIUS * OBJECT_RADIUS;
    for h in houses {
        let n = h.len();
        nodes.push(n as f64);
        rooms.push(h.spec.rooms.len() as f64);
        objects.push(h.spec.objects.len() as f64);
        let mut diam = 0u8;
        let mut comp_root = vec![usize::MAX; n];
        let mut comps = 0;
        for a in 0..n {
            let deg = h.neighbours(a as u16).len();
            if degree.len() <= deg {
                degree.resize(deg + 1, 0);
            }
            degree[deg] += 1;
            for &b in h.neighbours(a as u16) {
                if (b as usize) > a {
                    let (p, q) = (h.pos(a as u16), h.pos(b));
                    edge_len.push(
                        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2))
                            .sqrt() as f64,
                    );
                }
            }
            if comp_root[a] == usize::MAX {
                comps += 1;
            }
            for (b, root) in comp_root.iter_mut().enumerate().take(n) {
                let d = h.dist(a as u16, b as u16);
                if d == UNREACHABLE {
                    continue;
                }
                if *root == usize::MAX {
                    *root = a;
                }
                if a != b {
                    path_hist[d as usize] += 1;
                    diam = diam.max(d);
                }
            }
            let (near, near_room) = objects_near(h, a as u16, r2);
            opv.push(near as f64);
            opv_room.push(near_room as f64);
        }
        diameter.push(diam as f64);
        components.push(comps as f64);
    }
    WorldStats {
        houses: houses.len(),
        nodes: Summary::of(&nodes),
        degree: Summary::of_histogram(&degree),
        diameter: Summary::of(&diameter),
        path_len: Summary::of_histogram(&path_hist),
        components: Summary::of(&components),
        rooms: Summary::of(&rooms),
        objects: Summary::of(&objects),
        objects_per_viewpoint: Summary::of(&opv),
        objects_per_viewpoint_same_room: Summary::of(&opv_room),
        edge_len: Summary::of(&edge_len),
    }
}

impl WorldStats {
    /// (name, summary) rows, e.g. for a CSV file.
    pub fn rows(&self) -> Vec<(String, Summary)> {
        [
            ("nodes per house", self.nodes),
            ("degree", self.degree),
            ("diameter (hops)", self.diameter),
            ("shortest path (hops)", self.path_len),
            ("components", self.components),
            ("rooms per house", self.rooms),
            ("objects per house", self.objects),
            (
                "objects within 3 m of a viewpoint",
                self.objects_per_viewpoint,
            ),
            (
                "same-room objects within 3 m",
                self.objects_per_viewpoint_same_room,
            ),
            ("edge length (m)", self.edge_len),
        ]
        .into_iter()
        .map(|(n, s)| (n.to_string(), s))
        .collect()
    }

    /// A plain-text table with aligned columns.
    pub fn table(&self) -> String {
        let rows = self.rows();
        let w = rows
            .iter()
            .map(|(n, _)| n.len())
            .max()
            .unwrap_or(0)
            .max("statistic".len());
        let mut s = format!(
            "{} houses\n{:<w$}  {:>9}  {:>9}  {:>9}\n",
            self.houses, "statistic", "min", "median", "max"
        );
        for (name, v) in rows {
            s += &format!(
                "{name:<w$}  {:>9.2}  {:>9.2}  {:>9.2}\n",
                v.min, v.median, v.max
            );
        }
        s
    }
}
