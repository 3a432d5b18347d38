//! The framework on a problem that is not HAN: a corridor with its own assistant. Proves that the
//! intention environment is generic, and checks the rules of §4.2–§4.4 one by one.

use hari::framework::*;
use rand::{Rng as _, SeedableRng};

/// A corridor 0..len; moves are −1 / +1; the agent perceives only which third it is in.
struct Corridor {
    len: i32,
}

#[derive(Copy, Clone, Debug, PartialEq)]
enum CDesc {
    /// Coarse: which third of the corridor.
    Third(i32),
    /// Exact position.
    Exact(i32),
    /// "Somewhere ahead" (the initial goal description).
    Vague,
}

impl ExecutionEnv for Corridor {
    type State = i32;
    type Action = i32;
    type Desc = CDesc;
    fn perceive(&self, s: i32, _: &mut Rng) -> CDesc {
        CDesc::Third(3 * s / self.len)
    }
    fn transition(&self, s: i32, a: i32, _: &mut Rng) -> i32 {
        (s + a).clamp(0, self.len - 1)
    }
    fn task_error(&self, s: i32, g: i32) -> f32 {
        (s - g).abs() as f32
    }
}

/// Describes exactly; the subgoal is halfway to the goal (at most 3 cells).
struct Guide;

impl Assistant<Corridor> for Guide {
    fn describe_state(&self, _: &Corridor, s: i32, _: CDesc, _: &mut Rng) -> CDesc {
        CDesc::Exact(s)
    }
    fn describe_goal(&self, _: &Corridor, g: i32, _: CDesc, _: &mut Rng) -> CDesc {
        CDesc::Exact(g)
    }
    fn propose_subgoal(&self, _: &Corridor, s: i32, g: i32, _: &mut Rng) -> (i32, CDesc) {
        let step = ((g - s) / 2).clamp(-3, 3);
        (s + step, CDesc::Exact(s + step))
    }
}

/// Privileged oracle π*: moves toward the top goal, stops on it.
struct Toward;

impl ExecutionPolicy<Corridor> for Toward {
    fn reset(&mut self, _: usize) {}
    fn step(
        &mut self,
        _: &Corridor,
        inputs: &[ExecInput<Corridor>],
        _: &mut Rng,
        out: &mut [ExecView<i32>],
    ) {
        for (i, o) in inputs.iter().zip(out) {
            let dir = if i.goal >= i.state { 1 } else { -1 };
            *o = ExecView::certain(Some(dir), i.state == i.goal);
        }
    }
}

/// Uniformly random legal intentions.
struct RandomPsi;

impl IntentionPolicy for RandomPsi {
    fn reset(&mut self, _: usize, _: &mut Rng) {}
    fn act(&mut self, obs: &[IntentionObs], rng: &mut Rng, out: &mut [Intention]) {
        for (o, a) in obs.iter().zip(out) {
            let legal: Vec<Intention> = o.mask.iter().collect();
            *a = legal[rng.random_range(0..legal.len())];
        }
    }
}

fn rng() -> Rng {
    Rng::seed_from_u64(7)
}

fn cfg() -> IntentionEnvConfig {
    IntentionEnvConfig::new().with_costs(Costs {
        cur: 0.1,
        goal: 0.2,
        sub: 0.3,
        do_: 0.05,
    })
}

fn task() -> Task<Corridor> {
    Task {
        start: 2,
        goal: 9,
        goal_desc: CDesc::Vague,
    }
}

fn episode(c: &Corridor, cfg: &IntentionEnvConfig) -> IntentionEpisode<Corridor> {
    IntentionEpisode::new(c, cfg, &task(), &mut rng())
}

#[test]
fn goal_stack_replace_push_pop() {
    let mut g: GoalStack<i32, CDesc> = GoalStack::new(2, 9, CDesc::Vague);
    assert_eq!(g.len(), 1);
    g.replace_top_desc(CDesc::Exact(9));
    assert_eq!(g.top().unwrap().desc, CDesc::Exact(9));
    assert_eq!(g.len(), 1, "Goal replaces, never pushes");
    assert!(g.push(5, CDesc::Exact(5), 6));
    assert!(g.is_full());
    assert!(
        !g.push(4, CDesc::Exact(4), 3),
        "Sub cannot push onto a full stack"
    );
    assert_eq!(g.top().unwrap().goal, 5);
    assert_eq!(g.pop().unwrap().goal, 5);
    assert_eq!(g.top().unwrap().goal, 9);
    assert_eq!(g.main().unwrap().desc, CDesc::Exact(9));
    g.pop();
    assert!(g.is_empty());
}

