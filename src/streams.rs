//! Every random stream of the project, in one table. Each stream's seed is the run's seed mixed
//! with the stream's own salt (and an index where a stream has one per iteration, split or
//! episode), so no two streams share draws and adding draws to one moves no other. The values are
//! those the committed stages and tables were made with: changing one changes their numbers.

use rand::{Rng as _, SeedableRng};

use crate::framework::Rng;

/// Golden-ratio multiplier (Fibonacci hashing): spreads consecutive indices over all 64 bits.
const SPREAD: u64 = 0x9e37_79b9_7f4a_7c15;

/// One random stream and what it indexes.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Stream {
    /// The nine data splits of §5, drawn from the world's houses (`han::tasks`).
    Datasets,
    /// Turning and mirroring procedural house `index` (`han::generator`; its `Pcg64` takes the
    /// seed through `rng_for`).
    HouseTurn,
    /// DAgger iteration `it`: the batch's tasks, descriptions, events and β draws; each shard
    /// then draws its own seed from it.
    DaggerIteration(usize),
    /// Which pre-training validation tasks π̂'s validation runs (the run's seed itself).
    DaggerValidationTasks,
    /// π̂'s validation episodes ([`crate::train::dagger::exec_success`]): fixed at 0, the same
    /// whatever the run's seed.
    ExecValidation,
    /// A2C iteration `it`: the batch's tasks and the rollouts (with `a2c.shards` > 1, each
    /// shard then draws its own seed from it).
    A2cIteration(usize),
    /// ψθ's validation during A2C training.
    A2cValidation,
    /// Every evaluation run on the split of index `s` (`Split as u64`; one per (agent, split), so
    /// adding an agent or a split changes no other row). An index, so that this table needs
    /// nothing from HAN (whose data splits and houses draw from it).
    Evaluation(u64),
    /// Episode `id` of a `hari play` session.
    PlayEpisode(u64),
}

impl Stream {
    /// The stream's seed under the run's `seed`.
    pub fn seed(self, seed: u64) -> u64 {
        match self {
            Stream::Datasets => seed ^ 0x5eed_da7a,
            Stream::HouseTurn => seed ^ 0x7475_726e,
            Stream::DaggerIteration(it) => seed ^ (it as u64).wrapping_mul(SPREAD),
            Stream::DaggerValidationTasks => seed,
            Stream::ExecValidation => 0,
            Stream::A2cIteration(it) => seed ^ 0xa2c ^ (it as u64).wrapping_mul(SPREAD),
            Stream::A2cValidation => seed ^ 0xe7a1,
            Stream::Evaluation(s) => seed ^ (s << 8),
            Stream::PlayEpisode(id) => seed ^ id.wrapping_mul(SPREAD),
        }
    }

    /// The stream's generator under the run's `seed`.
    pub fn rng(self, seed: u64) -> Rng {
        Rng::seed_from_u64(self.seed(seed))
    }
}

/// The seed of burn's device generator (parameter initialisation and dropout) for iteration
/// `it` of a trainer run with `seed`.
pub fn device_seed(seed: u64, it: usize) -> u64 {
    seed.wrapping_add(it as u64)
}

/// A batch's shards: `shards` contiguous shares of `items`, each with its own stream drawn from
/// the iteration's `rng` in shard order. One process rolls them out side by side; rank r of a
/// data-parallel run rolls out shard r alone, so both draw them here (DAgger's and A2C's).
pub fn shard_streams<'a, T>(items: &'a [T], shards: usize, rng: &mut Rng) -> Vec<(&'a [T], Rng)> {
    let per = items.len().div_ceil(shards);
    items
        .chunks(per)
        .map(|c| (c, Rng::seed_from_u64(rng.random())))
        .collect()
}
