//! The writer thread: each finished chunk's parts (runs, and time series) written through the
//! part index while the next chunk computes (bounded: 2 chunks in flight).

use super::progress::ProgressShow;
use super::{extend, Job};
use crate::dataset::index::{self, Stamp};
use crate::dataset::layout::part_name;
use crate::dataset::parquet::{self as sink, TimeSeries};
use crate::dataset::Record;
use crate::error::Error;
use crate::study::design::RowTag;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::thread::JoinHandle;

/// A finished chunk on its way to the writer.
pub(super) struct ChunkOut {
    pub index: usize,
    pub rows: Rows,
    /// Rows carried over from the earlier plan of an extended dataset (runs, time series).
    pub kept: (Option<arrow::record_batch::RecordBatch>, Option<arrow::record_batch::RecordBatch>),
    pub tags: Option<Vec<RowTag>>,
    pub series: Option<TimeSeries>,
}

/// One chunk's rows: cylinder runs, or the values of a test function.
pub(super) enum Rows {
    Cylinder(Vec<Record>),
    Function { ids: Vec<u64>, x: Vec<Vec<f64>>, y: Vec<f64> },
}

/// Start the writer of `job`'s parts into `out`, through the private temporary directory
/// `private`: it counts every row it writes in `saved` (and shows it on `progress`) and returns
/// the parts written when the sender is dropped.
pub(super) fn spawn(
    job: &Job<'_>,
    out: PathBuf,
    stamp: Stamp,
    private: PathBuf,
    progress: Arc<ProgressShow>,
    saved: Arc<AtomicU64>,
) -> (mpsc::SyncSender<ChunkOut>, JoinHandle<Result<usize, Error>>) {
    let (spec_toml, spec_sha) = (job.spec_toml.clone(), job.spec_sha256.clone());
    let inputs: Vec<String> = job.function.as_ref().map(|f| f.0.clone()).unwrap_or_default();
    let bands = job.bands.clone();
    let meta_ts = sink::file_metadata(Some(&job.spec_toml), Some(&job.spec_sha256), TimeSeries::units_json());
    let (tx, rx) = mpsc::sync_channel::<ChunkOut>(1);
    // Fault injection for the crash tests: with HYDROSWEEP_FAULT=after_timeseries_rename:K the
    // process aborts right after chunk K's time-series part is in place and before its runs
    // part is written (the crash window, tests/sweep.rs); with HYDROSWEEP_FAULT=after_part:K it
    // aborts right after chunk K's runs part is in place (a pod killed mid-shard at a known
    // point, tests/cluster.rs). Only in builds made for tests (cargo feature `fault-injection`,
    // off by default).
    #[cfg(feature = "fault-injection")]
    let fault = |kind: &str| -> Option<usize> { std::env::var("HYDROSWEEP_FAULT").ok().and_then(|v| v.strip_prefix(kind).and_then(|k| k.parse().ok())) };
    #[cfg(feature = "fault-injection")]
    let (fault_after_ts_rename, fault_after_part) = (fault("after_timeseries_rename:"), fault("after_part:"));
    // HYDROSWEEP_FAULT=hold_until:PATH: after its first part the writer waits until PATH exists,
    // so a test can attack a writer that is provably still running, whatever the machine's speed.
    #[cfg(feature = "fault-injection")]
    let hold_until: Option<PathBuf> = std::env::var("HYDROSWEEP_FAULT").ok().and_then(|v| v.strip_prefix("hold_until:").map(PathBuf::from));
    let writer = std::thread::spawn(move || -> Result<usize, Error> {
        let mut written = 0;
        for c in rx {
            let rows = match &c.rows {
                Rows::Cylinder(r) => r.len(),
                Rows::Function { ids, .. } => ids.len(),
            } as u64;
            let name = part_name(c.index);
            let (kept_runs, kept_series) = c.kept;
            let rows = rows + kept_runs.as_ref().map_or(0, |b| b.num_rows() as u64);
            let series = match (c.series, kept_series) {
                (None, None) => None,
                (ts, kept) => Some(extend::merge(ts.filter(|t| !t.is_empty()).map(TimeSeries::batch), kept, &out.join("timeseries").join(&name))?),
            };
            if let Some(ts) = series {
                index::write_part(&stamp, "timeseries", c.index, &private.join(format!("timeseries-{name}")), &ts, meta_ts.clone())?;
                #[cfg(feature = "fault-injection")]
                if fault_after_ts_rename == Some(c.index) {
                    std::process::abort();
                }
            }
            let mut batch = match &c.rows {
                Rows::Cylinder(records) if !bands.is_empty() => sink::with_resonance_columns(sink::runs_batch(records), records, &bands),
                Rows::Cylinder(records) => sink::runs_batch(records),
                Rows::Function { ids, x, y } => sink::function_batch(ids, &inputs, x, y),
            };
            if let Some(tags) = &c.tags {
                let samples: Vec<u64> = tags.iter().map(|t| t.sample).collect();
                let matrices: Vec<&str> = tags.iter().map(|t| t.matrix).collect();
                let factors: Vec<Option<&str>> = tags.iter().map(|t| t.factor.as_deref()).collect();
                batch = sink::with_design_columns(batch, &samples, &matrices, &factors);
            }
            if kept_runs.is_some() {
                let computed = (batch.num_rows() > 0).then_some(batch);
                batch = extend::merge(computed, kept_runs, &out.join("runs").join(&name))?;
            }
            let meta = sink::file_metadata(Some(&spec_toml), Some(&spec_sha), sink::units_json_of(&batch.schema()));
            index::write_part(&stamp, "runs", c.index, &private.join(format!("runs-{name}")), &batch, meta)?;
            #[cfg(feature = "fault-injection")]
            if fault_after_part == Some(c.index) {
                std::process::abort();
            }
            #[cfg(feature = "fault-injection")]
            if let (Some(gate), 0) = (&hold_until, written) {
                while !gate.exists() {
                    std::thread::sleep(std::time::Duration::from_millis(5));
                }
            }
            written += 1;
            let total = saved.fetch_add(rows, Ordering::Relaxed) + rows;
            progress.saved(total);
        }
        Ok(written)
    });
    (tx, writer)
}
