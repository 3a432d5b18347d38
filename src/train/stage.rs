//! One stage runner for both trainers: burn-train's launch, the run directory, checkpoints and
//! resumption, `metrics.csv` (from the trainer's one `Serialize` row), the progress bar and the
//! interrupter. A trainer ([`Trainer`]) supplies only its batch and its validation; the runner
//! takes the update (burn-train's `train_step`, the gradients summed across the ranks of a
//! data-parallel run, `optimizer_step`).
//!
//! With several ranks ([`Collective`]), rank 0 runs the stage as one process would; every other
//! rank takes the same updates from the same checkpoint and writes nothing.
//!
//! burn-train writes metrics and checkpoints on threads of its own. A checkpoint is complete
//! only once they are on disk, so `Checkpointing::save` waits for both before it writes
//! `progress.json`: kill -9 at any point leaves either the previous checkpoint or this one.

use std::sync::{Arc, Mutex};

use burn::data::dataloader::Progress as LoaderProgress;
use burn::optim::AdamConfig;
use burn::tensor::Device;
use burn::train::checkpoint::{Checkpointer, FileCheckpointer, KeepLastNCheckpoints};
use burn::train::metric::store::{Aggregate, EventStoreClient, Split};
use burn::train::metric::{IterationSpeedMetric, LearningRateMetric, LossMetric};
use burn::train::{
    EventProcessorTraining, Interrupter, Learner, LearnerEvent, LearnerModel, LearningCheckpointer,
    SupervisedLearningStrategy, SupervisedTraining, SupervisedTrainingEventProcessor, TrainLoader,
    TrainStep, TrainingComponents, TrainingItem, TrainingStrategy, ValidLoader,
};
use serde::Serialize;

use super::collective::{Collective, checksum, sum_gradients};
use super::learner::{Column, CsvLogger, OnPolicy, StepOutput, cells, renderer};
use super::run::{
    CHECKPOINT_MODEL, CHECKPOINT_OPTIM, CHECKPOINT_SCHEDULER, MetricsCsv, Progress, RunDir,
    checkpoint_dir, progress_bar,
};

/// A trainer on the stage: its model, its row of `metrics.csv`, its batches and its validation.
pub trait Trainer: 'static {
    /// What burn-train's learner trains (its step's output is the trainer's row).
    type Model: LearnerModel + TrainStep<Output = StepOutput<Self::Row>>;
    /// One row of `metrics.csv`: its fields are the columns, in order, each serialised as the
    /// file holds it (the first is the iteration).
    type Row: StageRow;

    /// Iterations of the stage.
    fn total(&self) -> usize;

    /// The input of iteration `it` (from 0) for the current model of `learner`: everything random
    /// in it derives from (seed, it), so that resuming is exact. Its step (the model's
    /// `TrainStep`) rolls out, and returns the loss's gradients and the row without validation.
    fn batch(&self, learner: &Learner<Self::Model>, it: usize)
    -> <Self::Model as TrainStep>::Input;

    /// The validation due after `done` iterations, if any, into `row` (reported above `bar`).
    fn validate(
        &self,
        learner: &Learner<Self::Model>,
        done: usize,
        row: &mut Self::Row,
        bar: &indicatif::ProgressBar,
    );

    /// The progress bar's message after an iteration.
    fn message(&self, row: &Self::Row) -> String;

    /// Write a checkpoint every this many iterations.
    fn checkpoint_every(&self) -> usize;

    /// Writes the finished stage's parameters into `dir`.
    fn finish(&self, model: &Self::Model, dir: &RunDir) -> anyhow::Result<()>;
}

/// A row of `metrics.csv`, numbered by the stage.
pub trait StageRow: Serialize + Default + Send + 'static {
    /// Sets the row's iteration column: iterations done.
    fn set_iteration(&mut self, done: usize);
}

