//! Tasks "find ⟨object⟩ in ⟨room⟩" and the data splits of §5 and the appendix (Tables 3–4).
//!
//! A task's goal is one viewpoint near an instance of the target object, in the instance's room
//! (the human's imagined location: success means ending exactly there). Houses are partitioned
//! into pre-training / training-only / val UnseenEnv / test UnseenEnv; within seen houses,
//! UnseenStr tasks start in a room that is never a start for that (house, target type) in
//! pre-training or training, and UnseenObj tasks have a target type never a target there.

use std::collections::{HashMap, HashSet};
use std::io::BufRead;
use std::path::Path;

use anyhow::{Context, bail};
use burn::config::Config;
use rand::Rng as _;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

pub use super::description::SparseGoal;
use super::description::{DescKind, GOAL_RADIUS, HanDesc};
use super::house::UNREACHABLE;
use super::world::{HanState, World};
use crate::atomic::write_atomic;
use crate::framework::{InvalidValue, Rng, Task};

/// The data splits of the appendix's Table 3.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    Pretrain,
    PretrainVal,
    Train,
    ValUnseenStr,
    ValUnseenObj,
    ValUnseenEnv,
    TestUnseenStr,
    TestUnseenObj,
    TestUnseenEnv,
}

impl Split {
    pub const ALL: [Split; 9] = [
        Split::Pretrain,
        Split::PretrainVal,
        Split::Train,
        Split::ValUnseenStr,
        Split::ValUnseenObj,
        Split::ValUnseenEnv,
        Split::TestUnseenStr,
        Split::TestUnseenObj,
        Split::TestUnseenEnv,
    ];
    pub const VAL: [Split; 3] = [
        Split::ValUnseenStr,
        Split::ValUnseenObj,
        Split::ValUnseenEnv,
    ];
    pub const TEST: [Split; 3] = [
        Split::TestUnseenStr,
        Split::TestUnseenObj,
        Split::TestUnseenEnv,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Split::Pretrain => "pretrain",
            Split::PretrainVal => "pretrain_val",
            Split::Train => "train",
            Split::ValUnseenStr => "val_unseen_str",
            Split::ValUnseenObj => "val_unseen_obj",
            Split::ValUnseenEnv => "val_unseen_env",
            Split::TestUnseenStr => "test_unseen_str",
            Split::TestUnseenObj => "test_unseen_obj",
            Split::TestUnseenEnv => "test_unseen_env",
        }
    }

    pub fn parse(s: &str) -> Result<Split, String> {
        Split::ALL
            .into_iter()
            .find(|x| x.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Split::ALL.iter().map(|x| x.name()).collect();
                format!("unknown split '{s}': expected one of {}", names.join(", "))
            })
    }

    /// Path lengths of this split's tasks in graph nodes (start and goal included, so hops + 1;
    /// the appendix's unit): 1–10 for pre-training (1 node: start = goal), else 5–10.
    pub fn path_range(self, cfg: &DatasetConfig) -> (u8, u8) {
        match self {
            Split::Pretrain | Split::PretrainVal => {
                (cfg.pretrain_min_path_nodes, cfg.max_path_nodes)
            }
            _ => (cfg.min_path_nodes, cfg.max_path_nodes),
        }
    }

    fn size(self, cfg: &DatasetConfig) -> usize {
        match self {
            Split::Pretrain => cfg.pretrain,
            Split::PretrainVal => cfg.pretrain_val,
            Split::Train => cfg.train,
            Split::ValUnseenStr => cfg.val_unseen_str,
            Split::ValUnseenObj => cfg.val_unseen_obj,
            Split::ValUnseenEnv => cfg.val_unseen_env,
            Split::TestUnseenStr => cfg.test_unseen_str,
            Split::TestUnseenObj => cfg.test_unseen_obj,
            Split::TestUnseenEnv => cfg.test_unseen_env,
        }
    }
}

