//! HAN semantics (§5): description binning and sparsification, the assistant's subgoals,
//! datasets and splits, the oracle, and the rule-based agents.

use std::collections::HashSet;

use hari::agents::rules::Budgets;
use hari::agents::{FirstIntention, NoisyOracle, Oracle, RandomBudgets, RuleAgent, RuleKind};
use hari::config::Preset;
use hari::eval::run_agent;
use hari::framework::*;
use hari::han::assistant::HanAssistant;
use hari::han::description::*;
use hari::han::house::{House, HouseSpec, Object, Room};
use hari::han::source::{WorldSource, datasets, load_world};
use hari::han::tasks::{Dataset, SparseGoal, Split};
use hari::han::world::{HanState, Tokens, World};
use rand::SeedableRng;

/// A line of 6 viewpoints 2 m apart along +y in two rooms, with a few objects.
fn line_house() -> HouseSpec {
    HouseSpec {
        id: "line".into(),
        pos: (0..6).map(|i| [0.0, 2.0 * i as f32, 1.5]).collect(),
        node_room: vec![0, 0, 0, 1, 1, 1],
        edges: (0..5).map(|i| [i, i + 1]).collect(),
        rooms: vec![
            Room {
                name: "kitchen".into(),
            },
            Room {
                name: "bedroom".into(),
            },
        ],
        objects: vec![
            Object {
                name: "stove".into(),
                pos: [1.0, 0.0, 1.0],
                room: Some(0),
            },
            Object {
                name: "lamp".into(),
                pos: [0.0, 1.0, 3.0],
                room: Some(0),
            },
            Object {
                name: "rug".into(),
                pos: [0.0, -1.0, 0.0],
                room: Some(0),
            },
            Object {
                name: "bed".into(),
                pos: [0.5, 8.0, 0.5],
                room: Some(1),
            },
            Object {
                name: "zzz-rare".into(),
                pos: [0.0, 0.5, 1.5],
                room: Some(0),
            },
        ],
        node_names: vec![],
    }
}

#[test]
fn angle_and_distance_bins() {
    assert_eq!(horz_bin(0.0, 1.0), 0, "+y is heading 0");
    assert_eq!(horz_bin(1.0, 0.0), 3, "+x is 90°, clockwise");
    assert_eq!(horz_bin(0.0, -1.0), 6);
    assert_eq!(horz_bin(-1.0, 0.0), 9);
    assert_eq!(horz_bin(-0.01, 1.0), 0, "359° rounds to 0");
    assert_eq!(
        horz_bin(1.0, 1.0),
        2,
        "45° rounds to 60° (nearest, ties away)"
    );
    assert_eq!(horz_bin(0.5, 1.0), 1, "26.6° rounds to 30°");
    assert_eq!(vert_bin(1.0, 0.0, 0.0), 1);
    assert_eq!(vert_bin(1.0, 0.0, 0.2), 1, "11.3° rounds to 0°");
    assert_eq!(vert_bin(1.0, 0.0, 0.3), 2, "16.7° rounds to +30° (nearest)");
    assert_eq!(vert_bin(1.0, 0.0, 0.7), 2, "35° rounds to +30°");
    assert_eq!(vert_bin(1.0, 0.0, -5.0), 0, "−79° clamps to −30°");
    assert_eq!(vert_bin(0.0, 0.0, 5.0), 2, "straight up clamps to +30°");
    assert_eq!(dist_bin(0.2), 0);
    assert_eq!(dist_bin(2.99), 2);
    assert_eq!(dist_bin(4.7), 4);
    assert_eq!(dist_bin(40.0), 4, "capped at 4");
}

