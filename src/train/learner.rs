//! burn-train's side of a stage ([`super::stage`]): a step's output ([`StepOutput`]: its loss and
//! its row of `metrics.csv`, serialised into cells), the columns of `metrics.csv` as burn-train
//! metrics, the `MetricLogger` that writes them, a quiet renderer and the empty data loaders a
//! custom strategy is launched with.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use burn::data::dataloader::{DataLoader, DataLoaderIterator, Progress as LoaderProgress};
use burn::data::dataset::DatasetError;
use burn::tensor::{Device, ExecutionError, Tensor, TensorReadError};
use burn::train::Interrupter;
use burn::train::logger::{EvaluationProgressLogger, MetricLogger, TrainingProgressLogger};
use burn::train::metric::store::{EpochSummary, MetricsUpdate, Split};
use burn::train::metric::{
    Adaptor, ItemLazy, LossInput, Metric, MetricAttributes, MetricDefinition, MetricId,
    MetricMetadata, MetricName, Numeric, NumericAttributes, NumericEntry, SerializedEntry,
};
use burn::train::renderer::{
    EvaluationName, MetricState, MetricsRenderer, MetricsRendererEvaluation,
    MetricsRendererTraining,
};
use serde::Serialize;

use super::run::MetricsCsv;

/// A row of `metrics.csv` as its cells, in the file's column order (the row serialised: see
/// [`cells`]).
#[derive(Clone, Debug, Default)]
pub struct Cells(pub Vec<String>);

/// The header and the cells of `row`, as the `csv` crate serialises it: one column per field, in
/// order, `None` an empty cell.
pub fn cells<R: Serialize>(row: &R) -> (Vec<String>, Vec<String>) {
    let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
    w.serialize(row).expect("a metrics row serialises");
    let bytes = w.into_inner().expect("an in-memory writer");
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(&bytes[..]);
    let mut records = r
        .records()
        .map(|rec| rec.expect("its own CSV").iter().map(String::from).collect());
    let header = records.next().expect("a header");
    let cells = records.next().expect("a record");
    (header, cells)
}

/// A number that a metrics row writes with a fixed count of decimals.
pub trait Fixed {
    fn fixed(&self, decimals: usize) -> Option<String>;
}

impl Fixed for f32 {
    fn fixed(&self, decimals: usize) -> Option<String> {
        Some(format!("{self:.decimals$}"))
    }
}

impl Fixed for f64 {
    fn fixed(&self, decimals: usize) -> Option<String> {
        Some(format!("{self:.decimals$}"))
    }
}

impl<T: Fixed> Fixed for Option<T> {
    fn fixed(&self, decimals: usize) -> Option<String> {
        self.as_ref().and_then(|v| v.fixed(decimals))
    }
}

fn fixed<T: Fixed, S: serde::Serializer>(v: &T, decimals: usize, s: S) -> Result<S::Ok, S::Error> {
    match v.fixed(decimals) {
        Some(text) => s.serialize_str(&text),
        None => s.serialize_none(),
    }
}

/// `#[serde(serialize_with)]` of a metrics cell with 2 decimals (`None`: an empty cell).
pub fn dp2<T: Fixed, S: serde::Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    fixed(v, 2, s)
}

/// A metrics cell with 3 decimals.
pub fn dp3<T: Fixed, S: serde::Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    fixed(v, 3, s)
}

/// A metrics cell with 4 decimals.
pub fn dp4<T: Fixed, S: serde::Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    fixed(v, 4, s)
}

/// A metrics cell with 5 decimals.
pub fn dp5<T: Fixed, S: serde::Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    fixed(v, 5, s)
}

/// A step's output: the loss (for burn-train's `LossMetric`), the trainer's row of
/// `metrics.csv` and, once the stage has completed the row, its cells (for the [`Column`]s).
pub struct StepOutput<R> {
    pub loss: Tensor<1>,
    pub row: R,
    pub cells: Cells,
}

impl<R> StepOutput<R> {
    pub fn new(loss: Tensor<1>, row: R) -> Self {
        StepOutput {
            loss,
            row,
            cells: Cells::default(),
        }
    }
}

impl<R: Send> ItemLazy for StepOutput<R> {
    fn sync(self) -> Result<Self, ExecutionError> {
        Ok(StepOutput {
            loss: self.loss.without_autodiff(),
            ..self
        })
    }
}

impl<R> Adaptor<LossInput> for StepOutput<R> {
    fn adapt(&self) -> LossInput {
        LossInput::new(self.loss.clone())
    }
}

impl<R> Adaptor<Cells> for StepOutput<R> {
    fn adapt(&self) -> Cells {
        self.cells.clone()
    }
}

/// burn-train's validation step of a model whose stage validates inside its own iterations
/// (nothing: its validation loop is never run).
macro_rules! validated_by_its_stage {
    ($model:ty) => {
        impl burn::train::InferenceStep for $model {
            type Input = ();
            type Output = ();

            fn step(&self, _: ()) {}
        }
    };
}
pub(crate) use validated_by_its_stage;

/// One column of `metrics.csv` as a burn-train metric: its name is the column's, and its value
/// is the cell exactly as the CSV holds it (empty where the row has none, e.g. validation
/// columns between evaluations). Every column but the first (the iteration: the dashboard's
/// progress, not a curve) is numeric, and plotted by the dashboard.
#[derive(Clone)]
pub struct Column {
    name: MetricName,
    index: usize,
    last: Option<f64>,
}