/// Sizes and rules of the datasets (appendix Table 3 at `paper`).
#[derive(Config, Debug, PartialEq)]
pub struct DatasetConfig {
    /// Houses used for pre-training (and seen during training and UnseenStr/UnseenObj evaluation).
    #[config(default = 36)]
    pub houses_pretrain: usize,
    /// Houses seen only in the training phase.
    #[config(default = 18)]
    pub houses_train_only: usize,
    /// Unseen houses for validation UnseenEnv.
    #[config(default = 7)]
    pub houses_val_env: usize,
    /// Unseen houses for test UnseenEnv.
    #[config(default = 11)]
    pub houses_test_env: usize,
    /// Number of pre-training tasks.
    #[config(default = 82104)]
    pub pretrain: usize,
    /// Number of pre-training validation tasks.
    #[config(default = 3000)]
    pub pretrain_val: usize,
    /// Number of training tasks.
    #[config(default = 65133)]
    pub train: usize,
    /// Validation UnseenStr tasks.
    #[config(default = 1901)]
    pub val_unseen_str: usize,
    /// Validation UnseenObj tasks.
    #[config(default = 1912)]
    pub val_unseen_obj: usize,
    /// Validation UnseenEnv tasks.
    #[config(default = 1967)]
    pub val_unseen_env: usize,
    /// Test UnseenStr tasks.
    #[config(default = 1653)]
    pub test_unseen_str: usize,
    /// Test UnseenObj tasks.
    #[config(default = 1913)]
    pub test_unseen_obj: usize,
    /// Test UnseenEnv tasks.
    #[config(default = 1777)]
    pub test_unseen_env: usize,
    /// Nodes on the shortest path (start and goal included) of training and evaluation tasks,
    /// at least (appendix: 5 graph nodes, i.e. 4 moves).
    #[config(default = 5)]
    pub min_path_nodes: u8,
    /// Nodes on the shortest path of pre-training tasks, at least (appendix: 1, start = goal:
    /// π̂ learns to stop at once).
    #[config(default = 1)]
    pub pretrain_min_path_nodes: u8,
    /// Nodes on the shortest path of every task, at most (appendix: 10, i.e. 9 moves).
    #[config(default = 10)]
    pub max_path_nodes: u8,

    /// Share of target object types held out for UnseenObj (half validation, half test).
    #[config(default = 0.15)]
    pub unseen_obj_share: f64,
    /// Share of (house, target type, start room) triples held out for UnseenStr (half val, half test).
    #[config(default = 0.2)]
    pub unseen_str_share: f64,
}

impl DatasetConfig {
    pub fn validate(&self) -> Result<(), InvalidValue> {
        for (name, v) in [
            ("houses_pretrain", self.houses_pretrain),
            ("houses_val_env", self.houses_val_env),
            ("houses_test_env", self.houses_test_env),
        ] {
            if v == 0 {
                return Err(InvalidValue::new(name, v, "≥ 1 house"));
            }
        }
        if self.min_path_nodes < 2 {
            return Err(InvalidValue::new(
                "min_path_nodes",
                self.min_path_nodes,
                "≥ 2 (a training task needs a move)",
            ));
        }
        if self.pretrain_min_path_nodes == 0 {
            return Err(InvalidValue::new(
                "pretrain_min_path_nodes",
                0,
                "≥ 1 (a path has its start node)",
            ));
        }
        for (name, v) in [
            ("min_path_nodes", self.min_path_nodes),
            ("pretrain_min_path_nodes", self.pretrain_min_path_nodes),
        ] {
            if v > self.max_path_nodes {
                return Err(InvalidValue::new(
                    name,
                    v,
                    format!("≤ max_path_nodes ({})", self.max_path_nodes),
                ));
            }
        }
        for (name, v) in [
            ("unseen_obj_share", self.unseen_obj_share),
            ("unseen_str_share", self.unseen_str_share),
        ] {
            if !(0.0..1.0).contains(&v) {
                return Err(InvalidValue::new(name, v, "a share in [0, 1)"));
            }
        }
        Ok(())
    }

    /// Houses in all.
    pub fn houses(&self) -> usize {
        self.houses_pretrain + self.houses_train_only + self.houses_val_env + self.houses_test_env
    }
}

/// The role of each house in the partition.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct HousePartition {
    pub pretrain: Vec<String>,
    pub train_only: Vec<String>,
    pub val_env: Vec<String>,
    pub test_env: Vec<String>,
}

impl HousePartition {
    /// The first houses of the world, in order, by the configured counts.
    pub fn in_order(world: &World, cfg: &DatasetConfig) -> anyhow::Result<Self> {
        let ids: Vec<String> = world.houses.iter().map(|h| h.id().to_string()).collect();
        if ids.len() < cfg.houses() {
            bail!(
                "the world has {} houses but the dataset config asks for {}",
                ids.len(),
                cfg.houses()
            );
        }
        let (a, rest) = ids.split_at(cfg.houses_pretrain);
        let (b, rest) = rest.split_at(cfg.houses_train_only);
        let (c, rest) = rest.split_at(cfg.houses_val_env);
        let d = &rest[..cfg.houses_test_env];
        Ok(HousePartition {
            pretrain: a.to_vec(),
            train_only: b.to_vec(),
            val_env: c.to_vec(),
            test_env: d.to_vec(),
        })
    }
}