#[test]
fn dense_and_sparse_descriptions() {
    let h = House::new(line_house()).unwrap();
    let room_token = [10, 11];
    let object_token = [20, 21, 22, 23, 24];
    let frequent = [true, true, true, true, false];
    let d = HouseDescriptions::build(
        &h,
        &room_token,
        &object_token,
        &frequent,
        DescTokens {
            action_go: 1,
            action_stop: 2,
        },
    );
    let sd = d.state_dense.row(0);
    assert_eq!(sd[0], room_feature(10), "room first");
    // Objects within 5 m of node 0 by distance: zzz (0.5), stove (1.12), rug (1.80), lamp (1.80) — ties by id.
    let names: Vec<u32> = sd[1..].iter().map(|f| f.name).collect();
    assert_eq!(names, vec![24, 20, 21, 22]);
    let stove = sd[2];
    // 0.5 m below the camera at 1 m: −26.6°, nearest bin −30°.
    assert_eq!(
        (stove.horz, stove.vert, stove.dist, stove.kind),
        (3, 0, 1, FeatureType::Object)
    );
    let lamp = sd[3];
    assert_eq!(lamp.vert, 2, "lamp 1.5 m up at 1 m: +30°");
    let rug = sd[4];
    assert_eq!((rug.horz, rug.vert), (6, 0));
    // Sparse d^s: no room, no infrequent object.
    let ss: Vec<u32> = d.state_sparse.row(0).iter().map(|f| f.name).collect();
    assert_eq!(ss, vec![20, 21, 22]);
    // Dense d^g uses 3 m: the bed (8 m) is in neither; at node 4 (y = 8) the bed is 0.7 m away.
    assert!(d.goal_dense.row(4).iter().any(|f| f.name == 23));
    assert!(
        !d.state_dense.row(1).iter().any(|f| f.name == 23),
        "bed is 6 m from node 1"
    );
    // Sparse d^g keeps the room.
    assert_eq!(d.goal_sparse.row(4)[0], room_feature(11));
    // Actions: one per neighbour, then ActionStop.
    let a = d.actions.row(1);
    assert_eq!(a.len(), 3);
    assert_eq!(
        (a[0].horz, a[0].dist, a[0].kind, a[0].name),
        (6, 2, FeatureType::Action, 1),
        "node 0 is behind"
    );
    assert_eq!((a[1].horz, a[1].name), (0, 1));
    assert_eq!(a[2].name, 2, "ActionStop last");
}

#[test]
fn at_most_twenty_objects_and_radius_is_exclusive() {
    let mut spec = line_house();
    spec.objects = (0..30)
        .map(|i| Object {
            name: format!("o{i}"),
            pos: [0.1 * i as f32, 0.0, 1.5],
            room: Some(0),
        })
        .collect();
    spec.objects.push(Object {
        name: "edge".into(),
        pos: [0.0, -5.0, 1.5],
        room: Some(0),
    });
    let h = House::new(spec).unwrap();
    let ot: Vec<u32> = (0..31).map(|i| 100 + i).collect();
    let d = HouseDescriptions::build(
        &h,
        &[10, 11],
        &ot,
        &[true; 31],
        DescTokens {
            action_go: 1,
            action_stop: 2,
        },
    );
    let row = d.state_dense.row(0);
    assert_eq!(row.len(), 21, "room + 20 objects");
    assert_eq!(row[1].name, 100, "nearest first");
    assert!(
        !row.iter().any(|f| f.name == 130),
        "exactly 5 m is not closer than 5 m"
    );
}

#[test]
fn sparse_goal_options() {
    let mut w = World::build(vec![line_house()]).unwrap();
    let goal = |w: &World| {
        let mut f = Vec::new();
        // Target: the stove (object 0) from node 0, beside the lamp, the rug and a rare object.
        w.features(
            HanDesc {
                house: 0,
                node: 0,
                kind: DescKind::GoalSparse,
                extra: 0,
            },
            &mut f,
        );
        f
    };
    let name = |w: &World, n: &str| w.tokens.id(n).unwrap();
    // Default, the appendix's: goal room's name and the target object, nothing else.
    assert_eq!(w.sparse_goal, SparseGoal::TargetAndRoom);
    let f = goal(&w);
    assert_eq!(f.len(), 2, "{f:?}");
    assert_eq!(f[0], room_feature(name(&w, "kitchen")));
    assert_eq!(f[1].name, name(&w, "stove"));
    // §5 literally: also the frequent objects within 3 m of the goal.
    w.sparse_goal = SparseGoal::FrequentObjects;
    let f = goal(&w);
    assert_eq!(f[0], room_feature(name(&w, "kitchen")));
    for o in ["stove", "lamp", "rug"] {
        assert!(f.iter().any(|x| x.name == name(&w, o)), "{o} in {f:?}");
    }
    // The dense d^g holds at least as much as either sparse one.
    let mut dense = Vec::new();
    w.features(
        HanDesc {
            house: 0,
            node: 0,
            kind: DescKind::GoalDense,
            extra: 0,
        },
        &mut dense,
    );
    assert!(dense.len() >= f.len());
}