impl Column {
    /// The columns of `header`, in order.
    pub fn all(header: &[String]) -> Vec<Self> {
        header
            .iter()
            .enumerate()
            .map(|(index, name)| Column {
                name: Arc::new(name.clone()),
                index,
                last: None,
            })
            .collect()
    }

    /// Whether burn-train registers it as a numeric metric.
    pub fn is_numeric(&self) -> bool {
        self.index > 0
    }
}

impl Metric for Column {
    type Input = Cells;

    fn name(&self) -> MetricName {
        self.name.clone()
    }

    fn attributes(&self) -> MetricAttributes {
        if self.is_numeric() {
            NumericAttributes::default().into()
        } else {
            MetricAttributes::None
        }
    }

    fn update(
        &mut self,
        row: &Cells,
        _metadata: &MetricMetadata,
    ) -> Result<SerializedEntry, TensorReadError> {
        let cell = row.0[self.index].clone();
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

impl Numeric for Column {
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
/// metrics in the file's column order. Rows are kept in `csv` (shared with the stage, which
/// writes the file with every checkpoint).
pub struct CsvLogger {
    csv: Arc<Mutex<MetricsCsv>>,
    columns: Vec<String>,
    names: HashMap<MetricId, String>,
}

impl CsvLogger {
    pub fn new(csv: Arc<Mutex<MetricsCsv>>, columns: &[String]) -> Self {
        CsvLogger {
            csv,
            columns: columns.to_vec(),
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

/// The renderer of a run: burn-train's dashboard with `tui` (and the `tui` feature), showing
/// the stage's `total` iterations as its progress, else [`QuietRenderer`].
pub fn renderer(tui: bool, interrupter: &Interrupter, total: usize) -> Box<dyn MetricsRenderer> {
    #[cfg(feature = "tui")]
    if tui {
        return Box::new(dashboard::StageDashboard {
            inner: burn::train::renderer::tui::TuiMetricsRendererWrapper::new(
                interrupter.clone(),
                None,
            ),
            total,
        });
    }
    let _ = (tui, interrupter, total);
    Box::new(QuietRenderer)
}

/// burn-train's dashboard for one stage: burn-train starts it as epoch `checkpoint + 1` of one
/// epoch (its data loaders are empty), so its bars would read 100 % at once and past it after a
/// resume. The stage is one epoch of `total` iterations, and its split is started with that total
/// (`StartSplit` from the stage runner), so both bars read iterations done of the total.
#[cfg(feature = "tui")]
mod dashboard {
    use burn::train::LearnerSummary;
    use burn::train::logger::{EvaluationProgressLogger, TrainingProgressLogger};
    use burn::train::metric::MetricDefinition;
    use burn::train::renderer::{
        EvaluationName, MetricState, MetricsRenderer, MetricsRendererEvaluation,
        MetricsRendererTraining,
    };

    pub struct StageDashboard<R> {
        pub inner: R,
        pub total: usize,
    }

    impl<R: MetricsRendererTraining> MetricsRendererTraining for StageDashboard<R> {
        fn update_train(&mut self, state: MetricState) {
            self.inner.update_train(state)
        }
        fn update_valid(&mut self, state: MetricState) {
            self.inner.update_valid(state)
        }
        fn on_train_end(
            &mut self,
            summary: Option<LearnerSummary>,
        ) -> Result<(), Box<dyn std::error::Error>> {
            self.inner.on_train_end(summary)
        }
    }

    impl<R: MetricsRendererEvaluation> MetricsRendererEvaluation for StageDashboard<R> {
        fn update_test(&mut self, name: EvaluationName, state: MetricState) {
            self.inner.update_test(name, state)
        }
    }

    impl<R: TrainingProgressLogger> TrainingProgressLogger for StageDashboard<R> {
        fn start(
            &mut self,
            _epochs: usize,
            _start: usize,
            _items: Option<usize>,
            label: Option<&str>,
        ) {
            self.inner.start(1, 1, Some(self.total), label)
        }
        fn update_epoch(&mut self, epoch: usize) {
            self.inner.update_epoch(epoch)
        }
        fn start_split(&mut self, split: &str, total_items: usize) {
            self.inner.start_split(split, total_items)
        }
        fn update_split(&mut self, items_processed: usize) {
            self.inner.update_split(items_processed)
        }
        fn end_split(&mut self) {
            self.inner.end_split()
        }
        fn end(&mut self) {
            self.inner.end()
        }
        fn log_event_training(&mut self, event: String) {
            self.inner.log_event_training(event)
        }
    }

    impl<R: EvaluationProgressLogger> EvaluationProgressLogger for StageDashboard<R> {
        fn start_global_progress(&mut self, total_tests: usize) {
            self.inner.start_global_progress(total_tests)
        }
        fn start_test(&mut self, name: &str, total_items: usize) {
            self.inner.start_test(name, total_items)
        }
        fn update_test_progress(&mut self, items_processed: usize) {
            self.inner.update_test_progress(items_processed)
        }
        fn end_test(&mut self) {
            self.inner.end_test()
        }
        fn end_global_progress(&mut self) {
            self.inner.end_global_progress()
        }
        fn log_event_evaluation(&mut self, event: String) {
            self.inner.log_event_evaluation(event)
        }
    }

    impl<R: MetricsRenderer> MetricsRenderer for StageDashboard<R> {
        fn manual_close(&mut self) {
            self.inner.manual_close()
        }
        fn register_metric(&mut self, definition: MetricDefinition) {
            self.inner.register_metric(definition)
        }
    }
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
