//! One episode played with a person in the loop, driven one intention step at a time.
//!
//! The step loop is the framework's ([`crate::framework::Rollout`]) for a batch of one: π̂
//! updates its belief, ψθ chooses, the intention environment steps. What differs is who answers:
//! in [`Mode::Assist`] the episode pauses on every request until the person answers it; in
//! [`Mode::Agent`] the person chooses every intention (and the move a `Do` makes) and the
//! simulated assistant answers.

use rand::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::framework::{
    Assistant, EpisodeResult, ExecView, ExecutionPolicy, Intention, IntentionEnvConfig,
    IntentionEpisode, IntentionObs, IntentionPolicy, Rng, StepRecord, Task,
};
use crate::han::assistant::HanAssistant;
use crate::han::description::{DescKind, HanDesc};
use crate::han::house::UNREACHABLE;
use crate::han::tasks::{HanTask, Split};
use crate::han::world::{HanState, World};

/// Which side the person takes.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// The person is the assistant of a trained agent: answers its Cur, Goal and Sub requests.
    Assist,
    /// The person is the agent: sees what the agent sees and chooses every intention.
    Agent,
}

impl Mode {
    pub fn parse(s: &str) -> Result<Mode, String> {
        match s {
            "assist" => Ok(Mode::Assist),
            "agent" => Ok(Mode::Agent),
            _ => Err(format!("mode '{s}': expected assist or agent")),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Mode::Assist => "assist",
            Mode::Agent => "agent",
        }
    }
}

/// The agent a person assists: π̂ and ψθ, each prepared for one episode.
pub struct AgentPair {
    pub exec: Box<dyn ExecutionPolicy<World>>,
    pub policy: Box<dyn IntentionPolicy>,
}

/// A person's answer to a request (the body of `POST /api/episodes/N/answer`, and as logged).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged, deny_unknown_fields)]
pub enum Answer {
    /// Cur or Goal: the indices of [`World::edit_candidates`] to keep in the description.
    Keep { keep: Vec<usize> },
    /// Sub: the subgoal viewpoint.
    Node { node: u16 },
}

/// A person's choice of intention in [`Mode::Agent`]; `Do` needs the index of the move among
/// the viewpoint's neighbours.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Act {
    pub intention: Intention,
    pub r#move: Option<usize>,
}

/// Why a person's input cannot be applied now (the message says what is expected).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PlayError {
    #[error("the episode has ended ({0}); start a new one")]
    Over(String),
    #[error("{0}")]
    NotNow(String),
    #[error("{0}")]
    Invalid(String),
}

/// An assistant whose answer is the one a person gave (ρ_A and ω_A of a human).
struct PersonAnswer {
    desc: HanDesc,
    sub: HanState,
}

impl Assistant<World> for PersonAnswer {
    fn describe_state(&self, _: &World, _: HanState, _: HanDesc, _: &mut Rng) -> HanDesc {
        self.desc
    }
    fn describe_goal(&self, _: &World, _: HanState, _: HanDesc, _: &mut Rng) -> HanDesc {
        self.desc
    }
    fn propose_subgoal(
        &self,
        w: &World,
        s: HanState,
        _: HanState,
        _: &mut Rng,
    ) -> (HanState, HanDesc) {
        (self.sub, HanAssistant::subgoal_desc(w, s, self.sub))
    }
}

/// What the simulated assistant would answer to a pending request: the person starts from it.
#[derive(Clone, Debug, PartialEq)]
pub enum Proposal {
    /// Cur / Goal: the dense description of `desc.node` (a selection of its edit candidates).
    Describe { desc: HanDesc, keep: Vec<usize> },
    /// Sub: ω_A's subgoal.
    Subgoal { node: u16 },
}

impl Proposal {
    /// The answer that accepts the proposal as it is (what the log records as proposed).
    pub fn answer(&self) -> Answer {
        match self {
            Proposal::Describe { keep, .. } => Answer::Keep { keep: keep.clone() },
            Proposal::Subgoal { node } => Answer::Node { node: *node },
        }
    }
}

/// One episode in progress (or ended) with a person in the loop.
pub struct PlayEpisode {
    pub id: u64,
    pub mode: Mode,
    pub split: Split,
    /// Index of the task in its split's dataset.
    pub index: usize,
    pub han: HanTask,
    pub task: Task<World>,
    pub ep: IntentionEpisode<World>,
    pub cfg: IntentionEnvConfig,
    rng: Rng,
    agent: Option<AgentPair>,
    /// π̂'s view at the step the agent is paused on (its a^do, should the person be asked).
    view: ExecView<u16>,
    /// Assist mode: the request the agent made and the person has not answered yet.
    pub pending: Option<Intention>,
    pub steps: Vec<StepRecord<World>>,
    totals: (f32, f32),
    pub result: Option<EpisodeResult<World>>,
}