#[test]
fn cur_redescribes_without_moving() {
    let c = Corridor { len: 12 };
    let cfg = cfg();
    let mut ep = episode(&c, &cfg);
    assert_eq!(ep.state_desc, CDesc::Third(0));
    let out = ep.step(&c, &Guide, &cfg, Intention::Cur, Some(1), &mut rng());
    assert_eq!(ep.state, 2);
    assert_eq!(ep.state_desc, CDesc::Exact(2));
    assert_eq!(out.cost, 0.1);
    // Φ unchanged, so the shaped cost is the request cost.
    assert!((out.shaped_cost - 0.1).abs() < 1e-6);
    assert_eq!(ep.stack.len(), 1);
}

#[test]
fn goal_replaces_top_description() {
    let c = Corridor { len: 12 };
    let cfg = cfg();
    let mut ep = episode(&c, &cfg);
    let out = ep.step(&c, &Guide, &cfg, Intention::Goal, Some(1), &mut rng());
    assert_eq!(ep.stack.len(), 1);
    assert_eq!(ep.stack.top().unwrap().desc, CDesc::Exact(9));
    assert_eq!(out.cost, 0.2);
}

#[test]
fn sub_pushes_and_is_masked_when_full() {
    let c = Corridor { len: 12 };
    let cfg = cfg();
    let mut ep = episode(&c, &cfg);
    assert!(ep.mask().contains(Intention::Sub));
    let out = ep.step(&c, &Guide, &cfg, Intention::Sub, Some(1), &mut rng());
    assert_eq!(ep.stack.len(), 2);
    let top = *ep.stack.top().unwrap();
    assert_eq!(top.goal, 5);
    // Budget 3 × max(1, d(2, 5)) = 9.
    assert_eq!(top.do_budget, Some(9));
    assert_eq!(out.cost, 0.3);
    // Φ goes from d(2, 9) = 7 to d(2, 5) = 3.
    assert!((out.shaped_cost - (0.3 + 3.0 - 7.0)).abs() < 1e-6);
    assert!(
        !ep.mask().contains(Intention::Sub),
        "L = 2: the stack is full"
    );
    assert!(ep.mask().contains(Intention::Cur) && ep.mask().contains(Intention::Done));
    assert!(
        ep.mask().contains(Intention::Do),
        "Do is always legal: a^do may be a_done"
    );
}

/// §4.2: `Do` executes π̂'s most probable action; when that is a_done it terminates the top goal
/// exactly as `Done` would — a subgoal is popped for free, the main goal ends the episode with
/// the task error and no move cost.
#[test]
fn do_with_a_done_terminates_the_top_goal() {
    let c = Corridor { len: 12 };
    let cfg = cfg();
    let mut ep = episode(&c, &cfg);
    ep.step(&c, &Guide, &cfg, Intention::Sub, Some(1), &mut rng());
    let out = ep.step(&c, &Guide, &cfg, Intention::Do, None, &mut rng());
    assert_eq!((ep.state, ep.stack.len(), out.end), (2, 1, None));
    assert_eq!(out.cost, 0.0, "a subgoal's task error is excluded");
    let out = ep.step(&c, &Guide, &cfg, Intention::Do, None, &mut rng());
    assert_eq!(out.end, Some(EpisodeEnd::Done));
    assert_eq!(out.cost, 7.0, "task error d(2, 9), no Do cost");
    assert!(out.shaped_cost.abs() < 1e-6, "7 + Φ_end 0 − Φ 7");
    assert_eq!(ep.counts[Intention::Do.index()], 2);
    // The record's one rule: `asked` is ψ's choice, `intention` what happened.
    assert_eq!((out.asked, out.intention), (Intention::Do, Intention::Done));
    assert_eq!(
        ep.prev,
        Some(Intention::Do),
        "ψθ's ā_{{t−1}} stays its own choice"
    );
}

