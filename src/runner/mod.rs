//! The parallel runner: executes a plan in chunks with rayon and streams each chunk to its own
//! Parquet part file as soon as it is complete (the layout is [`crate::dataset::layout`]).
//!
//! A chunk is done when its `runs` part exists: that is what `--resume` skips. Chunks are
//! assigned to shards round-robin (chunk K belongs to shard K mod N), so N processes writing
//! into shared storage make one table.
//!
//! Results do not depend on the thread count: every run is computed independently and chunks
//! are collected in order.

pub mod extend;
pub mod interrupt;
pub mod lock;
pub mod limits;
pub mod progress;
pub mod shard;
pub mod status;

pub use progress::Progress;
pub use shard::Shard;
pub use status::{status, status_verified, DatasetStatus, ShardStatus};

use crate::dataset::index::{self, Expect, Stamp};
use crate::dataset::layout::{done_chunks, part_name, private_tmp, PrivateTmp};
use crate::dataset::parquet::{self as sink, TimeSeries};
use crate::dataset::{atomic, read_manifest, Manifest, Record, MANIFEST};
use crate::error::Error;
use crate::model::{Cylinder, ParamError};
use crate::simulate::{simulate_par, simulate_with, Sampler, SolverSettings, Status, Workspace};
use crate::study::design::RowTag;
use progress::ProgressShow;
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::Instant;

/// Runs per chunk without time series.
pub const CHUNK_RUNS: usize = 4096;
/// Runs per chunk with time series (each run carries t_end/sample_dt samples).
pub const CHUNK_RUNS_TIMESERIES: usize = 32;

/// Everything the runner needs to know about a plan.
pub struct Job<'a> {
    /// Valid runs in the whole plan.
    pub runs: u64,
    /// The valid run ids of ranks `[first, first + count)` of the plan, in order (`ids(first,
    /// count)`): chunks are listed one at a time, so nothing is stored per run of the plan.
    pub ids: &'a (dyn Fn(u64, u64) -> Vec<u64> + Sync),
    /// The case of a run id.
    pub case: &'a (dyn Fn(u64) -> Result<Cylinder, ParamError> + Sync),
    /// Solver settings of every run.
    pub settings: SolverSettings,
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

/// How a run goes.
#[derive(Debug, Clone)]
pub struct RunOptions {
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

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Runs in this shard's chunks of the plan.
    pub runs_planned: u64,
    /// Runs simulated by this invocation.
    pub runs_done: u64,
    /// Runs of this shard already present (their parts existed), not simulated again.
    pub runs_skipped: u64,
    /// Runs of an extended dataset carried over from the earlier plan by this invocation
    /// (written under their new run_ids, not simulated).
    pub runs_kept: u64,
    /// Runs of this invocation that failed.
    pub failures: u64,
    /// Part files written by this invocation.
    pub chunks_written: usize,
    /// Wall time, s.
    pub seconds: f64,
    /// The dataset directory.
    pub out: PathBuf,
    /// Whether the plan was split into shards.
    pub sharded: bool,
    /// Parts found damaged, foreign, of the wrong size or outside the plan, moved to
    /// `DIR/.damaged/` (and recomputed when in this shard's plan): one line each, naming it and why.
    pub moved_aside: Vec<String>,
    /// Whether the dataset has time series (`DIR/timeseries/`).
    pub timeseries: bool,
}

