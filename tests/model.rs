//! Tests of the burn modules in `hari::model`.
//!
//! burn 0.22's CPU backends share ONE global RNG, and cargo runs tests on parallel threads, so
//! every test takes [`LOCK`] first: seeded initialisation is then reproducible. Tests run on the
//! NdArray backend (single-threaded in this crate's feature set) unless they test Flex.

use std::sync::{Mutex, MutexGuard};

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Gradients, Tensor, TensorData};
use hari::han::description::{FeatureSet, FeatureType};
use hari::model::intention::{CUR, DO, DONE, START, SUB};
use hari::model::*;
use rand::SeedableRng;

static LOCK: Mutex<()> = Mutex::new(());

fn lock() -> MutexGuard<'static, ()> {
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

const VOCAB: usize = 16;
const GO: u32 = 1;
const STOP: u32 = 2;

fn fs(name: u32, horz: u8, vert: u8, dist: u8, kind: FeatureType) -> FeatureSet {
    FeatureSet {
        name,
        horz,
        vert,
        dist,
        kind,
    }
}

fn obj(name: u32, horz: u8, dist: u8) -> FeatureSet {
    fs(name, horz, 1, dist, FeatureType::Object)
}

fn room(name: u32) -> FeatureSet {
    fs(name, 0, 0, 0, FeatureType::Room)
}

fn go(horz: u8, dist: u8) -> FeatureSet {
    fs(GO, horz, 1, dist, FeatureType::Action)
}

fn stop() -> FeatureSet {
    fs(STOP, 0, 0, 0, FeatureType::Action)
}

fn tiny_exec(dropout: f64) -> ExecutionModelConfig {
    ExecutionModelConfig::new()
        .with_vocab_size(VOCAB)
        .with_hidden(16)
        .with_layers(1)
        .with_decoder_layers(1)
        .with_heads(2)
        .with_d_ff(32)
        .with_attention_dropout(dropout)
        .with_hidden_dropout(dropout)
}

fn tiny_intent() -> IntentionModelConfig {
    IntentionModelConfig::new()
        .with_belief_size(16)
        .with_top_k(3)
        .with_intention_embed(4)
        .with_hidden(8)
}

fn nd() -> Device {
    BackendKind::Ndarray.device()
}

fn vec2(t: &Tensor<2>) -> Vec<f32> {
    t.to_data().try_to_vec_as::<f32>().unwrap()
}

fn close(a: &[f32], b: &[f32], tol: f32) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

/// Batch of three variable-length examples: (state, goal, candidates).
type Descs = Vec<Vec<FeatureSet>>;

fn example_batch() -> (Descs, Descs, Descs) {
    let states = vec![
        vec![room(3), obj(5, 2, 1), obj(6, 7, 3)],
        vec![],
        vec![
            room(4),
            obj(7, 11, 4),
            obj(8, 0, 0),
            obj(9, 5, 2),
            obj(10, 6, 1),
        ],
    ];
    let goals = vec![
        vec![room(3), obj(5, 2, 1)],
        vec![room(4), obj(11, 3, 2), obj(12, 9, 0)],
        vec![obj(13, 1, 1)],
    ];
    let cands = vec![
        vec![go(0, 1), go(3, 2), stop()],
        vec![stop()],
        vec![go(1, 1), go(5, 1), go(9, 2), go(10, 3), stop()],
    ];
    (states, goals, cands)
}

/// Column of a_done (the last candidate) in each row.
fn stops(cands: &[Vec<FeatureSet>]) -> Vec<usize> {
    cands.iter().map(|c| c.len() - 1).collect()
}

fn refs(v: &[Vec<FeatureSet>]) -> Vec<&[FeatureSet]> {
    v.iter().map(|d| d.as_slice()).collect()
}

/// Collects, for every float parameter, whether its gradient is present and non-zero.
struct GradCheck<'a> {
    grads: &'a Gradients,
    path: Vec<String>,
    seen: usize,
    bad: Vec<String>,
}

impl ModuleVisitor for GradCheck<'_> {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.seen += 1;
        let ok = param.val().grad(self.grads).is_some_and(|g| {
            let s: f32 = g.abs().sum().into_scalar();
            s.is_finite() && s > 0.0
        });
        if !ok {
            self.bad.push(self.path.join("."));
        }
    }
}