#[test]
#[should_panic(expected = "not legal")]
fn illegal_intention_panics() {
    let c = Corridor { len: 12 };
    let cfg = cfg();
    let mut ep = episode(&c, &cfg);
    ep.step(&c, &Guide, &cfg, Intention::Sub, Some(1), &mut rng());
    ep.step(&c, &Guide, &cfg, Intention::Sub, Some(1), &mut rng());
}

#[test]
fn done_on_subgoal_costs_nothing_done_on_main_costs_task_error() {
    let c = Corridor { len: 12 };
    let cfg = cfg();
    let mut ep = episode(&c, &cfg);
    ep.step(&c, &Guide, &cfg, Intention::Sub, Some(1), &mut rng());
    let out = ep.step(&c, &Guide, &cfg, Intention::Done, Some(1), &mut rng());
    assert_eq!(out.cost, 0.0);
    assert_eq!(out.end, None);
    assert_eq!(ep.stack.len(), 1);
    // Back to the main goal: Φ rises from 3 to 7.
    assert!((out.shaped_cost - 4.0).abs() < 1e-6);
    let out = ep.step(&c, &Guide, &cfg, Intention::Done, Some(1), &mut rng());
    assert_eq!(out.cost, 7.0, "task error d(2, 9)");
    assert_eq!(out.end, Some(EpisodeEnd::Done));
    assert!(ep.is_over());
    assert_eq!(ep.mask(), Mask(0));
    // Φ = 0 after the end: shaped = 7 + 0 − 7.
    assert!(out.shaped_cost.abs() < 1e-6);
}

#[test]
fn do_moves_perceives_and_costs() {
    let c = Corridor { len: 12 };
    let cfg = cfg();
    let mut ep = episode(&c, &cfg);
    let out = ep.step(&c, &Guide, &cfg, Intention::Do, Some(1), &mut rng());
    assert_eq!(ep.state, 3);
    assert_eq!(ep.state_desc, CDesc::Third(0));
    assert_eq!(out.cost, 0.05);
    assert!((out.shaped_cost - (0.05 + 6.0 - 7.0)).abs() < 1e-6);
    for _ in 0..2 {
        ep.step(&c, &Guide, &cfg, Intention::Do, Some(1), &mut rng());
    }
    assert_eq!(
        ep.state_desc,
        CDesc::Third(1),
        "ρ(s_{{t+1}}) after the move"
    );
}

#[test]
fn subgoal_auto_pops_after_its_do_budget() {
    let c = Corridor { len: 12 };
    let cfg = cfg();
    let mut ep = episode(&c, &cfg);
    ep.step(&c, &Guide, &cfg, Intention::Sub, Some(1), &mut rng()); // subgoal 5, budget 9
    for i in 0..9 {
        let a = if i % 2 == 0 { 1 } else { -1 }; // dither, never settling
        let out = ep.step(&c, &Guide, &cfg, Intention::Do, Some(a), &mut rng());
        assert_eq!(
            out.auto_pop,
            i == 8,
            "auto pop exactly at the 9th Do (step {i})"
        );
    }
    assert_eq!(ep.stack.len(), 1);
    assert_eq!(ep.stack.top().unwrap().goal, 9);
}

#[test]
fn horizon_truncates_and_charges_task_error() {
    let c = Corridor { len: 12 };
    let cfg = cfg().with_horizon(3);
    let mut ep = episode(&c, &cfg);
    ep.step(&c, &Guide, &cfg, Intention::Cur, Some(1), &mut rng());
    ep.step(&c, &Guide, &cfg, Intention::Do, Some(1), &mut rng());
    let out = ep.step(&c, &Guide, &cfg, Intention::Do, Some(1), &mut rng());
    assert_eq!(out.end, Some(EpisodeEnd::Horizon));
    assert!(
        (out.cost - (0.05 + 5.0)).abs() < 1e-6,
        "Do cost plus d(4, 9)"
    );
}

