//! The parallel runner: executes a plan in chunks with rayon and streams each chunk to its own
//! Parquet part file as soon as it is complete (the layout is [`crate::dataset::layout`]).
//! [`Study`] is its entry point: a plan and the options of a run in, a [`Summary`] out.
//!
//! A run, in order: the manifest and the thread pool (`run`), the directory opened (the writer
//! lock, `prepare`: the directory under the manifest lock and every part verified), the work
//! left in this shard, then `compute` (the chunks on the pool) feeding `writer` (the parts, on
//! their own thread), and the summary.
//!
//! A chunk is done when its `runs` part exists: that is what `--resume` skips. Chunks are
//! assigned to shards round-robin (chunk K belongs to shard K mod N), so N processes writing
//! into shared storage make one table.
//!
//! Results do not depend on the thread count: every run is computed independently and chunks
//! are collected in order.

pub mod audit;
pub mod case;
mod compute;
pub mod estimate;
pub mod extend;
pub mod interrupt;
pub mod lock;
pub mod limits;
mod prepare;
pub mod progress;
pub mod scaling;
pub mod shard;
pub mod status;
pub mod study;
mod summary;
mod writer;

pub use progress::Progress;
pub use shard::Shard;
pub use status::{status, status_report, status_verified, DatasetStatus, ShardStatus, StatusReport};
pub use study::Study;
pub use summary::Summary;

use crate::dataset::index::Stamp;
use crate::dataset::layout::done_chunks;
use crate::dataset::parquet as sink;
use crate::dataset::{read_manifest_unchecked, Manifest};
use crate::error::Error;
use crate::model::{Cylinder, ParamError};
use crate::simulate::SolverSettings;
use crate::study::design::RowTag;
use progress::ProgressShow;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Runs per chunk without time series.
pub const CHUNK_RUNS: usize = 4096;
/// Runs per chunk with time series (each run carries t_end/sample_dt samples).
pub const CHUNK_RUNS_TIMESERIES: usize = 32;

/// Everything the runner needs to know about a plan ([`Study::run`] builds it from the plan).
pub(crate) struct Job<'a> {
    /// Valid runs in the whole plan.
    pub runs: u64,
    /// The valid run ids of ranks `[first, first + count)` of the plan, in order (`ids(first,
    /// count)`): chunks are listed one at a time, so nothing is stored per run of the plan.
    pub ids: &'a (dyn Fn(u64, u64) -> Vec<u64> + Sync),
    /// The case of a run id.
    pub case: &'a (dyn Fn(u64) -> Result<Cylinder, ParamError> + Sync),
    /// Solver settings of every run.
    pub settings: SolverSettings,
    /// `[solver] audit` (`None`: [`audit::default_count`]).
    pub audit: Option<u64>,
    /// Sampling step of the time series, if the spec asks for one.
    pub sample_dt: Option<f64>,
    /// The spec text, stored in the manifest and in every part file's metadata.
    pub spec_toml: String,
    /// sha256 of the spec text.
    pub spec_sha256: String,
    /// sha256 of the spec's canonical plan: only parts of the same plan go into one dataset.
    pub plan_sha256: String,
    /// The same without a Sobol' design's n (a larger n extends the dataset with `--resume`).
    pub extend_sha256: String,
    /// A Sobol' design's base samples n.
    pub sobol_n: Option<u64>,
    /// The spec's `name`.
    pub spec_name: String,
    /// The spec's file name, for messages.
    pub spec_file: String,
    /// Runs per part file, if the spec sets it.
    pub chunk_runs: Option<usize>,
    /// The structure's natural-frequency bands (the resonance columns); empty for none.
    pub bands: Vec<crate::simulate::resonance::Band>,
    /// A sampling design's provenance of a run id (the `sa_*` columns); `None` for a grid.
    pub tag: Option<&'a (dyn Fn(u64) -> RowTag + Sync)>,
    /// An analytic test function instead of the cylinder: its input names, and the inputs and
    /// value y of a run id.
    pub function: Option<(Vec<String>, &'a (dyn Fn(u64) -> (Vec<f64>, f64) + Sync))>,
    /// How this plan relates to a dataset already in `--out` ([`extend::check`]): a larger grid
    /// is an extension, whose kept runs are carried over instead of simulated (with `--resume`).
    pub extends: extend::Extends,
}

/// How a run goes (the options of a [`Study`]).
#[derive(Debug, Clone)]
pub(crate) struct RunOptions {
    /// The dataset directory (`--out`).
    pub out: PathBuf,
    /// Worker threads (`--threads`); `None` for rayon's default.
    pub threads: Option<usize>,
    /// Continue a dataset of the same spec, skipping the chunks already written (`--resume`).
    pub resume: bool,
    /// Discard a dataset of a different spec or model, or write into a non-empty directory that holds none (`--force`).
    pub force: bool,
    /// Which chunks of the plan this process runs.
    pub shard: Shard,
    /// How progress is shown.
    pub progress: Progress,
}


