//! The simulated human of §5: ρ_A answers `Cur` with the dense d^s of the agent's viewpoint and
//! `Goal` with the dense d^g of the goal; ω_A answers `Sub` with the node p_k of a shortest path
//! p from the agent to its goal, k = min(⌊|p|/2⌋, l_max), described by its dense d^g — or, when the
//! agent is adjacent to p_k, by the Action feature set of the move there.

use super::description::{DescKind, HanDesc};
use super::world::{HanState, World};
use crate::framework::{Assistant, InvalidValue, Rng};

/// The cooperative simulated assistant (the uncooperative variant is the intention environment's
/// `uncooperative` switch, since it is problem independent).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct HanAssistant {
    /// l_max: the farthest a subgoal is placed along the shortest path, in nodes (Table 4: 3).
    pub l_max: u32,
}

impl HanAssistant {
    pub fn new(l_max: u32) -> Result<Self, InvalidValue> {
        if l_max == 0 {
            return Err(InvalidValue::new(
                "l_max",
                0,
                "l_max ≥ 1 (a subgoal must be a step ahead)",
            ));
        }
        Ok(HanAssistant { l_max })
    }

    /// ω_A: the subgoal node p_k for an agent at `s` with goal `g`.
    #[inline]
    pub fn subgoal(&self, world: &World, s: HanState, g: HanState) -> HanState {
        let h = world.house(s.house);
        let d = h.dist(s.node, g.node);
        if d == crate::han::house::UNREACHABLE {
            return s;
        }
        let nodes = d as u32 + 1; // |p| counts nodes
        let k = (nodes / 2).min(self.l_max);
        HanState {
            house: s.house,
            node: h.path_node(s.node, g.node, k as usize),
        }
    }
}

impl HanAssistant {
    /// ρ_A(· | g', ∅) for a subgoal g' given to an agent at `s`: the dense d^g of g', or the
    /// Action feature set of the move there when `s` is adjacent to it.
    pub fn subgoal_desc(w: &World, s: HanState, sub: HanState) -> HanDesc {
        if w.dist(s, sub) == 1 {
            HanDesc {
                house: s.house,
                node: s.node,
                kind: DescKind::NextAction,
                extra: sub.node as u32,
            }
        } else {
            HanDesc {
                house: sub.house,
                node: sub.node,
                kind: DescKind::GoalDense,
                extra: 0,
            }
        }
    }
}

impl Assistant<World> for HanAssistant {
    #[inline]
    fn describe_state(
        &self,
        _w: &World,
        s: HanState,
        _current: HanDesc,
        _rng: &mut Rng,
    ) -> HanDesc {
        HanDesc {
            house: s.house,
            node: s.node,
            kind: DescKind::StateDense,
            extra: 0,
        }
    }

    #[inline]
    fn describe_goal(&self, _w: &World, g: HanState, _current: HanDesc, _rng: &mut Rng) -> HanDesc {
        HanDesc {
            house: g.house,
            node: g.node,
            kind: DescKind::GoalDense,
            extra: 0,
        }
    }

    #[inline]
    fn propose_subgoal(
        &self,
        w: &World,
        s: HanState,
        g: HanState,
        _rng: &mut Rng,
    ) -> (HanState, HanDesc) {
        let sub = self.subgoal(w, s, g);
        (sub, Self::subgoal_desc(w, s, sub))
    }
}
