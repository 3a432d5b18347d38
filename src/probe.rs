//! Linear probes of π̂'s belief b^s (a diagnosis, not the paper's method): how much of where the
//! agent stands — the room it is in, the house — a linear read-out of b^s recovers on episodes
//! it was not fitted on, beside the same read-out of the d^s π̂ was given (the bag of its
//! feature-set names). Issue 21 asks whether π̂'s belief keeps the room name a dense d^s brings.
//!
//! The read-out is a least-squares (ridge) classifier: W = (XᵀX + λI)⁻¹ XᵀY onto one-hot
//! classes, argmax. Deterministic, and enough to tell "linearly present" from "absent".

use crate::agents::learned::{SharedFeatures, features_of};
use crate::framework::{ExecInput, ExecView, ExecutionPolicy, Rng};
use crate::han::description::FeatureSet;
use crate::han::world::World;

/// One π̂ step of one episode: b^s after it, where the agent stood, and the names in its d^s.
#[derive(Clone, Debug)]
pub struct BeliefSample {
    /// Index of the episode's task in the evaluated split.
    pub task: usize,
    pub house: u16,
    pub node: u16,
    pub belief: Vec<f32>,
    /// Name tokens of d^s_t, as π̂ read them.
    pub names: Vec<u32>,
}

/// An execution policy that records, after every step of `inner`, each episode's b^s (read
/// from the features π̂ shares with ψθ) with the true state; what `inner` does is unchanged.
/// Without `features` it records nothing (an evaluation that is not probed).
pub struct BeliefRecorder<'a, P: ?Sized> {
    pub inner: &'a mut P,
    pub features: Option<SharedFeatures>,
    pub samples: Vec<BeliefSample>,
    /// Tasks of the chunks before the current one.
    offset: usize,
    chunk: usize,
    scratch: Vec<FeatureSet>,
}

impl<'a, P: ExecutionPolicy<World> + ?Sized> BeliefRecorder<'a, P> {
    pub fn new(inner: &'a mut P, features: Option<SharedFeatures>) -> Self {
        BeliefRecorder {
            inner,
            features,
            samples: Vec::new(),
            offset: 0,
            chunk: 0,
            scratch: Vec::new(),
        }
    }
}

impl<P: ExecutionPolicy<World> + ?Sized> ExecutionPolicy<World> for BeliefRecorder<'_, P> {
    fn reset(&mut self, n: usize) {
        // The evaluation resets once per chunk of tasks, in order.
        self.offset += self.chunk;
        self.chunk = n;
        self.inner.reset(n)
    }

    fn step(
        &mut self,
        world: &World,
        inputs: &[ExecInput<World>],
        rng: &mut Rng,
        out: &mut [ExecView<u16>],
    ) {
        self.inner.step(world, inputs, rng, out);
        let Some(shared) = &self.features else {
            return;
        };
        let mut feats = features_of(shared);
        for inp in inputs {
            self.scratch.clear();
            world.features(inp.state_desc, &mut self.scratch);
            self.samples.push(BeliefSample {
                task: self.offset + inp.episode,
                house: inp.state.house,
                node: inp.state.node,
                belief: feats.row_mut(inp.episode).0.to_vec(),
                names: self.scratch.iter().map(|f| f.name).collect(),
            });
        }
    }
}

/// What a probe reads out.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum ProbeTarget {
    /// The name of the room the agent stands in (a room token; rooms of one name are one class).
    Room,
    /// Which house the agent is in.
    House,
}

/// What a probe reads from.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum ProbeInput {
    /// b^s_t after the step.
    Belief,
    /// The names in d^s_t, as a multi-hot vector (the information π̂ was given at that step).
    Description,
}

/// A probe's held-out accuracy: two folds by viewpoint (each fitted on the other), so that it is
/// tested on viewpoints it was not fitted on (a d^s is a function of the viewpoint: folds by
/// episode would let the bag of names recognise viewpoints it has seen).
#[derive(Clone, Debug)]
pub struct ProbeResult {
    pub target: ProbeTarget,
    pub input: ProbeInput,
    pub samples: usize,
    pub classes: usize,
    pub accuracy: f64,
    /// Always answering the fitting fold's most frequent class.
    pub majority: f64,
}

