//! The computing side of a run: each chunk to do, its runs simulated in parallel on the pool
//! (or a test function evaluated), the runs an extension keeps carried over, and the chunk
//! handed to the writer.

use super::progress::ProgressShow;
use super::writer::{ChunkOut, Rows};
use super::{extend, interrupt, Job};
use crate::dataset::parquet::TimeSeries;
use crate::dataset::Record;
use crate::error::Error;
use crate::model::Cylinder;
use crate::simulate::{simulate_par, simulate_with, Sampler, Status, Workspace};
use crate::study::design::RowTag;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::SyncSender;

/// What the computing side did.
pub(super) struct Computed {
    /// Runs simulated (or evaluated).
    pub done_runs: u64,
    /// Runs carried over from the earlier plan of an extended dataset.
    pub kept_runs: u64,
    /// Whether a stop was asked for before every chunk was handed over.
    pub interrupted: bool,
    /// Whether the writer hung up (it failed: its error says why).
    pub send_failed: bool,
    /// Reading the kept runs of the earlier plan failed.
    pub carry_error: Option<Error>,
}

/// Compute the chunks `todo` (in order) on `pool` and send each to the writer `tx`; `runs_of`
/// lists a chunk's run ids, `carry` the runs an extension keeps.
pub(super) fn compute(
    job: &Job<'_>,
    pool: &rayon::ThreadPool,
    todo: &[usize],
    runs_of: &dyn Fn(usize) -> Vec<u64>,
    mut carry: Option<&mut extend::Carry<'_>>,
    tx: &SyncSender<ChunkOut>,
    progress: &ProgressShow,
) -> Computed {
    let done_runs = AtomicU64::new(0);
    let mut kept_runs = 0u64;
    let count = |rec: &Record| {
        if rec.output.status == Status::Failed {
            progress.failed(1);
        }
        done_runs.fetch_add(1, Ordering::Relaxed);
    };
    let mut send_failed = false;
    let mut interrupted = false;
    let mut carry_error: Option<Error> = None;
    for &k in todo {
        // Ctrl-C or SIGTERM: the chunk in flight has been handed to the writer; stop here.
        if interrupt::requested() {
            interrupted = true;
            break;
        }
        let all_ids = runs_of(k);
        // An extended dataset: the runs of the earlier plan are carried over, not simulated.
        let (ids, kept) = match carry.as_mut() {
            Some(c) => {
                let (keep, new): (Vec<u64>, Vec<u64>) = all_ids.iter().partition(|&&id| c.keeps(id));
                let rows = match c.rows(&keep, job.sample_dt.is_some()) {
                    Ok(r) => r,
                    Err(e) => {
                        carry_error = Some(e);
                        break;
                    }
                };
                kept_runs += keep.len() as u64;
                (std::borrow::Cow::Owned(new), rows)
            }
            None => (std::borrow::Cow::Owned(all_ids), (None, None)),
        };
        let ids: &[u64] = &ids;
        let tags = job.tag.map(|tag| ids.iter().map(|&id| tag(id)).collect::<Vec<RowTag>>());
        if let Some((_, eval)) = &job.function {
            let (x, y): (Vec<Vec<f64>>, Vec<f64>) = pool.install(|| ids.par_iter().map(|&id| eval(id)).unzip());
            progress.failed(y.iter().filter(|v| !v.is_finite()).count() as u64);
            done_runs.fetch_add(ids.len() as u64, Ordering::Relaxed);
            if tx.send(ChunkOut { index: k, rows: Rows::Function { ids: ids.to_vec(), x, y }, kept, tags, series: None }).is_err() {
                send_failed = true;
                break;
            }
            continue;
        }
        let results: Vec<(Record, Option<TimeSeries>)> = pool.install(|| match job.sample_dt {
            // Time series: one run at a time (the batched path has no sampler).
            Some(_) => ids
                .par_iter()
                .with_max_len(8)
                .map_init(Workspace::default, |ws, &id| {
                    let r = run_one(job, id, ws);
                    count(&r.0);
                    r
                })
                .collect(),
            // Fixed groups of consecutive runs, batched through SIMD lanes: results do not
            // depend on the thread count.
            None => simulate_par(ids, &job.settings, |&id| planned_case(job, id), |&run_id, cylinder, output| {
                let rec = Record { run_id, cylinder, output };
                count(&rec);
                (rec, None)
            }),
        });
        let mut records = Vec::with_capacity(results.len());
        let mut series = job.sample_dt.map(|_| TimeSeries::default());
        for (rec, ts) in results {
            records.push(rec);
            if let (Some(all), Some(mut one)) = (series.as_mut(), ts) {
                all.append(&mut one);
            }
        }
        if tx.send(ChunkOut { index: k, rows: Rows::Cylinder(records), kept, tags, series }).is_err() {
            send_failed = true;
            break;
        }
    }
    Computed { done_runs: done_runs.load(Ordering::Relaxed), kept_runs, interrupted, send_failed, carry_error }
}

/// The case of a planned run id. The planner validated every planned point, so this cannot fail.
fn planned_case(job: &Job<'_>, id: u64) -> Cylinder {
    match (job.case)(id) {
        Ok(c) => c,
        Err(e) => panic!("run {id}: the planner passed an invalid case: {e}"),
    }
}

/// One run of the plan, with its time series when the job samples one.
fn run_one(job: &Job<'_>, id: u64, ws: &mut Workspace) -> (Record, Option<TimeSeries>) {
    let cylinder = planned_case(job, id);
    match job.sample_dt {
        None => {
            let output = simulate_with(&cylinder, &job.settings, ws, None);
            (Record { run_id: id, cylinder, output }, None)
        }
        Some(dt) => {
            let mut ts = TimeSeries::default();
            let mut sink = |t: f64, y: &[f64; 4]| ts.push(id, t, y);
            let output = simulate_with(&cylinder, &job.settings, ws, Some(Sampler { dt, sink: &mut sink }));
            (Record { run_id: id, cylinder, output }, Some(ts))
        }
    }
}