/// The chunk size of a job.
pub(crate) fn chunk_runs(job: &Job<'_>) -> usize {
    if let Some(n) = job.chunk_runs {
        n
    } else if job.sample_dt.is_some() {
        CHUNK_RUNS_TIMESERIES
    } else {
        CHUNK_RUNS
    }
}

/// Run the job into `opts.out`: plan its parts, open the dataset (lock, prepare, verify), work
/// out what is left to do, compute it while the writer thread writes the parts, and sum up.
pub(crate) fn run(job: &Job<'_>, opts: &RunOptions) -> Result<Summary, Error> {
    let chunk = chunk_runs(job);
    let manifest = manifest_of(job, opts, chunk)?;
    let n_chunks = manifest.chunks;
    let pool = thread_pool(opts.threads)?;
    // A stop asked for while the plan was validated: nothing has been written yet, and into a
    // new directory nothing is. A dataset already there is opened (and verified) as a resume
    // would, so a complete one is reported complete (exit 0) and an incomplete one interrupted.
    interrupt::install();
    if interrupt::requested() && read_manifest_unchecked(&opts.out).ok().flatten().is_none() {
        return Err(Error::Interrupted { runs_saved: 0, parts: 0, out: opts.out.clone(), spec: job.spec_file.clone() });
    }
    let open = open_dataset(job, opts, &manifest, chunk)?;
    let stamp = Stamp { out: opts.out.clone(), spec_sha256: job.spec_sha256.clone(), plan_sha256: job.plan_sha256.clone(), extend_sha256: job.extend_sha256.clone() };
    let extension = match &job.extends {
        extend::Extends::Yes(e) if extend::in_progress(&opts.out) => Some(&**e),
        _ => None,
    };
    let mut carry = extension.map(extend::Carry::open).transpose()?;
    let runs_of = |k: usize| (job.ids)(k as u64 * chunk as u64, chunk as u64);
    let work = Work::new(job, opts, chunk, n_chunks, &runs_of, carry.as_ref())?;
    // A run that will write into the dataset makes this shard's audit stale: it goes now and is
    // written again once the shard is complete.
    if work.todo_runs + work.kept_todo > 0 || !open.moved_aside.is_empty() {
        crate::dataset::audit::remove(&opts.out, opts.shard.index, opts.shard.count)?;
    }

    // Rows this invocation writes: the runs it computes and those an extension carries over
    // (the writer counts both as saved).
    let progress = Arc::new(ProgressShow::new(opts.progress, work.todo_runs + work.kept_todo));
    let saved_runs = Arc::new(AtomicU64::new(0));
    interrupt::install();
    let start = Instant::now();
    // The writer thread: parts are written while the next chunk computes (bounded: 2 in flight).
    let (tx, writer) = writer::spawn(job, opts.out.clone(), stamp, open.tmp.path().to_path_buf(), progress.clone(), saved_runs.clone());
    let computed = compute::compute(job, &pool, &work.todo, &runs_of, carry.as_mut(), &tx, &progress);
    drop(tx);
    let written = writer.join().expect("writer thread does not panic");
    let saved = saved_runs.load(Ordering::Relaxed);
    progress.finish(saved);
    let written = written?;
    if let Some(e) = computed.carry_error {
        return Err(e);
    }
    debug_assert!(!computed.send_failed);
    drop(open.tmp);
    let done = done_chunks(&opts.out)?;
    // An extension is finished when every chunk of the extended plan is in place.
    if extension.is_some() && done.len() == n_chunks {
        extend::finish(&opts.out)?;
    }
    // A stop asked for while chunks were still to do is reported as one (exit 130); one that
    // came when every chunk of this shard was already written (a dataset that was complete, or
    // completed as the signal came) is not: the dataset is complete, and the run says so.
    let stopped = computed.interrupted || interrupt::requested();
    let complete = (0..n_chunks).filter(|&k| opts.shard.owns(k)).all(|k| done.contains(&k));
    if stopped && !complete {
        return Err(Error::Interrupted { runs_saved: saved, parts: written, out: opts.out.clone(), spec: job.spec_file.clone() });
    }
    // The accuracy audit of this shard's share of the sample, once its parts are all written
    // (a stop asked for now leaves it for the next --resume).
    let audit = if complete && !stopped { audit::run(job, opts, chunk, &pool)? } else { None };
    Ok(Summary {
        runs_planned: work.planned,
        runs_done: computed.done_runs,
        runs_skipped: work.planned - work.todo_runs - work.kept_todo,
        runs_kept: computed.kept_runs,
        failures: progress.failures(),
        chunks_written: written,
        seconds: start.elapsed().as_secs_f64(),
        out: opts.out.clone(),
        sharded: opts.shard.count > 1,
        moved_aside: open.moved_aside,
        timeseries: job.sample_dt.is_some(),
        stop_after_complete: stopped,
        audit,
    })
}

