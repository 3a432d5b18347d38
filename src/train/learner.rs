//! What the trainers share on burn-train's `Learner`: the columns of `metrics.csv` as
//! burn-train metrics, the `MetricLogger` that writes them, a quiet renderer, the empty data
//! loaders a custom strategy is launched with, and the checkpoint/resume bookkeeping of a run
//! directory (burn-train's checkpointer, numbered by checkpoint; `progress.json` says which one
//! is complete).
//!
//! burn-train writes metrics and checkpoints on threads of its own. A checkpoint is complete
//! only once they are on disk, so [`Checkpointing::save`] waits for both before it writes
//! `progress.json`: kill -9 at any point leaves either the previous checkpoint or this one.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use burn::data::dataloader::{DataLoader, DataLoaderIterator, Progress as LoaderProgress};
use burn::data::dataset::DatasetError;
use burn::tensor::{Device, TensorReadError};
use burn::train::checkpoint::{FileCheckpointer, KeepLastNCheckpoints};
use burn::train::logger::{EvaluationProgressLogger, MetricLogger, TrainingProgressLogger};
use burn::train::metric::store::{Aggregate, EpochSummary, EventStoreClient, MetricsUpdate, Split};
use burn::train::metric::{
    Metric, MetricAttributes, MetricDefinition, MetricId, MetricMetadata, MetricName, Numeric,
    NumericAttributes, NumericEntry, SerializedEntry,
};
use burn::train::renderer::{
    EvaluationName, MetricState, MetricsRenderer, MetricsRendererEvaluation,
    MetricsRendererTraining,
};
use burn::train::{
    EventProcessorTraining, Interrupter, Learner, LearnerModel, LearningCheckpointer,
    SupervisedTraining, SupervisedTrainingEventProcessor, TrainingStrategy,
};

use super::run::{MetricsCsv, Progress, RunDir};

/// One column of `metrics.csv` as a burn-train metric: its name is the column's, and its value
/// is the cell exactly as the CSV holds it (empty where the row has none, e.g. validation
/// columns between evaluations). Numeric cells are also plotted by the dashboard.
pub struct Column<R> {
    name: MetricName,
    cell: fn(&R) -> Option<String>,
    last: Option<f64>,
}

impl<R> Clone for Column<R> {
    fn clone(&self) -> Self {
        Column {
            name: self.name.clone(),
            cell: self.cell,
            last: self.last,
        }
    }
}

impl<R> Column<R> {
    pub fn new(name: &str, cell: fn(&R) -> Option<String>) -> Self {
        Column {
            name: Arc::new(name.to_string()),
            cell,
            last: None,
        }
    }
}

impl<R: Send + Sync + 'static> Metric for Column<R> {
    type Input = R;

    fn name(&self) -> MetricName {
        self.name.clone()
    }

    fn attributes(&self) -> MetricAttributes {
        NumericAttributes::default().into()
    }

    fn update(
        &mut self,
        row: &R,
        _metadata: &MetricMetadata,
    ) -> Result<SerializedEntry, TensorReadError> {
        let cell = (self.cell)(row).unwrap_or_default();
        self.last = cell.parse().ok();
        Ok(SerializedEntry::new(format!("{} {cell}", self.name), cell))
    }

    fn compute(&mut self) -> Result<SerializedEntry, TensorReadError> {
        let cell = self.last.map(|v| v.to_string()).unwrap_or_default();
        Ok(SerializedEntry::new(format!("{} {cell}", self.name), cell))
    }

    fn clear(&mut self) {
        self.last = None;
    }
}

impl<R> Numeric for Column<R> {
    fn value(&self) -> Option<NumericEntry> {
        self.last.map(NumericEntry::Value)
    }

    fn running_value(&self) -> Option<NumericEntry> {
        self.value()
    }

    fn final_value(&self) -> NumericEntry {
        NumericEntry::Final(self.last.unwrap_or(f64::NAN))
    }
}

/// The `MetricLogger` of `metrics.csv`: one row per training item, its cells the [`Column`]
/// metrics in the file's column order. Rows are kept in `csv` (shared with the trainer, which
/// writes the file with every checkpoint).
pub struct CsvLogger {
    csv: Arc<Mutex<MetricsCsv>>,
    columns: Vec<String>,
    names: HashMap<MetricId, String>,
}

impl CsvLogger {
    pub fn new(csv: Arc<Mutex<MetricsCsv>>, columns: &[&str]) -> Self {
        CsvLogger {
            csv,
            columns: columns.iter().map(|c| c.to_string()).collect(),
            names: HashMap::new(),
        }
    }
}