fn assert_all_grads<M: Module>(module: &M, grads: &Gradients) {
    let mut v = GradCheck {
        grads,
        path: vec![],
        seen: 0,
        bad: vec![],
    };
    module.visit(&mut v);
    assert!(v.seen > 0, "no parameters visited");
    assert!(
        v.bad.is_empty(),
        "{} of {} parameters without a non-zero gradient: {:?}",
        v.bad.len(),
        v.seen,
        v.bad
    );
}

#[test]
fn backend_kind_parses() {
    let _g = lock();
    assert_eq!("flex".parse::<BackendKind>().unwrap(), BackendKind::Flex);
    assert_eq!(
        "NdArray".parse::<BackendKind>().unwrap(),
        BackendKind::Ndarray
    );
    // A GPU backend is a cargo feature; a build without it names the feature to enable.
    #[cfg(not(feature = "cuda"))]
    assert!(
        "cuda"
            .parse::<BackendKind>()
            .unwrap_err()
            .to_string()
            .contains("--features cuda")
    );
    assert!("tpu".parse::<BackendKind>().is_err());
    assert_eq!(BackendKind::Flex.to_string(), "flex");
    assert!(BackendKind::Flex.autodiff_device().is_autodiff());
    assert!(!BackendKind::Ndarray.device().is_autodiff());
    assert!(BackendKind::Ndarray.device_for(true).is_autodiff());
}

#[test]
fn eval_of_learned_psi_needs_the_learned_exec() {
    use clap::Parser;
    // ψθ reads π̂'s belief and p_t: with an oracle executor there is nothing to read.
    let cli = hari::cli::Cli::try_parse_from([
        "hari",
        "eval",
        "--preset",
        "tiny",
        "--agent",
        "learned_rl",
        "--exec",
        "oracle",
        "--quiet",
    ])
    .unwrap();
    let err = hari::cli::run(cli).unwrap_err().to_string();
    assert!(err.contains("needs --exec learned"), "{err}");
    // An unknown agent is refused as the command line is read, naming the known ones.
    let err = hari::cli::Cli::try_parse_from(["hari", "eval", "--agent", "learned_rl_sampled"])
        .unwrap_err()
        .to_string();
    assert!(err.contains("unknown agent 'learned_rl_sampled'"), "{err}");
    assert!(err.contains("learned_rl, learned_rl_greedy"), "{err}");
}

#[test]
fn desc_batch_pads_and_offsets() {
    let _g = lock();
    let a = [room(3), obj(5, 2, 1), go(11, 4)];
    let b: [FeatureSet; 0] = [];
    let c = [obj(7, 0, 0)];
    let batch = DescBatch::new(&[&a, &b, &c], VOCAB);
    assert_eq!((batch.batch, batch.len), (3, 3));
    assert_eq!(batch.lengths, vec![3, 0, 1]);
    assert_eq!(
        batch.pad,
        vec![false, false, false, true, true, true, false, true, true]
    );
    let v = VOCAB as i64;
    // obj(5, horz 2, vert 1, dist 1, Object)
    assert_eq!(
        &batch.ids[5..10],
        &[5, v + 2, v + 12 + 1, v + 15 + 1, v + 20]
    );
    // go(11, 4): Action = type 2
    assert_eq!(
        &batch.ids[10..15],
        &[GO as i64, v + 11, v + 13, v + 19, v + 22]
    );
    let t = batch.to_tensors(&nd());
    assert_eq!(t.ids.dims(), [3, 15]);
    assert_eq!(t.pad_mask.dims(), [3, 3]);
    // All empty → still length 1.
    assert_eq!(DescBatch::new(&[&b], VOCAB).len, 1);
}

#[test]
#[should_panic(expected = "out of vocabulary")]
fn desc_batch_rejects_unknown_tokens() {
    let _g = lock();
    DescBatch::new(&[&[room(VOCAB as u32)]], VOCAB);
}

