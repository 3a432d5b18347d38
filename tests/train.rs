//! The trainers: pre-training description rules, DAgger's loss falls, A2C's cost-to-go, and
//! checkpoint → resume reproduces the uninterrupted run exactly.
//!
//! burn's CPU backends share one process-global RNG, so tests that initialise models take LOCK.

use std::sync::{Mutex, MutexGuard};

use burn::optim::AdamConfig;
use hari::agents::exec::Exec;
use hari::config::Preset;
use hari::experiment::{Pipeline, Variant};
use hari::framework::Rng;
use hari::han::assistant::HanAssistant;
use hari::han::description::{DescKind, FeatureSet, HanDesc};
use hari::han::source::WorldSource;
use hari::han::tasks::{HanTask, Split};
use hari::model::{BackendKind, ExecutionModel, ExecutionModelConfig};
use hari::train::a2c::{TrainSpec, cost_to_go, train};
use hari::train::dagger::trace::{DaggerTrace, trace_loss};
use hari::train::dagger::{
    DaggerConfig, GoalVariant, PretrainSpec, dagger_grads, dagger_loss, drop_features,
    goal_features, goal_variant, oracle_index, pretrain,
};
use hari::train::run::RunDir;
use rand::SeedableRng;

static LOCK: Mutex<()> = Mutex::new(());

fn lock() -> MutexGuard<'static, ()> {
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

fn pipeline() -> Pipeline {
    let preset = Preset::load("tiny").unwrap();
    Pipeline::new(
        preset,
        &WorldSource::Procedural,
        std::env::temp_dir(),
        BackendKind::Ndarray,
        true,
    )
    .unwrap()
}

fn resolved(p: &Pipeline, s: Split) -> Vec<(u16, &HanTask)> {
    p.dataset(s)
        .tasks
        .iter()
        .map(|t| (p.world.world.house_index(&t.house).unwrap(), t))
        .collect()
}

fn small_exec(vocab: usize) -> ExecutionModelConfig {
    ExecutionModelConfig::new()
        .with_vocab_size(vocab)
        .with_hidden(16)
        .with_layers(1)
        .with_decoder_layers(1)
        .with_heads(2)
        .with_d_ff(32)
        .with_attention_dropout(0.0)
        .with_hidden_dropout(0.0)
}

#[test]
fn feature_dropping_keeps_between_min5_and_all_in_order() {
    let p = pipeline();
    let w = &p.world.world;
    let mut rng = Rng::seed_from_u64(1);
    let mut dense = Vec::new();
    let mut out: Vec<FeatureSet> = Vec::new();
    for node in 0..w.house(0).len() as u16 {
        dense.clear();
        w.features(
            HanDesc {
                house: 0,
                node,
                kind: DescKind::StateDense,
                extra: 0,
            },
            &mut dense,
        );
        let total = dense.len();
        for _ in 0..20 {
            drop_features(&dense, &mut rng, &mut out);
            assert!(
                out.len() >= total.min(5) && out.len() <= total,
                "{} of {total}",
                out.len()
            );
            // A subsequence of the dense description (order kept).
            let mut it = dense.iter();
            assert!(out.iter().all(|f| it.any(|g| g == f)));
        }
    }
}

#[test]
fn goal_variants_follow_the_appendix() {
    let mut rng = Rng::seed_from_u64(2);
    let far: Vec<GoalVariant> = (0..600).map(|_| goal_variant(4, &mut rng)).collect();
    assert!(
        !far.contains(&GoalVariant::NextAction),
        "the next action is described only next to the goal"
    );
    let dense = far.iter().filter(|&&v| v == GoalVariant::Dense).count();
    assert!(
        (240..360).contains(&dense),
        "dense and sparse alternate uniformly: {dense}/600"
    );
    let near: Vec<GoalVariant> = (0..900).map(|_| goal_variant(1, &mut rng)).collect();
    for v in [
        GoalVariant::Dense,
        GoalVariant::TargetAndRoom,
        GoalVariant::NextAction,
    ] {
        let n = near.iter().filter(|&&x| x == v).count();
        assert!((240..360).contains(&n), "{v:?}: {n}/900, expected a third");
    }
    // "adjacent or equals": start = goal draws the same three variants.
    let at: Vec<GoalVariant> = (0..300).map(|_| goal_variant(0, &mut rng)).collect();
    assert!(at.contains(&GoalVariant::NextAction) && at.contains(&GoalVariant::Dense));
}

#[test]
fn pretraining_goal_descriptions() {
    let p = pipeline();
    let w = &p.world.world;
    let tasks = resolved(&p, Split::Pretrain);
    let mut out = Vec::new();
    // At the goal, the next ground-truth action is the stop.
    let (house, t) = *tasks.iter().find(|(_, t)| t.start == t.goal).unwrap();
    goal_features(w, house, t, GoalVariant::NextAction, &mut out);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].name, hari::han::world::Tokens::ACTION_STOP);
    // The sparse variant is the goal room's name and the target object, as in deployment's
    // default sparse d^g₁.
    let (house, t) = *tasks.iter().find(|(_, t)| t.hops() >= 3).unwrap();
    goal_features(w, house, t, GoalVariant::TargetAndRoom, &mut out);
    let mut deployed = Vec::new();
    w.features(t.to_task(house).goal_desc, &mut deployed);
    assert_eq!(out, deployed);
    assert_eq!(out.len(), 2);
}

#[test]
fn pretraining_events_add_labelled_steps_without_moves() {
    let _g = lock();
    let p = pipeline();
    let w = &p.world.world;
    let device = BackendKind::Ndarray.device();
    let ad = device.clone().autodiff();
    ad.seed(3);
    let assistant = HanAssistant::new(3).unwrap();
    let batch: Vec<_> = resolved(&p, Split::Pretrain)
        .into_iter()
        .filter(|(_, t)| t.hops() >= 3)
        .take(8)
        .collect();
    let moves: usize = batch.iter().map(|(_, t)| usize::from(t.hops()) + 1).sum();
    let run = |event_prob: f64| {
        let model = small_exec(w.tokens.len()).init(&ad);
        let cfg = DaggerConfig::new()
            .with_event_prob(event_prob)
            .with_max_events(3);
        let mut rng = Rng::seed_from_u64(7);
        let (_, s) = dagger_loss(
            &model,
            p.dagger_problem(&cfg, &assistant, &ad),
            &batch,
            1.0,
            &mut rng,
            None,
        );
        s
    };
    // Plain DAgger under π*: every labelled state is a move or the final stop.
    assert_eq!(run(0.0).states, moves);
    // Every step an event until three were spent: three more labelled states per episode, plus
    // one stop per subgoal reached (π* reaches every subgoal, which then pops).
    let s = run(1.0).states;
    assert!(
        (moves + 3 * batch.len()..=moves + 4 * batch.len()).contains(&s),
        "{s} labelled states for {moves} moves"
    );
    assert!(
        s > moves + 3 * batch.len(),
        "some Sub events were drawn and popped"
    );
}

#[test]
fn oracle_labels_are_shortest_path_moves() {
    let p = pipeline();
    let w = &p.world.world;
    for (house, t) in resolved(&p, Split::Pretrain).into_iter().take(50) {
        let h = w.house(house);
        let s = hari::han::world::HanState {
            house,
            node: t.start,
        };
        let k = oracle_index(w, s, t.goal);
        if t.start == t.goal {
            assert_eq!(k, h.neighbours(t.start).len(), "start = goal: stop at once");
            continue;
        }
        let next = h.neighbours(t.start)[k];
        assert_eq!(h.dist(next, t.goal) + 1, h.dist(t.start, t.goal));
        assert_eq!(
            oracle_index(
                w,
                hari::han::world::HanState {
                    house,
                    node: t.goal
                },
                t.goal
            ),
            h.neighbours(t.goal).len(),
            "stop at the goal"
        );
    }
}

