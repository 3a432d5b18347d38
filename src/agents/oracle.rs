//! Privileged execution policies on HAN: they read the true state and top goal.

use rand::Rng as _;

use crate::framework::{ExecInput, ExecView, ExecutionPolicy, Rng};
use crate::han::world::World;

/// The shortest-path oracle π*: its distribution is one-hot on the optimal action (a_done at the
/// goal). At the goal its "most probable move" is the first neighbour.
#[derive(Copy, Clone, Debug, Default)]
pub struct Oracle;

impl ExecutionPolicy<World> for Oracle {
    fn reset(&mut self, _n: usize) {}

    fn step(
        &mut self,
        world: &World,
        inputs: &[ExecInput<World>],
        _rng: &mut Rng,
        out: &mut [ExecView<u16>],
    ) {
        for (inp, o) in inputs.iter().zip(out.iter_mut()) {
            let h = world.house(inp.state.house);
            let (s, g) = (inp.state.node, inp.goal.node);
            let at_goal = s == g;
            let best_move = if at_goal {
                h.neighbours(s).first().copied()
            } else {
                Some(h.next_hop(s, g))
            };
            *o = ExecView::certain(best_move.filter(|&m| m != s), at_goal);
        }
    }
}

/// A noisy oracle: at each step it takes the optimal move with probability `p`, else a uniformly
/// random neighbour; it stops when it is at its (top) goal. Its reported p_t is the mixture
/// p·onehot(optimal) + (1 − p)·uniform(neighbours), and a^do is a draw from it.
#[derive(Copy, Clone, Debug)]
pub struct NoisyOracle {
    pub p: f32,
}

impl NoisyOracle {
    pub fn new(p: f32) -> Result<Self, crate::framework::InvalidValue> {
        if !(0.0..=1.0).contains(&p) {
            return Err(crate::framework::InvalidValue::new(
                "noisy oracle p",
                p,
                "a probability in [0, 1]",
            ));
        }
        Ok(NoisyOracle { p })
    }
}

impl ExecutionPolicy<World> for NoisyOracle {
    fn reset(&mut self, _n: usize) {}

    fn step(
        &mut self,
        world: &World,
        inputs: &[ExecInput<World>],
        rng: &mut Rng,
        out: &mut [ExecView<u16>],
    ) {
        for (inp, o) in inputs.iter().zip(out.iter_mut()) {
            let h = world.house(inp.state.house);
            let (s, g) = (inp.state.node, inp.goal.node);
            let nbrs = h.neighbours(s);
            if nbrs.is_empty() {
                *o = ExecView::certain(None, true);
                continue;
            }
            let k = nbrs.len() as f32;
            let q = (1.0 - self.p) / k;
            if s == g {
                *o = ExecView::certain(Some(nbrs[rng.random_range(0..nbrs.len())]), true);
                continue;
            }
            let best = h.next_hop(s, g);
            let mv = if rng.random::<f32>() < self.p {
                best
            } else {
                nbrs[rng.random_range(0..nbrs.len())]
            };
            let top = self.p + q;
            let mut entropy = -top * top.max(1e-12).ln();
            if q > 0.0 {
                entropy -= (k - 1.0) * q * q.ln();
            }
            *o = ExecView {
                best_move: Some(mv),
                wants_stop: false,
                top_prob: top,
                entropy,
                stop_prob: 0.0,
            };
        }
    }
}