#[test]
fn exec_shapes_and_padding_invariance() {
    let _g = lock();
    let device = nd();
    device.seed(1);
    let model = tiny_exec(0.1).init(&device); // plain device: dropout inactive
    let (states, goals, cands) = example_batch();
    let enc_s = model.encode(DescTensors::from_descs(&refs(&states), VOCAB, &device));
    let enc_g = model.encode(DescTensors::from_descs(&refs(&goals), VOCAB, &device));
    assert_eq!(enc_s.hidden.dims(), [3, 5, 16]);
    assert_eq!(enc_g.hidden.dims(), [3, 3, 16]);
    let c = DescTensors::from_descs(&refs(&cands), VOCAB, &device);
    let b0 = model.initial_belief(3);
    let (belief, logits) = model.step(b0, &enc_s, &enc_g, c);
    assert_eq!(belief.dims(), [3, 16]);
    assert_eq!(logits.dims(), [3, 5]);
    let l = vec2(&logits);
    for (i, cand) in cands.iter().enumerate() {
        for j in 0..5 {
            let x = l[i * 5 + j];
            if j < cand.len() {
                assert!(x.is_finite() && x > -1e6, "real candidate logit {x}");
            } else {
                assert_eq!(x, NEG_LOGIT, "padding logit");
            }
        }
    }
    let p = vec2(&prob_summary(logits.clone(), &stops(&cands), 2));
    assert_eq!(p.len(), 3 * 4);

    // A second step from the new belief works and changes it.
    let c2 = DescTensors::from_descs(&refs(&cands), VOCAB, &device);
    let (belief2, _) = model.step(belief.clone(), &enc_s, &enc_g, c2);
    assert!(!close(&vec2(&belief), &vec2(&belief2), 1e-6));

    // Each item alone (no padding) gives the same belief and real-candidate logits.
    for i in 0..3 {
        let s1 = model.encode(DescTensors::from_descs(&[&states[i]], VOCAB, &device));
        let g1 = model.encode(DescTensors::from_descs(&[&goals[i]], VOCAB, &device));
        let c1 = DescTensors::from_descs(&[&cands[i]], VOCAB, &device);
        let (b1, l1) = model.step(model.initial_belief(1), &s1, &g1, c1);
        let bi = &vec2(&belief)[i * 16..(i + 1) * 16];
        assert!(
            close(&vec2(&b1), bi, 1e-4),
            "belief of item {i} depends on padding"
        );
        let li = &l[i * 5..i * 5 + cands[i].len()];
        assert!(
            close(&vec2(&l1), li, 1e-4),
            "logits of item {i} depend on padding"
        );

        // Encoded::item trims, Encoded::cat re-pads: same step result.
        let si = enc_s.item(i);
        assert_eq!(si.len(), states[i].len().max(1));
        assert!(close(
            &vec2(&si.hidden.clone().reshape([si.len() * 16, 1]).transpose()),
            &vec2(&s1.hidden.clone().reshape([s1.len() * 16, 1]).transpose()),
            1e-4
        ));
    }
    let recat_s = Encoded::cat((0..3).map(|i| enc_s.item(i)).collect());
    let recat_g = Encoded::cat((0..3).map(|i| enc_g.item(i)).collect());
    assert_eq!(recat_s.hidden.dims(), [3, 5, 16]);
    let c3 = DescTensors::from_descs(&refs(&cands), VOCAB, &device);
    let (b3, l3) = model.step(model.initial_belief(3), &recat_s, &recat_g, c3);
    assert!(close(&vec2(&b3), &vec2(&belief), 1e-4));
    assert!(close(&vec2(&l3), &l, 1e-3));

    // select reorders.
    let sel = enc_g.select(&[2, 0]);
    assert_eq!(sel.lengths, vec![1, 2]);
    assert_eq!(sel.hidden.dims(), [2, 3, 16]);
}

/// π̂'s decoder computes its last layer at the belief and candidate rows only: row for row the
/// same as the full layer, pre- and post-norm, with padding and more than one layer.
#[test]
fn decoder_rows_equal_the_full_decoder_at_those_rows() {
    use burn::nn::transformer::{TransformerEncoderConfig, TransformerEncoderInput};
    use burn::tensor::{Bool, Distribution, s};
    let _g = lock();
    let device = nd();
    device.seed(7);
    let (batch, len, d, cand_start) = (3, 9, 16, 6);
    for norm_first in [false, true] {
        let decoder = TransformerEncoderConfig::new(d, 32, 2, 2)
            .with_dropout(0.0)
            .with_norm_first(norm_first)
            .init(&device);
        let seq = Tensor::<3>::random([batch, len, d], Distribution::Normal(0.0, 1.0), &device);
        // Item 1 pads two state/goal rows and its last candidate; item 2 pads nothing.
        let mut pad = vec![false; batch * len];
        for j in [4, 5, 8] {
            pad[len + j] = true;
        }
        let mask = Tensor::<2, Bool>::from_data(TensorData::new(pad, [batch, len]), &device);
        let full =
            decoder.forward(TransformerEncoderInput::new(seq.clone()).mask_pad(mask.clone()));
        let want = Tensor::cat(
            vec![
                full.clone().slice(s![.., 0..1, ..]),
                full.slice(s![.., cand_start..len, ..]),
            ],
            1,
        );
        let got = decode_rows(&decoder, seq, mask, cand_start);
        assert_eq!(got.dims(), [batch, 1 + len - cand_start, d]);
        let (got, want) = (
            got.to_data().try_to_vec::<f32>().unwrap(),
            want.to_data().try_to_vec::<f32>().unwrap(),
        );
        assert!(close(&got, &want, 1e-5), "norm_first = {norm_first}");
    }
}