impl Summary {
    /// Runs simulated per second of wall time.
    pub fn throughput(&self) -> f64 {
        self.runs_done as f64 / self.seconds.max(1e-9)
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let plural = |n: u64, one: &str, many: &str| if n == 1 { one.to_string() } else { many.to_string() };
        let scope = if self.sharded { "in this shard's plan" } else { "in the plan" };
        let kept = if self.runs_kept > 0 { format!(", {} kept from the earlier plan", self.runs_kept) } else { String::new() };
        writeln!(
            f,
            "runs: {} done ({} already present{kept}, {} {scope}), failures: {}",
            self.runs_done,
            self.runs_skipped,
            self.runs_planned,
            self.failures
        )?;
        writeln!(f, "wall time: {:.2} s, throughput: {:.0} runs/s", self.seconds, self.throughput())?;
        write!(
            f,
            "dataset: {}{} ({} part {} written{})",
            self.out.join("runs").display(),
            if self.timeseries { format!(" and {}", self.out.join("timeseries").display()) } else { String::new() },
            self.chunks_written,
            plural(self.chunks_written as u64, "file", "files"),
            if self.timeseries { " in each" } else { "" }
        )?;
        if !self.moved_aside.is_empty() {
            write!(f, "\nmoved aside to {} (not trusted; recomputed when planned here): {}", self.out.join(index::DAMAGED).display(), self.moved_aside.len())?;
            for m in &self.moved_aside {
                write!(f, "\n  {m}")?;
            }
        }
        Ok(())
    }
}