impl MetricLogger for CsvLogger {
    fn log(&mut self, update: MetricsUpdate, _epoch: usize, split: &Split) {
        if *split != Split::Train {
            return;
        }
        let mut cells: HashMap<&str, String> = HashMap::new();
        let entries = update
            .entries
            .iter()
            .chain(update.entries_numeric.iter().map(|u| &u.entry));
        for e in entries {
            if let Some(name) = self.names.get(&e.metric_id) {
                let s = &e.serialized_entry.serialized;
                let s = if s == SerializedEntry::NOT_AVAILABLE {
                    String::new()
                } else {
                    s.clone()
                };
                cells.insert(name.as_str(), s);
            }
        }
        if !cells.contains_key(self.columns[0].as_str()) {
            return;
        }
        let row: Vec<String> = self
            .columns
            .iter()
            .map(|c| cells.remove(c.as_str()).unwrap_or_default())
            .collect();
        self.csv.lock().unwrap().push(&row);
    }

    fn read_numeric(
        &mut self,
        _name: &str,
        _epoch: usize,
        _split: &Split,
    ) -> Result<Vec<NumericEntry>, String> {
        Ok(Vec::new())
    }

    fn log_metric_definition(&mut self, definition: MetricDefinition) {
        self.names
            .insert(definition.metric_id, definition.name.to_string());
    }

    fn log_epoch_summary(&mut self, _summary: EpochSummary) {}
}

/// The renderer of a run without the dashboard: nothing (the trainer's progress bar, hidden
/// under `--quiet`, reports instead).
pub struct QuietRenderer;

impl MetricsRendererTraining for QuietRenderer {
    fn update_train(&mut self, _state: MetricState) {}
    fn update_valid(&mut self, _state: MetricState) {}
}

impl MetricsRendererEvaluation for QuietRenderer {
    fn update_test(&mut self, _name: EvaluationName, _state: MetricState) {}
}

impl TrainingProgressLogger for QuietRenderer {
    fn start(&mut self, _: usize, _: usize, _: Option<usize>, _: Option<&str>) {}
    fn update_epoch(&mut self, _epoch: usize) {}
    fn start_split(&mut self, _split: &str, _total_items: usize) {}
    fn update_split(&mut self, _items_processed: usize) {}
    fn end_split(&mut self) {}
    fn end(&mut self) {}
    fn log_event_training(&mut self, _event: String) {}
}

impl EvaluationProgressLogger for QuietRenderer {
    fn start_global_progress(&mut self, _total_tests: usize) {}
    fn start_test(&mut self, _name: &str, _total_items: usize) {}
    fn update_test_progress(&mut self, _items_processed: usize) {}
    fn end_test(&mut self) {}
    fn end_global_progress(&mut self) {}
    fn log_event_evaluation(&mut self, _event: String) {}
}

impl MetricsRenderer for QuietRenderer {
    fn manual_close(&mut self) {}
    fn register_metric(&mut self, _definition: MetricDefinition) {}
}

/// The renderer of a run: burn-train's dashboard with `tui` (and the `tui` feature), else
/// [`QuietRenderer`].
pub fn renderer(tui: bool, interrupter: &Interrupter, start: usize) -> Box<dyn MetricsRenderer> {
    #[cfg(feature = "tui")]
    if tui {
        return Box::new(burn::train::renderer::tui::TuiMetricsRendererWrapper::new(
            interrupter.clone(),
            (start > 0).then_some(start),
        ));
    }
    let _ = (tui, interrupter, start);
    Box::new(QuietRenderer)
}

/// The data loader of an on-policy stage: no items (each step's data is generated by the
/// current model inside the strategy).
pub struct OnPolicy;

impl<O> Iterator for NoItemsOf<O> {
    type Item = Result<O, DatasetError>;
    fn next(&mut self) -> Option<Self::Item> {
        None
    }
}

struct NoItemsOf<O>(std::marker::PhantomData<O>);

impl<O> DataLoaderIterator<O> for NoItemsOf<O> {
    fn progress(&self) -> LoaderProgress {
        LoaderProgress::new(0, 0, None)
    }
}

impl<O: 'static> DataLoader<O> for OnPolicy {
    fn iter<'a>(&'a self) -> Box<dyn DataLoaderIterator<O> + 'a> {
        Box::new(NoItemsOf(std::marker::PhantomData))
    }
    fn num_items(&self) -> usize {
        0
    }
    fn to_device(&self, _device: &Device) -> Arc<dyn DataLoader<O>> {
        Arc::new(OnPolicy)
    }
    fn slice(&self, _start: usize, _end: usize) -> Arc<dyn DataLoader<O>> {
        Arc::new(OnPolicy)
    }
}