/// One task "find <target_object> in <goal_room>".
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HanTask {
    pub id: u32,
    /// House id.
    pub house: String,
    /// Start viewpoint s₁ and goal viewpoint g₁ (node indices of the house).
    pub start: u16,
    pub goal: u16,
    /// Index of the target instance among the house's objects.
    pub target: u32,
    /// Its category name.
    pub target_object: String,
    /// Room type of the goal.
    pub goal_room: String,
    /// Nodes on the shortest path from start to goal, both included (hops + 1).
    pub path_nodes: u8,
}

impl HanTask {
    /// Moves on the shortest path (path_nodes − 1).
    pub fn hops(&self) -> u8 {
        self.path_nodes - 1
    }
}

impl HanTask {
    /// (s₁, g₁, d^g₁) with the sparse goal description of §5 (room name + target object).
    pub fn to_task(&self, house: u16) -> Task<World> {
        Task {
            start: HanState {
                house,
                node: self.start,
            },
            goal: HanState {
                house,
                node: self.goal,
            },
            goal_desc: HanDesc {
                house,
                node: self.goal,
                kind: DescKind::GoalSparse,
                extra: self.target,
            },
        }
    }
}

/// A split's tasks with the stamp of what made them.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    pub header: DatasetHeader,
    pub tasks: Vec<HanTask>,
}

/// Version of the dataset file format (2: `path_nodes`, seen-environment splits in pre-training
/// houses only).
pub const DATASET_FORMAT: u32 = 2;

/// First line of a dataset file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DatasetHeader {
    /// Format marker and version.
    pub hari_dataset: u32,
    pub split: Split,
    pub seed: u64,
    /// Where the houses came from (e.g. `procedural`), and its config as JSON.
    pub world: String,
    pub world_config: serde_json::Value,
    pub dataset_config: serde_json::Value,
    pub count: usize,
}

/// A goal candidate: a viewpoint near an instance, in the instance's room.
struct Goal {
    node: u16,
    target: u32,
    category: u32,
}