/// Every (target, input) probe on `samples`.
pub fn probes(world: &World, samples: &[BeliefSample]) -> Vec<ProbeResult> {
    let mut out = Vec::new();
    for target in [ProbeTarget::Room, ProbeTarget::House] {
        let labels: Vec<u32> = samples
            .iter()
            .map(|s| match target {
                ProbeTarget::Room => world.room_token(s.house, s.node),
                ProbeTarget::House => s.house as u32,
            })
            .collect();
        for input in [ProbeInput::Belief, ProbeInput::Description] {
            out.push(probe(samples, &labels, target, input));
        }
    }
    out
}

fn probe(
    samples: &[BeliefSample],
    labels: &[u32],
    target: ProbeTarget,
    input: ProbeInput,
) -> ProbeResult {
    let mut classes: Vec<u32> = labels.to_vec();
    classes.sort_unstable();
    classes.dedup();
    let class = |l: u32| classes.binary_search(&l).expect("a label's class");
    let mut names: Vec<u32> = samples
        .iter()
        .flat_map(|s| s.names.iter().copied())
        .collect();
    names.sort_unstable();
    names.dedup();
    let row = |s: &BeliefSample| -> Vec<f64> {
        let mut x = match input {
            ProbeInput::Belief => s.belief.iter().map(|&v| v as f64).collect::<Vec<_>>(),
            ProbeInput::Description => {
                let mut x = vec![0.0; names.len()];
                for n in &s.names {
                    x[names.binary_search(n).expect("a sample's name")] = 1.0;
                }
                x
            }
        };
        x.push(1.0); // bias
        x
    };
    let (mut right, mut right_majority, mut tested) = (0usize, 0usize, 0usize);
    for fold in 0..2 {
        let fit: Vec<usize> = (0..samples.len())
            .filter(|&i| fold_of(&samples[i]) != fold)
            .collect();
        let test: Vec<usize> = (0..samples.len())
            .filter(|&i| fold_of(&samples[i]) == fold)
            .collect();
        if fit.is_empty() || test.is_empty() {
            continue;
        }
        let xs: Vec<Vec<f64>> = fit.iter().map(|&i| row(&samples[i])).collect();
        let ys: Vec<usize> = fit.iter().map(|&i| class(labels[i])).collect();
        let w = ridge(&xs, &ys, classes.len());
        let mut counts = vec![0usize; classes.len()];
        for &y in &ys {
            counts[y] += 1;
        }
        let majority = (0..classes.len()).max_by_key(|&c| counts[c]).unwrap_or(0);
        for &i in &test {
            let x = row(&samples[i]);
            let y = class(labels[i]);
            let scores: Vec<f64> = (0..classes.len())
                .map(|c| x.iter().zip(&w).map(|(v, r)| v * r[c]).sum())
                .collect();
            let best = (0..classes.len())
                .max_by(|&a, &b| scores[a].total_cmp(&scores[b]))
                .unwrap_or(0);
            right += (best == y) as usize;
            right_majority += (majority == y) as usize;
            tested += 1;
        }
    }
    let t = tested.max(1) as f64;
    ProbeResult {
        target,
        input,
        samples: samples.len(),
        classes: classes.len(),
        accuracy: right as f64 / t,
        majority: right_majority as f64 / t,
    }
}

/// A sample's fold: by its viewpoint.
fn fold_of(s: &BeliefSample) -> usize {
    (s.house as usize + s.node as usize) % 2
}

/// Ridge regression of one-hot `ys` (of `c` classes) on `xs`: `[dim][c]` weights. λ is 10⁻³ of
/// the mean diagonal of XᵀX, so that collinear inputs (a multi-hot bag) still solve.
fn ridge(xs: &[Vec<f64>], ys: &[usize], c: usize) -> Vec<Vec<f64>> {
    let d = xs[0].len();
    let mut a = vec![vec![0.0; d]; d];
    let mut b = vec![vec![0.0; c]; d];
    for (x, &y) in xs.iter().zip(ys) {
        for i in 0..d {
            if x[i] == 0.0 {
                continue;
            }
            for j in 0..d {
                a[i][j] += x[i] * x[j];
            }
            b[i][y] += x[i];
        }
    }
    let lambda = 1e-3 * (0..d).map(|i| a[i][i]).sum::<f64>() / d as f64 + 1e-9;
    for (i, r) in a.iter_mut().enumerate() {
        r[i] += lambda;
    }
    cholesky_solve(a, b)
}

