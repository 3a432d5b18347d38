//! Data-parallel training's ranks: each rolls out its share of an iteration's batch, the
//! gradients are summed across the ranks, and every rank takes the same optimiser step, so the
//! ranks' parameters never part (habitat-lab's DD-PPO, CleanRL's `ppo_atari_multigpu.py`).
//!
//! A [`Collective`] is what the ranks share: element-wise sums and a barrier. [`Single`] is one
//! process (no rank to share with); [`Threads`] is ranks as threads of one process (the tests);
//! `Mpi` (cargo feature `mpi`) is ranks as processes under `mpirun` or `srun`.

use std::sync::{Arc, Barrier, Mutex};

use burn::module::{Module, ModuleVisitor, Param, ParamId};
use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor, TensorData};

/// The ranks of one run and what they share.
pub trait Collective: Send + Sync {
    /// This process's rank, 0 ≤ rank < size; rank 0 alone writes the run directory.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// Every rank's `buf`, summed element-wise, into every rank's `buf`.
    fn sum_f32(&self, buf: &mut [f32]);
    /// The same for `f64` (counts and statistics: exact for integers below 2⁵³).
    fn sum_f64(&self, buf: &mut [f64]);
    /// Returns once every rank has called it.
    fn barrier(&self) {
        self.sum_f64(&mut [0.0]);
    }
}

/// One process, one rank: every sum is the buffer itself.
#[derive(Clone, Copy, Debug, Default)]
pub struct Single;

impl Collective for Single {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn sum_f32(&self, _: &mut [f32]) {}
    fn sum_f64(&self, _: &mut [f64]) {}
}

/// Ranks as threads of one process: a sum adds the ranks' buffers in rank order, so it is the
/// same on every rank and does not depend on which thread came first.
pub struct Threads {
    rank: usize,
    shared: Arc<Shared>,
}

struct Shared {
    size: usize,
    barrier: Barrier,
    f32s: Mutex<Vec<Vec<f32>>>,
    f64s: Mutex<Vec<Vec<f64>>>,
}

impl Threads {
    /// `size` ranks, one handle each (hand handle r to the thread of rank r).
    pub fn group(size: usize) -> Vec<Threads> {
        assert!(size >= 1, "a group has at least one rank");
        let shared = Arc::new(Shared {
            size,
            barrier: Barrier::new(size),
            f32s: Mutex::new(vec![Vec::new(); size]),
            f64s: Mutex::new(vec![Vec::new(); size]),
        });
        (0..size)
            .map(|rank| Threads {
                rank,
                shared: shared.clone(),
            })
            .collect()
    }

    fn sum<T: Copy + std::ops::Add<Output = T>>(&self, slots: &Mutex<Vec<Vec<T>>>, buf: &mut [T]) {
        slots.lock().unwrap()[self.rank] = buf.to_vec();
        self.shared.barrier.wait();
        {
            let slots = slots.lock().unwrap();
            assert!(
                slots.iter().all(|s| s.len() == buf.len()),
                "ranks summed buffers of different lengths"
            );
            for (i, b) in buf.iter_mut().enumerate() {
                *b = slots[1..].iter().fold(slots[0][i], |acc, s| acc + s[i]);
            }
        }
        // Nobody writes the next sum's slot before every rank has read this one's.
        self.shared.barrier.wait();
    }
}

impl Collective for Threads {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.shared.size
    }
    fn sum_f32(&self, buf: &mut [f32]) {
        self.sum(&self.shared.f32s, buf);
    }
    fn sum_f64(&self, buf: &mut [f64]) {
        self.sum(&self.shared.f64s, buf);
    }
}

/// Ranks as MPI processes (`mpirun -np N hari pretrain …`, or `srun` under Slurm): sums are
/// `MPI_Allreduce` over `MPI_COMM_WORLD`.
#[cfg(feature = "mpi")]
pub struct Mpi {
    world: mpi::topology::SimpleCommunicator,
    // Finalises MPI when dropped, after the communicator.
    _universe: mpi::environment::Universe,
}

#[cfg(feature = "mpi")]
impl Mpi {
    /// Initialises MPI (a process started without `mpirun` is a world of one).
    pub fn init() -> anyhow::Result<Self> {
        use mpi::traits::Communicator;
        let universe = mpi::initialize()
            .ok_or_else(|| anyhow::anyhow!("MPI was already initialised in this process"))?;
        let world = universe.world();
        anyhow::ensure!(world.size() >= 1, "MPI reports an empty world");
        Ok(Mpi {
            world,
            _universe: universe,
        })
    }
}

// The communicator is used from the training thread only; burn-train runs the strategy (and so
// every collective call) on the thread that launched it.
#[cfg(feature = "mpi")]
unsafe impl Send for Mpi {}
#[cfg(feature = "mpi")]
unsafe impl Sync for Mpi {}

#[cfg(feature = "mpi")]
impl Collective for Mpi {
    fn rank(&self) -> usize {
        use mpi::traits::Communicator;
        self.world.rank() as usize
    }
    fn size(&self) -> usize {
        use mpi::traits::Communicator;
        self.world.size() as usize
    }
    fn sum_f32(&self, buf: &mut [f32]) {
        use mpi::collective::SystemOperation;
        use mpi::traits::CommunicatorCollectives;
        let send = buf.to_vec();
        self.world
            .all_reduce_into(&send[..], buf, SystemOperation::sum());
    }
    fn sum_f64(&self, buf: &mut [f64]) {
        use mpi::collective::SystemOperation;
        use mpi::traits::CommunicatorCollectives;
        let send = buf.to_vec();
        self.world
            .all_reduce_into(&send[..], buf, SystemOperation::sum());
    }
}

