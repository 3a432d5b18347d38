//! What an episode's steps leave on the map: the intention marks, moves and subgoal pushes.

use std::collections::{BTreeMap, BTreeSet};

use crate::eval::{TraceEpisode, intention_named};
use crate::framework::Intention;

/// The marks drawn at a viewpoint, each in its own slot around it.
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(super) enum Mark {
    Cur,
    Goal,
    Sub,
    /// `Do` when π̂'s best action was to stop: it terminated the top goal in place.
    DoStop,
    Done,
    AutoPop,
}

impl Mark {
    pub(super) const ALL: [Mark; 6] = [
        Mark::Cur,
        Mark::Goal,
        Mark::Sub,
        Mark::DoStop,
        Mark::Done,
        Mark::AutoPop,
    ];

    /// Direction of the slot (degrees, counter-clockwise from east).
    pub(super) fn angle(self) -> f64 {
        match self {
            Mark::Cur => 135.0,
            Mark::Goal => 90.0,
            Mark::Sub => 45.0,
            Mark::DoStop => 225.0,
            Mark::Done => 270.0,
            Mark::AutoPop => 315.0,
        }
    }

    pub(super) fn label(self) -> &'static str {
        match self {
            Mark::Cur => "Cur (describe where I am)",
            Mark::Goal => "Goal (describe the goal)",
            Mark::Sub => "Sub (push a subgoal) → subgoal",
            Mark::DoStop => "Do where the executor stops (pops)",
            Mark::Done => "Done (pop the top goal)",
            Mark::AutoPop => "subgoal's Do budget ran out (auto pop)",
        }
    }
}

/// What an episode's steps leave on the map.
pub(super) struct Tally {
    /// Marks per viewpoint, counted.
    pub(super) marks: BTreeMap<(u16, Mark), u32>,
    /// Moves (directed edges).
    pub(super) moves: BTreeSet<(u16, u16)>,
    /// Subgoal pushes (from, subgoal).
    pub(super) pushes: BTreeSet<(u16, u16)>,
    /// Steps whose answer differed from the request.
    pub(super) differed: usize,
}

impl Tally {
    pub(super) fn of(ep: &TraceEpisode) -> Self {
        let mut tally = Tally {
            marks: BTreeMap::new(),
            moves: BTreeSet::new(),
            pushes: BTreeSet::new(),
            differed: 0,
        };
        for s in &ep.steps {
            let i = intention_named(&s.intention).unwrap_or(Intention::Do);
            let do_stop = s.asked == "do" && s.intention == "done";
            if s.asked != s.intention && !do_stop {
                tally.differed += 1;
            }
            if s.node != s.next_node {
                tally.moves.insert((s.node, s.next_node));
            }
            let mark = match i {
                Intention::Cur => Some(Mark::Cur),
                Intention::Goal => Some(Mark::Goal),
                Intention::Sub => Some(Mark::Sub),
                // Older traces recorded a Do that stopped as `do` (no move).
                Intention::Done if do_stop => Some(Mark::DoStop),
                Intention::Do if s.node == s.next_node => Some(Mark::DoStop),
                Intention::Do => None,
                Intention::Done => Some(Mark::Done),
            };
            if let Some(m) = mark {
                *tally.marks.entry((s.node, m)).or_default() += 1;
            }
            if i == Intention::Sub
                && s.next_stack.len() > s.stack.len()
                && let Some(&g) = s.next_stack.last()
            {
                tally.pushes.insert((s.node, g));
            }
            if s.auto_pop {
                *tally.marks.entry((s.next_node, Mark::AutoPop)).or_default() += 1;
            }
        }
        tally
    }
}