/// Solves A·W = B for a symmetric positive definite A (Cholesky), column by column of B.
fn cholesky_solve(mut a: Vec<Vec<f64>>, mut b: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    let d = a.len();
    for j in 0..d {
        let s = a[j][j] - (0..j).map(|k| a[j][k] * a[j][k]).sum::<f64>();
        a[j][j] = s.max(1e-12).sqrt();
        for i in j + 1..d {
            let s = a[i][j] - (0..j).map(|k| a[i][k] * a[j][k]).sum::<f64>();
            a[i][j] = s / a[j][j];
        }
    }
    let c = b[0].len();
    let mut cols: Vec<Vec<f64>> = (0..c).map(|k| b.iter().map(|r| r[k]).collect()).collect();
    for z in &mut cols {
        // L·z = b, then Lᵀ·w = z.
        for i in 0..d {
            let s = z[i] - (0..i).map(|k| a[i][k] * z[k]).sum::<f64>();
            z[i] = s / a[i][i];
        }
        for i in (0..d).rev() {
            let s = z[i] - (i + 1..d).map(|k| a[k][i] * z[k]).sum::<f64>();
            z[i] = s / a[i][i];
        }
    }
    for (i, r) in b.iter_mut().enumerate() {
        for (k, v) in r.iter_mut().enumerate() {
            *v = cols[k][i];
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ridge_recovers_a_linearly_separable_class_and_not_noise() {
        // Class = sign of the first coordinate; the second is constant.
        let xs: Vec<Vec<f64>> = (0..40)
            .map(|i| vec![if i % 2 == 0 { 1.0 } else { -1.0 }, 0.5, 1.0])
            .collect();
        let ys: Vec<usize> = (0..40).map(|i| i % 2).collect();
        let w = ridge(&xs, &ys, 2);
        for (x, &y) in xs.iter().zip(&ys) {
            let s: Vec<f64> = (0..2)
                .map(|c| x.iter().zip(&w).map(|(v, r)| v * r[c]).sum())
                .collect();
            assert_eq!((s[1] > s[0]) as usize, y);
        }
    }

    fn sample(node: u16, belief: Vec<f32>, names: Vec<u32>) -> BeliefSample {
        BeliefSample {
            task: 0,
            house: 0,
            node,
            belief,
            names,
        }
    }

    #[test]
    fn a_probe_reads_what_its_input_holds_on_unseen_viewpoints() {
        // Three classes, each on both folds' viewpoints; the belief holds the class one-hot, the
        // names say nothing; class 0 is half of each fold.
        let labels: Vec<u32> = (0..64u32)
            .map(|i| [0, 0, 0, 0, 1, 1, 2, 2][i as usize % 8])
            .collect();
        let samples: Vec<BeliefSample> = labels
            .iter()
            .enumerate()
            .map(|(i, &l)| {
                let mut b = vec![0.0; 3];
                b[l as usize] = 1.0;
                sample(i as u16, b, vec![7])
            })
            .collect();
        let held = probe(&samples, &labels, ProbeTarget::Room, ProbeInput::Belief);
        assert_eq!(held.accuracy, 1.0);
        assert_eq!(held.classes, 3);
        assert_eq!(held.majority, 0.5);
        let blind = probe(
            &samples,
            &labels,
            ProbeTarget::Room,
            ProbeInput::Description,
        );
        assert_eq!(
            blind.accuracy, blind.majority,
            "a constant input can only answer one class"
        );
    }

    #[test]
    fn cholesky_solves_a_small_system() {
        let a = vec![vec![4.0, 2.0], vec![2.0, 3.0]];
        let b = vec![vec![2.0], vec![1.0]];
        let w = cholesky_solve(a, b);
        // 4x + 2y = 2, 2x + 3y = 1 → x = 0.5, y = 0.
        assert!((w[0][0] - 0.5).abs() < 1e-12 && w[1][0].abs() < 1e-12);
    }
}