impl PlayEpisode {
    /// Starts task `han` (index `index` of `split`). `agent` is the assisted agent (assist mode
    /// only); `seed` fixes every random draw of the episode, so that replaying the person's
    /// inputs reproduces it.
    #[allow(clippy::too_many_arguments)]
    pub fn start(
        world: &World,
        cfg: &IntentionEnvConfig,
        assistant: &HanAssistant,
        id: u64,
        mode: Mode,
        split: Split,
        index: usize,
        han: HanTask,
        task: Task<World>,
        agent: Option<AgentPair>,
        seed: u64,
    ) -> Self {
        let mut rng = Rng::seed_from_u64(seed);
        // The order of the rollout's draws: episode, then π̂ and ψθ reset.
        let ep = IntentionEpisode::new(world, cfg, &task, &mut rng);
        let mut agent = agent;
        if let Some(a) = agent.as_mut() {
            a.exec.reset(1);
            a.policy.reset(1, &mut rng);
        }
        let mut p = PlayEpisode {
            id,
            mode,
            split,
            index,
            han,
            task,
            ep,
            cfg: cfg.clone(),
            rng,
            agent,
            view: ExecView::default(),
            pending: None,
            steps: Vec::new(),
            totals: (0.0, 0.0),
            result: None,
        };
        p.advance(world, assistant);
        p
    }

    pub fn is_over(&self) -> bool {
        self.result.is_some()
    }

    fn check_running(&self) -> Result<(), PlayError> {
        match &self.result {
            Some(r) => Err(PlayError::Over(format!(
                "{}, task error {}",
                if r.success { "success" } else { "failure" },
                r.task_error
            ))),
            None => Ok(()),
        }
    }

    /// Assist mode: runs π̂ and ψθ until the agent asks something or the episode ends.
    fn advance(&mut self, world: &World, assistant: &HanAssistant) {
        while self.pending.is_none() && !self.ep.is_over() {
            let Some(agent) = self.agent.as_mut() else {
                return;
            };
            let input = self.ep.exec_input(0, self.cfg.belief_advances);
            let mut views = [ExecView::default()];
            agent.exec.step(world, &[input], &mut self.rng, &mut views);
            let obs = IntentionObs::new(0, &self.ep, &views[0]);
            let mut chosen = [Intention::Done];
            agent.policy.act(&[obs], &mut self.rng, &mut chosen);
            self.view = views[0];
            // An uncooperative assistant answers a random request: the person is not asked.
            if chosen[0].is_request() && !self.cfg.uncooperative {
                self.pending = Some(chosen[0]);
                return;
            }
            let a_do = self.view.a_do();
            self.apply(world, assistant, chosen[0], a_do);
        }
    }

    /// One step of the intention environment, recorded as a rollout records it.
    fn apply<A: Assistant<World>>(
        &mut self,
        world: &World,
        assistant: &A,
        asked: Intention,
        a_do: Option<u16>,
    ) {
        let ep = &mut self.ep;
        let (state, stack) = (
            ep.state,
            ep.stack.entries().iter().map(|g| g.goal).collect(),
        );
        let out = ep.step(world, assistant, &self.cfg, asked, a_do, &mut self.rng);
        self.totals.0 += out.cost;
        self.totals.1 += out.shaped_cost;
        self.steps.push(StepRecord::after(ep, state, stack, out));
        if let Some(end) = out.end {
            let steps = self.steps.clone();
            self.result = Some(EpisodeResult::of(
                world,
                &self.cfg,
                ep,
                end,
                self.totals,
                steps,
            ));
        }
    }

    /// What the simulated assistant would answer to the pending request.
    pub fn proposal(&self, world: &World, assistant: &HanAssistant) -> Option<Proposal> {
        let asked = self.pending?;
        let (s, top) = (self.ep.state, self.ep.stack.top()?.goal);
        let mut rng = Rng::seed_from_u64(0); // the simulated assistant draws nothing
        let desc = match asked {
            Intention::Cur => assistant.describe_state(world, s, self.ep.state_desc, &mut rng),
            Intention::Goal => assistant.describe_goal(world, top, self.ep.state_desc, &mut rng),
            Intention::Sub => {
                return Some(Proposal::Subgoal {
                    node: assistant.subgoal(world, s, top).node,
                });
            }
            _ => return None,
        };
        let mask = world
            .dense_mask(desc)
            .expect("ρ_A answers with a dense description");
        Some(Proposal::Describe {
            desc,
            keep: (0..32).filter(|k| mask & (1 << k) != 0).collect(),
        })
    }

    /// Checks a person's answer to the pending request without applying it.
    pub fn validate_answer(
        &self,
        world: &World,
        assistant: &HanAssistant,
        answer: &Answer,
    ) -> Result<(), PlayError> {
        self.answer_checked(world, assistant, answer).map(|_| ())
    }

    /// Assist mode: the person's answer to the pending request; the agent then goes on until
    /// its next request or the episode's end.
    pub fn answer(
        &mut self,
        world: &World,
        assistant: &HanAssistant,
        answer: &Answer,
    ) -> Result<(), PlayError> {
        let (asked, person) = self.answer_checked(world, assistant, answer)?;
        self.pending = None;
        let a_do = self.view.a_do();
        self.apply(world, &person, asked, a_do);
        self.advance(world, assistant);
        Ok(())
    }