#[test]
fn dagger_loss_falls_on_a_fixed_batch() {
    let _g = lock();
    let p = pipeline();
    let w = &p.world.world;
    let device = BackendKind::Ndarray.device();
    let ad = device.clone().autodiff();
    ad.seed(3);
    let mut model = small_exec(w.tokens.len()).init(&ad);
    let mut optim = AdamConfig::new().init();
    let cfg = DaggerConfig::new()
        .with_learning_rate(3e-3)
        .with_max_steps(15);
    let assistant = HanAssistant::new(3).unwrap();
    let batch: Vec<_> = resolved(&p, Split::Pretrain).into_iter().take(8).collect();
    let mut losses = Vec::new();
    for it in 0..100 {
        // β = 1: pure oracle roll-outs, so the batch's states are the same every time (the
        // d^g variants and dropped d^s features vary, as in pre-training).
        let mut rng = Rng::seed_from_u64(7 + it);
        let (grads, _, s) = dagger_grads(
            &model,
            p.dagger_problem(&cfg, &assistant, &ad),
            &batch,
            1.0,
            &mut rng,
        );
        model = optim.step(cfg.learning_rate, model, grads);
        losses.push(s.loss);
    }
    let first = losses[..5].iter().sum::<f32>() / 5.0;
    let last = losses[95..].iter().sum::<f32>() / 5.0;
    assert!(last < 0.5 * first, "DAgger loss {first:.3} → {last:.3}");
    // The fitted π̂ navigates its tasks alone; the untrained one (a random policy) does not.
    ad.seed(3);
    let untrained = small_exec(w.tokens.len()).init(&device);
    let success = |m: hari::model::ExecutionModel| {
        let mut exec = hari::agents::learned::LearnedExec::new(m, device.clone(), 4);
        hari::train::dagger::exec_success(&mut exec, w, &batch, true, 15, 8)
    };
    let (before, after) = (
        success(untrained),
        success(burn::module::Module::valid(&model)),
    );
    eprintln!("success on its tasks: untrained {before:.2}, trained {after:.2}");
    assert!(
        after >= 0.6 && after > before + 0.5,
        "untrained {before:.2} → trained {after:.2}"
    );
}

/// The autodiff device of `kind` seeded with 5, and a small π̂ initialised on it.
fn seeded_exec(p: &Pipeline, kind: BackendKind) -> (burn::tensor::Device, ExecutionModel) {
    let ad = kind.device().autodiff();
    ad.seed(5);
    let model = small_exec(p.world.world.tokens.len()).init(&ad);
    (ad, model)
}

#[test]
fn a_recorded_dagger_iteration_replays_to_the_same_loss() {
    let _g = lock();
    let p = pipeline();
    let (ad, model) = seeded_exec(&p, BackendKind::Ndarray);
    // β = 0.5 and events: episodes end at different steps and goals change mid-rollout, so the
    // replay must follow the rollout's kept rows and goal re-encodings.
    let cfg = DaggerConfig::new().with_max_events(3);
    let batch: Vec<_> = resolved(&p, Split::Pretrain).into_iter().take(12).collect();
    let mut trace = DaggerTrace::default();
    let (loss, stats) = dagger_loss(
        &model,
        p.dagger_problem(&cfg, &HanAssistant::new(3).unwrap(), &ad),
        &batch,
        0.5,
        &mut Rng::seed_from_u64(11),
        Some(&mut trace),
    );
    assert_eq!(trace.states(), stats.states);
    assert!(trace.steps.iter().any(|s| s.keep.len() < s.targets.len()));
    assert!(trace.steps.iter().skip(1).any(|s| s.goal.is_some()));
    let json = serde_json::to_string(&trace).unwrap();
    let back: DaggerTrace = serde_json::from_str(&json).unwrap();
    assert_eq!(back, trace);
    let value = |t: burn::tensor::Tensor<1>| t.into_data().try_to_vec::<f32>().unwrap()[0];
    let (a, b) = (value(loss), value(trace_loss(&model, &back, &ad)));
    assert_eq!(a, b, "rollout loss {a} against replayed {b}");
}

/// Every float parameter's gradient in `grads` (zeros where it has none), in visiting order.
struct Grads<'a>(&'a burn::optim::GradientsParams, Vec<f32>);

impl burn::module::ModuleVisitor for Grads<'_> {
    fn visit_float<const D: usize>(
        &mut self,
        param: &burn::module::Param<burn::tensor::Tensor<D>>,
    ) {
        let n = param.val().shape().num_elements();
        match self.0.get::<D>(param.id) {
            Some(g) => self
                .1
                .extend(g.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()),
            None => self.1.extend(std::iter::repeat_n(0.0, n)),
        }
    }
}

fn grads_of(m: &impl burn::module::Module, g: &burn::optim::GradientsParams) -> Vec<f32> {
    let mut v = Grads(g, Vec::new());
    m.visit(&mut v);
    v.1
}

#[test]
fn sharded_dagger_gradients_are_the_batch_mean_cross_entropy() {
    use burn::optim::GradientsParams;
    use rand::Rng as _;
    let _g = lock();
    let p = pipeline();
    let (ad, model) = seeded_exec(&p, BackendKind::Ndarray);
    let assistant = HanAssistant::new(3).unwrap();
    let cfg = DaggerConfig::new().with_max_events(3);
    let batch: Vec<_> = resolved(&p, Split::Pretrain).into_iter().take(10).collect();
    let two = cfg.clone().with_shards(2);
    let sharded = |seed: u64| {
        dagger_grads(
            &model,
            p.dagger_problem(&two, &assistant, &ad),
            &batch,
            0.5,
            &mut Rng::seed_from_u64(seed),
        )
    };
    // The reference: the two halves rolled out one after the other from the streams the
    // shards draw, their mean cross-entropies weighted by their labelled states in one graph.
    let mut rng = Rng::seed_from_u64(9);
    let mut half = |tasks: &[(u16, &HanTask)]| {
        let mut r = Rng::seed_from_u64(rng.random());
        dagger_loss(
            &model,
            p.dagger_problem(&cfg, &assistant, &ad),
            tasks,
            0.5,
            &mut r,
            None,
        )
    };
    let (l1, s1) = half(&batch[..5]);
    let (l2, s2) = half(&batch[5..]);
    let n = (s1.states + s2.states) as f32;
    let mean = l1.mul_scalar(s1.states as f32 / n) + l2.mul_scalar(s2.states as f32 / n);
    let want = grads_of(
        &model,
        &GradientsParams::from_grads(mean.backward(), &model),
    );
    let (got, loss, stats) = sharded(9);
    let got = grads_of(&model, &got);
    assert_eq!(stats.states, s1.states + s2.states);
    assert_eq!(stats.moves, s1.moves + s2.moves);
    let value = |t: burn::tensor::Tensor<1>| t.into_data().try_to_vec::<f32>().unwrap()[0];
    let want_loss = value(mean);
    assert!((value(loss) - want_loss).abs() < 1e-5 * want_loss.abs().max(1.0));
    assert!((stats.loss - want_loss).abs() < 1e-5 * want_loss.abs().max(1.0));
    let scale = want.iter().fold(0.0f32, |m, x| m.max(x.abs()));
    assert!(scale > 0.0, "the loss has gradients");
    let worst = want
        .iter()
        .zip(&got)
        .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        worst <= 1e-5 * scale,
        "sharded gradients differ from the batch's by {worst} (largest gradient {scale})"
    );
    // Deterministic: the same stream gives the same gradients, bit for bit, whichever thread
    // ran which shard.
    assert!(same(&grads_of(&model, &sharded(9).0), &got));
}

