//! Agents evaluated on the frozen π̂, one executor per kind for a whole experiment.

use std::collections::HashMap;
use std::hash::{DefaultHasher, Hash as _, Hasher as _};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use burn::module::{ModuleVisitor, Param};
use burn::tensor::Tensor;

use crate::agents::exec::Exec;
use crate::agents::learned::{Decoding, LearnedIntention};
use crate::eval::{EvalRow, run_agent};
use crate::framework::{EpisodeResult, IntentionPolicy};
use crate::han::assistant::HanAssistant;
use crate::han::tasks::Split;
use crate::han::world::World;
use crate::model::{ExecutionModel, IntentionActor};

use super::Variant;
use super::pipeline::Pipeline;

/// An intention policy to evaluate: a ready-made one, or the learned ψθ with its decoding, which
/// reads π̂'s shared outputs and is therefore built per run.
pub enum Agent<'a> {
    Policy(Box<dyn IntentionPolicy>),
    Learned(&'a IntentionActor, Decoding),
}

/// One table row to evaluate: `name`, the agent its maker builds (once per run, on the thread
/// that runs it), in variant `v` on split `s`.
pub struct RowJob<'a> {
    pub name: String,
    pub v: &'a Variant,
    pub s: Split,
    pub agent: MakeAgent<'a>,
}

/// Builds an agent for one run.
pub type MakeAgent<'a> = Box<dyn Fn() -> anyhow::Result<Agent<'a>> + Sync + 'a>;

impl<'a> RowJob<'a> {
    pub fn new(
        name: impl Into<String>,
        v: &'a Variant,
        s: Split,
        agent: impl Fn() -> anyhow::Result<Agent<'a>> + Sync + 'a,
    ) -> Self {
        RowJob {
            name: name.into(),
            v,
            s,
            agent: Box::new(agent),
        }
    }
}

/// Evaluations a pipeline has run, by everything that decides their episodes: π̂'s parameters,
/// the intention environment, the executor (plain or skyline), the split and the agent (a
/// ready-made policy's [`IntentionPolicy::identity`], or ψθ's parameters and decoding). The
/// tasks, the batch and each split's stream are the pipeline's, so a run with the same key has
/// the same episodes, and the experiments of one command (`all`: seeds' ψθ seed 1 is main's ψθ,
/// as are the sweeps' base points) evaluate each once.
#[derive(Default)]
pub struct Memo {
    runs: Mutex<HashMap<RunKey, Vec<EpisodeResult<World>>>>,
    reused: AtomicUsize,
}

#[derive(Clone, PartialEq, Eq, Hash)]
struct RunKey {
    /// π̂'s [`fingerprint`].
    exec: u64,
    env: String,
    skyline: bool,
    split: Split,
    agent: String,
    /// The episodes carry their steps.
    recorded: bool,
}

impl Memo {
    /// How many runs were answered from the memo.
    pub fn reused(&self) -> usize {
        self.reused.load(Ordering::Relaxed)
    }

    /// The episodes of `key`'s run, if it ran.
    fn get(&self, key: &RunKey) -> Option<Vec<EpisodeResult<World>>> {
        let runs = self.runs.lock().unwrap_or_else(|e| e.into_inner());
        let hit = runs.get(key)?.clone();
        self.reused.fetch_add(1, Ordering::Relaxed);
        Some(hit)
    }

    /// Keeps `key`'s episodes; a recorded run also answers the same run unrecorded (its
    /// episodes without their steps).
    fn put(&self, key: RunKey, results: &[EpisodeResult<World>]) {
        let mut runs = self.runs.lock().unwrap_or_else(|e| e.into_inner());
        if key.recorded {
            let bare = RunKey {
                recorded: false,
                ..key.clone()
            };
            runs.entry(bare).or_insert_with(|| {
                results
                    .iter()
                    .map(|e| EpisodeResult {
                        steps: Vec::new(),
                        ..e.clone()
                    })
                    .collect()
            });
        }
        runs.entry(key).or_insert_with(|| results.to_vec());
    }
}

/// A fingerprint of every parameter of `m` (shapes and bits): two loads of one stage agree.
fn fingerprint(m: &impl burn::module::Module) -> u64 {
    struct Bits(DefaultHasher);
    impl ModuleVisitor for Bits {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            let value = param.val();
            value.dims().hash(&mut self.0);
            let data = value.into_data().convert::<f32>();
            for x in data.as_slice::<f32>().expect("converted to f32") {
                x.to_bits().hash(&mut self.0);
            }
        }
    }
    let mut bits = Bits(DefaultHasher::new());
    m.visit(&mut bits);
    bits.0.finish()
}

/// Runs agents on the frozen π̂. It keeps one π̂ executor per kind (plain and skyline) for all
/// its runs, so each description is encoded once per experiment, not once per (agent, split).
pub struct Evaluator<'p> {
    pub p: &'p Pipeline,
    plain: Exec,
    skyline: Exec,
    /// π̂'s [`fingerprint`], part of every [`RunKey`].
    exec_id: u64,
    /// The second evaluator, kept (with its encodings) from one [`Evaluator::par_map`] to the next.
    fork: Option<Box<Evaluator<'p>>>,
}