#[test]
fn exec_gradients_reach_every_parameter() {
    let _g = lock();
    let device = BackendKind::Ndarray.autodiff_device();
    device.seed(2);
    let model = tiny_exec(0.1).init(&device);
    let (states, goals, cands) = example_batch();
    let enc_s = model.encode(DescTensors::from_descs(&refs(&states), VOCAB, &device));
    let enc_g = model.encode(DescTensors::from_descs(&refs(&goals), VOCAB, &device));
    let mut belief = model.initial_belief(3);
    let mut loss = Tensor::<1>::zeros([1], &device);
    for _ in 0..2 {
        let c = DescTensors::from_descs(&refs(&cands), VOCAB, &device);
        let (b, logits) = model.step(belief, &enc_s, &enc_g, c);
        belief = b;
        loss = loss + action_cross_entropy_from(logits, &[1, 0, 3], Some(&[1.0, 1.0, 0.5]));
    }
    let value: f32 = loss.clone().into_scalar();
    assert!(value.is_finite() && value > 0.0);
    let grads = loss.backward();
    assert_all_grads(&model, &grads);
}

#[test]
fn actor_and_critic_gradients_reach_every_parameter() {
    let _g = lock();
    let device = BackendKind::Ndarray.autodiff_device();
    device.seed(3);
    let cfg = tiny_intent();
    let actor = cfg.init_actor(&device);
    let critic = cfg.init_critic(&device);
    let batch = 4;
    let legal: Vec<bool> = (0..batch * 5).map(|i| i % 5 != 2 || i < 5).collect();
    let mask = legal_mask(&legal, 5, &device);
    let mut prev = vec![START; batch];
    let (mut sa, mut sc) = (None, None);
    let mut loss = Tensor::<1>::zeros([1], &device);
    for t in 0..3 {
        let belief = Tensor::<2>::random(
            [batch, 16],
            burn::tensor::Distribution::Normal(0.0, 1.0),
            &device,
        );
        let exec_logits = Tensor::<2>::random(
            [batch, 2 + t],
            burn::tensor::Distribution::Normal(0.0, 1.0),
            &device,
        );
        let input = IntentionInput::from_exec(
            belief,
            exec_logits,
            &vec![1 + t; batch],
            &prev,
            cfg.top_k,
            &device,
        );
        let (logits, na) = actor.step(input.clone(), sa);
        let (values, nc) = critic.step(input, sc);
        sa = Some(na);
        sc = Some(nc);
        assert_eq!(logits.dims(), [batch, 5]);
        assert_eq!(values.dims(), [batch]);
        let actions = sample_masked(
            &logits,
            &legal,
            &mut rand_pcg::Pcg64::seed_from_u64(t as u64),
        );
        let act_t = Tensor::<1, burn::tensor::Int>::from_data(
            TensorData::new(
                actions.iter().map(|&a| a as i64).collect::<Vec<_>>(),
                [batch],
            ),
            &device,
        );
        let lp = masked_log_prob(logits.clone(), mask.clone(), act_t);
        let ent = masked_entropy(logits, mask.clone());
        loss = loss - lp.sum() - ent.sum().mul_scalar(0.01) + values.powf_scalar(2.0).sum();
        prev = actions;
    }
    let grads = loss.backward();
    assert_all_grads(&actor, &grads);
    assert_all_grads(&critic, &grads);
}