#[test]
fn dagger_ranks_sum_to_the_one_process_shards_bit_for_bit() {
    use hari::train::collective::{Collective, Single, Threads, sum_gradients};
    use hari::train::dagger::rank_grads;
    let _g = lock();
    let p = pipeline();
    let (ad, model) = seeded_exec(&p, BackendKind::Ndarray);
    let plain = BackendKind::Ndarray.device();
    let assistant = HanAssistant::new(3).unwrap();
    let cfg = DaggerConfig::new().with_max_events(3).with_shards(2);
    let batch: Vec<_> = resolved(&p, Split::Pretrain).into_iter().take(10).collect();
    let value = |t: burn::tensor::Tensor<1>| t.into_data().try_to_vec::<f32>().unwrap()[0];
    // Built out here: the ranks' threads share it, not the pipeline.
    let at = p.dagger_problem(&cfg, &assistant, &ad);
    let run = |c: &dyn Collective, m: &ExecutionModel| {
        let mut rng = Rng::seed_from_u64(9);
        let (g, loss, stats) = if c.size() == 1 {
            dagger_grads(m, at, &batch, 0.5, &mut rng)
        } else {
            rank_grads(m, at, &batch, 0.5, &mut rng, c)
        };
        let g = sum_gradients(g, m, &plain, c);
        (grads_of(m, &g), value(loss), stats)
    };
    let (want, want_loss, want_stats) = run(&Single, &model);
    assert!(want.iter().any(|x| *x != 0.0), "the loss has gradients");
    let group = Threads::group(2);
    let ranks: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = group
            .iter()
            .map(|c| {
                let m = model.clone();
                s.spawn(move || run(c, &m))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (r, (got, loss, stats)) in ranks.iter().enumerate() {
        assert!(
            same(got, &want),
            "rank {r}: its summed gradients are not the shards'"
        );
        assert_eq!(loss.to_bits(), want_loss.to_bits(), "rank {r}: loss");
        assert_eq!(
            stats.loss.to_bits(),
            want_stats.loss.to_bits(),
            "rank {r}: stats loss"
        );
        assert_eq!(
            (stats.states, stats.agreed, stats.moves),
            (want_stats.states, want_stats.agreed, want_stats.moves),
            "rank {r}: counts"
        );
    }
}

#[test]
fn sharded_dagger_gradients_do_not_depend_on_the_thread_count() {
    let _g = lock();
    let p = pipeline();
    let (ad, model) = seeded_exec(&p, BackendKind::Flex);
    let assistant = HanAssistant::new(3).unwrap();
    let cfg = DaggerConfig::new().with_max_events(3).with_shards(3);
    let batch: Vec<_> = resolved(&p, Split::Pretrain).into_iter().take(12).collect();
    let at = p.dagger_problem(&cfg, &assistant, &ad);
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let (g, _, s) =
            pool.install(|| dagger_grads(&model, at, &batch, 0.5, &mut Rng::seed_from_u64(4)));
        (grads_of(&model, &g), s.states)
    };
    let (one, states) = on(1);
    assert!(states > batch.len());
    for threads in [2, 3] {
        assert!(same(&on(threads).0, &one), "{threads} threads");
    }
}

/// A2C's shards: the losses of a batch cut into two shards of episodes, each normalised by the
/// whole batch's live (episode, step) pairs, add up to the whole batch's losses (so their summed
/// gradients are the batch's).
#[test]
fn a2c_shard_losses_add_up_to_the_batch_losses() {
    use hari::agents::learned::StepInputs;
    use hari::train::a2c::{ActorCritic, RolloutBuffer, losses};
    use rand::Rng as _;
    let device = BackendKind::Ndarray.device();
    let cfg = hari::model::IntentionModelConfig::new()
        .with_belief_size(6)
        .with_top_k(2)
        .with_hidden(8);
    let width = cfg.feature_size();
    let ac = ActorCritic::fresh(&cfg, 3, &device);
    let mut rng = Rng::seed_from_u64(5);
    let (episodes, steps) = (4, 3);
    // Episode 3 ends after one step, episode 1 after two.
    let alive = |t: usize, i: usize| !(i == 3 && t > 0 || i == 1 && t > 1);
    let step = |t: usize, rng: &mut Rng| StepInputs {
        features: (0..episodes * width).map(|_| rng.random::<f32>()).collect(),
        prev: (0..episodes).map(|_| rng.random_range(0..6)).collect(),
        legal: (0..episodes * 5)
            .map(|k| k % 5 == 3 || rng.random_bool(0.7))
            .collect(),
        action: vec![3; episodes],
        alive: (0..episodes).map(|i| alive(t, i)).collect(),
    };
    let full: Vec<StepInputs> = (0..steps).map(|t| step(t, &mut rng)).collect();
    let cost: Vec<Vec<f32>> = (0..steps)
        .map(|t| {
            (0..episodes)
                .map(|i| if alive(t, i) { rng.random() } else { 0.0 })
                .collect()
        })
        .collect();
    let columns = |from: usize, to: usize| RolloutBuffer {
        steps: full
            .iter()
            .map(|s| StepInputs {
                features: s.features[from * width..to * width].to_vec(),
                prev: s.prev[from..to].to_vec(),
                legal: s.legal[from * 5..to * 5].to_vec(),
                action: s.action[from..to].to_vec(),
                alive: s.alive[from..to].to_vec(),
            })
            .collect(),
        cost_to_go: cost.iter().map(|c| c[from..to].to_vec()).collect(),
        bootstrap: vec![vec![0.0; to - from]; steps],
        n: 0,
    };
    let pairs = (0..steps)
        .flat_map(|t| (0..episodes).map(move |i| (t, i)))
        .filter(|&(t, i)| alive(t, i))
        .count();
    let value = |t: burn::tensor::Tensor<1>| t.into_data().try_to_vec::<f32>().unwrap()[0];
    let of = |b: &RolloutBuffer| {
        let (a, c, e) = losses(&ac, b, width, 0.01, true, pairs, &device);
        [value(a), value(c), value(e)]
    };
    let whole = of(&columns(0, episodes));
    let (left, right) = (of(&columns(0, 2)), of(&columns(2, episodes)));
    for k in 0..3 {
        let sum = left[k] + right[k];
        assert!(
            (sum - whole[k]).abs() <= 1e-5 * whole[k].abs().max(1.0),
            "loss {k}: shards {sum} against the batch's {}",
            whole[k]
        );
    }
    assert!(whole.iter().all(|x| *x != 0.0), "{whole:?}");
}

#[test]
fn cost_to_go_sums_the_remaining_shaped_costs() {
    let (c, boot) = cost_to_go(&[vec![1.0, 2.0, 3.0], vec![0.5]], 3, 0);
    assert_eq!(c[0], vec![6.0, 0.5]);
    assert_eq!(c[1], vec![5.0, 0.0]);
    assert_eq!(c[2], vec![3.0, 0.0]);
    assert!(
        boot.iter().flatten().all(|&b| b == 0.0),
        "Monte-Carlo: no bootstrapping"
    );
}

/// n-step targets: the next n shaped costs, plus V_φ(b̄_{t+n}) where the episode still runs.
#[test]
fn n_step_cost_to_go_cuts_and_marks_bootstrapped_steps() {
    let (c, boot) = cost_to_go(&[vec![1.0, 2.0, 3.0, 4.0], vec![0.5, 0.25]], 4, 2);
    assert_eq!(c[0], vec![3.0, 0.75]);
    assert_eq!(c[1], vec![5.0, 0.25]);
    assert_eq!(c[2], vec![7.0, 0.0]);
    assert_eq!(c[3], vec![4.0, 0.0]);
    assert_eq!(
        boot[0],
        vec![1.0, 0.0],
        "episode 0 runs at t = 2; episode 1 has ended"
    );
    assert_eq!(boot[1], vec![1.0, 0.0]);
    assert_eq!(boot[2], vec![0.0, 0.0], "t + n = 4 is past the end");
}

fn pretrain_spec<'a>(p: &'a Pipeline, stop_after: Option<usize>) -> PretrainSpec<'a> {
    PretrainSpec {
        world: &p.world.world,
        assistant: HanAssistant::new(p.preset.l_max).unwrap(),
        env: p.preset.env.clone(),
        train: resolved(p, Split::Pretrain),
        val: resolved(p, Split::PretrainVal)
            .into_iter()
            .take(20)
            .collect(),
        model: small_exec(p.world.world.tokens.len()).with_hidden_dropout(0.1),
        dagger: DaggerConfig::new()
            .with_iterations(6)
            .with_batch_size(4)
            .with_eval_every(3)
            .with_checkpoint_every(3)
            .with_learning_rate(1e-3),
        seed: 5,
        device: BackendKind::Ndarray.device(),
        top_k: 4,
        quiet: true,
        tui: false,
        stop_after,
        interrupter: None,
        collective: std::sync::Arc::new(hari::train::collective::Single),
    }
}