/// How a stage is run, beside its trainer.
pub struct StageOptions<'a> {
    /// The progress bar's label.
    pub label: &'a str,
    /// Adam's learning rate.
    pub learning_rate: f64,
    pub quiet: bool,
    /// burn-train's live dashboard instead of the progress bar.
    pub tui: bool,
    /// Stop (as if interrupted) once this many iterations are done, after checkpointing.
    pub stop_after: Option<usize>,
    /// Stops the run, after checkpointing, at the end of the iteration it is stopped in.
    pub interrupter: Option<Interrupter>,
    /// The ranks that share each update (one process: [`super::collective::Single`]).
    pub collective: Arc<dyn Collective>,
    /// The plain device, where the summed gradients are put back.
    pub device: Device,
}

/// Runs (or resumes) `trainer`'s stage in `dir` from `fresh` with one Adam, on burn-train's
/// learner; returns the trained model on the plain device.
pub fn run<T: Trainer>(
    trainer: T,
    fresh: T::Model,
    opts: &StageOptions,
    dir: &RunDir,
) -> anyhow::Result<T::Model> {
    if opts.collective.rank() > 0 {
        return follow(trainer, fresh, opts, dir);
    }
    let (header, _) = cells(&T::Row::default());
    let launch = Launch::open(dir, &header, opts.interrupter.clone())?;
    ensure_resumable(dir, &launch.progress)?;
    let start = launch.progress.iteration;
    let trainer_total = trainer.total();
    let bar = progress_bar(opts.quiet || opts.tui, opts.label, trainer_total, start);
    // burn-train takes a strategy as an `Arc` and runs it on the launching thread; A2C's frozen
    // π̂ shares its outputs with ψθ through an `Rc`, so a strategy need not be `Send`.
    #[allow(clippy::arc_with_non_send_sync)]
    let strategy = Arc::new(Stage {
        update: Update {
            trainer,
            collective: opts.collective.clone(),
            device: opts.device.clone(),
        },
        stop_after: opts.stop_after,
        bar,
        dir: dir.clone(),
        launch,
        error: Mutex::new(None),
    });
    let mut training =
        strategy
            .launch
            .training(dir, &header, opts.tui, trainer_total, strategy.clone());
    for c in Column::all(&header) {
        training = if c.is_numeric() {
            training.metric_train_numeric(c)
        } else {
            training.metric_train(c)
        };
    }
    let training = training
        .metric_train_numeric(LossMetric::new())
        .metric_train_numeric(LearningRateMetric::new())
        .metric_train_numeric(IterationSpeedMetric::new());
    let learner = Learner::new(fresh, AdamConfig::new().init(), opts.learning_rate);
    let result = training.launch(learner);
    outcome(result, &strategy.error, dir)
}

/// Ranks other than 0: the same updates as rank 0 from its last checkpoint, no validation, no
/// files. Returns the model, which is rank 0's.
fn follow<T: Trainer>(
    trainer: T,
    fresh: T::Model,
    opts: &StageOptions,
    dir: &RunDir,
) -> anyhow::Result<T::Model> {
    let progress = dir.progress()?;
    ensure_resumable(dir, &progress)?;
    let mut learner = Learner::new(fresh, AdamConfig::new().init(), opts.learning_rate);
    if let Some(k) = progress.checkpoint {
        let ckpt = checkpoint_dir(&dir.path);
        // Checkpoint k's record of one part (model, optim, scheduler), its error naming it.
        macro_rules! restore {
            ($name:expr, $what:literal) => {
                FileCheckpointer::new(&ckpt, $name)
                    .restore(k)
                    .map_err(|e| {
                        anyhow::anyhow!("{}: checkpoint {k}'s {}: {e:?}", dir.path.display(), $what)
                    })?
            };
        }
        learner.load_model(restore!(CHECKPOINT_MODEL, "model"));
        learner.load_optim(restore!(CHECKPOINT_OPTIM, "optimiser"));
        learner.load_scheduler(restore!(CHECKPOINT_SCHEDULER, "scheduler"));
    }
    same_start(progress.iteration, &learner, &*opts.collective, dir)?;
    let update = Update {
        trainer,
        collective: opts.collective.clone(),
        device: opts.device.clone(),
    };
    let total = update.trainer.total();
    for it in progress.iteration..total {
        update.apply(&mut learner, it);
        if opts.stop_after == Some(it + 1) {
            break;
        }
    }
    Ok(learner.model())
}

