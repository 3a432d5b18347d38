//! Uncertainty baselines (beyond the paper; the "logit" family of the YRC framework for learning
//! to ask): request help when π̂'s confidence crosses a threshold tuned on validation.
//!
//! At t = 1 the agent asks `Goal`. Afterwards, when π̂ is uncertain — its largest action
//! probability is below τ ([`Signal::TopProb`]) or its entropy above τ ([`Signal::Entropy`]) — it
//! makes its request (`Cur` or `Sub`), unless it made that request at the previous step (the
//! answer is already in hand); otherwise it calls `Done` when π̂'s most probable action is a_done
//! and `Do` else.

use crate::framework::{Intention, IntentionObs, IntentionPolicy, Rng};

/// Which confidence signal of p_t is thresholded.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Signal {
    /// Uncertain when max_a p_t(a) < τ.
    TopProb,
    /// Uncertain when H(p_t) > τ.
    Entropy,
}

/// A thresholded-confidence intention policy.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct ThresholdAgent {
    pub signal: Signal,
    pub threshold: f32,
    /// `Cur` or `Sub`.
    pub request: Intention,
}

impl ThresholdAgent {
    /// Thresholds searched when tuning on validation.
    pub fn grid(signal: Signal) -> Vec<f32> {
        match signal {
            Signal::TopProb => vec![0.2, 0.35, 0.5, 0.65, 0.8, 0.95],
            Signal::Entropy => vec![0.1, 0.25, 0.5, 1.0, 1.5, 2.0],
        }
    }

    /// Agent name used in tables: `uncertainty_{top_prob|entropy}_{cur|sub}`.
    pub fn name(signal: Signal, request: Intention) -> String {
        let s = match signal {
            Signal::TopProb => "top_prob",
            Signal::Entropy => "entropy",
        };
        let r = if request == Intention::Sub {
            "sub"
        } else {
            "cur"
        };
        format!("uncertainty_{s}_{r}")
    }

    fn uncertain(&self, o: &IntentionObs) -> bool {
        match self.signal {
            Signal::TopProb => o.top_prob < self.threshold,
            Signal::Entropy => o.entropy > self.threshold,
        }
    }
}

impl IntentionPolicy for ThresholdAgent {
    fn reset(&mut self, _n: usize, _rng: &mut Rng) {}

    fn act(&mut self, obs: &[IntentionObs], _rng: &mut Rng, out: &mut [Intention]) {
        for (o, a) in obs.iter().zip(out.iter_mut()) {
            *a = if o.t == 0 && o.mask.contains(Intention::Goal) {
                Intention::Goal
            } else if self.uncertain(o)
                && o.mask.contains(self.request)
                && o.prev != Some(self.request)
            {
                self.request
            } else if o.wants_stop || !o.mask.contains(Intention::Do) {
                Intention::Done
            } else {
                Intention::Do
            };
        }
    }
    fn identity(&self) -> Option<String> {
        Some(format!(
            "threshold {:?} {:?} {}",
            self.signal,
            self.request,
            self.threshold.to_bits()
        ))
    }
}