#[test]
fn world_tokens_and_sparse_goal_target() {
    let w = World::build(vec![line_house()]).unwrap();
    assert_eq!(w.tokens.name(Tokens::ACTION_GO), "ActionGo");
    assert!(w.tokens.id("kitchen").is_some() && w.tokens.id("stove").is_some());
    assert_eq!(
        w.frequent.len(),
        5,
        "fewer than 100 categories: all are frequent"
    );
    let mut f = Vec::new();
    // Target: the bed (object 3) seen from node 4.
    w.features(
        HanDesc {
            house: 0,
            node: 4,
            kind: DescKind::GoalSparse,
            extra: 3,
        },
        &mut f,
    );
    assert_eq!(f[0].kind, FeatureType::Room);
    assert_eq!(
        f.iter()
            .filter(|x| x.name == w.tokens.id("bed").unwrap())
            .count(),
        1,
        "target once, not duplicated"
    );
    f.clear();
    w.features(
        HanDesc {
            house: 0,
            node: 0,
            kind: DescKind::GoalSparse,
            extra: 3,
        },
        &mut f,
    );
    assert!(
        f.iter()
            .any(|x| x.name == w.tokens.id("bed").unwrap() && x.dist == 4),
        "the target is added even when far"
    );
    f.clear();
    w.features(
        HanDesc {
            house: 0,
            node: 0,
            kind: DescKind::StateSparse,
            extra: 0,
        },
        &mut f,
    );
    assert!(
        f.iter().all(|x| x.kind != FeatureType::Room),
        "sparse d^s has no room name"
    );
}

#[test]
fn subgoal_is_halfway_capped_at_l_max_and_adjacent_gives_an_action() {
    let mut spec = line_house();
    spec.pos = (0..12).map(|i| [0.0, 2.0 * i as f32, 1.5]).collect();
    spec.node_room = vec![0; 12];
    spec.edges = (0..11).map(|i| [i, i + 1]).collect();
    let w = World::build(vec![spec]).unwrap();
    let a = HanAssistant::new(3).unwrap();
    let s = |n| HanState { house: 0, node: n };
    // |p| = 11 nodes from 0 to 10: k = min(5, 3) = 3.
    assert_eq!(a.subgoal(&w, s(0), s(10)), s(3));
    // |p| = 5 from 0 to 4: k = 2.
    assert_eq!(a.subgoal(&w, s(0), s(4)), s(2));
    // |p| = 3 from 5 to 3: k = 1, adjacent: the answer is the next action.
    let mut r = Rng::seed_from_u64(0);
    let (g, d) = a.propose_subgoal(&w, s(5), s(3), &mut r);
    assert_eq!(g, s(4));
    assert_eq!(d.kind, DescKind::NextAction);
    let mut f = Vec::new();
    w.features(d, &mut f);
    assert_eq!(f.len(), 1);
    assert_eq!(
        (f[0].kind, f[0].name, f[0].horz, f[0].dist),
        (FeatureType::Action, Tokens::ACTION_GO, 6, 2)
    );
    let (g, d) = a.propose_subgoal(&w, s(0), s(10), &mut r);
    assert_eq!((g, d.kind), (s(3), DescKind::GoalDense));
    // At the goal: |p| = 1, k = 0.
    assert_eq!(a.subgoal(&w, s(7), s(7)), s(7));
    assert!(HanAssistant::new(0).is_err());
    let a1 = HanAssistant::new(1).unwrap();
    assert_eq!(a1.subgoal(&w, s(0), s(10)), s(1));
}

fn tiny() -> (Preset, hari::han::source::LoadedWorld, Vec<Dataset>) {
    let preset = Preset::load("tiny").unwrap();
    let w = load_world(&preset, &WorldSource::Procedural).unwrap();
    let d = datasets(&preset, &w).unwrap();
    (preset, w, d)
}