/// Every float parameter's values, in visiting order.
struct Values(Vec<f32>);

impl burn::module::ModuleVisitor for Values {
    fn visit_float<const D: usize>(
        &mut self,
        param: &burn::module::Param<burn::tensor::Tensor<D>>,
    ) {
        self.0.extend(
            param
                .val()
                .into_data()
                .convert::<f32>()
                .try_to_vec::<f32>()
                .unwrap(),
        );
    }
}

fn params(m: &impl burn::module::Module) -> Vec<f32> {
    let mut v = Values(Vec::new());
    m.visit(&mut v);
    v.0
}

fn same(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn interrupted_pretraining_resumes_to_the_same_model_and_metrics() {
    let _g = lock();
    let p = pipeline();
    let root = tempfile::tempdir().unwrap();
    let cfg = serde_json::json!({"test": "resume"});
    let a = RunDir::open(&root.path().join("a"), "pretrain", "t", cfg.clone()).unwrap();
    let b = RunDir::open(&root.path().join("b"), "pretrain", "t", cfg).unwrap();
    let full = pretrain(&pretrain_spec(&p, None), &a).unwrap();
    let part = pretrain(&pretrain_spec(&p, Some(3)), &b).unwrap();
    assert_eq!(b.progress().unwrap().iteration, 3);
    assert!(!b.progress().unwrap().done);
    assert!(!same(&params(&part), &params(&full)), "stopped halfway");
    let resumed = pretrain(&pretrain_spec(&p, None), &b).unwrap();
    assert!(b.progress().unwrap().done);
    let ma = std::fs::read_to_string(a.file("metrics.csv")).unwrap();
    let mb = std::fs::read_to_string(b.file("metrics.csv")).unwrap();
    assert_eq!(ma, mb, "same per-iteration metrics");
    assert!(
        same(&params(&resumed), &params(&full)),
        "same final parameters"
    );
    // A finished stage is loaded, not retrained.
    let again = pretrain(&pretrain_spec(&p, None), &b).unwrap();
    assert!(same(&params(&again), &params(&full)));
}

/// The tiny pipeline in `runs` with a 16-wide π̂ trained for `iterations` updates of 4
/// episodes, β decaying over `beta_iterations` (0: half the iterations), validating and
/// checkpointing every 3.
fn short_pi(runs: &std::path::Path, iterations: usize, beta_iterations: usize) -> Pipeline {
    let mut p = pipeline();
    p.runs = runs.to_path_buf();
    p.preset.exec_model = small_exec(0);
    p.preset.dagger = DaggerConfig::new()
        .with_iterations(iterations)
        .with_beta_iterations(beta_iterations)
        .with_batch_size(4)
        .with_eval_every(3)
        .with_eval_tasks(10)
        .with_checkpoint_every(3)
        .with_learning_rate(1e-3);
    p
}

#[test]
fn a_longer_pi_continues_a_shorter_one_and_takes_the_updates_of_a_run_from_scratch() {
    use hari::train::dagger::continues;
    let _g = lock();
    let root = tempfile::tempdir().unwrap();
    let (scratch, chain) = (root.path().join("scratch"), root.path().join("chain"));
    let from_scratch = short_pi(&scratch, 9, 4);
    let full = from_scratch.pretrained().unwrap();
    let full_rows =
        std::fs::read_to_string(from_scratch.pretrain_dir().unwrap().file("metrics.csv")).unwrap();

    // The shorter run, its first row marked so that a copy of it can be told from a retrain.
    let short = short_pi(&chain, 6, 4);
    short.pretrained().unwrap();
    let short_dir = short.pretrain_dir().unwrap();
    let rows = std::fs::read_to_string(short_dir.file("metrics.csv")).unwrap();
    let marked = rows.replacen("\n1,", "\n1,9.99999,", 1);
    assert_ne!(marked, rows);
    std::fs::write(short_dir.file("metrics.csv"), &marked).unwrap();

    let long = short_pi(&chain, 9, 4);
    let long_dir = long.pretrain_dir().unwrap();
    assert!(continues(&short_dir.config, &long_dir.config));
    let resumed = long.pretrained().unwrap();
    let long_rows = std::fs::read_to_string(long_dir.file("metrics.csv")).unwrap();
    assert!(
        long_rows.contains("\n1,9.99999,"),
        "continued from the shorter run"
    );
    assert_eq!(
        long_rows.replacen("\n1,9.99999,", "\n1,", 1),
        full_rows,
        "then the rows of a run from scratch"
    );
    assert!(
        same(&params(&resumed), &params(&full)),
        "and its parameters"
    );

    // Another β schedule is another run from its first update: trained from scratch.
    let other = short_pi(&chain, 9, 0);
    assert!(!continues(
        &short_dir.config,
        &other.pretrain_dir().unwrap().config
    ));
    other.pretrained().unwrap();
    let other_rows =
        std::fs::read_to_string(other.pretrain_dir().unwrap().file("metrics.csv")).unwrap();
    assert!(!other_rows.contains("9.99999"));
    // Nor does a longer run continue from any other difference, or a run continue itself.
    let mut seed = long_dir.config.clone();
    seed["seed"] = serde_json::json!(2);
    assert!(!continues(&short_dir.config, &seed));
    assert!(!continues(&long_dir.config, &short_dir.config));
    assert!(!continues(&long_dir.config, &long_dir.config));
}

/// An interrupter already stopped when a launch starts: the stage checkpoints after its first
/// iteration and stops.
fn stopped() -> Option<burn::train::Interrupter> {
    let i = burn::train::Interrupter::new();
    i.stop(Some("test"));
    Some(i)
}

#[test]
fn pretraining_stopped_by_the_interrupter_at_every_iteration_resumes_identically() {
    let _g = lock();
    let p = pipeline();
    let root = tempfile::tempdir().unwrap();
    let cfg = serde_json::json!({"test": "interrupter"});
    let a = RunDir::open(&root.path().join("a"), "pretrain", "t", cfg.clone()).unwrap();
    let b = RunDir::open(&root.path().join("b"), "pretrain", "t", cfg).unwrap();
    let full = pretrain(&pretrain_spec(&p, None), &a).unwrap();
    let mut launches = 0;
    let resumed = loop {
        launches += 1;
        let spec = PretrainSpec {
            interrupter: stopped(),
            ..pretrain_spec(&p, None)
        };
        match pretrain(&spec, &b) {
            Ok(m) => break m,
            Err(e) => {
                assert!(e.to_string().contains("interrupted after iteration"), "{e}");
                assert_eq!(b.progress().unwrap().iteration, launches);
            }
        }
    };
    assert_eq!(
        launches, 7,
        "one iteration per launch, then one that finishes"
    );
    let ma = std::fs::read_to_string(a.file("metrics.csv")).unwrap();
    let mb = std::fs::read_to_string(b.file("metrics.csv")).unwrap();
    assert_eq!(ma, mb, "same per-iteration metrics");
    assert!(same(&params(&resumed), &params(&full)), "same parameters");
    let kept: Vec<_> = std::fs::read_dir(b.file("checkpoint")).unwrap().collect();
    assert_eq!(
        kept.len(),
        6,
        "burn-train keeps the last two checkpoints (3 files each)"
    );
}

/// ψθ's training for the A2C tests, in one process: ψθ on π̂'s 16-wide belief (top 4), 2 + 4
/// iterations of `batch` episodes, a checkpoint and a validation on 10 UnseenEnv tasks every 2.
fn a2c_test_spec<'a>(p: &'a Pipeline, v: &Variant, batch: usize) -> TrainSpec<'a> {
    let mut intent = p.preset.intent_model.clone();
    intent.belief_size = 16;
    intent.top_k = 4;
    TrainSpec {
        world: &p.world.world,
        assistant: hari::han::assistant::HanAssistant::new(3).unwrap(),
        env: v.env(&p.preset),
        train: p.tasks(Split::Train).unwrap(),
        val: vec![(
            Split::ValUnseenEnv,
            p.tasks(Split::ValUnseenEnv)
                .unwrap()
                .into_iter()
                .take(10)
                .collect(),
        )],
        model: intent,
        a2c: hari::train::a2c::A2cConfig::new()
            .with_critic_pretrain_iterations(2)
            .with_iterations(4)
            .with_batch_size(batch)
            .with_learning_rate(1e-3)
            .with_eval_every(2)
            .with_eval_tasks(10)
            .with_checkpoint_every(2),
        skyline: false,
        seed: 9,
        device: BackendKind::Ndarray.device(),
        quiet: true,
        tui: false,
        stop_after: None,
        interrupter: None,
        collective: std::sync::Arc::new(hari::train::collective::Single),
    }
}