#[test]
fn frozen_exec_feeds_trainable_actor() {
    let _g = lock();
    let plain = nd();
    let ad = plain.clone().autodiff();
    plain.seed(4);
    let exec = tiny_exec(0.1).init(&ad).valid(); // frozen copy, off the autodiff graph
    assert!(!exec.init_belief.val().device().is_autodiff());
    let cfg = tiny_intent();
    let actor = cfg.init_actor(&ad);
    let (states, goals, cands) = example_batch();
    let enc_s = exec.encode(DescTensors::from_descs(&refs(&states), VOCAB, &plain));
    let enc_g = exec.encode(DescTensors::from_descs(&refs(&goals), VOCAB, &plain));
    let c = DescTensors::from_descs(&refs(&cands), VOCAB, &plain);
    let (belief, logits) = exec.step(exec.initial_belief(3), &enc_s, &enc_g, c);
    let input =
        IntentionInput::from_exec(belief, logits, &stops(&cands), &[START; 3], cfg.top_k, &ad);
    let (out, _) = actor.step(input, None);
    let grads = out.sum().backward();
    assert_all_grads(&actor.head, &grads);
}

#[test]
fn tiny_exec_overfits_synthetic_steps() {
    let _g = lock();
    let device = BackendKind::Ndarray.autodiff_device();
    device.seed(5);
    let mut model = tiny_exec(0.0).with_hidden(32).with_d_ff(64).init(&device);
    // 8 steps: the right candidate is the Go action whose horz bin equals the horz bin of the
    // goal description's object 13.
    let mut states = vec![];
    let mut goals = vec![];
    let mut cands = vec![];
    let mut targets = vec![];
    for i in 0..8u8 {
        let h = (i * 5 + 1) % 12;
        states.push(vec![
            room(3 + (i % 2) as u32),
            obj(5 + (i % 3) as u32, (i * 7) % 12, i % 5),
        ]);
        goals.push(vec![room(4), obj(13, h, 1), obj(6, (h + 3) % 12, 2)]);
        let n = 3 + (i % 3) as usize;
        let mut c: Vec<FeatureSet> = (0..n)
            .map(|j| go((h + 2 + 3 * j as u8) % 12, 1 + (j % 3) as u8))
            .collect();
        let t = (i as usize * 3) % n;
        c[t] = go(h, 1 + (t % 3) as u8);
        c.push(stop());
        cands.push(c);
        targets.push(t);
    }
    let s = DescBatch::new(&refs(&states), VOCAB);
    let g = DescBatch::new(&refs(&goals), VOCAB);
    let c = CandBatch::new(&refs(&cands), VOCAB);
    let mut optim = AdamConfig::new().init();
    let mut first = None;
    let mut last = f32::INFINITY;
    for _ in 0..150 {
        let enc_s = model.encode(s.to_tensors(&device));
        let enc_g = model.encode(g.to_tensors(&device));
        let (_, logits) = model.step(
            model.initial_belief(8),
            &enc_s,
            &enc_g,
            c.to_tensors(&device),
        );
        let loss = action_cross_entropy_from(logits, &targets, None);
        last = loss.clone().into_scalar();
        first.get_or_insert(last);
        if last < 0.05 {
            break;
        }
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optim.step(3e-3, model, grads);
    }
    let first = first.unwrap();
    assert!(last < 0.05, "loss {first} → {last} after 150 Adam steps");
    let valid = model.valid();
    let plain = device.clone().without_autodiff();
    let enc_s = valid.encode(s.to_tensors(&plain));
    let enc_g = valid.encode(g.to_tensors(&plain));
    let (_, logits) = valid.step(
        valid.initial_belief(8),
        &enc_s,
        &enc_g,
        c.to_tensors(&plain),
    );
    assert_eq!(argmax_rows(&logits), targets);
}

#[test]
fn masked_intentions_are_never_sampled() {
    let _g = lock();
    let device = nd();
    // Illegal intentions have by far the largest logits; one row has non-finite logits.
    let logits = Tensor::<2>::from_data(
        TensorData::new(
            vec![
                50.0f32,
                0.0,
                0.5,
                50.0,
                50.0, //
                f32::NAN,
                f32::INFINITY,
                1.0,
                -1.0,
                3.0, //
                0.0,
                0.0,
                0.0,
                0.0,
                0.0, //
                -1e30,
                100.0,
                -1e30,
                100.0,
                100.0,
            ],
            [4, 5],
        ),
        &device,
    );
    let legal = vec![
        false, true, true, false, false, //
        false, false, true, true, false, //
        false, false, false, false, true, //
        true, false, true, false, false,
    ];
    let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
    let mut counts = [[0usize; 5]; 4];
    for _ in 0..3000 {
        for (row, a) in sample_masked(&logits, &legal, &mut rng)
            .into_iter()
            .enumerate()
        {
            assert!(
                legal[row * 5 + a],
                "sampled illegal intention {a} in row {row}"
            );
            counts[row][a] += 1;
        }
    }
    // Both legal entries of rows 0, 1 and 3 are drawn; row 0 favours index 2 (logit 0.5 > 0).
    assert!(counts[0][1] > 0 && counts[0][2] > counts[0][1]);
    assert!(counts[1][2] > 0 && counts[1][3] > 0);
    assert_eq!(counts[2][4], 3000);
    assert!(counts[3][0] > 0 && counts[3][2] > 0);
    assert_eq!(greedy_masked(&logits, &legal)[0], 2);
    assert_eq!(greedy_masked(&logits, &legal)[2], 4);
}