#[test]
fn shaping_telescopes_over_random_episodes() {
    let c = Corridor { len: 30 };
    for l in 1..=3 {
        let cfg = cfg().with_stack_size(l).with_horizon(25);
        let tasks: Vec<Task<Corridor>> = (0..200)
            .map(|i| Task {
                start: i % 30,
                goal: (i * 7 + 3) % 30,
                goal_desc: CDesc::Vague,
            })
            .collect();
        let mut r = Rng::seed_from_u64(l as u64);
        let results = Rollout::default().run(
            &c,
            &Guide,
            &cfg,
            &tasks,
            &mut Toward,
            &mut RandomPsi,
            &mut r,
            true,
        );
        for (t, res) in tasks.iter().zip(&results) {
            let phi1 = c.task_error(t.start, t.goal);
            assert!(
                (res.total_shaped_cost - (res.total_cost - phi1)).abs() < 1e-3,
                "Σc̃ = Σc̄ − Φ(s1, g1)"
            );
            let sum: f32 = res.steps.iter().map(|s| s.outcome.cost).sum();
            assert!((sum - res.total_cost).abs() < 1e-4);
            for s in &res.steps {
                assert!(
                    s.stack.len() <= l && s.next_stack.len() <= l,
                    "stack never exceeds L"
                );
            }
            assert!(res.steps.len() <= 25);
        }
    }
}

#[test]
fn oracle_with_no_requests_always_succeeds() {
    struct DoUntilStop;
    impl IntentionPolicy for DoUntilStop {
        fn reset(&mut self, _: usize, _: &mut Rng) {}
        fn act(&mut self, obs: &[IntentionObs], _: &mut Rng, out: &mut [Intention]) {
            for (o, a) in obs.iter().zip(out) {
                *a = if o.wants_stop {
                    Intention::Done
                } else {
                    Intention::Do
                };
            }
        }
    }
    let c = Corridor { len: 20 };
    let tasks: Vec<Task<Corridor>> = (0..20)
        .map(|i| Task {
            start: i,
            goal: 19 - i,
            goal_desc: CDesc::Vague,
        })
        .collect();
    let results = Rollout::default().run(
        &c,
        &Guide,
        &IntentionEnvConfig::new(),
        &tasks,
        &mut Toward,
        &mut DoUntilStop,
        &mut rng(),
        false,
    );
    assert!(
        results
            .iter()
            .all(|r| r.success && r.end == EpisodeEnd::Done)
    );
    for (t, r) in tasks.iter().zip(&results) {
        assert_eq!(
            r.counts[Intention::Do.index()] as i32,
            (t.start - t.goal).abs()
        );
    }
}

#[test]
fn uncooperative_assistant_answers_a_random_legal_request() {
    let c = Corridor { len: 12 };
    let cfg = cfg().with_uncooperative(true);
    let mut r = rng();
    let mut differ = 0;
    let mut seen = [0; 3];
    for _ in 0..300 {
        let mut ep = episode(&c, &cfg);
        let out = ep.step(&c, &Guide, &cfg, Intention::Cur, Some(1), &mut r);
        assert!(out.intention.is_request());
        seen[out.intention.index()] += 1;
        differ += usize::from(out.intention != out.asked);
        assert_eq!(out.asked, Intention::Cur);
        assert_eq!(out.cost, 0.1, "the agent pays for what it asked");
        // With a full stack, Sub is never the answer.
        if !ep.stack.is_full() {
            ep.step(
                &c,
                &Guide,
                &IntentionEnvConfig::new(),
                Intention::Sub,
                Some(1),
                &mut r,
            );
        }
        if ep.stack.is_full() {
            let o2 = ep.step(&c, &Guide, &cfg, Intention::Goal, Some(1), &mut r);
            assert_ne!(o2.intention, Intention::Sub);
        }
        // Do and Done are never replaced.
        let o3 = ep.step(&c, &Guide, &cfg, Intention::Do, Some(1), &mut r);
        assert_eq!(o3.intention, Intention::Do);
    }
    assert!(
        seen.iter().all(|&n| n > 60),
        "all three requests answered: {seen:?}"
    );
    assert!(differ > 150);
}

