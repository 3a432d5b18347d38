//! One house of the HAN problem (§5 "Environment"): a viewpoint graph with 3D positions, the room
//! of every viewpoint, typed rooms and placed objects, plus the all-pairs shortest paths that the
//! task error, the shaping potential Φ and the assistant's subgoals read.

use serde::{Deserialize, Serialize};

/// Hop distance used when two viewpoints are not connected.
pub const UNREACHABLE: u8 = u8::MAX;

/// A room (Matterport3D "region"): its type name, e.g. `kitchen`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Room {
    pub name: String,
}

/// An object instance: category name and centre position in metres (z up).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Object {
    pub name: String,
    pub pos: [f32; 3],
    /// Room the object stands in, when known.
    pub room: Option<u32>,
}

/// The raw, serialisable part of a house; [`House::new`] validates it and derives the rest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HouseSpec {
    pub id: String,
    /// Viewpoint positions in metres (x, y, z; z up).
    pub pos: Vec<[f32; 3]>,
    /// Room index of every viewpoint.
    pub node_room: Vec<u32>,
    /// Undirected navigable edges.
    pub edges: Vec<[u32; 2]>,
    pub rooms: Vec<Room>,
    pub objects: Vec<Object>,
    /// External viewpoint ids (Matterport3D image ids); empty for procedural houses.
    #[serde(default)]
    pub node_names: Vec<String>,
}

/// A validated house with precomputed adjacency (CSR), hop distances and next hops.
#[derive(Clone, Debug)]
pub struct House {
    pub spec: HouseSpec,
    adj_start: Vec<u32>,
    adj: Vec<u16>,
    /// Row-major n × n hop counts; [`UNREACHABLE`] when disconnected.
    dist: Vec<u8>,
    /// Row-major n × n: the neighbour of `a` that starts a shortest path to `b` (`a` when a == b).
    next: Vec<u16>,
}

/// Why a [`HouseSpec`] is not a valid house.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum HouseError {
    #[error("house {house}: no viewpoints")]
    Empty { house: String },
    #[error("house {house}: {n} viewpoints, at most 65535 are supported")]
    TooLarge { house: String, n: usize },
    #[error("house {house}: node_room has {got} entries, expected one per viewpoint ({expected})")]
    RoomCount {
        house: String,
        got: usize,
        expected: usize,
    },
    #[error("house {house}: viewpoint {node} is in room {room}, but there are only {rooms} rooms")]
    BadRoom {
        house: String,
        node: usize,
        room: u32,
        rooms: usize,
    },
    #[error("house {house}: edge {index} [{a}, {b}] names a viewpoint outside 0..{n}")]
    BadEdge {
        house: String,
        index: usize,
        a: u32,
        b: u32,
        n: usize,
    },
    #[error("house {house}: edge {index} is a self loop at viewpoint {a}")]
    SelfLoop { house: String, index: usize, a: u32 },
    #[error(
        "house {house}: object {index} ({name}) is in room {room}, but there are only {rooms} rooms"
    )]
    BadObjectRoom {
        house: String,
        index: usize,
        name: String,
        room: u32,
        rooms: usize,
    },
    #[error("house {house}: a shortest path is longer than 254 hops")]
    TooDeep { house: String },
    #[error("house {house}: {field} holds a non-finite coordinate")]
    NonFinite { house: String, field: &'static str },
}

impl House {
    /// Validates `spec`, removes duplicate edges and precomputes all-pairs shortest paths (BFS).
    pub fn new(mut spec: HouseSpec) -> Result<Self, HouseError> {
        check_spec(&spec)?;
        let n = spec.pos.len();
        let neigh = neighbour_lists(&spec)?;
        spec.edges = (0..n)
            .flat_map(|a| {
                neigh[a]
                    .iter()
                    .filter(move |&&b| (b as usize) > a)
                    .map(move |&b| [a as u32, b as u32])
            })
            .collect();
        let mut adj_start = Vec::with_capacity(n + 1);
        let mut adj = Vec::new();
        adj_start.push(0);
        for l in &neigh {
            adj.extend_from_slice(l);
            adj_start.push(adj.len() as u32);
        }
        let dist = hop_distances(&spec.id, &adj_start, &adj)?;
        let next = next_hops(&adj_start, &adj, &dist);
        Ok(House {
            spec,
            adj_start,
            adj,
            dist,
            next,
        })
    }

    pub fn id(&self) -> &str {
        &self.spec.id
    }

    /// Number of viewpoints.
    pub fn len(&self) -> usize {
        self.spec.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.spec.pos.is_empty()
    }

    /// Neighbours of `a`, ascending by id.
    #[inline]
    pub fn neighbours(&self, a: u16) -> &[u16] {
        &self.adj[self.adj_start[a as usize] as usize..self.adj_start[a as usize + 1] as usize]
    }

    /// Unweighted shortest-path length in hops; [`UNREACHABLE`] when disconnected.
    #[inline]
    pub fn dist(&self, a: u16, b: u16) -> u8 {
        self.dist[a as usize * self.len() + b as usize]
    }

    /// First step of a shortest path from `a` to `b` (`a` itself when a == b or unreachable).
    #[inline]
    pub fn next_hop(&self, a: u16, b: u16) -> u16 {
        self.next[a as usize * self.len() + b as usize]
    }