#[test]
fn actor_probabilities_sum_to_one_over_legal() {
    let _g = lock();
    let device = BackendKind::Ndarray.autodiff_device();
    device.seed(6);
    let cfg = tiny_intent();
    let actor = cfg.init_actor(&device);
    let batch = 3;
    let belief = Tensor::<2>::ones([batch, 16], &device);
    let exec_logits = Tensor::<2>::zeros([batch, 4], &device);
    let input = IntentionInput::from_exec(
        belief,
        exec_logits,
        &[3; 3],
        &[START, DO, CUR],
        cfg.top_k,
        &device,
    );
    let (logits, _) = actor.step(input, None);
    let legal = vec![
        true, true, true, true, true, //
        false, true, false, true, true, //
        false, false, false, true, false,
    ];
    let mask = legal_mask(&legal, 5, &device);
    let p = masked_softmax(logits.clone(), mask.clone());
    let pv = vec2(&p);
    for r in 0..batch {
        let legal_sum: f32 = (0..5)
            .filter(|&i| legal[r * 5 + i])
            .map(|i| pv[r * 5 + i])
            .sum();
        assert!((legal_sum - 1.0).abs() < 1e-5, "row {r}: {legal_sum}");
        for i in 0..5 {
            if !legal[r * 5 + i] {
                assert_eq!(pv[r * 5 + i], 0.0);
            }
        }
    }
    // Entropy and log-probs are finite and so are their gradients.
    let ent = masked_entropy(logits.clone(), mask.clone());
    let ev = ent.to_data().try_to_vec_as::<f32>().unwrap();
    assert!(ev.iter().all(|x| x.is_finite()));
    assert!(
        ev[2].abs() < 1e-6,
        "single legal intention has zero entropy"
    );
    let lp = masked_log_softmax(logits.clone(), mask);
    assert!(vec2(&lp).iter().all(|x| x.is_finite()));
    let grads = (ent.sum() + lp.sum()).backward();
    let g = actor.head.weight.val().grad(&grads).unwrap();
    assert!(vec2(&g).iter().all(|x| x.is_finite()));
}

#[test]
fn prob_summary_sorts_pads_and_adds_entropy() {
    let _g = lock();
    let device = nd();
    let logits = Tensor::<2>::from_data(
        TensorData::new(vec![0.0f32, 2.0f32.ln(), NEG_LOGIT, 0.0, 0.0, 0.0], [2, 3]),
        &device,
    );
    // Row 0's a_done is column 1 (the third column is padding), row 1's is column 2.
    let v = vec2(&prob_summary(logits, &[1, 2], 4));
    let h0 = -(1.0f32 / 3.0 * (1.0f32 / 3.0).ln() + 2.0 / 3.0 * (2.0f32 / 3.0).ln());
    let expect0 = [2.0 / 3.0, 1.0 / 3.0, 0.0, 0.0, h0, 2.0 / 3.0];
    let expect1 = [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 0.0, 3.0f32.ln(), 1.0 / 3.0];
    assert!(close(&v[..6], &expect0, 1e-5), "{v:?}");
    assert!(close(&v[6..], &expect1, 1e-5), "{v:?}");
    // The CPU twin fed to ψθ agrees.
    let mut sorted = Vec::new();
    let mut out = [0.0f32; 6];
    hari::agents::learned::summarise(&[1.0 / 3.0, 2.0 / 3.0], 4, &mut sorted, &mut out);
    assert!(close(&out, &expect0, 1e-5), "{out:?}");
}