#[test]
fn splits_are_disjoint_and_follow_their_rules() {
    let (preset, w, ds) = tiny();
    let get = |s: Split| ds.iter().find(|d| d.header.split == s).unwrap();
    for d in &ds {
        assert!(!d.tasks.is_empty(), "{} is empty", d.header.split.name());
        let (lo, hi) = d.header.split.path_range(&preset.data);
        assert!(
            d.tasks
                .iter()
                .all(|t| t.path_nodes >= lo && t.path_nodes <= hi),
            "{} path lengths",
            d.header.split.name()
        );
        for t in &d.tasks {
            let h = w.world.house(w.world.house_index(&t.house).unwrap());
            // Lengths count graph nodes, start and goal included (the appendix's unit).
            assert_eq!(h.dist(t.start, t.goal) + 1, t.path_nodes);
            assert_eq!(h.spec.rooms[h.room_of(t.goal) as usize].name, t.goal_room);
            assert_eq!(h.spec.objects[t.target as usize].name, t.target_object);
        }
    }
    let houses = |s: Split| {
        get(s)
            .tasks
            .iter()
            .map(|t| t.house.clone())
            .collect::<HashSet<_>>()
    };
    let pre: HashSet<String> = w.partition.pretrain.iter().cloned().collect();
    let seen: HashSet<String> = w
        .partition
        .pretrain
        .iter()
        .chain(&w.partition.train_only)
        .cloned()
        .collect();
    assert!(houses(Split::Pretrain).is_subset(&pre));
    assert!(houses(Split::Train).is_subset(&seen));
    // "Seen" means seen by π̂: UnseenStr and UnseenObj lie in the pre-training houses only,
    // while ψθ also trains in the training-only houses.
    for s in [
        Split::ValUnseenStr,
        Split::ValUnseenObj,
        Split::TestUnseenStr,
        Split::TestUnseenObj,
    ] {
        assert!(houses(s).is_subset(&pre), "{} outside π̂'s houses", s.name());
    }
    assert!(
        houses(Split::Train).iter().any(|h| !pre.contains(h)),
        "ψθ trains in training-only houses too"
    );
    // Evaluation paths: 5–10 nodes (4–9 moves); pre-training 1–10 nodes, start = goal included.
    assert_eq!(Split::TestUnseenEnv.path_range(&preset.data), (5, 10));
    assert_eq!(Split::Pretrain.path_range(&preset.data), (1, 10));
    assert!(
        get(Split::Pretrain)
            .tasks
            .iter()
            .any(|t| t.start == t.goal && t.path_nodes == 1),
        "pre-training holds start = goal tasks (π̂ learns to stop at once)"
    );
    assert!(
        [Split::Train, Split::ValUnseenEnv, Split::TestUnseenStr]
            .iter()
            .all(|&s| get(s).tasks.iter().all(|t| t.hops() >= 4)),
        "no training or evaluation task is shorter than 4 moves"
    );
    for (s, env) in [
        (Split::ValUnseenEnv, &w.partition.val_env),
        (Split::TestUnseenEnv, &w.partition.test_env),
    ] {
        let env: HashSet<String> = env.iter().cloned().collect();
        assert!(houses(s).is_subset(&env));
        assert!(env.is_disjoint(&seen));
    }
    // UnseenObj: the target type is never a target in pre-training or training.
    let trained_types: HashSet<String> = [Split::Pretrain, Split::Train]
        .iter()
        .flat_map(|&s| get(s).tasks.iter().map(|t| t.target_object.clone()))
        .collect();
    for s in [Split::ValUnseenObj, Split::TestUnseenObj] {
        assert!(
            get(s)
                .tasks
                .iter()
                .all(|t| !trained_types.contains(&t.target_object)),
            "{}",
            s.name()
        );
    }
    let val_obj: HashSet<&String> = get(Split::ValUnseenObj)
        .tasks
        .iter()
        .map(|t| &t.target_object)
        .collect();
    assert!(
        get(Split::TestUnseenObj)
            .tasks
            .iter()
            .all(|t| !val_obj.contains(&t.target_object)),
        "val and test types differ"
    );
    // UnseenStr: seen (house, type), start room never a start for it before.
    let start_room = |t: &hari::han::tasks::HanTask| {
        let h = w.world.house(w.world.house_index(&t.house).unwrap());
        (t.house.clone(), t.target_object.clone(), h.room_of(t.start))
    };
    let trained: HashSet<_> = [Split::Pretrain, Split::Train]
        .iter()
        .flat_map(|&s| get(s).tasks.iter().map(start_room))
        .collect();
    let trained_pairs: HashSet<_> = trained
        .iter()
        .map(|(h, o, _)| (h.clone(), o.clone()))
        .collect();
    for s in [Split::ValUnseenStr, Split::TestUnseenStr] {
        for t in &get(s).tasks {
            let k = start_room(t);
            assert!(
                !trained.contains(&k),
                "{}: start room seen in training",
                s.name()
            );
            assert!(
                trained_pairs.contains(&(k.0, k.1)),
                "{}: (house, type) must be seen",
                s.name()
            );
        }
    }
    // Pre-training and its validation share no (start, goal) pair.
    let pairs = |s: Split| {
        get(s)
            .tasks
            .iter()
            .map(|t| (t.house.clone(), t.start, t.goal, t.target))
            .collect::<HashSet<_>>()
    };
    assert!(pairs(Split::Pretrain).is_disjoint(&pairs(Split::PretrainVal)));
}