#[test]
fn config_validation_names_the_field() {
    let e = IntentionEnvConfig::new()
        .with_stack_size(0)
        .validate()
        .unwrap_err();
    assert_eq!(e.field, "stack_size");
    assert_eq!(e.value, "0");
    let e = IntentionEnvConfig::new()
        .with_horizon(0)
        .validate()
        .unwrap_err();
    assert_eq!(e.to_string(), "horizon = 0: expected H ≥ 1");
    let neg = IntentionEnvConfig::new().with_costs(Costs {
        cur: -1.0,
        goal: 0.0,
        sub: 0.0,
        do_: 0.0,
    });
    assert_eq!(neg.validate().unwrap_err().field, "costs.cur");
    assert!(IntentionEnvConfig::new().validate().is_ok());
}

/// §4.2: a new d^s (a move, Cur's answer) is appended to π̂'s history; a new d^g replaces the
/// goal description. Under `belief_advances = new_state` every step that follows no new d^s
/// replaces the last one; under the default none does.
#[test]
fn belief_advances_only_on_a_new_state_description_under_new_state() {
    let c = Corridor { len: 12 };
    let mut r = rng();
    // (intention carried out, π̂'s a^do, whether the next input replaces the last step).
    let script = [
        (Intention::Goal, Some(1), true),
        (Intention::Cur, Some(1), false),
        (Intention::Sub, Some(1), true),
        (Intention::Do, Some(1), false),
        // a^do = a_done on the subgoal: popped without a move.
        (Intention::Do, None, true),
        (Intention::Sub, Some(1), true),
        (Intention::Done, Some(1), true),
        (Intention::Do, Some(1), false),
    ];
    for advances in [BeliefAdvance::EveryStep, BeliefAdvance::NewState] {
        let conf = cfg().with_belief_advances(advances);
        let mut ep = episode(&c, &conf);
        assert!(
            !ep.exec_input(0, advances).replaces_last,
            "t = 1 has no last step"
        );
        for (k, &(intention, a_do, replaces)) in script.iter().enumerate() {
            ep.step(&c, &Guide, &conf, intention, a_do, &mut r);
            assert!(!ep.is_over());
            let input = ep.exec_input(0, advances);
            assert_eq!(
                input.replaces_last,
                replaces && advances == BeliefAdvance::NewState,
                "{advances:?}, after step {k} ({intention:?}, a^do {a_do:?})"
            );
            // Reading the input consumes the new d^s: read again with nothing carried out in
            // between, the input replaces under `new_state`.
            assert_eq!(
                ep.exec_input(0, advances).replaces_last,
                advances == BeliefAdvance::NewState
            );
        }
    }
    assert_eq!(
        IntentionEnvConfig::new().belief_advances,
        BeliefAdvance::EveryStep
    );
}