    fn answer_checked(
        &self,
        world: &World,
        assistant: &HanAssistant,
        answer: &Answer,
    ) -> Result<(Intention, PersonAnswer), PlayError> {
        self.check_running()?;
        let Some(asked) = self.pending else {
            return Err(PlayError::NotNow(match self.mode {
                Mode::Agent => "this episode is played by a person: send an intention to \
                                /act, there is nothing to answer"
                    .into(),
                Mode::Assist => "the agent has not asked anything yet".into(),
            }));
        };
        Ok((asked, self.person_answer(world, assistant, asked, answer)?))
    }

    /// Checks a person's answer against the pending request and turns it into an assistant.
    fn person_answer(
        &self,
        world: &World,
        assistant: &HanAssistant,
        asked: Intention,
        answer: &Answer,
    ) -> Result<PersonAnswer, PlayError> {
        let s = self.ep.state;
        let n = world.house(s.house).len();
        match (self.proposal(world, assistant), answer) {
            (Some(Proposal::Describe { desc, .. }), Answer::Keep { keep }) => {
                let mut all = Vec::new();
                world.edit_candidates(desc.house, desc.node, &mut all);
                let mut mask = 0u32;
                for &k in keep {
                    if k >= all.len() {
                        return Err(PlayError::Invalid(format!(
                            "keep: index {k} is not a feature set of this description \
                             (expected indices 0..{})",
                            all.len()
                        )));
                    }
                    mask |= 1 << k;
                }
                if mask == 0 {
                    return Err(PlayError::Invalid(
                        "keep: an empty description; keep at least one feature set".into(),
                    ));
                }
                let desc = if Some(mask) == world.dense_mask(desc) {
                    desc
                } else {
                    HanDesc {
                        house: desc.house,
                        node: desc.node,
                        kind: DescKind::Edited,
                        extra: mask,
                    }
                };
                Ok(PersonAnswer { desc, sub: s })
            }
            (Some(Proposal::Subgoal { .. }), &Answer::Node { node }) => {
                if node as usize >= n {
                    return Err(PlayError::Invalid(format!(
                        "node: viewpoint {node} is not in house {} (viewpoints 0..{n})",
                        self.han.house
                    )));
                }
                if world.house(s.house).dist(s.node, node) == UNREACHABLE {
                    return Err(PlayError::Invalid(format!(
                        "node: viewpoint {node} cannot be reached from the agent's viewpoint {}",
                        s.node
                    )));
                }
                let sub = HanState {
                    house: s.house,
                    node,
                };
                Ok(PersonAnswer {
                    desc: self.ep.state_desc,
                    sub,
                })
            }
            (_, Answer::Keep { .. }) => Err(PlayError::Invalid(format!(
                "the agent asked {}: answer with {{\"node\": <viewpoint>}}",
                asked.name()
            ))),
            (_, Answer::Node { .. }) => Err(PlayError::Invalid(format!(
                "the agent asked {}: answer with {{\"keep\": [<feature set indices>]}}",
                asked.name()
            ))),
        }
    }

    /// Checks a person's intention without applying it.
    pub fn validate_act(&self, world: &World, act: Act) -> Result<(), PlayError> {
        self.act_checked(world, act).map(|_| ())
    }

    /// Agent mode: the person's intention (and move, for `Do`), answered by the simulated
    /// assistant.
    pub fn act(
        &mut self,
        world: &World,
        assistant: &HanAssistant,
        act: Act,
    ) -> Result<(), PlayError> {
        let a_do = self.act_checked(world, act)?;
        self.apply(world, assistant, act.intention, a_do);
        Ok(())
    }

    /// π̂'s stand-in a^do for the person's act: the chosen neighbour for `Do`.
    fn act_checked(&self, world: &World, act: Act) -> Result<Option<u16>, PlayError> {
        self.check_running()?;
        if self.mode != Mode::Agent {
            return Err(PlayError::NotNow(
                "in assist mode the trained agent chooses; answer its request at /answer".into(),
            ));
        }
        if !self.ep.mask().contains(act.intention) {
            return Err(PlayError::NotNow(format!(
                "{} is not legal now: the goal stack is full (L = {})",
                act.intention.name(),
                self.cfg.stack_size
            )));
        }
        let s = self.ep.state;
        let moves = world.house(s.house).neighbours(s.node);
        match (act.intention, act.r#move) {
            (Intention::Do, Some(k)) => Ok(Some(*moves.get(k).ok_or_else(|| {
                PlayError::Invalid(format!(
                    "move {k}: viewpoint {} has {} moves (0..{})",
                    s.node,
                    moves.len(),
                    moves.len()
                ))
            })?)),
            (Intention::Do, None) => Err(PlayError::Invalid(
                "do needs a move: {\"intention\": \"do\", \"move\": <index>}".into(),
            )),
            (_, Some(_)) => Err(PlayError::Invalid(format!(
                "{} takes no move (only do does)",
                act.intention.name()
            ))),
            (_, None) => Ok(None),
        }
    }
}