/// Fails unless every rank starts from the same iteration with the same parameters (a rank
/// that read another checkpoint, or initialised otherwise, would take other updates): the sums
/// over ranks of each value and of its square are N times this rank's exactly when all agree.
/// Ranks initialise from the preset's seed, so they agree without a broadcast.
fn same_start<M: LearnerModel>(
    start: usize,
    learner: &Learner<M>,
    c: &dyn Collective,
    dir: &RunDir,
) -> anyhow::Result<()> {
    if c.size() == 1 {
        return Ok(());
    }
    let [total, squares] = checksum(&learner.model());
    let own = [start as f64, total, squares];
    let mut sums: Vec<f64> = own.iter().flat_map(|x| [*x, x * x]).collect();
    c.sum_f64(&mut sums);
    let n = c.size() as f64;
    let agree = own.iter().enumerate().all(|(i, x)| {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0);
        close(sums[2 * i], n * x) && close(sums[2 * i + 1], n * x * x)
    });
    anyhow::ensure!(
        agree,
        "{}: the {} ranks start from different iterations or parameters (this one: iteration \
         {start}, parameter sum {total})",
        dir.path.display(),
        c.size()
    );
    Ok(())
}

/// One update of a stage: the trainer's batch, burn-train's step (rollout, loss, gradients),
/// the gradients summed across the ranks, one Adam step; the row numbered.
struct Update<T: Trainer> {
    trainer: T,
    collective: Arc<dyn Collective>,
    device: Device,
}

impl<T: Trainer> Update<T> {
    fn apply(&self, learner: &mut Learner<T::Model>, it: usize) -> StepOutput<T::Row> {
        update(&self.trainer, learner, it, &*self.collective, &self.device)
    }
}

/// Iteration `it` of `trainer` on `learner`: its batch, burn-train's step (rollout, loss,
/// gradients), the gradients summed across the ranks of `c` (put back on the plain `device`),
/// one Adam step; the row numbered.
pub fn update<T: Trainer>(
    trainer: &T,
    learner: &mut Learner<T::Model>,
    it: usize,
    c: &dyn Collective,
    device: &Device,
) -> StepOutput<T::Row> {
    let batch = trainer.batch(learner, it);
    learner.lr_step();
    let out = learner.train_step(batch);
    let grads = if c.size() > 1 {
        sum_gradients(out.grads, &learner.model(), device, c)
    } else {
        out.grads
    };
    learner.optimizer_step(grads);
    let mut item = out.item;
    item.row.set_iteration(it + 1);
    item
}

/// A stage on burn-train's learner: the trainer's iterations, validation and checkpoints.
struct Stage<T: Trainer> {
    update: Update<T>,
    stop_after: Option<usize>,
    bar: indicatif::ProgressBar,
    dir: RunDir,
    launch: Launch,
    /// An error kept for the caller (burn-train's `fit` cannot return one).
    error: Mutex<Option<anyhow::Error>>,
}

type Processor<M> = SupervisedTrainingEventProcessor<M>;

impl<T: Trainer> SupervisedLearningStrategy<T::Model> for Stage<T> {
    fn fit(
        &self,
        c: TrainingComponents<T::Model>,
        mut learner: Learner<T::Model>,
        _: TrainLoader<T::Model>,
        _: ValidLoader<T::Model>,
        _: usize,
    ) -> (T::Model, Processor<T::Model>) {
        let mut processor = c.event_processor;
        let mut ckpt = Checkpointing {
            checkpointer: c
                .checkpointer
                .expect("the stage configures its checkpointer"),
            store: c.event_store,
            number: self.launch.progress.checkpoint.unwrap_or(0),
        };
        let run = self.iterations(&mut learner, &mut processor, &mut ckpt, &c.interrupter);
        if let Err(e) = run {
            *self.error.lock().unwrap() = Some(e);
        }
        self.bar.finish_and_clear();
        (learner.model(), processor)
    }
}