#[test]
fn recurrent_state_reset_and_select() {
    let _g = lock();
    let device = nd();
    device.seed(8);
    let cfg = tiny_intent().with_layers(2);
    let critic = cfg.init_critic(&device);
    let input = IntentionInput::from_exec(
        Tensor::ones([3, 16], &device),
        Tensor::zeros([3, 2], &device),
        &[1; 3],
        &[START, SUB, DONE],
        cfg.top_k,
        &device,
    );
    let (v, st) = critic.step(input.clone(), None);
    assert_eq!(st.layers.len(), 2);
    let st = st.reset(&[false, true, false]);
    let h = vec2(&st.layers[1].hidden);
    assert!(h[8..16].iter().all(|&x| x == 0.0));
    assert!(h[..8].iter().any(|&x| x != 0.0));
    let sub = st.select(&[2, 0]);
    assert_eq!(sub.layers[0].cell.dims(), [2, 8]);
    // A reset state equals a fresh one.
    let (v2, _) = critic.step(input, Some(st));
    let (a, b) = (
        v.to_data().try_to_vec_as::<f32>().unwrap(),
        v2.to_data().try_to_vec_as::<f32>().unwrap(),
    );
    assert!((a[1] - b[1]).abs() < 1e-6);
}

#[test]
fn same_seed_same_model_and_outputs() {
    let _g = lock();
    for kind in BackendKind::ALL {
        let device = kind.device();
        let run = |seed: u64| {
            device.seed(seed);
            let exec = tiny_exec(0.1).init(&device);
            let actor = tiny_intent().init_actor(&device);
            let (states, goals, cands) = example_batch();
            let enc_s = exec.encode(DescTensors::from_descs(&refs(&states), VOCAB, &device));
            let enc_g = exec.encode(DescTensors::from_descs(&refs(&goals), VOCAB, &device));
            let c = DescTensors::from_descs(&refs(&cands), VOCAB, &device);
            let (b, l) = exec.step(exec.initial_belief(3), &enc_s, &enc_g, c);
            let input = IntentionInput::from_exec(
                b.clone(),
                l.clone(),
                &stops(&cands),
                &[START; 3],
                3,
                &device,
            );
            let (a, _) = actor.step(input, None);
            (
                vec2(&exec.init_belief.val().reshape([1, 16])),
                vec2(&b),
                vec2(&l),
                vec2(&a),
            )
        };
        let x = run(11);
        let y = run(11);
        let z = run(12);
        assert_eq!(x, y, "{kind}: same seed, different model/outputs");
        assert_ne!(x.0, z.0, "{kind}: different seeds, same parameters");
    }
}

#[test]
fn flex_backend_trains_one_step() {
    let _g = lock();
    let device = BackendKind::Flex.autodiff_device();
    device.seed(13);
    let model = tiny_exec(0.1).init(&device);
    let (states, goals, cands) = example_batch();
    let enc_s = model.encode(DescTensors::from_descs(&refs(&states), VOCAB, &device));
    let enc_g = model.encode(DescTensors::from_descs(&refs(&goals), VOCAB, &device));
    let c = DescTensors::from_descs(&refs(&cands), VOCAB, &device);
    let (_, logits) = model.step(model.initial_belief(3), &enc_s, &enc_g, c);
    let loss = action_cross_entropy_from(logits, &[2, 0, 4], None);
    let grads = loss.backward();
    assert_all_grads(&model, &grads);
    let grads = GradientsParams::from_grads(grads, &model);
    let mut optim = AdamConfig::new().init();
    let before = vec2(&model.query.weight.val());
    let model = optim.step(1e-3, model, grads);
    assert_ne!(before, vec2(&model.query.weight.val()));
}

