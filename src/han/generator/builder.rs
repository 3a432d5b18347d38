//! The house being built: rooms as rectangles, each with a jittered grid of viewpoints, and the
//! edges within and between rooms (doorways, open plans); the room types it names.

use rand::Rng;
use rand_pcg::Pcg64;

use super::GeneratorConfig;
use crate::han::house::{HouseSpec, Object, Room};
use crate::han::vocabulary::Vocabulary;

#[derive(Clone, Copy, Debug)]
pub(super) struct Rect {
    pub(super) x0: f32,
    pub(super) y0: f32,
    pub(super) x1: f32,
    pub(super) y1: f32,
}

impl Rect {
    pub(super) fn new(x0: f32, y0: f32, x1: f32, y1: f32) -> Self {
        Rect {
            x0: x0.min(x1),
            y0: y0.min(y1),
            x1: x0.max(x1),
            y1: y0.max(y1),
        }
    }
    pub(super) fn w(&self) -> f32 {
        self.x1 - self.x0
    }
    pub(super) fn h(&self) -> f32 {
        self.y1 - self.y0
    }
    pub(super) fn area(&self) -> f32 {
        self.w() * self.h()
    }
}

pub(super) struct RoomGeo {
    pub(super) ty: usize,
    pub(super) rect: Rect,
    pub(super) floor_z: f32,
    pub(super) nodes: Vec<u32>,
}

/// Room types the generator names, resolved against the vocabulary (fallback: type 0).
#[derive(Clone, Copy)]
pub(super) struct Types {
    pub(super) hallway: usize,
    pub(super) bathroom: usize,
    pub(super) bedroom: usize,
    pub(super) closet: usize,
    pub(super) stairs: usize,
    pub(super) kitchen: usize,
    pub(super) living: usize,
    pub(super) dining: usize,
    pub(super) entryway: usize,
    pub(super) porch: usize,
    pub(super) outdoor: usize,
    pub(super) garage: usize,
    pub(super) balcony: usize,
    pub(super) toilet: usize,
}

pub(super) fn sample_weighted(weights: &[f32], rng: &mut Pcg64) -> usize {
    let total: f32 = weights.iter().map(|w| w.max(0.0)).sum();
    let mut u = rng.random::<f32>() * total;
    for (i, w) in weights.iter().enumerate() {
        u -= w.max(0.0);
        if u < 0.0 {
            return i;
        }
    }
    weights.len() - 1
}

pub(super) fn uni(rng: &mut Pcg64, lo: f32, hi: f32) -> f32 {
    lo + (hi - lo) * rng.random::<f32>()
}

pub(super) struct Builder<'a> {
    pub(super) cfg: &'a GeneratorConfig,
    pub(super) vocab: &'a Vocabulary,
    pub(super) t: Types,
    /// Multiplies the viewpoint spacing (adjusted by retries to meet the node-count bounds).
    pub(super) scale: f32,
    pub(super) pos: Vec<[f32; 3]>,
    pub(super) node_room: Vec<u32>,
    pub(super) edges: Vec<[u32; 2]>,
    pub(super) rooms: Vec<RoomGeo>,
    pub(super) objects: Vec<Object>,
}

impl<'a> Builder<'a> {
    pub(super) fn new(cfg: &'a GeneratorConfig, vocab: &'a Vocabulary, scale: f32) -> Self {
        let r = |n: &str| vocab.room_type(n).unwrap_or(0);
        let t = Types {
            hallway: r("hallway"),
            bathroom: r("bathroom"),
            bedroom: r("bedroom"),
            closet: r("closet"),
            stairs: r("stairs"),
            kitchen: r("kitchen"),
            living: r("living room"),
            dining: r("dining room"),
            entryway: r("entryway"),
            porch: r("porch"),
            outdoor: r("outdoor"),
            garage: r("garage"),
            balcony: r("balcony"),
            toilet: r("toilet"),
        };
        Builder {
            cfg,
            vocab,
            t,
            scale,
            pos: Vec::new(),
            node_room: Vec::new(),
            edges: Vec::new(),
            rooms: Vec::new(),
            objects: Vec::new(),
        }
    }

    pub(super) fn name(&self, ty: usize) -> &str {
        self.vocab
            .room_types
            .get(ty)
            .map(|t| t.name.as_str())
            .unwrap_or("")
    }

    pub(super) fn add_node(&mut self, room: u32, p: [f32; 3]) -> u32 {
        let id = self.pos.len() as u32;
        self.pos.push(p);
        self.node_room.push(room);
        self.rooms[room as usize].nodes.push(id);
        id
    }