impl<'p> Evaluator<'p> {
    pub fn new(p: &'p Pipeline, exec_model: &ExecutionModel) -> Self {
        Evaluator {
            p,
            plain: Exec::new(p.learned_exec(exec_model), false),
            skyline: Exec::new(p.learned_exec(exec_model), true),
            exec_id: fingerprint(exec_model),
            fork: None,
        }
    }

    /// `job(ev, i)` for every i in `0..n`, on this evaluator and a second one side by side (one
    /// per worker of the CPU pool, each taking the next job when it is done), the results in
    /// index order. Which evaluator runs a job does not change its result: every run draws from
    /// its own split's stream, and an encoding of a description is the same bits whichever run
    /// computed it (`tests/train.rs` checks Table 1 against one evaluator's). On a
    /// one-thread pool the jobs run here, in order.
    pub fn par_map<R: Send>(
        &mut self,
        n: usize,
        job: impl Fn(&mut Evaluator<'p>, usize) -> anyhow::Result<R> + Sync,
    ) -> anyhow::Result<Vec<R>> {
        if n < 2 || rayon::current_num_threads() < 2 {
            return (0..n).map(|i| job(self, i)).collect();
        }
        let mut fork = match self.fork.take() {
            Some(f) => f,
            None => Box::new(Evaluator::new(self.p, self.plain.model())),
        };
        let next = AtomicUsize::new(0);
        let done: Mutex<Vec<Option<anyhow::Result<R>>>> =
            Mutex::new((0..n).map(|_| None).collect());
        let work = |ev: &mut Evaluator<'p>| {
            loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let r = job(ev, i);
                let failed = r.is_err();
                done.lock().unwrap_or_else(|e| e.into_inner())[i] = Some(r);
                if failed {
                    // The other evaluator finishes the job it holds and stops.
                    next.store(n, Ordering::Relaxed);
                }
            }
        };
        rayon::join(|| work(self), || work(&mut fork));
        self.fork = Some(fork);
        let done = done.into_inner().unwrap_or_else(|e| e.into_inner());
        // The first failure in job order; the jobs it stopped never ran.
        let mut out = Vec::with_capacity(n);
        let mut skipped = false;
        for r in done {
            match r {
                Some(Ok(r)) => out.push(r),
                Some(Err(e)) => return Err(e),
                None => skipped = true,
            }
        }
        anyhow::ensure!(!skipped, "an evaluation job did not run");
        Ok(out)
    }

    /// Runs `agent` on split `s` in variant `v`.
    pub fn run(
        &mut self,
        v: &Variant,
        s: Split,
        agent: Agent,
        record: bool,
    ) -> anyhow::Result<Vec<EpisodeResult<World>>> {
        let p = self.p;
        let env = v.env(&p.preset);
        let identity = match &agent {
            Agent::Policy(psi) => psi.identity(),
            Agent::Learned(actor, decoding) => {
                Some(format!("ψθ {decoding:?} {:016x}", fingerprint(*actor)))
            }
        };
        let key = identity.map(|agent| RunKey {
            exec: self.exec_id,
            env: format!("{env:?}"),
            skyline: v.skyline,
            split: s,
            agent,
            recorded: record,
        });
        if let Some(hit) = key.as_ref().and_then(|k| p.memo.get(k)) {
            return Ok(hit);
        }
        let assistant = HanAssistant::new(p.preset.l_max)?;
        let tasks = p.tasks(s)?;
        let exec = if v.skyline {
            &mut self.skyline
        } else {
            &mut self.plain
        };
        let mut psi: Box<dyn IntentionPolicy> = match agent {
            Agent::Policy(psi) => psi,
            Agent::Learned(actor, decoding) => Box::new(LearnedIntention::new(
                actor.clone(),
                p.backend.device(),
                exec.features(),
                decoding,
            )),
        };
        let mut rng = crate::eval::split_rng(p.preset.seed, s);
        let results = run_agent(
            &p.world.world,
            &assistant,
            &env,
            &tasks,
            exec,
            &mut *psi,
            &mut rng,
            p.preset.eval_batch,
            record,
        );
        if let Some(k) = key {
            p.memo.put(k, &results);
        }
        Ok(results)
    }

    /// [`Evaluator::run`] of the agent `agent` makes on each split of `splits`, side by side
    /// ([`Evaluator::par_map`]); the results in `splits`' order.
    pub fn run_splits<'a>(
        &mut self,
        v: &Variant,
        splits: &[Split],
        agent: impl Fn() -> anyhow::Result<Agent<'a>> + Sync,
        record: bool,
    ) -> anyhow::Result<Vec<Vec<EpisodeResult<World>>>> {
        self.par_map(splits.len(), |ev, i| ev.run(v, splits[i], agent()?, record))
    }

    /// The table rows of `jobs`, side by side ([`Evaluator::par_map`]), in `jobs`' order.
    pub fn rows(&mut self, jobs: &[RowJob]) -> anyhow::Result<Vec<EvalRow>> {
        self.par_map(jobs.len(), |ev, i| {
            let j = &jobs[i];
            ev.row(&j.name, j.v, j.s, (j.agent)()?)
        })
    }

    /// [`Evaluator::run`] aggregated into one table row named `name`.
    pub fn row(
        &mut self,
        name: &str,
        v: &Variant,
        s: Split,
        agent: Agent,
    ) -> anyhow::Result<EvalRow> {
        Ok(EvalRow::from_results(
            name,
            s,
            &self.run(v, s, agent, false)?,
        ))
    }
}