impl<T: Trainer> Stage<T> {
    fn iterations(
        &self,
        learner: &mut Learner<T::Model>,
        processor: &mut Processor<T::Model>,
        ckpt: &mut Checkpointing<T::Model>,
        interrupter: &Interrupter,
    ) -> anyhow::Result<()> {
        let total = self.update.trainer.total();
        // The dashboard's progress is the stage's: iterations done of its total (burn-train's
        // own split counts the items of the data loaders, which an on-policy stage has none of).
        let split = LearnerEvent::StartSplit {
            epoch_number: 1,
            total_items: total,
        };
        interrupter.fail_on_error(processor.process_train(split));
        let collective = &*self.update.collective;
        same_start(
            self.launch.progress.iteration,
            learner,
            collective,
            &self.dir,
        )?;
        for it in self.launch.progress.iteration..total {
            let mut item = self.update.apply(learner, it);
            let done = it + 1;
            self.update
                .trainer
                .validate(learner, done, &mut item.row, &self.bar);
            item.cells.0 = cells(&item.row).1;
            let message = self.update.trainer.message(&item.row);
            let progress = LoaderProgress::new(done, total, None);
            let lr = Some(learner.lr_current());
            let event =
                LearnerEvent::ProcessedItem(TrainingItem::new(item, progress, Some(done), lr));
            interrupter.fail_on_error(processor.process_train(event));
            self.bar.set_message(message);
            self.bar.inc(1);
            if self.stop_after == Some(done) && done < total {
                interrupter.stop(Some(STOP_AFTER));
            }
            let stop = interrupter.should_stop();
            if done % self.update.trainer.checkpoint_every() == 0 || done == total || stop {
                ckpt.save(learner, processor, &self.launch.csv, &self.dir, done)?;
            }
            if stop {
                return Ok(());
            }
        }
        self.update.trainer.finish(&learner.model(), &self.dir)?;
        self.dir.set_progress(&Progress {
            iteration: total,
            done: true,
            checkpoint: None,
        })
    }
}

/// How a stage is launched: its run directory, the rows of its `metrics.csv`, its interrupter.
struct Launch {
    csv: Arc<Mutex<MetricsCsv>>,
    progress: Progress,
    interrupter: Interrupter,
}

impl Launch {
    /// Opens the stage in `dir` at its last checkpoint (`metrics.csv` cut to it).
    fn open(
        dir: &RunDir,
        columns: &[String],
        interrupter: Option<Interrupter>,
    ) -> anyhow::Result<Self> {
        let progress = dir.progress()?;
        let csv = MetricsCsv::open(dir.file("metrics.csv"), columns, progress.iteration)?;
        Ok(Launch {
            csv: Arc::new(Mutex::new(csv)),
            progress,
            interrupter: interrupter.unwrap_or_default(),
        })
    }