/// The collective of this process: MPI's world when built with `mpi`, otherwise [`Single`]
/// (refused when an MPI launcher started several: they would train apart over the same files).
pub fn of_process() -> anyhow::Result<Arc<dyn Collective>> {
    #[cfg(feature = "mpi")]
    {
        Ok(Arc::new(Mpi::init()?))
    }
    #[cfg(not(feature = "mpi"))]
    {
        let ranks = launched_ranks();
        anyhow::ensure!(
            ranks <= 1,
            "started as one of {ranks} MPI ranks by a build without MPI (build with `--features mpi`)"
        );
        Ok(Arc::new(Single))
    }
}

/// The number of ranks an MPI launcher started this process as one of (Open MPI's `mpirun` sets
/// `OMPI_COMM_WORLD_SIZE`, Slurm's `srun` with PMI `PMI_SIZE`); 1 when started alone.
pub fn launched_ranks() -> usize {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"]
        .iter()
        .find_map(|v| std::env::var(v).ok()?.parse().ok())
        .unwrap_or(1)
}

/// `grads` of `model`'s parameters summed across the ranks (one sum over every parameter's
/// gradient, flattened in the module's order). A parameter without a gradient on a rank counts
/// as zeros there, and gets one wherever any rank had one. With one rank, `grads` unchanged.
pub fn sum_gradients<M: Module>(
    grads: GradientsParams,
    model: &M,
    device: &Device,
    c: &dyn Collective,
) -> GradientsParams {
    if c.size() == 1 {
        return grads;
    }
    let mut gather = Gather {
        grads,
        params: Vec::new(),
        flat: Vec::new(),
    };
    model.visit(&mut gather);
    let Gather {
        mut grads,
        params,
        mut flat,
    } = gather;
    // Presence flags ride in the same sum: a count of the ranks that had each gradient.
    flat.extend(params.iter().map(|p| if p.present { 1.0 } else { 0.0 }));
    c.sum_f32(&mut flat);
    let (values, present) = flat.split_at(flat.len() - params.len());
    let mut offset = 0;
    for (p, &count) in params.iter().zip(present) {
        let n: usize = p.shape.iter().product();
        if count > 0.0 {
            let data = TensorData::new(values[offset..offset + n].to_vec(), p.shape.clone());
            p.register(&mut grads, data, device);
        }
        offset += n;
    }
    grads
}

/// The sum of every float parameter value of `model`, and of their squares (to compare ranks).
pub fn checksum<M: Module>(model: &M) -> [f64; 2] {
    struct Sums([f64; 2]);
    impl ModuleVisitor for Sums {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            let data = param.val().into_data().convert::<f32>();
            for &x in data.as_slice::<f32>().expect("converted to f32") {
                self.0[0] += x as f64;
                self.0[1] += (x as f64) * (x as f64);
            }
        }
    }
    let mut sums = Sums([0.0; 2]);
    model.visit(&mut sums);
    sums.0
}

/// One float parameter's place in the flattened gradient.
struct Slot {
    id: ParamId,
    shape: Vec<usize>,
    rank: usize,
    present: bool,
}

impl Slot {
    fn register(&self, grads: &mut GradientsParams, data: TensorData, device: &Device) {
        macro_rules! reg {
            ($($d:literal),*) => {
                match self.rank {
                    $($d => grads.register::<$d>(self.id, Tensor::<$d>::from_data(data, device)),)*
                    r => panic!("a parameter of rank {r}: gradients are summed up to rank 6"),
                }
            };
        }
        reg!(1, 2, 3, 4, 5, 6)
    }
}

/// Takes every float parameter's gradient out of `grads` into `flat`, in the module's order.
struct Gather {
    grads: GradientsParams,
    params: Vec<Slot>,
    flat: Vec<f32>,
}

impl ModuleVisitor for Gather {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let shape = param.val().dims().to_vec();
        let n: usize = shape.iter().product();
        let present = match self.grads.remove::<D>(param.id) {
            Some(g) => {
                let data = g.into_data().convert::<f32>();
                self.flat.extend_from_slice(
                    data.as_slice::<f32>()
                        .expect("a gradient converted to f32 reads as f32"),
                );
                true
            }
            None => {
                self.flat.extend(std::iter::repeat_n(0.0, n));
                false
            }
        };
        self.params.push(Slot {
            id: param.id,
            shape,
            rank: D,
            present,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_ranks_sum_in_rank_order_on_every_rank() {
        let group = Threads::group(3);
        let out: Vec<Vec<f32>> = std::thread::scope(|s| {
            let hs: Vec<_> = group
                .iter()
                .map(|c| {
                    s.spawn(move || {
                        let r = c.rank() as f32;
                        let mut a = vec![r, 1e8, -1e8 + r];
                        c.sum_f32(&mut a);
                        let mut b = [r as f64 * 0.5];
                        c.sum_f64(&mut b);
                        a.push(b[0] as f32);
                        a
                    })
                })
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        let expect = vec![
            3.0,
            (1e8f32 + 1e8) + 1e8,
            ((-1e8f32) + (-1e8 + 1.0)) + (-1e8 + 2.0),
            1.5,
        ];
        for o in &out {
            assert_eq!(o, &expect);
        }
    }

    #[test]
    fn one_rank_sums_nothing() {
        let mut a = [1.0f32, 2.0];
        Single.sum_f32(&mut a);
        assert_eq!(a, [1.0, 2.0]);
        assert_eq!((Single.rank(), Single.size()), (0, 1));
    }
}