/// Prepare `out` for a run: refuse a non-empty directory without `--resume`, refuse a different
/// spec without `--force` (which then discards the old parts), write the manifest. A shard of N
/// joins a dataset of the same spec split into the same N shards without `--resume` while none
/// of its own parts is there (shards started by hand at once into one directory).
///
/// It runs under the manifest lock ([`lock`]). A shard never changes the manifest under other
/// running shards (another shard count, or discarding their dataset with `--force`); a
/// directory with part files and no manifest is refused unless `--force` (which discards them).
fn prepare_dir(job: &Job<'_>, opts: &RunOptions, manifest: &Manifest, writers: &lock::WriterLock) -> Result<PrivateTmp, Error> {
    let out = &opts.out;
    if out.exists() && !out.is_dir() {
        return Err(Error::flag("--out", format!("{} exists and is not a directory", out.display())));
    }
    let _manifest_lock = writers.manifest()?;
    let (non_empty, foreign) = dir_entries(out)?;
    if non_empty {
        let existing = read_manifest(out)?;
        // Parts without a manifest: whose they are is unknown; never adopted.
        let has_parts = |sub: &str| std::fs::read_dir(out.join(sub)).is_ok_and(|mut rd| rd.next().is_some());
        if existing.is_none() && (has_parts("runs") || has_parts("timeseries")) {
            if !opts.force {
                return Err(Error::flag(
                    "--out",
                    format!(
                        "{} holds part files but no {MANIFEST}: which spec they belong to is unknown, so they are not adopted; \
                         use another --out, or --force to discard them",
                        out.display()
                    ),
                ));
            }
            discard(out)?;
        }
        // Other shards are writing: nothing they rely on may change.
        let others = writers.others();
        if !others.is_empty() {
            if let Some(m) = existing.as_ref().filter(|m| m.shards != opts.shard.count) {
                return Err(Error::flag(
                    "--shard",
                    format!(
                        "{} is being written by shards of a {}-way split ({}); a shard of a {}-way split would change the manifest they rely on: \
                         wait for them, or use --shard I/{}",
                        out.display(),
                        m.shards,
                        others.join("; "),
                        opts.shard.count,
                        m.shards
                    ),
                ));
            }
        }
        // The same spec, cut the same way, by the same model: only then may parts be mixed.
        // The same plan (by its canonical text, so a comment edit is the same plan; by the
        // spec text for manifests older than that), or a Sobol' design extended to a larger n.
        let same_plan = |m: &Manifest| {
            if m.plan_sha256.is_empty() {
                m.spec_sha256 == job.spec_sha256
            } else {
                m.plan_sha256 == manifest.plan_sha256
            }
        };
        let extends = |m: &Manifest| {
            !m.extend_sha256.is_empty()
                && m.extend_sha256 == manifest.extend_sha256
                && matches!((m.sobol_n, manifest.sobol_n), (Some(old), Some(new)) if new > old)
        };
        let same_spec = existing.as_ref().map(|m| {
            (same_plan(m) || extends(m)) && m.chunk_runs == manifest.chunk_runs && m.model_version == manifest.model_version
        });
        // Extending n: the earlier runs keep their run ids and values; only a last part that
        // was not full is recomputed (its runs are a prefix of the new, full chunk).
        if let (Some(m), Some(true)) = (&existing, same_spec) {
            if extends(m) && opts.resume && m.chunk_runs > 0 && m.runs % m.chunk_runs as u64 != 0 {
                let last = part_name((m.runs / m.chunk_runs as u64) as usize);
                for sub in ["runs", "timeseries"] {
                    let p = out.join(sub).join(&last);
                    if p.exists() {
                        std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
                    }
                }
            }
        }
        let extension = match &job.extends {
            extend::Extends::Yes(e) => Some(e),
            _ => None,
        };
        if let (Some(ext), Some(false), true, false) = (extension, same_spec, opts.resume, opts.force) {
            if opts.shard.count > 1 {
                return Err(Error::flag(
                    "--shard",
                    format!(
                        "this spec's plan contains the {} runs of the dataset in {} and adds more; extending a dataset \
                         is done by one process: run it once without --shard (then shards may --resume it)",
                        ext.carried.len(),
                        out.display()
                    ),
                ));
            }
            extend::move_aside(ext, &out.join(".tmp"))?;
        }
        match same_spec {
            Some(false) if extension.is_some() && opts.resume && !opts.force => {}
            Some(false) if !opts.force => {
                let m = existing.expect("manifest present");
                let relation = match &job.extends {
                    extend::Extends::Yes(e) => format!(
                        "This spec's plan contains all {} of its runs: --resume keeps them and computes only the new ones. ",
                        e.carried.len()
                    ),
                    extend::Extends::No(why) => format!("It cannot be extended to this plan: {why}. "),
                    extend::Extends::NotApplicable => String::new(),
                };
                return Err(Error::flag(
                    "--out",
                    format!(
                        "{} holds a dataset of a different spec or model ({} with sha256 {}, model version {}, \
                         {} runs per part); this spec has sha256 {} (model version {}, {} runs per part). \
                         {relation}Use another --out, or --force to discard the old dataset",
                        out.display(),
                        m.spec_name,
                        m.spec_sha256,
                        m.model_version,
                        m.chunk_runs,
                        job.spec_sha256,
                        manifest.model_version,
                        manifest.chunk_runs
                    ),
                ));
            }
            Some(false) => {
                if !others.is_empty() {
                    return Err(Error::flag(
                        "--force",
                        format!("{} is being written by other shards ({}); it cannot be discarded under them", out.display(), others.join("; ")),
                    ));
                }
                discard(out)?;
            }
            None if foreign && !opts.force => {
                return Err(Error::flag(
                    "--out",
                    format!("{} is not empty and holds no hydrosweep dataset; use an empty or new directory", out.display()),
                ));
            }
            Some(true) if !opts.resume && !opts.force => {
                // Joining: a shard may start beside the other shards of the same split (shards
                // started by hand at once) as long as none of its own parts is there yet.
                let m = existing.expect("manifest present");
                let own = done_chunks(out)?.into_iter().filter(|&k| opts.shard.owns(k)).count();
                let split = m.shards == opts.shard.count;
                if !(opts.shard.count > 1 && split && own == 0) {
                    let why = if opts.shard.count > 1 && split {
                        format!("already holds {own} part(s) of shard {}/{} of this spec", opts.shard.index, opts.shard.count)
                    } else if opts.shard.count > 1 {
                        format!("already holds a dataset of this spec split into {} shard(s), not {}", m.shards, opts.shard.count)
                    } else {
                        "already holds a dataset of this spec".to_string()
                    };
                    return Err(Error::flag("--out", format!("{} {why}; use --resume to continue it", out.display())));
                }
            }
            _ => {}
        }
    }
    for sub in ["runs", "timeseries"] {
        if sub == "timeseries" && !manifest.timeseries {
            continue;
        }
        let p = out.join(sub);
        std::fs::create_dir_all(&p).map_err(|e| Error::io(&p, e))?;
    }
    if opts.resume {
        // Leftovers of killed or interrupted processes of this host (never another host's).
        for stale in crate::dataset::layout::stale_tmp_dirs(out) {
            let _ = std::fs::remove_dir_all(&stale);
        }
    }
    let tmp = private_tmp(out)?;
    // Every shard of a dataset writes the same manifest; rewrite it only when it changes.
    let text = serde_json::to_string_pretty(manifest).expect("manifest serialises");
    if std::fs::read_to_string(out.join(MANIFEST)).ok().as_deref() != Some(text.as_str()) {
        atomic::write_bytes(&tmp.path().join(MANIFEST), &out.join(MANIFEST), text.as_bytes())?;
    }
    Ok(tmp)
}

