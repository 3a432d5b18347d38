//! The goal stack G of §4.2: the (sub)goals the agent has been given and not yet declared done.
//! `Goal` replaces the top description, `Sub` pushes (only when not full), `Done` pops.

/// One element of the stack: a goal state g, its description d^g, and the `Do` budget after
/// which a subgoal is popped automatically (appendix, Table 4: 3 × the shortest distance).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct GoalEntry<S, D> {
    pub goal: S,
    pub desc: D,
    /// `Do` steps allowed while this entry is on top; `None` for the main goal.
    pub do_budget: Option<u32>,
    /// `Do` steps taken while this entry was on top.
    pub do_taken: u32,
}

/// A goal stack of capacity L. Pushing and popping never allocate once the stack is built.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalStack<S, D> {
    entries: Vec<GoalEntry<S, D>>,
    capacity: usize,
}

impl<S: Copy, D: Copy> GoalStack<S, D> {
    /// G₁ = {(g₁, d^g₁)} with capacity `capacity` (L ≥ 1).
    pub fn new(capacity: usize, goal: S, desc: D) -> Self {
        assert!(capacity >= 1, "goal stack capacity L must be at least 1");
        let mut entries = Vec::with_capacity(capacity);
        entries.push(GoalEntry {
            goal,
            desc,
            do_budget: None,
            do_taken: 0,
        });
        GoalStack { entries, capacity }
    }

    /// Reuses the storage for a new episode's G₁.
    pub fn reset(&mut self, goal: S, desc: D) {
        self.entries.clear();
        self.entries.push(GoalEntry {
            goal,
            desc,
            do_budget: None,
            do_taken: 0,
        });
    }

    /// L, the most entries the stack can hold.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// |G|.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True once the main goal has been popped.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// `Sub` is legal only while |G| < L.
    pub fn is_full(&self) -> bool {
        self.entries.len() >= self.capacity
    }

    /// G.top(): the goal executed now, g_t.
    pub fn top(&self) -> Option<&GoalEntry<S, D>> {
        self.entries.last()
    }

    pub fn top_mut(&mut self) -> Option<&mut GoalEntry<S, D>> {
        self.entries.last_mut()
    }

    /// The main goal g₁ at the bottom.
    pub fn main(&self) -> Option<&GoalEntry<S, D>> {
        self.entries.first()
    }

    /// Entries bottom to top.
    pub fn entries(&self) -> &[GoalEntry<S, D>] {
        &self.entries
    }

    /// `Goal`: the top description becomes `desc`.
    pub fn replace_top_desc(&mut self, desc: D) {
        if let Some(top) = self.entries.last_mut() {
            top.desc = desc;
        }
    }

    /// `Sub`: pushes a subgoal with its `Do` budget. Returns false (and changes nothing) when full.
    pub fn push(&mut self, goal: S, desc: D, do_budget: u32) -> bool {
        if self.is_full() {
            return false;
        }
        self.entries.push(GoalEntry {
            goal,
            desc,
            do_budget: Some(do_budget),
            do_taken: 0,
        });
        true
    }

    /// `Done`: pops the top entry.
    pub fn pop(&mut self) -> Option<GoalEntry<S, D>> {
        self.entries.pop()
    }
}