/// The manifest of a job's dataset, its parts counted (at most 999,999,999 of them).
fn manifest_of(job: &Job<'_>, opts: &RunOptions, chunk: usize) -> Result<Manifest, Error> {
    let n_chunks = usize::try_from(job.runs.div_ceil(chunk as u64)).unwrap_or(usize::MAX);
    if n_chunks > 999_999_999 {
        return Err(Error::Spec(crate::study::SpecError {
            file: job.spec_file.clone(),
            line: None,
            key: Some("output.chunk_runs".into()),
            message: format!("{n_chunks} part files would be needed; raise chunk_runs (at most 999,999,999 parts)"),
        }));
    }
    Ok(Manifest {
        hydrosweep_version: env!("CARGO_PKG_VERSION").to_string(),
        model_version: sink::MODEL_VERSION.to_string(),
        spec_name: job.spec_name.clone(),
        spec_file: job.spec_file.clone(),
        shards: opts.shard.count,
        spec_sha256: job.spec_sha256.clone(),
        spec_toml: job.spec_toml.clone(),
        runs: job.runs,
        chunk_runs: chunk,
        chunks: n_chunks,
        timeseries: job.sample_dt.is_some(),
        plan_sha256: job.plan_sha256.clone(),
        extend_sha256: job.extend_sha256.clone(),
        sobol_n: job.sobol_n,
        manifest_sha256: String::new(),
    })
}

/// The worker pool of `threads` (checked against [`limits::max_threads`]), rayon's default for
/// `None`.
fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, Error> {
    if let Some(n) = threads {
        limits::check_threads(n).map_err(|m| Error::flag("--threads", m))?;
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::flag("--threads", e.to_string()))
}

/// A dataset directory opened for writing: its writer lock (held until the run ends), the
/// process's private temporary directory, and the parts moved aside by the verification.
struct OpenDataset {
    _lock: lock::WriterLock,
    tmp: crate::dataset::layout::PrivateTmp,
    moved_aside: Vec<String>,
}

/// Open `opts.out` for writing: refuse a directory of the user's, take the writer lock (the
/// shards of one split side by side), prepare the directory under the manifest lock, and verify
/// every part already there.
fn open_dataset(job: &Job<'_>, opts: &RunOptions, manifest: &Manifest, chunk: usize) -> Result<OpenDataset, Error> {
    if opts.out.exists() && !opts.out.is_dir() {
        return Err(Error::flag("--out", format!("{} exists and is not a directory", opts.out.display())));
    }
    // A directory of the user's (no manifest, entries of its own) is refused before the lock
    // files are created in it (and again, under the lock, by `prepare_dir`).
    if !opts.force && prepare::dir_entries(&opts.out)?.1 && read_manifest_unchecked(&opts.out)?.is_none() {
        return Err(Error::flag("--out", format!("{} is not empty and holds no hydrosweep dataset; use an empty or new directory", opts.out.display())));
    }
    // Nothing is followed out of DIR: a linked runs/, .tmp/, .lock/, ... is refused first.
    crate::dataset::layout::check_own_dirs(&opts.out)?;
    // One writer per dataset (the shards of one split side by side): held until the end.
    let lock = lock::acquire(&opts.out, opts.shard)?;
    let (tmp, mut moved_aside) = prepare::prepare_dir(job, opts, manifest, &lock)?;
    moved_aside.extend(prepare::repair(&opts.out, manifest, job.ids, chunk, opts.shard)?);
    Ok(OpenDataset { _lock: lock, tmp, moved_aside })
}

/// What is left to do in this shard's chunks.
struct Work {
    /// This shard's chunks not written yet, in order.
    todo: Vec<usize>,
    /// Runs in this shard's chunks.
    planned: u64,
    /// Runs of the chunks to do that an extension carries over.
    kept_todo: u64,
    /// Runs of the chunks to do that are computed.
    todo_runs: u64,
}

impl Work {
    fn new(job: &Job<'_>, opts: &RunOptions, chunk: usize, n_chunks: usize, runs_of: &dyn Fn(usize) -> Vec<u64>, carry: Option<&extend::Carry<'_>>) -> Result<Work, Error> {
        let done = done_chunks(&opts.out)?;
        let mine: Vec<usize> = (0..n_chunks).filter(|&k| opts.shard.owns(k)).collect();
        let todo: Vec<usize> = mine.iter().copied().filter(|k| !done.contains(k)).collect();
        let size_of = |k: usize| (job.runs - k as u64 * chunk as u64).min(chunk as u64);
        let planned: u64 = mine.iter().map(|&k| size_of(k)).sum();
        let kept_todo: u64 = carry.map_or(0, |c| todo.iter().map(|&k| runs_of(k).iter().filter(|&&id| c.keeps(id)).count() as u64).sum());
        let todo_runs: u64 = todo.iter().map(|&k| size_of(k)).sum::<u64>() - kept_todo;
        Ok(Work { todo, planned, kept_todo, todo_runs })
    }
}