/// Entries a dataset (or a shard starting beside us) may have; anything else is the user's.
fn ours(name: &str) -> bool {
    matches!(name, MANIFEST | "runs" | "timeseries" | ".tmp" | extend::PREVIOUS | lock::LOCK_DIR | index::INDEX | index::DAMAGED)
}

/// Whether `out` has entries, and whether any of them is not a dataset's.
fn dir_entries(out: &std::path::Path) -> Result<(bool, bool), Error> {
    let (mut non_empty, mut foreign) = (false, false);
    if out.is_dir() {
        for e in std::fs::read_dir(out).map_err(|e| Error::io(out, e))? {
            let e = e.map_err(|e| Error::io(out, e))?;
            non_empty = true;
            foreign |= !ours(&e.file_name().to_string_lossy());
        }
    }
    Ok((non_empty, foreign))
}

/// Discard a dataset (under the exclusive lock, or no other shard running): its parts, their
/// records, an extension's earlier dataset, and the temporary directories of dead processes
/// (never another host's).
fn discard(out: &std::path::Path) -> Result<(), Error> {
    for sub in ["runs", "timeseries", index::INDEX, extend::PREVIOUS] {
        let p = out.join(sub);
        if p.exists() {
            std::fs::remove_dir_all(&p).map_err(|e| Error::io(&p, e))?;
        }
    }
    for stale in crate::dataset::layout::stale_tmp_dirs(out) {
        let _ = std::fs::remove_dir_all(&stale);
    }
    Ok(())
}

/// Verify before trusting: every part in `out` outside the plan (a stray) is moved to
/// `out/.damaged/`; every present part of this shard's chunks is checked against its record
/// (sha256, size, rows, run_id range, plan), and a chunk whose runs or time-series part fails is
/// moved aside whole, so it is recomputed. One line per moved file.
fn repair(out: &std::path::Path, manifest: &Manifest, ids: &(dyn Fn(u64, u64) -> Vec<u64> + Sync), chunk: usize, shard: Shard) -> Result<Vec<String>, Error> {
    let n_chunks = manifest.chunks;
    let mut moved = Vec::new();
    let tables: &[&str] = if manifest.timeseries { &index::TABLES } else { &index::TABLES[..1] };
    for &table in tables {
        for p in index::strays(out, table, n_chunks)? {
            let name = p.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
            index::move_aside(out, table, &p)?;
            moved.push(format!("{table}/{name}: not a part of this plan"));
        }
    }
    for k in (0..n_chunks).filter(|&k| shard.owns(k)) {
        let name = part_name(k);
        let (runs, series) = (out.join("runs").join(&name), out.join("timeseries").join(&name));
        if !runs.exists() {
            continue; // to do anyway; an orphan time-series part is overwritten
        }
        let these = ids(k as u64 * chunk as u64, chunk as u64);
        let span = these.first().zip(these.last()).map(|(a, b)| (*a, *b));
        let expect = Expect { plan_sha256: &manifest.plan_sha256, extend_sha256: &manifest.extend_sha256, spec_sha256: &manifest.spec_sha256, rows: Some(these.len() as u64), ids: span };
        let mut why = index::check_part(out, "runs", k, &expect, true).err().map(|w| format!("runs/{name}: {w}"));
        if why.is_none() && manifest.timeseries {
            let expect = Expect { rows: None, ..expect };
            why = if !series.exists() {
                Some(format!("timeseries/{name}: missing while its runs part is there"))
            } else {
                index::check_part(out, "timeseries", k, &expect, true).err().map(|w| format!("timeseries/{name}: {w}"))
            };
        }
        if let Some(why) = why {
            index::move_aside(out, "runs", &runs)?;
            if series.exists() {
                index::move_aside(out, "timeseries", &series)?;
            }
            moved.push(why);
        }
    }
    Ok(moved)
}