    /// The shortest path from `a` to `b` as nodes, both ends included (p_0 = a); empty if unreachable.
    pub fn path(&self, a: u16, b: u16) -> Vec<u16> {
        if self.dist(a, b) == UNREACHABLE {
            return Vec::new();
        }
        let mut p = vec![a];
        let mut u = a;
        while u != b {
            u = self.next_hop(u, b);
            p.push(u);
        }
        p
    }

    /// Node `k` of the shortest path from `a` to `b` without building the path (k clamped to its end).
    #[inline]
    pub fn path_node(&self, a: u16, b: u16, k: usize) -> u16 {
        let mut u = a;
        for _ in 0..k {
            if u == b {
                break;
            }
            u = self.next_hop(u, b);
        }
        u
    }

    /// Room index of viewpoint `a`.
    #[inline]
    pub fn room_of(&self, a: u16) -> u32 {
        self.spec.node_room[a as usize]
    }

    pub fn pos(&self, a: u16) -> [f32; 3] {
        self.spec.pos[a as usize]
    }
}

/// Checks everything of `spec` but its edges: size, finite coordinates, room references.
fn check_spec(spec: &HouseSpec) -> Result<(), HouseError> {
    let n = spec.pos.len();
    let house = spec.id.clone();
    if n == 0 {
        return Err(HouseError::Empty { house });
    }
    if n > u16::MAX as usize {
        return Err(HouseError::TooLarge { house, n });
    }
    if spec.pos.iter().flatten().any(|v| !v.is_finite()) {
        return Err(HouseError::NonFinite {
            house,
            field: "pos",
        });
    }
    if spec
        .objects
        .iter()
        .flat_map(|o| o.pos)
        .any(|v| !v.is_finite())
    {
        return Err(HouseError::NonFinite {
            house,
            field: "objects.pos",
        });
    }
    if spec.node_room.len() != n {
        return Err(HouseError::RoomCount {
            house,
            got: spec.node_room.len(),
            expected: n,
        });
    }
    let rooms = spec.rooms.len();
    if let Some((node, &room)) = spec
        .node_room
        .iter()
        .enumerate()
        .find(|(_, r)| **r as usize >= rooms)
    {
        return Err(HouseError::BadRoom {
            house,
            node,
            room,
            rooms,
        });
    }
    for (index, o) in spec.objects.iter().enumerate() {
        if let Some(room) = o.room.filter(|r| *r as usize >= rooms) {
            return Err(HouseError::BadObjectRoom {
                house,
                index,
                name: o.name.clone(),
                room,
                rooms,
            });
        }
    }
    Ok(())
}

/// Sorted, duplicate-free neighbours of every viewpoint; errors on an edge to a missing
/// viewpoint or a self loop.
fn neighbour_lists(spec: &HouseSpec) -> Result<Vec<Vec<u16>>, HouseError> {
    let n = spec.pos.len();
    let mut neigh: Vec<Vec<u16>> = vec![Vec::new(); n];
    for (index, &[a, b]) in spec.edges.iter().enumerate() {
        if a as usize >= n || b as usize >= n {
            return Err(HouseError::BadEdge {
                house: spec.id.clone(),
                index,
                a,
                b,
                n,
            });
        }
        if a == b {
            return Err(HouseError::SelfLoop {
                house: spec.id.clone(),
                index,
                a,
            });
        }
        neigh[a as usize].push(b as u16);
        neigh[b as usize].push(a as u16);
    }
    for l in &mut neigh {
        l.sort_unstable();
        l.dedup();
    }
    Ok(neigh)
}

/// Row-major n × n hop counts of the CSR graph (`adj_start`, `adj`), [`UNREACHABLE`] when
/// disconnected; errors when a path is too long for a `u8`.
fn hop_distances(house: &str, adj_start: &[u32], adj: &[u16]) -> Result<Vec<u8>, HouseError> {
    let n = adj_start.len() - 1;
    let mut dist = vec![UNREACHABLE; n * n];
    let mut queue = Vec::with_capacity(n);
    // BFS from every target b: the next hop from a toward b is a neighbour of a one step closer to b.
    for b in 0..n {
        let row = &mut dist[b * n..(b + 1) * n];
        row[b] = 0;
        queue.clear();
        queue.push(b as u16);
        let mut head = 0;
        while head < queue.len() {
            let u = queue[head] as usize;
            head += 1;
            let du = row[u];
            for &v in &adj[adj_start[u] as usize..adj_start[u + 1] as usize] {
                if row[v as usize] == UNREACHABLE {
                    if du >= UNREACHABLE - 1 {
                        return Err(HouseError::TooDeep {
                            house: house.to_string(),
                        });
                    }
                    row[v as usize] = du + 1;
                    queue.push(v);
                }
            }
        }
    }
    Ok(dist)
}

/// Row-major n × n next hops from the hop counts `dist` of the CSR graph (`adj_start`, `adj`).
fn next_hops(adj_start: &[u32], adj: &[u16], dist: &[u8]) -> Vec<u16> {
    let n = adj_start.len() - 1;
    let mut next = vec![0u16; n * n];
    // dist is symmetric; next[a][b] = smallest-id neighbour of a with dist[b][nbr] = dist[b][a] - 1.
    for a in 0..n {
        for b in 0..n {
            let d = dist[b * n + a];
            next[a * n + b] = if a == b || d == UNREACHABLE {
                a as u16
            } else {
                *adj[adj_start[a] as usize..adj_start[a + 1] as usize]
                    .iter()
                    .find(|&&v| dist[b * n + v as usize] + 1 == d)
                    .expect("BFS layers are consistent")
            };
        }
    }
    next
}