#[test]
fn datasets_are_deterministic_and_round_trip() {
    let (_, _, a) = tiny();
    let (_, _, b) = tiny();
    assert_eq!(a, b, "same seed, same datasets");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("train.jsonl");
    a[2].save(&path).unwrap();
    assert_eq!(Dataset::load(&path).unwrap(), a[2]);
    // Truncate: the header's count no longer matches.
    let text = std::fs::read_to_string(&path).unwrap();
    let cut: String = text.lines().take(5).map(|l| format!("{l}\n")).collect();
    std::fs::write(&path, cut).unwrap();
    let e = format!("{:#}", Dataset::load(&path).unwrap_err());
    assert!(e.contains("truncated") && e.contains("train.jsonl"), "{e}");
    // Corrupt line 3.
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[2] = "{\"id\": oops".into();
    std::fs::write(&path, lines.join("\n")).unwrap();
    let e = format!("{:#}", Dataset::load(&path).unwrap_err());
    assert!(e.contains("train.jsonl:3"), "{e}");
}

#[test]
fn oracle_reaches_every_goal() {
    let (preset, w, ds) = tiny();
    let a = HanAssistant::new(preset.l_max).unwrap();
    for d in &ds {
        let tasks = d.framework_tasks(&w.world).unwrap();
        let mut rng = Rng::seed_from_u64(1);
        let res = run_agent(
            &w.world,
            &a,
            &preset.env,
            &tasks,
            &mut Oracle,
            &mut RuleAgent {
                kind: RuleKind::NoAssistance,
            },
            &mut rng,
            64,
            false,
        );
        assert!(
            res.iter().all(|r| r.success),
            "{}: oracle must succeed everywhere",
            d.header.split.name()
        );
        for (t, r) in d.tasks.iter().zip(&res) {
            assert_eq!(
                r.counts[Intention::Do.index()],
                u32::from(t.hops()),
                "oracle takes the shortest path"
            );
        }
    }
}

#[test]
fn rule_agents_follow_their_rules() {
    let (preset, w, ds) = tiny();
    let a = HanAssistant::new(preset.l_max).unwrap();
    let d = &ds[3];
    let tasks = d.framework_tasks(&w.world).unwrap();
    let run = |psi: &mut dyn IntentionPolicy, exec: &mut dyn ExecutionPolicy<World>| {
        let mut rng = Rng::seed_from_u64(3);
        run_agent(
            &w.world,
            &a,
            &preset.env,
            &tasks,
            exec,
            psi,
            &mut rng,
            32,
            true,
        )
    };
    let res = run(
        &mut RuleAgent {
            kind: RuleKind::DenseGoalAndState,
        },
        &mut Oracle,
    );
    for r in &res {
        assert_eq!(r.steps[0].outcome.asked, Intention::Goal);
        assert_eq!(r.counts[Intention::Goal.index()], 1);
        assert!(
            r.steps.windows(2).all(
                |w| w[1].outcome.asked != Intention::Do || w[0].outcome.asked == Intention::Cur
            ),
            "Cur before every Do"
        );
        assert!(r.success);
    }
    // `--first-intention`: the forced intention at t = 1 only, the wrapped agent's choices after.
    let res = run(
        &mut FirstIntention {
            inner: RuleAgent {
                kind: RuleKind::NoAssistance,
            },
            first: Intention::Sub,
        },
        &mut Oracle,
    );
    for r in &res {
        assert_eq!(r.steps[0].outcome.asked, Intention::Sub);
        assert_eq!(r.counts[Intention::Sub.index()], 1, "Sub at t = 1 only");
        assert_eq!(r.steps[0].next_stack.len(), 2, "the subgoal was pushed");
        assert!(r.success);
    }
    let res = run(
        &mut RuleAgent {
            kind: RuleKind::NoAssistance,
        },
        &mut NoisyOracle::new(0.5).unwrap(),
    );
    assert!(res.iter().all(|r| r.counts[..3].iter().all(|&c| c == 0)));
    assert!(res.iter().any(|r| !r.success), "a noisy π̂ fails sometimes");
    // Random baseline: Goal first, budgets respected, never more Done than Sub while Sub budget lasts.
    let b = Budgets {
        cur: 2.0,
        goal: 1.0,
        sub: 1.5,
        r#do: 11.3,
    };
    let res = run(
        &mut RandomBudgets::new(b).unwrap(),
        &mut NoisyOracle::new(0.7).unwrap(),
    );
    let mut subs = 0.0;
    for r in &res {
        assert_eq!(r.steps[0].outcome.asked, Intention::Goal);
        assert!(
            r.counts[Intention::Cur.index()] <= 2
                && r.counts[Intention::Goal.index()] <= 1
                && r.counts[Intention::Sub.index()] <= 2
        );
        subs += r.counts[Intention::Sub.index()] as f64;
    }
    let mean_sub = subs / res.len() as f64;
    assert!(mean_sub > 0.8 && mean_sub <= 2.0, "mean Sub {mean_sub}");
    // §6: it *first* takes Goal whatever X_Goal is (learned RL may ask Goal less than once per
    // episode), and that first Goal is the only one when X_Goal ≤ 1.
    let res = run(
        &mut RandomBudgets::new(Budgets { goal: 0.2, ..b }).unwrap(),
        &mut NoisyOracle::new(0.7).unwrap(),
    );
    for r in &res {
        assert_eq!(r.steps[0].outcome.asked, Intention::Goal);
        assert_eq!(r.counts[Intention::Goal.index()], 1);
        // X_Sub = 1.5 gives every episode a Sub budget of 1 or 2: no Done before the first Sub.
        let first_sub = r
            .steps
            .iter()
            .position(|st| st.outcome.asked == Intention::Sub);
        let first_done = r
            .steps
            .iter()
            .position(|st| st.outcome.asked == Intention::Done);
        if let Some(d) = first_done {
            assert!(first_sub.is_some_and(|s| s < d), "Done before any Sub");
        }
    }
}