/// Goal candidates of a house: for every object in a room, the nearest viewpoint of that room,
/// if it lies within [`GOAL_RADIUS`] of the object (so the dense d^g at the goal shows it).
fn goal_candidates(world: &World, house: u16) -> Vec<Goal> {
    let h = world.house(house);
    let mut out = Vec::new();
    for (i, o) in h.spec.objects.iter().enumerate() {
        let Some(room) = o.room else { continue };
        let best = (0..h.len() as u16)
            .filter(|&v| h.room_of(v) == room)
            .map(|v| {
                let p = h.pos(v);
                let d = ((p[0] - o.pos[0]).powi(2)
                    + (p[1] - o.pos[1]).powi(2)
                    + (p[2] - o.pos[2]).powi(2))
                .sqrt();
                (d, v)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        if let Some((d, v)) = best
            && d < GOAL_RADIUS
        {
            out.push(Goal {
                node: v,
                target: i as u32,
                category: world.object_tokens[house as usize][i],
            });
        }
    }
    out
}

/// A candidate (house, goal, start) before sampling.
#[derive(Copy, Clone)]
struct Cand {
    house: u16,
    goal: u32,
    start: u16,
}

/// Builds all nine splits of §5 from `world`, deterministically from `seed`.
pub fn build_datasets(
    world: &World,
    partition: &HousePartition,
    cfg: &DatasetConfig,
    seed: u64,
    world_name: &str,
    world_config: serde_json::Value,
) -> anyhow::Result<Vec<Dataset>> {
    cfg.validate()?;
    let mut rng = crate::streams::Stream::Datasets.rng(seed);
    let index = |ids: &[String]| -> anyhow::Result<Vec<u16>> {
        ids.iter()
            .map(|id| {
                world.house_index(id).with_context(|| {
                    format!("partition names house '{id}', which is not in the world")
                })
            })
            .collect()
    };
    let houses = PartitionIndex {
        pre: index(&partition.pretrain)?,
        train_only: index(&partition.train_only)?,
        val_env: index(&partition.val_env)?,
        test_env: index(&partition.test_env)?,
    };
    let goals: HashMap<u16, Vec<Goal>> = houses
        .pre
        .iter()
        .chain(&houses.train_only)
        .chain(&houses.val_env)
        .chain(&houses.test_env)
        .map(|&h| (h, goal_candidates(world, h)))
        .collect();
    // The order of the draws below is part of the datasets' definition (same seed → same tasks).
    let held = held_out_types(&houses.pre, &goals, cfg, &mut rng);
    let mut pools = seen_pools(world, &houses, &goals, &held, cfg, &mut rng);
    env_pools(world, &houses, &goals, cfg, &mut pools);
    let header = |split: Split, count: usize| -> anyhow::Result<DatasetHeader> {
        Ok(DatasetHeader {
            hari_dataset: DATASET_FORMAT,
            split,
            seed,
            world: world_name.to_string(),
            world_config: world_config.clone(),
            dataset_config: serde_json::to_value(cfg)?,
            count,
        })
    };
    sample_splits(world, &goals, pools, cfg, &mut rng)
        .into_iter()
        .map(|(split, tasks)| {
            Ok(Dataset {
                header: header(split, tasks.len())?,
                tasks,
            })
        })
        .collect()
}

/// The partition's houses as world indices.
struct PartitionIndex {
    pre: Vec<u16>,
    train_only: Vec<u16>,
    val_env: Vec<u16>,
    test_env: Vec<u16>,
}

/// Target types held out for UnseenObj (validation, test): a share of the categories that are
/// targets in the pre-training houses (where the UnseenObj tasks lie).
struct HeldOut {
    val: HashSet<u32>,
    test: HashSet<u32>,
}

impl HeldOut {
    /// The UnseenObj split a target type is held out for, if any.
    fn split_of(&self, category: u32) -> Option<Split> {
        if self.val.contains(&category) {
            Some(Split::ValUnseenObj)
        } else if self.test.contains(&category) {
            Some(Split::TestUnseenObj)
        } else {
            None
        }
    }
}

fn held_out_types(
    pre: &[u16],
    goals: &HashMap<u16, Vec<Goal>>,
    cfg: &DatasetConfig,
    rng: &mut Rng,
) -> HeldOut {
    let mut cats: Vec<u32> = pre
        .iter()
        .flat_map(|h| goals[h].iter().map(|g| g.category))
        .collect();
    cats.sort_unstable();
    cats.dedup();
    cats.shuffle(rng);
    let n_held = ((cats.len() as f64) * cfg.unseen_obj_share).round() as usize;
    HeldOut {
        val: cats[..n_held / 2].iter().copied().collect(),
        test: cats[n_held / 2..n_held].iter().copied().collect(),
    }
}

/// The candidate pools of the splits in seen houses: pre-training, training, UnseenStr and
/// UnseenObj. Task lengths are compared in hops (nodes − 1).
///
/// Seen-environment evaluation (UnseenStr, UnseenObj) lies in π̂'s pre-training houses only:
/// "seen" means seen by π̂. Training-only houses give ψθ training tasks (§5: ψθ trains in houses
/// "previously seen as well as unseen during the pre-training phase"), never evaluation tasks.
/// Pairs are visited in a fixed order (house, goal, start) so the triple roles are reproducible.
fn seen_pools(
    world: &World,
    houses: &PartitionIndex,
    goals: &HashMap<u16, Vec<Goal>>,
    held: &HeldOut,
    cfg: &DatasetConfig,
    rng: &mut Rng,
) -> HashMap<Split, Vec<Cand>> {
    // UnseenStr: every (pre-training house, target type, start room) triple is train, val or test.
    let mut triple_role: HashMap<(u16, u32, u32), Split> = HashMap::new();
    let mut role_of = |key: (u16, u32, u32), rng: &mut Rng| -> Split {
        *triple_role.entry(key).or_insert_with(|| {
            let x: f64 = rng.random();
            if x < cfg.unseen_str_share / 2.0 {
                Split::ValUnseenStr
            } else if x < cfg.unseen_str_share {
                Split::TestUnseenStr
            } else {
                Split::Train
            }
        })
    };
    let (lo, hi) = (cfg.min_path_nodes - 1, cfg.max_path_nodes - 1);
    let plo = cfg.pretrain_min_path_nodes - 1;
    let mut pools: HashMap<Split, Vec<Cand>> = HashMap::new();
    for (&h, in_pre) in houses
        .pre
        .iter()
        .map(|h| (h, true))
        .chain(houses.train_only.iter().map(|h| (h, false)))
    {
        let house = world.house(h);
        for (gi, g) in goals[&h].iter().enumerate() {
            let held = held.split_of(g.category);
            for s in 0..house.len() as u16 {
                let d = house.dist(s, g.node);
                if d == UNREACHABLE || d < plo || d > hi {
                    continue;
                }
                let c = Cand {
                    house: h,
                    goal: gi as u32,
                    start: s,
                };
                let mut push = |split: Split| pools.entry(split).or_default().push(c);
                match (held, in_pre) {
                    // A held-out type is never a pre-training or training target anywhere.
                    (Some(split), true) if d >= lo => push(split),
                    (Some(_), _) => {}
                    (None, false) if d >= lo => push(Split::Train),
                    (None, false) => {}
                    (None, true) => match role_of((h, g.category, house.room_of(s)), rng) {
                        Split::Train => {
                            push(Split::Pretrain);
                            if d >= lo {
                                push(Split::Train);
                            }
                        }
                        split if d >= lo => push(split),
                        _ => {}
                    },
                }
            }
        }
    }
    pools
}

/// Adds the UnseenEnv pools: every (goal, start) pair of the right length in the val / test
/// houses.
fn env_pools(
    world: &World,
    houses: &PartitionIndex,
    goals: &HashMap<u16, Vec<Goal>>,
    cfg: &DatasetConfig,
    pools: &mut HashMap<Split, Vec<Cand>>,
) {
    let (lo, hi) = (cfg.min_path_nodes - 1, cfg.max_path_nodes - 1);
    for (split, hs) in [
        (Split::ValUnseenEnv, &houses.val_env),
        (Split::TestUnseenEnv, &houses.test_env),
    ] {
        let pool = pools.entry(split).or_default();
        for &h in hs.iter() {
            let house = world.house(h);
            for (gi, g) in goals[&h].iter().enumerate() {
                for s in 0..house.len() as u16 {
                    let d = house.dist(s, g.node);
                    if d != UNREACHABLE && d >= lo && d <= hi {
                        pool.push(Cand {
                            house: h,
                            goal: gi as u32,
                            start: s,
                        });
                    }
                }
            }
        }
    }
}

/// Draws every split's tasks from its pool, in [`Split::ALL`]'s order. Pre-training validation
/// takes from what pre-training left; UnseenStr needs its (house, target type) to be a target of
/// the sampled pre-training or training tasks (not merely of their pools).
fn sample_splits(
    world: &World,
    goals: &HashMap<u16, Vec<Goal>>,
    mut pools: HashMap<Split, Vec<Cand>>,
    cfg: &DatasetConfig,
    rng: &mut Rng,
) -> Vec<(Split, Vec<HanTask>)> {
    let mut pretrain_rest: Vec<Cand> = Vec::new();
    let mut sampled: HashSet<(u16, u32)> = HashSet::new();
    let category = |c: &Cand| goals[&c.house][c.goal as usize].category;
    debug_assert!(
        Split::ALL.iter().position(|&s| s == Split::Train)
            < Split::ALL.iter().position(|&s| s == Split::ValUnseenStr)
    );
    let mut out = Vec::new();
    for split in Split::ALL {
        let mut pool = match split {
            Split::PretrainVal => std::mem::take(&mut pretrain_rest),
            _ => pools.remove(&split).unwrap_or_default(),
        };
        if matches!(split, Split::ValUnseenStr | Split::TestUnseenStr) {
            pool.retain(|c| sampled.contains(&(c.house, category(c))));
        }
        pool.shuffle(rng);
        let n = split.size(cfg).min(pool.len());
        if split == Split::Pretrain {
            pretrain_rest = pool.split_off(n);
        }
        pool.truncate(n);
        if matches!(split, Split::Pretrain | Split::Train) {
            sampled.extend(pool.iter().map(|c| (c.house, category(c))));
        }
        let tasks = pool
            .iter()
            .enumerate()
            .map(|(id, c)| han_task(world, &goals[&c.house][c.goal as usize], id, c))
            .collect();
        out.push((split, tasks));
    }
    out
}

/// The task of candidate `c` (goal `g`), numbered `id` in its split.
fn han_task(world: &World, g: &Goal, id: usize, c: &Cand) -> HanTask {
    let house = world.house(c.house);
    let room = house.room_of(g.node) as usize;
    HanTask {
        id: id as u32,
        house: house.id().to_string(),
        start: c.start,
        goal: g.node,
        target: g.target,
        target_object: house.spec.objects[g.target as usize].name.clone(),
        goal_room: house.spec.rooms[room].name.clone(),
        path_nodes: house.dist(c.start, g.node) + 1,
    }
}

impl Dataset {
    /// Writes the dataset as JSON lines: the header, then one task per line.
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        write_atomic(path, |w| {
            serde_json::to_writer(&mut *w, &self.header)?;
            w.write_all(b"\n")?;
            for t in &self.tasks {
                serde_json::to_writer(&mut *w, t)?;
                w.write_all(b"\n")?;
            }
            Ok(())
        })
    }

    /// Reads a dataset written by [`Dataset::save`]; errors name the file and line.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let f = std::fs::File::open(path)
            .with_context(|| format!("{}: cannot open dataset file", path.display()))?;
        let mut lines = std::io::BufReader::new(f).lines();
        let first = lines.next().with_context(|| {
            format!(
                "{}: empty file, expected a dataset header line",
                path.display()
            )
        })?;
        let first = first.with_context(|| format!("{}:1: unreadable", path.display()))?;
        let header: DatasetHeader = serde_json::from_str(&first).with_context(|| {
            format!(
                "{}:1: expected a dataset header {{\"hari_dataset\": {DATASET_FORMAT}, \"split\", \"seed\", ...}}",
                path.display()
            )
        })?;
        if header.hari_dataset != DATASET_FORMAT {
            bail!(
                "{}:1: hari_dataset = {}: expected format version {DATASET_FORMAT} (version 1 counted path lengths in hops and drew seen-environment tasks from training-only houses too: regenerate it with `hari data`)",
                path.display(),
                header.hari_dataset
            );
        }
        let mut tasks = Vec::with_capacity(header.count);
        for (i, line) in lines.enumerate() {
            let line = line.with_context(|| format!("{}:{}: unreadable", path.display(), i + 2))?;
            if line.trim().is_empty() {
                continue;
            }
            let t: HanTask = serde_json::from_str(&line).with_context(|| {
                format!("{}:{}: expected a task {{id, house, start, goal, target, target_object, goal_room, path_nodes}}", path.display(), i + 2)
            })?;
            tasks.push(t);
        }
        if tasks.len() != header.count {
            bail!(
                "{}: header says {} tasks but the file holds {} (truncated?)",
                path.display(),
                header.count,
                tasks.len()
            );
        }
        Ok(Dataset { header, tasks })
    }

    /// Checks every task against `world`: house known, nodes in range, path length true.
    pub fn check(&self, world: &World, path: &Path) -> anyhow::Result<()> {
        for (i, t) in self.tasks.iter().enumerate() {
            let line = i + 2;
            let h = world.house_index(&t.house).with_context(|| {
                format!(
                    "{}:{line}: house '{}' is not in the world",
                    path.display(),
                    t.house
                )
            })?;
            let house = world.house(h);
            if t.start as usize >= house.len() || t.goal as usize >= house.len() {
                bail!(
                    "{}:{line}: start {} / goal {} outside the house's {} viewpoints",
                    path.display(),
                    t.start,
                    t.goal,
                    house.len()
                );
            }
            if t.target as usize >= house.spec.objects.len() {
                bail!(
                    "{}:{line}: target {} outside the house's {} objects",
                    path.display(),
                    t.target,
                    house.spec.objects.len()
                );
            }
            if house.dist(t.start, t.goal).saturating_add(1) != t.path_nodes {
                bail!(
                    "{}:{line}: path_nodes {} but the shortest path has {} nodes",
                    path.display(),
                    t.path_nodes,
                    house.dist(t.start, t.goal).saturating_add(1)
                );
            }
        }
        Ok(())
    }

    /// The tasks as framework tasks.
    pub fn framework_tasks(&self, world: &World) -> anyhow::Result<Vec<Task<World>>> {
        self.tasks
            .iter()
            .map(|t| {
                let h = world
                    .house_index(&t.house)
                    .with_context(|| format!("task {}: unknown house '{}'", t.id, t.house))?;
                Ok(t.to_task(h))
            })
            .collect()
    }
}