    /// A room with a jittered viewpoint grid and its internal edges.
    pub(super) fn add_room(
        &mut self,
        rng: &mut Pcg64,
        ty: usize,
        rect: Rect,
        floor_z: f32,
    ) -> usize {
        let cfg = self.cfg;
        let r = self.rooms.len();
        self.rooms.push(RoomGeo {
            ty,
            rect,
            floor_z,
            nodes: Vec::new(),
        });
        let s = cfg.spacing * self.scale;
        let nx = ((rect.w() / s).round() as usize).max(1);
        let ny = ((rect.h() / s).round() as usize).max(1);
        let (cx, cy) = (rect.w() / nx as f32, rect.h() / ny as f32);
        let zc = floor_z + cfg.camera_height + uni(rng, -0.05, 0.05);
        for i in 0..nx {
            for j in 0..ny {
                let x = rect.x0 + (i as f32 + 0.5) * cx + cfg.jitter * cx * uni(rng, -1.0, 1.0);
                let y = rect.y0 + (j as f32 + 0.5) * cy + cfg.jitter * cy * uni(rng, -1.0, 1.0);
                self.add_node(r as u32, [x, y, zc]);
            }
        }
        // Spanning tree (Prim) plus most candidate pairs within the edge radius.
        let nodes = self.rooms[r].nodes.clone();
        let n = nodes.len();
        let d = |a: u32, b: u32, pos: &[[f32; 3]]| hdist(pos[a as usize], pos[b as usize]);
        let mut in_tree = vec![false; n];
        let mut best = vec![(f32::INFINITY, 0usize); n];
        let mut tree = Vec::new();
        if n > 0 {
            in_tree[0] = true;
            for k in 1..n {
                best[k] = (d(nodes[0], nodes[k], &self.pos), 0);
            }
            for _ in 1..n {
                let k = (0..n)
                    .filter(|&k| !in_tree[k])
                    .min_by(|&a, &b| best[a].0.total_cmp(&best[b].0))
                    .expect("node left");
                in_tree[k] = true;
                tree.push((best[k].1.min(k), best[k].1.max(k)));
                for m in 0..n {
                    if !in_tree[m] {
                        let dm = d(nodes[k], nodes[m], &self.pos);
                        if dm < best[m].0 {
                            best[m] = (dm, k);
                        }
                    }
                }
            }
        }
        for a in 0..n {
            for b in a + 1..n {
                let on_tree = tree.contains(&(a, b));
                if on_tree
                    || (d(nodes[a], nodes[b], &self.pos) <= cfg.edge_radius
                        && rng.random::<f32>() < cfg.edge_keep)
                {
                    self.edges.push([nodes[a], nodes[b]]);
                }
            }
        }
        r
    }

    /// A doorway at `door` (x, y): joins the viewpoints of `a` and `b` nearest to it.
    pub(super) fn connect_door(&mut self, a: usize, b: usize, door: [f32; 2]) {
        let near = |room: &RoomGeo, pos: &[[f32; 3]]| {
            *room
                .nodes
                .iter()
                .min_by(|&&p, &&q| {
                    hdist2(pos[p as usize], door).total_cmp(&hdist2(pos[q as usize], door))
                })
                .expect("room has viewpoints")
        };
        let (u, v) = (
            near(&self.rooms[a], &self.pos),
            near(&self.rooms[b], &self.pos),
        );
        self.edges.push([u, v]);
    }

    /// An open boundary: joins all cross pairs within the edge radius (at least the nearest pair).
    pub(super) fn connect_open(&mut self, a: usize, b: usize) {
        let mut nearest = (f32::INFINITY, 0, 0);
        let mut any = false;
        for &u in &self.rooms[a].nodes {
            for &v in &self.rooms[b].nodes {
                let d = hdist(self.pos[u as usize], self.pos[v as usize]);
                if d <= self.cfg.edge_radius {
                    self.edges.push([u, v]);
                    any = true;
                }
                if d < nearest.0 {
                    nearest = (d, u, v);
                }
            }
        }
        if !any {
            self.edges.push([nearest.1, nearest.2]);
        }
    }

    pub(super) fn finish(self, id: String) -> HouseSpec {
        let rooms = self
            .rooms
            .iter()
            .map(|r| Room {
                name: self
                    .vocab
                    .room_types
                    .get(r.ty)
                    .map(|t| t.name.clone())
                    .unwrap_or_default(),
            })
            .collect();
        HouseSpec {
            id,
            pos: self.pos,
            node_room: self.node_room,
            edges: self.edges,
            rooms,
            objects: self.objects,
            node_names: Vec::new(),
        }
    }
}

pub(super) fn dist_to_rect(r: &Rect, x: f32) -> f32 {
    if x < r.x0 {
        r.x0 - x
    } else if x > r.x1 {
        x - r.x1
    } else {
        0.0
    }
}

pub(super) fn hdist(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

pub(super) fn hdist2(a: [f32; 3], p: [f32; 2]) -> f32 {
    (a[0] - p[0]).powi(2) + (a[1] - p[1]).powi(2)
}