/// `hari eval --sparse-state`: §5's value rebuilds exactly the sparse d^s the world was built
/// with; the others put back the room name, the infrequent objects, or both, and nothing else.
#[test]
fn sparse_state_ablations_rebuild_d_s_from_the_dense_one() {
    let preset = Preset::load("tiny").unwrap();
    let built = load_world(&preset, &WorldSource::Procedural).unwrap().world;
    let row = |w: &World, h: u16, v: u16, kind: DescKind| {
        let mut f = Vec::new();
        w.features(
            HanDesc {
                house: h,
                node: v,
                kind,
                extra: 0,
            },
            &mut f,
        );
        f
    };
    let mut rebuilt = built.clone();
    let mut with_room = built.clone();
    let mut all = built.clone();
    let mut dense = built.clone();
    rebuilt.set_sparse_state(SparseState::FrequentObjects);
    with_room.set_sparse_state(SparseState::FrequentObjectsAndRoom);
    all.set_sparse_state(SparseState::AllObjects);
    dense.set_sparse_state(SparseState::Dense);
    let mut rare_seen = 0;
    for h in 0..built.houses.len() as u16 {
        for v in 0..built.house(h).len() as u16 {
            let sparse = row(&built, h, v, DescKind::StateSparse);
            let full = row(&built, h, v, DescKind::StateDense);
            assert_eq!(row(&rebuilt, h, v, DescKind::StateSparse), sparse);
            assert_eq!(row(&dense, h, v, DescKind::StateSparse), full);
            let objects: Vec<FeatureSet> = full[1..].to_vec();
            assert_eq!(full[0].kind, FeatureType::Room);
            assert_eq!(row(&all, h, v, DescKind::StateSparse), objects);
            let mut room_and_sparse = vec![full[0]];
            room_and_sparse.extend_from_slice(&sparse);
            assert_eq!(
                row(&with_room, h, v, DescKind::StateSparse),
                room_and_sparse
            );
            rare_seen += objects.len() - sparse.len();
            // The dense descriptions stay as built.
            assert_eq!(row(&all, h, v, DescKind::StateDense), full);
        }
    }
    assert!(
        rare_seen > 0,
        "the tiny world has infrequent objects near some viewpoint"
    );
    assert!(
        "frequent_objects_and_room".parse::<SparseState>().unwrap()
            == SparseState::FrequentObjectsAndRoom
    );
    let err = "room".parse::<SparseState>().unwrap_err();
    assert!(err.contains("expected one of frequent_objects"), "{err}");
}
