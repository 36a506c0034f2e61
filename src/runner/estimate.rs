//! What a plan will cost before it runs (`hydrosweep plan`): the wall time from a short
//! calibration, the time series' size and chunking under the memory budget, the dataset's size
//! on disk.

use super::limits;
use super::study::{mean_samples, timeseries_chunk};
use crate::dataset::parquet::{self as sink, TimeSeries};
use crate::error::Error;
use crate::simulate::{simulate_with, Sampler, Workspace};
use crate::study::spec::ModelKind;
use crate::study::Plan;
use crate::Status;

/// Runs a calibration takes at most, spread evenly over the plan.
pub const CALIBRATION_RUNS: u64 = 64;

/// The wall-time calibration of a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// Runs simulated (up to [`CALIBRATION_RUNS`], spread evenly over the plan, on one thread).
    pub runs: u64,
    /// Of those, the first runs whose time series were also sampled and written (as `run` does;
    /// the runs that fit one part under the memory budget); 0 without time series.
    pub timeseries_runs: u64,
    /// Calibration runs that failed.
    pub failed: usize,
    /// Seconds per run (with the time series' cost added per run).
    pub per_run: f64,
    /// The threads the estimate assumes.
    pub threads: usize,
    /// The estimated wall time of the whole plan, s.
    pub total_seconds: f64,
}

/// The time series of a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeSeriesSize {
    /// Mean samples per run (over up to 1,000 runs spread evenly).
    pub samples_per_run: f64,
    /// Runs per part under the memory budget.
    pub chunk_runs: usize,
}

/// What a plan will cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The calibration; `None` for a test function (evaluated, not simulated: it costs nothing).
    pub calibration: Option<Calibration>,
    /// The time series, when the plan writes them.
    pub timeseries: Option<TimeSeriesSize>,
    /// The dataset's estimated size on disk, bytes ([`limits::dataset_bytes`]).
    pub dataset_bytes: f64,
}

/// Estimate what `plan` costs on `threads` threads under the memory `budget` of its time
/// series. The same checks as a run: a too-fine `sample_dt`, or a chunk over the budget, is a
/// spec error here too.
pub fn estimate(plan: &Plan, threads: usize, budget: u64) -> Result<Estimate, Error> {
    let len = plan.len();
    let n_cal = if plan.spec().model == ModelKind::Cylinder { len.min(CALIBRATION_RUNS) } else { 0 };
    let calibration = if n_cal > 0 { Some(calibrate(plan, n_cal, threads, budget)?) } else { None };
    let timeseries = if plan.output().timeseries && plan.spec().model == ModelKind::Cylinder {
        let chunk_runs = timeseries_chunk(plan, budget)?;
        Some(TimeSeriesSize { samples_per_run: mean_samples(plan), chunk_runs })
    } else {
        None
    };
    let dataset_bytes = limits::dataset_bytes(len, timeseries.map(|t| t.samples_per_run));
    Ok(Estimate { calibration, timeseries, dataset_bytes })
}

/// Calibration: `n_cal` runs spread evenly over the plan, on one thread. The run ids are picked
/// by rank, never listed: memory does not grow with the plan. With time series the cost of
/// sampling them and writing them (on long records that, not the integration, is most of the
/// cost) is measured on the first runs of the calibration that fit one part under the memory
/// budget, and added per run.
fn calibrate(plan: &Plan, n_cal: u64, threads: usize, budget: u64) -> Result<Calibration, Error> {
    let len = plan.len();
    let mut ws = Workspace::default();
    let ts_dt = plan.output().timeseries.then(|| plan.output().sample_dt);
    let ts_runs = match ts_dt {
        Some(_) => (timeseries_chunk(plan, budget)? as u64).min(n_cal),
        None => 0,
    };
    let ids: Vec<u64> = (0..n_cal).map(|i| plan.nth_run((i as u128 * len as u128 / n_cal as u128) as u64)).collect();
    let mut failed = 0;
    let start = std::time::Instant::now();
    let mut plain_first = 0.0; // seconds of the first ts_runs runs without time series
    for (i, &id) in ids.iter().enumerate() {
        let cyl = plan.case(id).map_err(|e| Error::Spec(plan.explain(id, &e)))?;
        failed += (simulate_with(&cyl, plan.solver(), &mut ws, None).status == Status::Failed) as usize;
        if i as u64 + 1 == ts_runs {
            plain_first = start.elapsed().as_secs_f64();
        }
    }
    let mut per_run = start.elapsed().as_secs_f64() / n_cal as f64;
    if let (Some(dt), true) = (ts_dt, ts_runs > 0) {
        let scratch = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
        let mut ts = TimeSeries::default();
        let start = std::time::Instant::now();
        for &id in &ids[..ts_runs as usize] {
            let cyl = plan.case(id).map_err(|e| Error::Spec(plan.explain(id, &e)))?;
            let mut sink = |t: f64, y: &[f64; 4]| ts.push(id, t, y);
            simulate_with(&cyl, plan.solver(), &mut ws, Some(Sampler { dt, sink: &mut sink }));
        }
        let path = scratch.path().join("calibration.parquet");
        let meta = sink::file_metadata(None, None, TimeSeries::units_json());
        sink::write_parquet_atomic(&path, TimeSeries::schema(), &[ts.batch()], meta)?;
        per_run += ((start.elapsed().as_secs_f64() - plain_first) / ts_runs as f64).max(0.0);
    }
    let total_seconds = per_run * len as f64 / threads as f64;
    Ok(Calibration { runs: n_cal, timeseries_runs: ts_runs, failed, per_run, threads, total_seconds })
}