/// The other readings of the intention environment (docs/deviations.md), each against its
/// default.
#[test]
fn every_other_reading_does_what_it_says() {
    let c = Corridor { len: 12 };
    let mut r = rng();
    // ā_{t−1} = the asked intention, not the uncooperative assistant's substitute.
    for (prev, expect_asked) in [
        (PrevIntention::Answered, false),
        (PrevIntention::Asked, true),
    ] {
        let conf = cfg().with_uncooperative(true).with_prev_intention(prev);
        let mut asked_seen = 0;
        let mut differ = 0;
        for _ in 0..100 {
            let mut ep = episode(&c, &conf);
            let out = ep.step(&c, &Guide, &conf, Intention::Cur, Some(1), &mut r);
            if out.intention != out.asked {
                differ += 1;
                asked_seen += usize::from(ep.prev == Some(Intention::Cur));
                assert_eq!(
                    ep.prev == Some(out.asked),
                    expect_asked,
                    "{prev:?}: ā = {:?}",
                    ep.prev
                );
            }
        }
        assert!(differ > 30);
        assert_eq!(asked_seen > 0, expect_asked);
    }
    // `any`: Sub may be the answer on a full stack, and then nothing happens.
    let conf = cfg()
        .with_uncooperative(true)
        .with_uncooperative_draw(UncooperativeDraw::Any);
    let mut subs_on_full = 0;
    for _ in 0..200 {
        let mut ep = episode(&c, &conf);
        ep.step(
            &c,
            &Guide,
            &cfg().with_uncooperative(false),
            Intention::Sub,
            Some(1),
            &mut r,
        );
        assert!(ep.stack.is_full());
        let before: Vec<i32> = ep.stack.entries().iter().map(|g| g.goal).collect();
        let out = ep.step(&c, &Guide, &conf, Intention::Goal, Some(1), &mut r);
        if out.intention == Intention::Sub {
            subs_on_full += 1;
            let after: Vec<i32> = ep.stack.entries().iter().map(|g| g.goal).collect();
            assert_eq!(before, after, "a Sub on a full stack pushes nothing");
            assert_eq!(out.cost, 0.2, "the agent pays for what it asked (Goal)");
        }
    }
    assert!(
        subs_on_full > 40,
        "Sub drawn on a full stack {subs_on_full} times"
    );
    // `skip`: Sub standing on the top goal pushes nothing but costs γ_Sub; `push` pushes s_t.
    for (empty, pushed) in [(EmptySubgoal::Push, true), (EmptySubgoal::Skip, false)] {
        let conf = cfg().with_empty_subgoal(empty);
        let t = Task {
            start: 4,
            goal: 4,
            goal_desc: CDesc::Vague,
        };
        let mut ep = IntentionEpisode::new(&c, &conf, &t, &mut rng());
        let out = ep.step(&c, &Guide, &conf, Intention::Sub, Some(1), &mut r);
        assert_eq!(ep.stack.len() == 2, pushed, "{empty:?}");
        assert_eq!(out.cost, 0.3);
    }
    // `every`: Cur and Goal count against the subgoal's budget as Do does.
    for (steps, pops_at) in [(SubgoalSteps::Do, None), (SubgoalSteps::Every, Some(7))] {
        let conf = cfg().with_subgoal_steps(steps);
        let mut ep = episode(&c, &conf);
        ep.step(&c, &Guide, &conf, Intention::Sub, Some(1), &mut r); // subgoal 5, budget 9
        ep.step(&c, &Guide, &conf, Intention::Do, Some(1), &mut r); // 1 of 9
        let mut popped = None;
        for i in 0..10 {
            let asked = if i % 2 == 0 {
                Intention::Cur
            } else {
                Intention::Goal
            };
            if ep.step(&c, &Guide, &conf, asked, Some(1), &mut r).auto_pop {
                popped = Some(i);
                break;
            }
        }
        assert_eq!(popped, pops_at, "{steps:?}");
    }
    // `failure`: an episode that runs into H on g₁ fails; one that terminates there succeeds.
    for (end, succeeds) in [(HorizonEnd::LikeDone, true), (HorizonEnd::Failure, false)] {
        let conf = cfg().with_horizon(3).with_horizon_end(end);
        let tasks: Vec<Task<Corridor>> = (0..2)
            .map(|_| Task {
                start: 4,
                goal: 4,
                goal_desc: CDesc::Vague,
            })
            .collect();
        let res = Rollout::default().run(
            &c,
            &Guide,
            &conf,
            &tasks,
            &mut Toward,
            &mut AlwaysCur,
            &mut rng(),
            false,
        );
        assert!(res.iter().all(|e| e.end == EpisodeEnd::Horizon));
        assert!(res.iter().all(|e| e.success == succeeds), "{end:?}");
        assert!(res.iter().all(|e| e.task_error == 0.0));
    }
}

/// Asks Cur at every step (it never terminates: the horizon ends its episodes).
struct AlwaysCur;

impl IntentionPolicy for AlwaysCur {
    fn reset(&mut self, _: usize, _: &mut Rng) {}
    fn act(&mut self, _: &[IntentionObs], _: &mut Rng, out: &mut [Intention]) {
        out.fill(Intention::Cur);
    }
}

/// Run hashes see a reading option only when it is not the default, so stages trained before
/// the options existed keep their names.
#[test]
fn env_stamp_leaves_default_readings_out() {
    let d = IntentionEnvConfig::new().stamp();
    for key in IntentionEnvConfig::READINGS {
        assert!(d.get(key).is_none(), "{key} at its default is not stamped");
    }
    assert!(d.get("horizon").is_some() && d.get("costs").is_some());
    let s = IntentionEnvConfig::new()
        .with_subgoal_steps(SubgoalSteps::Every)
        .stamp();
    assert_eq!(s["subgoal_steps"], "every");
    assert_ne!(d, s);
    let b = IntentionEnvConfig::new()
        .with_belief_advances(BeliefAdvance::NewState)
        .stamp();
    assert_eq!(b["belief_advances"], "new_state");
}