/// π̂ pre-trained from scratch under `root` (the A2C tests' own, so they share no stage).
fn pretrained_in(p: &Pipeline, root: &std::path::Path) -> ExecutionModel {
    let dir = RunDir::open(root, "pretrain", "t", serde_json::json!(1)).unwrap();
    pretrain(&pretrain_spec(p, None), &dir).unwrap()
}

/// The frozen π̂ `model` (16 wide) as A2C rolls out with it, on the plain ndarray device.
fn frozen(model: &ExecutionModel) -> Exec {
    Exec::new(
        hari::agents::learned::LearnedExec::new(model.clone(), BackendKind::Ndarray.device(), 4),
        false,
    )
}

#[test]
fn interrupted_a2c_resumes_to_the_same_metrics() {
    let _g = lock();
    let p = pipeline();
    let root = tempfile::tempdir().unwrap();
    let exec_model = pretrained_in(&p, root.path());
    let v = Variant::of(&p.preset);
    let spec = |stop_after| TrainSpec {
        stop_after,
        ..a2c_test_spec(&p, &v, 4)
    };
    let exec = || frozen(&exec_model);
    let a = RunDir::open(&root.path().join("a"), "train", "t", serde_json::json!(2)).unwrap();
    let b = RunDir::open(&root.path().join("b"), "train", "t", serde_json::json!(2)).unwrap();
    let full = train(&spec(None), &exec, &a).unwrap();
    train(&spec(Some(3)), &exec, &b).unwrap();
    assert_eq!(b.progress().unwrap().iteration, 3);
    let resumed = train(&spec(None), &exec, &b).unwrap();
    let ma = std::fs::read_to_string(a.file("metrics.csv")).unwrap();
    let mb = std::fs::read_to_string(b.file("metrics.csv")).unwrap();
    assert_eq!(ma, mb, "same per-iteration metrics");
    assert_eq!(ma.lines().count(), 7, "header + 6 iterations");
    assert!(same(&params(&resumed), &params(&full)));
    // Stopped by the interrupter after every iteration (critic pre-training and joint phase,
    // one launch each), resumed each time: the same metrics and ψθ.
    let c = RunDir::open(&root.path().join("c"), "train", "t", serde_json::json!(2)).unwrap();
    let mut launches = 0;
    let stepped = loop {
        launches += 1;
        let s = TrainSpec {
            interrupter: stopped(),
            ..spec(None)
        };
        match train(&s, &exec, &c) {
            Ok(actor) => break actor,
            Err(e) => assert_eq!(c.progress().unwrap().iteration, launches, "{e}"),
        }
    };
    assert_eq!(launches, 7);
    let mc = std::fs::read_to_string(c.file("metrics.csv")).unwrap();
    assert_eq!(ma, mc, "same per-iteration metrics");
    assert!(same(&params(&stepped), &params(&full)));
}