/// The chunk size of a job.
pub fn chunk_runs(job: &Job<'_>) -> usize {
    if let Some(n) = job.chunk_runs {
        n
    } else if job.sample_dt.is_some() {
        CHUNK_RUNS_TIMESERIES
    } else {
        CHUNK_RUNS
    }
}

/// A finished chunk on its way to the writer.
struct ChunkOut {
    index: usize,
    rows: Rows,
    /// Rows carried over from the earlier plan of an extended dataset (runs, time series).
    kept: (Option<arrow::record_batch::RecordBatch>, Option<arrow::record_batch::RecordBatch>),
    tags: Option<Vec<RowTag>>,
    series: Option<TimeSeries>,
}

/// One chunk's rows: cylinder runs, or the values of a test function.
enum Rows {
    Cylinder(Vec<Record>),
    Function { ids: Vec<u64>, x: Vec<Vec<f64>>, y: Vec<f64> },
}

/// Run the job into `opts.out`.
pub fn run(job: &Job<'_>, opts: &RunOptions) -> Result<Summary, Error> {
    let chunk = chunk_runs(job);
    let n_chunks = usize::try_from(job.runs.div_ceil(chunk as u64)).unwrap_or(usize::MAX);
    let manifest = Manifest {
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
    };
    if n_chunks > 999_999_999 {
        return Err(Error::Spec(crate::study::SpecError {
            file: job.spec_file.clone(),
            line: None,
            key: Some("output.chunk_runs".into()),
            message: format!("{n_chunks} part files would be needed; raise chunk_runs (at most 999,999,999 parts)"),
        }));
    }
    if let Some(n) = opts.threads {
        limits::check_threads(n).map_err(|m| Error::flag("--threads", m))?;
    }
    let threads = opts.threads.unwrap_or(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::flag("--threads", e.to_string()))?;
    // A stop asked for while the plan was validated: nothing has been written yet.
    interrupt::install();
    if interrupt::requested() {
        return Err(Error::Interrupted { runs_saved: 0, parts: 0, out: opts.out.clone(), spec: job.spec_file.clone() });
    }
    // A directory of the user's (no manifest, entries of its own) is refused before the lock
    // files are created in it (and again, under the lock, by `prepare_dir`).
    if !opts.force && dir_entries(&opts.out)?.1 && read_manifest(&opts.out)?.is_none() {
        return Err(Error::flag("--out", format!("{} is not empty and holds no hydrosweep dataset; use an empty or new directory", opts.out.display())));
    }
    // One writer per dataset (the shards of one split side by side): held until the end.
    let writer_lock = lock::acquire(&opts.out, opts.shard)?;
    let tmp_dir = prepare_dir(job, opts, &manifest, &writer_lock)?;
    let moved_aside = repair(&opts.out, &manifest, job.ids, chunk, opts.shard)?;
    let stamp = Stamp { out: opts.out.clone(), spec_sha256: job.spec_sha256.clone(), plan_sha256: job.plan_sha256.clone(), extend_sha256: job.extend_sha256.clone() };
    let extension = match &job.extends {
        extend::Extends::Yes(e) if extend::in_progress(&opts.out) => Some(&**e),
        _ => None,
    };
    let mut carry = extension.map(extend::Carry::open).transpose()?;
    let done = done_chunks(&opts.out)?;
    let mine: Vec<usize> = (0..n_chunks).filter(|&k| opts.shard.owns(k)).collect();
    let todo: Vec<usize> = mine.iter().copied().filter(|k| !done.contains(k)).collect();
    let runs_of = |k: usize| (job.ids)(k as u64 * chunk as u64, chunk as u64);
    let size_of = |k: usize| (job.runs - k as u64 * chunk as u64).min(chunk as u64);
    let planned: u64 = mine.iter().map(|&k| size_of(k)).sum();
    let kept_todo: u64 = carry.as_ref().map_or(0, |c| todo.iter().map(|&k| runs_of(k).iter().filter(|&&id| c.keeps(id)).count() as u64).sum());
    let todo_runs: u64 = todo.iter().map(|&k| size_of(k)).sum::<u64>() - kept_todo;
    let mut kept_runs = 0u64;

    let done_runs = AtomicU64::new(0);
    // Rows this invocation writes: the runs it computes and those an extension carries over
    // (the writer counts both as saved).
    let progress = std::sync::Arc::new(ProgressShow::new(opts.progress, todo_runs + kept_todo));
    let saved_runs = std::sync::Arc::new(AtomicU64::new(0));
    interrupt::install();
    let start = Instant::now();
    let (spec_toml, spec_sha) = (job.spec_toml.clone(), job.spec_sha256.clone());
    let inputs: Vec<String> = job.function.as_ref().map(|f| f.0.clone()).unwrap_or_default();
    let bands = job.bands.clone();
    let meta_ts = sink::file_metadata(Some(&job.spec_toml), Some(&job.spec_sha256), TimeSeries::units_json());

    // The writer thread: parts are written while the next chunk computes (bounded: 2 in flight).
    let (tx, rx) = mpsc::sync_channel::<ChunkOut>(1);
    let out_dir = opts.out.clone();
    let private = tmp_dir.path().to_path_buf();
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
    let (progress_w, saved_w) = (progress.clone(), saved_runs.clone());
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
                (ts, kept) => Some(extend::merge(ts.filter(|t| !t.is_empty()).map(TimeSeries::batch), kept, &out_dir.join("timeseries").join(&name))?),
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
                batch = extend::merge(computed, kept_runs, &out_dir.join("runs").join(&name))?;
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
            let saved = saved_w.fetch_add(rows, Ordering::Relaxed) + rows;
            progress_w.saved(saved);
        }
        Ok(written)
    });

    let count = |rec: &Record| {
        if rec.output.status == Status::Failed {
            progress.failed(1);
        }
        done_runs.fetch_add(1, Ordering::Relaxed);
    };
    let mut send_failed = false;
    let mut interrupted = false;
    let mut carry_error: Option<Error> = None;
    for &k in &todo {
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
    drop(tx);
    let written = writer.join().expect("writer thread does not panic");
    let saved = saved_runs.load(Ordering::Relaxed);
    progress.finish(saved);
    let written = written?;
    if let Some(e) = carry_error {
        return Err(e);
    }
    debug_assert!(!send_failed);
    drop(tmp_dir);
    // An extension is finished when every chunk of the extended plan is in place.
    if extension.is_some() && !interrupted && done_chunks(&opts.out)?.len() == n_chunks {
        extend::finish(&opts.out)?;
    }
    // A stop asked for after the last chunk was handed over is still reported as one.
    if interrupted || interrupt::requested() {
        return Err(Error::Interrupted { runs_saved: saved, parts: written, out: opts.out.clone(), spec: job.spec_file.clone() });
    }
    Ok(Summary {
        runs_planned: planned,
        runs_done: done_runs.load(Ordering::Relaxed),
        runs_skipped: planned - todo_runs - kept_todo,
        runs_kept: kept_runs,
        failures: progress.failures(),
        chunks_written: written,
        seconds: start.elapsed().as_secs_f64(),
        out: opts.out.clone(),
        sharded: opts.shard.count > 1,
        moved_aside,
        timeseries: job.sample_dt.is_some(),
    })
}

/// One run of the plan. A case that cannot be built (it was validated by the planner, so this is
/// not expected) becomes a failed row too.
/// The case of a planned run id. The planner validated every planned point, so this cannot fail.
fn planned_case(job: &Job<'_>, id: u64) -> Cylinder {
    match (job.case)(id) {
        Ok(c) => c,
        Err(e) => panic!("run {id}: the planner passed an invalid case: {e}"),
    }
}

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