/// A frozen π̂ with a one-layer decoder gathers the state and goal tokens' keys and values,
/// computed once per description (`step_with_memory`, what `LearnedExec` runs): bit for bit
/// `step`'s belief and logits, on the flex backend at `small`'s sizes, for batches of 1 to 32
/// with empty, one-token (gemm takes another kernel for a single row) and full descriptions,
/// and with the tokens of many descriptions projected in one product or one at a time.
#[test]
fn memory_step_equals_step_bit_for_bit() {
    use burn::tensor::Bool;
    use rand::Rng as _;
    let _g = lock();
    let device = BackendKind::Flex.device();
    device.seed(3);
    let model = ExecutionModelConfig::new()
        .with_vocab_size(VOCAB)
        .with_hidden(64)
        .with_layers(1)
        .with_decoder_layers(1)
        .with_heads(4)
        .with_d_ff(128)
        .with_attention_dropout(0.0)
        .with_hidden_dropout(0.0)
        .init(&device);
    assert!(model.has_memory_path());
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let desc = |rng: &mut rand::rngs::StdRng, max: usize| -> Vec<FeatureSet> {
        let n = rng.random_range(0..=max);
        (0..n)
            .map(|i| {
                if i == 0 && rng.random_bool(0.5) {
                    room(rng.random_range(1..VOCAB as u32))
                } else {
                    obj(
                        rng.random_range(1..VOCAB as u32),
                        rng.random_range(0..12),
                        rng.random_range(0..5),
                    )
                }
            })
            .collect()
    };
    let vec3 = |t: Tensor<2>| t.to_data().try_to_vec::<f32>().unwrap();
    for (round, batch) in [1usize, 1, 2, 5, 32].into_iter().enumerate() {
        let states: Descs = (0..batch).map(|_| desc(&mut rng, 21)).collect();
        let goals: Descs = (0..batch).map(|_| desc(&mut rng, 4)).collect();
        let cands: Descs = (0..batch)
            .map(|_| {
                let n = rng.random_range(0..8);
                let mut c: Vec<FeatureSet> = (0..n)
                    .map(|_| go(rng.random_range(0..12), rng.random_range(0..5)))
                    .collect();
                c.push(stop());
                c
            })
            .collect();
        let enc = |d: &Vec<FeatureSet>| model.encode(DescTensors::from_descs(&[d], VOCAB, &device));
        let enc_s: Vec<Encoded> = states.iter().map(enc).collect();
        let enc_g: Vec<Encoded> = goals.iter().map(enc).collect();
        let prev = Tensor::<2>::random(
            [batch, 64],
            burn::tensor::Distribution::Normal(0.0, 1.0),
            &device,
        );
        let c = || DescTensors::from_descs(&refs(&cands), VOCAB, &device);
        let (b_want, l_want) = model.step(
            prev.clone(),
            &Encoded::cat(enc_s.clone()),
            &Encoded::cat(enc_g.clone()),
            c(),
        );
        // Keys and values per description, padded with zeros as LearnedExec's bank gathers them.
        let memory = |encs: &[Encoded], seg: Segment, together: bool| -> Memory {
            let tokens: Vec<Option<Tensor<2>>> =
                encs.iter().map(|e| model.memory_tokens(e, seg)).collect();
            let kv: Vec<Option<(Tensor<2>, Tensor<2>)>> = if together {
                let all: Vec<Tensor<2>> = tokens.iter().flatten().cloned().collect();
                let (k, v) = model.memory_kv(Tensor::cat(all, 0));
                let mut at = 0;
                encs.iter()
                    .map(|e| {
                        let l = e.lengths[0];
                        at += l;
                        (l > 0).then(|| {
                            (
                                k.clone().slice(burn::tensor::s![at - l..at, ..]),
                                v.clone().slice(burn::tensor::s![at - l..at, ..]),
                            )
                        })
                    })
                    .collect()
            } else {
                tokens
                    .into_iter()
                    .map(|t| t.map(|t| model.memory_kv(t)))
                    .collect()
            };
            let len = encs.iter().map(|e| e.lengths[0].max(1)).max().unwrap();
            let pad_to = |t: Option<Tensor<2>>, l: usize| {
                let mut parts = Vec::new();
                parts.extend(t);
                if l < len {
                    parts.push(Tensor::<2>::zeros([len - l, 64], &device));
                }
                Tensor::cat(parts, 0).reshape([1, len, 64])
            };
            let (mut ks, mut vs, mut pad) = (Vec::new(), Vec::new(), Vec::new());
            for (e, kv) in encs.iter().zip(kv) {
                let l = e.lengths[0];
                let (k, v) = kv.unzip();
                ks.push(pad_to(k, l));
                vs.push(pad_to(v, l));
                pad.extend((0..len).map(|j| j >= l));
            }
            Memory {
                key: Tensor::cat(ks, 0),
                value: Tensor::cat(vs, 0),
                pad_mask: Tensor::<2, Bool>::from_data(
                    TensorData::new(pad, [encs.len(), len]),
                    &device,
                ),
            }
        };
        for together in [false, true] {
            let (b, l) = model.step_with_memory(
                prev.clone(),
                &memory(&enc_s, Segment::State, together),
                &memory(&enc_g, Segment::Goal, together),
                c(),
            );
            assert_eq!(vec3(b), vec3(b_want.clone()), "belief, round {round}");
            assert_eq!(vec3(l), vec3(l_want.clone()), "logits, round {round}");
        }
    }
}