/// Data-parallel A2C: with `a2c.shards = 2`, one process (both shards side by side) and two
/// ranks of a thread collective (one shard each, rank 0 writing the run directory) take the same
/// updates, bit for bit; and two shards are another sample than one (their own streams).
#[test]
fn a2c_ranks_equal_the_one_process_shards_bit_for_bit() {
    use hari::train::collective::{Collective, Single, Threads};
    let _g = lock();
    let p = pipeline();
    let root = tempfile::tempdir().unwrap();
    let exec_model = pretrained_in(&p, root.path());
    let v = Variant::of(&p.preset);
    let spec = |shards: usize, collective: std::sync::Arc<dyn Collective>| {
        let mut s = a2c_test_spec(&p, &v, 5);
        s.a2c.shards = shards;
        s.collective = collective;
        s
    };
    let exec = || frozen(&exec_model);
    let dir = |name: &str| {
        RunDir::open(&root.path().join(name), "train", "t", serde_json::json!(2)).unwrap()
    };
    let metrics = |d: &RunDir| std::fs::read_to_string(d.file("metrics.csv")).unwrap();
    let (one, two) = (dir("one"), dir("two"));
    let whole = train(&spec(1, std::sync::Arc::new(Single)), &exec, &one).unwrap();
    let sharded = train(&spec(2, std::sync::Arc::new(Single)), &exec, &two).unwrap();
    assert_eq!(metrics(&two).lines().count(), 7, "header + 6 iterations");
    assert_ne!(
        metrics(&one),
        metrics(&two),
        "two shards draw from streams of their own"
    );
    assert!(!same(&params(&whole), &params(&sharded)));
    let ranks_dir = dir("ranks");
    // Built out here: the ranks' threads share the specs, not the pipeline.
    let specs: Vec<TrainSpec> = Threads::group(2)
        .into_iter()
        .map(|c| spec(2, std::sync::Arc::new(c)))
        .collect();
    let actors: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = specs
            .iter()
            .map(|rank| {
                let (d, exec_model) = (&ranks_dir, &exec_model);
                s.spawn(move || train(rank, &|| frozen(exec_model), d).unwrap())
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(metrics(&ranks_dir), metrics(&two), "the ranks' metrics");
    for (r, actor) in actors.iter().enumerate() {
        assert!(
            same(&params(actor), &params(&sharded)),
            "rank {r}: its ψθ is not the one process's"
        );
    }
    // One rank per shard: three ranks for two shards are refused.
    let three = Threads::group(3).into_iter().next().unwrap();
    let e = train(&spec(2, std::sync::Arc::new(three)), &exec, &dir("three")).unwrap_err();
    assert!(
        e.to_string()
            .contains("3 ranks with a2c.shards = 2: data-parallel A2C runs one shard per rank"),
        "{e}"
    );
}

/// A problem where one request clearly pays: with the skyline π̂ (subgoals executed perfectly)
/// on top of an untrained π̂, `Sub` is the only way to reach the goal. A2C must learn to lower
/// the episode cost, and does so by asking for subgoals.
#[test]
fn a2c_learns_to_request_subgoals_when_they_pay() {
    let _g = lock();
    let p = pipeline();
    let device = BackendKind::Ndarray.device();
    device.clone().autodiff().seed(11);
    let exec_model = burn::module::Module::valid(
        &small_exec(p.world.world.tokens.len()).init(&device.clone().autodiff()),
    );
    let v = Variant {
        skyline: true,
        ..Variant::of(&p.preset)
    };
    let mut intent = p.preset.intent_model.clone();
    intent.belief_size = 16;
    intent.top_k = 4;
    let spec = TrainSpec {
        world: &p.world.world,
        assistant: hari::han::assistant::HanAssistant::new(3).unwrap(),
        env: v.env(&p.preset),
        train: p.tasks(Split::Train).unwrap(),
        val: Vec::new(),
        model: intent,
        a2c: hari::train::a2c::A2cConfig::new()
            .with_critic_pretrain_iterations(10)
            .with_iterations(120)
            .with_batch_size(16)
            .with_learning_rate(3e-3)
            .with_eval_every(1000)
            .with_checkpoint_every(1000),
        skyline: true,
        seed: 4,
        device: device.clone(),
        quiet: true,
        tui: false,
        stop_after: None,
        interrupter: None,
        collective: std::sync::Arc::new(hari::train::collective::Single),
    };
    let root = tempfile::tempdir().unwrap();
    let dir = RunDir::open(root.path(), "train", "t", serde_json::json!(3)).unwrap();
    let exec = || {
        Exec::new(
            hari::agents::learned::LearnedExec::new(exec_model.clone(), device.clone(), 4),
            true,
        )
    };
    train(&spec, &exec, &dir).unwrap();
    let text = std::fs::read_to_string(dir.file("metrics.csv")).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').filter_map(|x| x.parse().ok()).collect())
        .collect();
    // Columns (numeric ones): iteration, actor_loss, critic_loss, entropy, cost, shaped_cost, success, cur, goal, sub, do, done.
    let mean = |r: &[Vec<f64>], k: usize| r.iter().map(|x| x[k]).sum::<f64>() / r.len() as f64;
    let (early, late) = (&rows[10..30], &rows[rows.len() - 20..]);
    let (c0, c1) = (mean(early, 4), mean(late, 4));
    let (s0, s1) = (mean(early, 9), mean(late, 9));
    eprintln!("cost {c0:.3} → {c1:.3}, Sub {s0:.2} → {s1:.2}");
    assert!(c1 < 0.8 * c0, "mean episode cost {c0:.3} → {c1:.3}");
    assert!(s1 > s0, "Sub requests per episode {s0:.2} → {s1:.2}");
}

/// An untrained hidden-16 π̂ as a frozen executor with top-4 p_t summaries (take LOCK first).
fn untrained_exec(p: &Pipeline) -> hari::agents::learned::LearnedExec {
    let device = BackendKind::Ndarray.device();
    device.clone().autodiff().seed(12);
    let model = burn::module::Module::valid(
        &small_exec(p.world.world.tokens.len()).init(&device.clone().autodiff()),
    );
    hari::agents::learned::LearnedExec::new(model, device, 4)
}

/// π̂'s input at a task's first step (episode 0, main goal on top, its request's d^g), seeing
/// the start as `desc`; tests change the fields they vary.
fn first_input(
    task: &hari::framework::Task<hari::han::world::World>,
    desc: HanDesc,
) -> hari::framework::ExecInput<hari::han::world::World> {
    hari::framework::ExecInput {
        episode: 0,
        state_desc: desc,
        goal_desc: task.goal_desc,
        state: task.start,
        goal: task.goal,
        goal_changed: true,
        depth: 1,
        replaces_last: false,
    }
}

/// A step that replaces the last one (`belief_advances = new_state` after Goal, Sub or a pop)
/// starts from the belief the last step started from: π̂'s b^s after (d^s, d^g₁) then a
/// replacing (d^s, d^g₂) equals one step of (d^s, d^g₂) from the initial belief, bit for bit,
/// while the default reading stacks a second step.
#[test]
fn a_replacing_step_recomputes_the_belief_from_the_last_steps_start() {
    use hari::agents::learned::features_of;
    use hari::framework::{ExecInput, ExecView, ExecutionEnv, ExecutionPolicy};
    let _g = lock();
    let p = pipeline();
    let w = &p.world.world;
    let hidden = 16;
    let task = p.tasks(Split::Train).unwrap()[0].clone();
    let mut rng = Rng::seed_from_u64(1);
    let desc = w.perceive(task.start, &mut rng);
    let dense_goal = HanDesc {
        kind: DescKind::GoalDense,
        ..task.goal_desc
    };
    let input = |goal_desc, replaces_last| ExecInput {
        goal_desc,
        replaces_last,
        ..first_input(&task, desc)
    };
    let belief = |exec: &hari::agents::learned::LearnedExec| {
        let f = features_of(&exec.features);
        f.rows[..hidden].to_vec()
    };
    let mut out = [ExecView::default()];
    let mut one = untrained_exec(&p);
    one.reset(1);
    one.step(w, &[input(dense_goal, false)], &mut rng, &mut out);
    let fresh = belief(&one);
    let mut two = untrained_exec(&p);
    two.reset(1);
    two.step(w, &[input(task.goal_desc, false)], &mut rng, &mut out);
    let first = belief(&two);
    two.step(w, &[input(dense_goal, true)], &mut rng, &mut out);
    assert_eq!(belief(&two), fresh, "the replacing step starts from b^s_0");
    two.step(w, &[input(dense_goal, true)], &mut rng, &mut out);
    assert_eq!(belief(&two), fresh, "and so does a second one in a row");
    let mut stacked = untrained_exec(&p);
    stacked.reset(1);
    stacked.step(w, &[input(task.goal_desc, false)], &mut rng, &mut out);
    assert_eq!(belief(&stacked), first);
    stacked.step(w, &[input(dense_goal, false)], &mut rng, &mut out);
    assert_ne!(belief(&stacked), fresh, "the default stacks a second step");
}

/// The skyline's executor is perfect on subgoals, and ψθ must see it so: while a subgoal is on
/// top, the view moves along the shortest path and offers no move at the subgoal (only a_done),
/// and the p_t part of ψθ's input is that certain executor's one-hot (p(a_done) = 1 exactly at
/// the subgoal); rows of the main goal keep π̂'s own outputs.
#[test]
fn skyline_executor_is_certain_and_psi_sees_it() {
    use hari::agents::learned::{SkylineExec, feature_width};
    use hari::framework::{ExecInput, ExecView, ExecutionEnv, ExecutionPolicy};
    let _g = lock();
    let p = pipeline();
    let w = &p.world.world;
    let hidden = 16;
    let mut sky = SkylineExec::learned(untrained_exec(&p));
    let feats = sky.inner.features.clone();
    let task = p.tasks(Split::Train).unwrap()[0].clone();
    let mut rng = Rng::seed_from_u64(1);
    let house = w.house(task.start.house);
    let next = house.next_hop(task.start.node, task.goal.node);
    let desc = w.perceive(task.start, &mut rng);
    let input = |episode, goal, depth| ExecInput {
        episode,
        goal,
        depth,
        ..first_input(&task, desc)
    };
    // Episode 0 follows a subgoal elsewhere, 1 stands on its subgoal, 2 follows the main goal.
    let inputs = [
        input(0, task.goal, 2),
        input(1, task.start, 2),
        input(2, task.goal, 1),
    ];
    sky.reset(3);
    let mut out = [ExecView::default(); 3];
    sky.step(w, &inputs, &mut rng, &mut out);
    assert_eq!(out[0].best_move, Some(next));
    assert!(!out[0].wants_stop && out[0].top_prob == 1.0 && out[0].entropy == 0.0);
    assert_eq!(
        out[1].best_move, None,
        "at the subgoal the perfect executor only stops"
    );
    assert!(out[1].wants_stop && out[1].stop_prob == 1.0);
    assert!(out[0].stop_prob == 0.0);
    assert!(out[2].top_prob < 1.0, "the main goal is π̂'s own");
    let f = hari::agents::learned::features_of(&feats);
    let width = feature_width(hidden, 4);
    assert_eq!(f.width, width);
    let summary = |e: usize| f.rows[e * width + hidden..(e + 1) * width].to_vec();
    assert_eq!(summary(0), vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(summary(1), vec![1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let s2 = summary(2);
    assert!(s2[0] < 1.0 && s2[4] > 0.0, "π̂'s top-k and entropy: {s2:?}");
    assert!(s2[5] > 0.0 && s2[5] < 1.0, "π̂'s p(a_done): {s2:?}");
}

/// The optional stack context ψθ reads after π̂'s outputs: |G_t| − 1 and the kind of the top
/// goal's d^g; the skyline's certain p_t summary leaves it alone.
#[test]
fn stack_context_follows_the_goal_stack() {
    use hari::agents::learned::{STACK_CONTEXT, SkylineExec, feature_width};
    use hari::framework::{ExecInput, ExecView, ExecutionEnv, ExecutionPolicy};
    let _g = lock();
    let p = pipeline();
    let w = &p.world.world;
    let hidden = 16;
    let mut sky = SkylineExec::learned(untrained_exec(&p).with_stack_context(true));
    let feats = sky.inner.features.clone();
    let task = p.tasks(Split::Train).unwrap()[0].clone();
    let mut rng = Rng::seed_from_u64(1);
    let desc = w.perceive(task.start, &mut rng);
    let next = w
        .house(task.start.house)
        .next_hop(task.start.node, task.goal.node);
    let goal_desc = |kind, extra| HanDesc {
        kind,
        extra,
        ..task.goal_desc
    };
    let input = |episode, goal_desc, depth| ExecInput {
        episode,
        goal_desc,
        depth,
        ..first_input(&task, desc)
    };
    // The request's sparse d^g on the main goal; a dense d^g (Goal answered); a next action
    // on a subgoal (Sub answered next to it).
    let inputs = [
        input(0, task.goal_desc, 1),
        input(1, goal_desc(DescKind::GoalDense, 0), 1),
        input(2, goal_desc(DescKind::NextAction, u32::from(next)), 2),
    ];
    sky.reset(3);
    let mut out = [ExecView::default(); 3];
    sky.step(w, &inputs, &mut rng, &mut out);
    let f = hari::agents::learned::features_of(&feats);
    let width = feature_width(hidden, 4) + STACK_CONTEXT;
    assert_eq!(f.width, width);
    let context = |e: usize| f.rows[(e + 1) * width - STACK_CONTEXT..(e + 1) * width].to_vec();
    assert_eq!(context(0), vec![0.0, 1.0, 0.0, 0.0]);
    assert_eq!(context(1), vec![0.0, 0.0, 1.0, 0.0]);
    assert_eq!(context(2), vec![1.0, 0.0, 0.0, 1.0]);
    // The skyline's one-hot p_t summary sits before the context.
    let summary = f.rows[2 * width + hidden..3 * width - STACK_CONTEXT].to_vec();
    assert_eq!(summary, vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    // ψθ's input width follows the option.
    let mut cfg = p.preset.intent_model.clone();
    cfg.belief_size = hidden;
    cfg.top_k = 4;
    cfg.stack_context = true;
    assert_eq!(cfg.feature_size(), width);
}

/// Committed stages: a finished stage exported to a stages folder fills an empty run folder of
/// the same name (so a fresh clone re-evaluates instead of retraining); an unfinished one
/// never does; `reuse_only` refuses to train what neither holds.
#[test]
fn finished_stages_travel_and_reuse_only_refuses_to_train() {
    use hari::train::run::Progress;
    let root = tempfile::tempdir().unwrap();
    let cfg = serde_json::json!({"stage": "x"});
    let a = RunDir::open(&root.path().join("a"), "train", "t", cfg.clone()).unwrap();
    std::fs::write(a.file("actor.bpk"), b"weights").unwrap();
    std::fs::create_dir_all(a.file("checkpoint")).unwrap();
    std::fs::write(a.file("checkpoint/model-1.bpk"), b"not exported").unwrap();
    std::fs::write(a.file("metrics.csv"), b"iteration\n1\n").unwrap();
    let stages = root.path().join("stages");
    let b = RunDir::open(&root.path().join("b"), "train", "t", cfg).unwrap();
    a.set_progress(&Progress {
        iteration: 1,
        done: false,
        checkpoint: None,
    })
    .unwrap();
    a.export_to(&stages).unwrap();
    assert!(
        !b.seed_from(&stages).unwrap(),
        "an unfinished stage is not reused"
    );
    a.set_progress(&Progress {
        iteration: 1,
        done: true,
        checkpoint: None,
    })
    .unwrap();
    a.export_to(&stages).unwrap();
    let name = a.path.file_name().unwrap();
    assert!(!stages.join(name).join("checkpoint").exists());
    assert!(b.seed_from(&stages).unwrap());
    assert!(b.progress().unwrap().done);
    assert_eq!(std::fs::read(b.file("actor.bpk")).unwrap(), b"weights");
    assert!(
        !b.seed_from(&stages).unwrap(),
        "a finished run folder is left alone"
    );

    let mut p = pipeline();
    p.runs = root.path().join("empty");
    p.reuse_only = true;
    let e = p.pretrained().unwrap_err().to_string();
    assert!(e.contains("--reuse-only") && e.contains("pretrain"), "{e}");
}

/// `hari experiment ARGS --runs RUNS --out OUT`, which must succeed; returns its stderr.
fn experiment(args: &[&str], runs: &std::path::Path, out: &std::path::Path) -> String {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_hari"))
        .arg("experiment")
        .args(args)
        .arg("--runs")
        .arg(runs)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{args:?}: {err}");
    err
}

fn read(p: &std::path::Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The evaluation gives the same tables on one evaluator, run after run (a one-thread pool),
/// as on two side by side, each with its own π̂ encodings (`Evaluator::par_map`): Table 1 with
/// its tunings of the random baseline and the uncertainty thresholds, and Figure 2.
#[test]
fn evaluation_side_by_side_gives_the_tables_of_one_evaluator() {
    let root = tempfile::tempdir().unwrap();
    let runs = root.path().join("runs");
    let main = ["main", "--preset", "tiny", "--quiet", "--jobs", "1"];
    let (one, two) = (root.path().join("one"), root.path().join("two"));
    experiment(
        &[&main[..], &["--threads", "1", "--retrain"]].concat(),
        &runs,
        &one,
    );
    experiment(
        &[&main[..], &["--threads", "2", "--reuse-only"]].concat(),
        &runs,
        &two,
    );
    for f in [
        "table1_test_long.csv",
        "table1_config.txt",
        "figure2a_actions_per_split.csv",
        "figure2b_actions_over_time.csv",
    ] {
        let at = |dir: &std::path::Path| read(&dir.join("tiny").join(f));
        assert_eq!(at(&one), at(&two), "{f}");
    }
    let config = String::from_utf8(read(&one.join("tiny/table1_config.txt"))).unwrap();
    assert!(config.contains("# random_matched: target"), "{config}");
}

/// The experiments of one command evaluate a run once (`Pipeline::memo`): the time-limit sweep's
/// H = 30 point is Table 1's ψθ on the validation splits, which Table 1 ran (with its steps, for
/// Figure 2b) before it. The sweep then writes what it writes when it runs alone.
#[test]
fn experiments_of_one_command_reuse_the_runs_before_them_with_the_same_tables() {
    let root = tempfile::tempdir().unwrap();
    let runs = root.path().join("runs");
    let (both, alone) = (root.path().join("both"), root.path().join("alone"));
    let tiny = ["--preset", "tiny", "--jobs", "1"];
    let log = experiment(
        &[&["main", "horizon", "--retrain"][..], &tiny[..]].concat(),
        &runs,
        &both,
    );
    let reused: usize = log
        .lines()
        .find_map(|l| {
            l.strip_suffix(" evaluation runs were reused from the experiments before them")
        })
        .unwrap_or_else(|| panic!("no reuse reported: {log}"))
        .parse()
        .unwrap();
    assert_eq!(
        reused, 3,
        "the H = 30 point on the three validation splits: {log}"
    );
    let log = experiment(
        &[&["horizon", "--reuse-only"][..], &tiny[..]].concat(),
        &runs,
        &alone,
    );
    assert!(!log.contains("were reused"), "{log}");
    for f in ["figure3_horizon.csv", "figure3_horizon_config.txt"] {
        let at = |dir: &std::path::Path| read(&dir.join("tiny").join(f));
        assert_eq!(at(&both), at(&alone), "{f}");
    }
}

/// `hari experiment --jobs 2` trains an experiment's ψθ stages in child processes side by side
/// and gives the same stages and tables as `--jobs 1` (one after another, in one process).
#[test]
fn experiment_jobs_train_the_same_stages_side_by_side() {
    let root = tempfile::tempdir().unwrap();
    let run = |jobs: &str| {
        let (runs, out) = (
            root.path().join(format!("runs{jobs}")),
            root.path().join(format!("out{jobs}")),
        );
        let args = ["stack", "--preset", "tiny", "--retrain", "--jobs", jobs];
        let err = experiment(&args, &runs, &out);
        (out.join("tiny"), err)
    };
    let (one, _) = run("1");
    let (two, log) = run("2");
    // L = 1, 2, 3, each with ψθ seeds 1–3 (Table 2 over seeds).
    assert!(
        log.contains("training 9 ψθ stages, 2 side by side"),
        "{log}"
    );
    for f in [
        "table2_val_stack_size.csv",
        "table2_val_stack_size_long.csv",
        "table2_val_stack_size_seeds.csv",
    ] {
        assert_eq!(read(&one.join(f)), read(&two.join(f)), "{f}");
    }
    let stages: Vec<_> = std::fs::read_dir(one.join("stages"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(stages.len(), 10, "π̂ and nine ψθ: {stages:?}");
    for s in stages {
        let m = std::path::Path::new(&s).join("metrics.csv");
        assert_eq!(
            read(&one.join("stages").join(&m)),
            read(&two.join("stages").join(&m)),
            "{}",
            m.display()
        );
    }
}

#[test]
fn a_psi_seed_names_its_own_stage_and_the_preset_seed_names_the_default_one() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = pipeline();
    p.runs = dir.path().to_path_buf();
    let base = Variant::of(&p.preset);
    let same = Variant {
        psi_seed: Some(p.preset.seed),
        ..base.clone()
    };
    let other = Variant {
        psi_seed: Some(p.preset.seed + 1),
        ..base.clone()
    };
    let path = |v: &Variant| p.train_dir(v).unwrap().path;
    assert_eq!(path(&base), path(&same));
    assert_ne!(path(&base), path(&other));
    // Only ψθ's stage moves: π̂ (and the world, datasets, evaluation) keep the preset's seed.
    assert_eq!(other.train_seed(&p.preset), p.preset.seed + 1);
    assert!(
        hari::experiment::variant_name(&other).ends_with(&format!("ψθ seed {}", p.preset.seed + 1))
    );
}

/// π̂'s Sub events read l_max and the subgoal budget factor, so a preset that changes either
/// names another π̂ stage; with the values every committed π̂ was trained with, or with the
/// events off, the name is the one it always had.
#[test]
fn the_subgoal_events_settings_name_their_own_pi_stage() {
    let dir = tempfile::tempdir().unwrap();
    let named = |edit: &dyn Fn(&mut Preset)| {
        let mut preset = Preset::load("tiny").unwrap();
        edit(&mut preset);
        let mut p = Pipeline::new(
            preset,
            &WorldSource::Procedural,
            dir.path().to_path_buf(),
            BackendKind::Ndarray,
            true,
        )
        .unwrap();
        p.runs = dir.path().to_path_buf();
        p.pretrain_dir().unwrap().path
    };
    let base = named(&|_| {});
    assert_eq!(named(&|p| p.l_max = hari::config::L_MAX), base);
    let l_max = named(&|p| p.l_max = 4);
    let factor = named(&|p| p.env.subgoal_budget_factor = 2.0);
    assert_ne!(l_max, base);
    assert_ne!(factor, base);
    assert_ne!(l_max, factor);
    // Without events π̂ never asks the assistant for a subgoal.
    let quiet = |p: &mut Preset| p.dagger.event_prob = 0.0;
    assert_ne!(named(&quiet), base);
    assert_eq!(
        named(&|p| {
            quiet(p);
            p.l_max = 4;
        }),
        named(&quiet)
    );
}

/// `hari eval --probe-belief`'s recorder: one sample per π̂ step of every episode (tasks indexed
/// across the evaluation's chunks), each with the state π̂ read and the b^s it shares with ψθ,
/// and the episodes unchanged by recording.
#[test]
fn the_belief_recorder_records_every_step_without_changing_the_episodes() {
    use hari::agents::rules::{RuleAgent, RuleKind};
    use hari::eval::run_agent;
    use hari::probe::{BeliefRecorder, ProbeInput, ProbeTarget, probes};
    let _g = lock();
    let p = pipeline();
    let world = &p.world.world;
    let assistant = HanAssistant::new(p.preset.l_max).unwrap();
    let tasks = p
        .dataset(Split::ValUnseenStr)
        .framework_tasks(world)
        .unwrap();
    let run = |exec: &mut dyn hari::framework::ExecutionPolicy<hari::han::world::World>| {
        let mut rng = Rng::seed_from_u64(5);
        run_agent(
            world,
            &assistant,
            &p.preset.env,
            &tasks,
            exec,
            &mut RuleAgent {
                kind: RuleKind::NoAssistance,
            },
            &mut rng,
            7, // several chunks
            true,
        )
    };
    let plain = run(&mut untrained_exec(&p));
    let mut exec = untrained_exec(&p);
    let features = exec.features.clone();
    let mut recorder = BeliefRecorder::new(&mut exec, Some(features));
    let recorded = run(&mut recorder);
    // (EpisodeResult<World> is PartialEq only where World is.)
    assert_eq!(
        format!("{recorded:?}"),
        format!("{plain:?}"),
        "recording changed the episodes"
    );
    let steps: usize = plain.iter().map(|r| r.steps.len()).sum();
    assert_eq!(recorder.samples.len(), steps);
    for (i, r) in plain.iter().enumerate() {
        let mine: Vec<_> = recorder.samples.iter().filter(|s| s.task == i).collect();
        assert_eq!(mine.len(), r.steps.len(), "task {i}");
        for (s, st) in mine.iter().zip(&r.steps) {
            assert_eq!((s.house, s.node), (st.state.house, st.state.node));
            assert_eq!(s.belief.len(), 16);
            assert!(!s.names.is_empty());
        }
    }
    let found = probes(world, &recorder.samples);
    assert_eq!(found.len(), 4);
    let names_room = found
        .iter()
        .find(|r| r.target == ProbeTarget::Room && r.input == ProbeInput::Description)
        .unwrap();
    assert!((0.0..=1.0).contains(&names_room.accuracy));
    assert!(names_room.classes >= 2);
}

/// `dagger.room_loss_weight` (not the paper's): the step's loss gains w × a cross-entropy of the
/// room the agent stands in, read from b^s; training on it teaches the belief its room.
#[test]
fn the_room_loss_adds_a_weighted_room_cross_entropy_that_training_lowers() {
    let _g = lock();
    let p = pipeline();
    let w = &p.world.world;
    let ad = BackendKind::Ndarray.device().autodiff();
    ad.seed(4);
    let mut model = small_exec(w.tokens.len()).init(&ad);
    let assistant = HanAssistant::new(3).unwrap();
    let batch: Vec<_> = resolved(&p, Split::Pretrain).into_iter().take(8).collect();
    let with = |weight: f64| {
        DaggerConfig::new()
            .with_max_steps(15)
            .with_room_loss_weight(weight)
    };
    let loss = |m: &ExecutionModel, weight: f64| {
        let cfg = with(weight);
        // β = 1 and one stream: the same states and descriptions for every weight.
        let mut rng = Rng::seed_from_u64(11);
        let (l, _) = dagger_loss(
            m,
            p.dagger_problem(&cfg, &assistant, &ad),
            &batch,
            1.0,
            &mut rng,
            None,
        );
        l.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()[0] as f64
    };
    let room_part = |m: &ExecutionModel| loss(m, 1.0) - loss(m, 0.0);
    let (half, full) = (loss(&model, 0.5) - loss(&model, 0.0), room_part(&model));
    assert!(
        full > 0.5,
        "a cross-entropy over the room names at init: {full}"
    );
    assert!(
        (full - 2.0 * half).abs() < 1e-4 * full,
        "weighted: {half} at 0.5, {full} at 1"
    );
    let before = full;
    let cfg = with(1.0);
    let mut optim = AdamConfig::new().init();
    for it in 0..60 {
        let mut rng = Rng::seed_from_u64(11 + it % 2);
        let (grads, _, _) = dagger_grads(
            &model,
            p.dagger_problem(&cfg, &assistant, &ad),
            &batch,
            1.0,
            &mut rng,
        );
        model = optim.step(3e-3, model, grads);
    }
    let after = room_part(&model);
    assert!(
        after < 0.5 * before,
        "room cross-entropy {before:.3} → {after:.3}"
    );
}