    /// burn-train's supervised training, configured for a custom on-policy strategy in `dir`:
    /// checkpoints under `dir/checkpoint/` (the last two kept), `metrics.csv` through
    /// [`CsvLogger`], the dashboard when `tui`.
    fn training<M: LearnerModel>(
        &self,
        dir: &RunDir,
        columns: &[String],
        tui: bool,
        total: usize,
        strategy: Arc<dyn burn::train::SupervisedLearningStrategy<M>>,
    ) -> SupervisedTraining<M> {
        let ckpt = checkpoint_dir(&dir.path);
        let training = SupervisedTraining::new(&dir.path, Arc::new(OnPolicy), Arc::new(OnPolicy))
            .with_training_strategy(TrainingStrategy::Custom(strategy))
            .with_custom_checkpointers(
                FileCheckpointer::new(&ckpt, CHECKPOINT_MODEL),
                FileCheckpointer::new(&ckpt, CHECKPOINT_OPTIM),
                FileCheckpointer::new(&ckpt, CHECKPOINT_SCHEDULER),
            )
            .with_checkpointing_strategy(KeepLastNCheckpoints::new(2))
            .with_metric_logger(CsvLogger::new(self.csv.clone(), columns))
            .with_application_logger(None)
            .with_interrupter(self.interrupter.clone())
            .renderer(renderer(tui, &self.interrupter, total));
        // burn-train resumes from the checkpoint before the strategy runs.
        match self.progress.checkpoint {
            Some(k) => training.checkpoint(k),
            None => training,
        }
    }
}

/// The checkpoint bookkeeping of a stage inside its strategy.
struct Checkpointing<M: LearnerModel> {
    checkpointer: LearningCheckpointer<M>,
    store: Arc<EventStoreClient>,
    /// Number of the last complete checkpoint (0: none).
    number: usize,
}

impl<M: LearnerModel> Checkpointing<M> {
    /// Writes a checkpoint of `learner` after `iteration` iterations: waits for the metric rows
    /// up to it (the event store answers queries in order), writes `metrics.csv`, the learner's
    /// model, optimiser and scheduler (reading them back waits for the checkpointer's thread),
    /// then `progress.json`.
    fn save(
        &mut self,
        learner: &Learner<M>,
        processor: &mut SupervisedTrainingEventProcessor<M>,
        csv: &Mutex<MetricsCsv>,
        dir: &RunDir,
        iteration: usize,
    ) -> anyhow::Result<()> {
        processor
            .flush()
            .map_err(|e| anyhow::anyhow!("metrics: {e}"))?;
        let _ = self
            .store
            .find_metric("iteration", 1, Aggregate::Mean, &Split::Train);
        csv.lock().unwrap().flush()?;
        self.number += 1;
        self.checkpointer
            .checkpoint(learner, self.number, &self.store);
        let _ = self
            .checkpointer
            .load_checkpoint(learner.clone(), self.number);
        dir.set_progress(&Progress {
            iteration,
            done: false,
            checkpoint: Some(self.number),
        })
    }
}

/// What a launch ended with: the trained model on the plain device, or why not. A stop asked
/// for by `stop_after` is a result (the tests' interruption); any other stop is an error that
/// says how to resume.
fn outcome<M: LearnerModel>(
    result: burn::train::LearningResult<M>,
    error: &Mutex<Option<anyhow::Error>>,
    dir: &RunDir,
) -> anyhow::Result<M> {
    if let Some(e) = error.lock().unwrap().take() {
        return Err(e);
    }
    if let Some(e) = result.error {
        anyhow::bail!("{}: training failed: {e}", dir.path.display());
    }
    if let Some(i) = &result.interrupted
        && i.reason.as_deref() != Some(STOP_AFTER)
        && !dir.progress()?.done
    {
        anyhow::bail!(
            "{}: interrupted after iteration {} (run the same command to resume)",
            dir.path.display(),
            dir.progress()?.iteration
        );
    }
    Ok(result.model)
}

/// The interrupter's reason for a stop asked for by a spec's `stop_after`.
pub const STOP_AFTER: &str = "stop_after";

/// Refuses a run directory whose unfinished stage was checkpointed by the trainers before
/// burn-train's (its checkpoints are not where the checkpointer looks).
fn ensure_resumable(dir: &RunDir, progress: &Progress) -> anyhow::Result<()> {
    anyhow::ensure!(
        progress.iteration == 0 || progress.checkpoint.is_some(),
        "{}: an unfinished stage checkpointed by an earlier revision; delete the directory to restart",
        dir.path.display()
    );
    Ok(())
}