/// How a stage is launched: its run directory, the rows of its `metrics.csv`, its interrupter.
pub struct Launch {
    pub csv: Arc<Mutex<MetricsCsv>>,
    pub progress: Progress,
    pub interrupter: Interrupter,
}

impl Launch {
    /// Opens the stage in `dir` at its last checkpoint (`metrics.csv` cut to it).
    pub fn open(
        dir: &RunDir,
        columns: &[&str],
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
    pub fn training<M: LearnerModel>(
        &self,
        dir: &RunDir,
        columns: &[&str],
        tui: bool,
        strategy: Arc<dyn burn::train::SupervisedLearningStrategy<M>>,
    ) -> SupervisedTraining<M> {
        let ckpt = checkpoint_dir(&dir.path);
        let training = SupervisedTraining::new(&dir.path, Arc::new(OnPolicy), Arc::new(OnPolicy))
            .with_training_strategy(TrainingStrategy::Custom(strategy))
            .with_custom_checkpointers(
                FileCheckpointer::new(&ckpt, "model"),
                FileCheckpointer::new(&ckpt, "optim"),
                FileCheckpointer::new(&ckpt, "scheduler"),
            )
            .with_checkpointing_strategy(KeepLastNCheckpoints::new(2))
            .with_metric_logger(CsvLogger::new(self.csv.clone(), columns))
            .with_application_logger(None)
            .with_interrupter(self.interrupter.clone())
            .renderer(renderer(tui, &self.interrupter, self.progress.iteration));
        // burn-train resumes from the checkpoint before the strategy runs.
        match self.progress.checkpoint {
            Some(k) => training.checkpoint(k),
            None => training,
        }
    }
}

/// Where burn-train's checkpointer writes in a run directory.
pub fn checkpoint_dir(run: &Path) -> PathBuf {
    run.join("checkpoint")
}

/// The checkpoint bookkeeping of a stage inside its strategy.
/// The body of both stages' `SupervisedLearningStrategy::fit`: their checkpointing state from the
/// components, the stage's iterations, an error kept for the caller (burn-train's `fit` cannot
/// return one), the progress bar cleared.
pub fn fit_stage<M: LearnerModel>(
    c: burn::train::TrainingComponents<M>,
    mut learner: Learner<M>,
    last_checkpoint: Option<usize>,
    error: &Mutex<Option<anyhow::Error>>,
    bar: &indicatif::ProgressBar,
    iterations: impl FnOnce(
        &mut Learner<M>,
        &mut SupervisedTrainingEventProcessor<M>,
        &mut Checkpointing<M>,
        &Interrupter,
    ) -> anyhow::Result<()>,
) -> (M, SupervisedTrainingEventProcessor<M>) {
    let mut processor = c.event_processor;
    let mut ckpt = Checkpointing {
        checkpointer: c
            .checkpointer
            .expect("the stage configures its checkpointer"),
        store: c.event_store,
        number: last_checkpoint.unwrap_or(0),
    };
    if let Err(e) = iterations(&mut learner, &mut processor, &mut ckpt, &c.interrupter) {
        *error.lock().unwrap() = Some(e);
    }
    bar.finish_and_clear();
    (learner.model(), processor)
}

pub struct Checkpointing<M: LearnerModel> {
    pub checkpointer: LearningCheckpointer<M>,
    pub store: Arc<EventStoreClient>,
    /// Number of the last complete checkpoint (0: none).
    pub number: usize,
}

impl<M: LearnerModel> Checkpointing<M> {
    /// Writes a checkpoint of `learner` after `iteration` iterations: waits for the metric rows
    /// up to it (the event store answers queries in order), writes `metrics.csv`, the learner's
    /// model, optimiser and scheduler (reading them back waits for the checkpointer's thread),
    /// then `progress.json`.
    pub fn save(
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
pub fn outcome<M: LearnerModel>(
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
pub fn ensure_resumable(dir: &RunDir, progress: &Progress) -> anyhow::Result<()> {
    anyhow::ensure!(
        progress.iteration == 0 || progress.checkpoint.is_some(),
        "{}: an unfinished stage checkpointed by an earlier revision; delete the directory to restart",
        dir.path.display()
    );
    Ok(())
}
