//! The parallel runner: executes a plan in chunks with rayon and streams each chunk to its own
//! Parquet part file as soon as it is complete.
//!
//! ## Layout of an output directory
//! - `hydrosweep.json`: the manifest (spec sha256, spec text, chunk size, runs, chunks).
//! - `runs/part-KKKKKK.parquet`: chunk K of the plan: the valid run ids in positions
//!   `[K·chunk, (K+1)·chunk)` of the plan, in run_id order. Part names sort in run_id order.
//! - `timeseries/part-KKKKKK.parquet`: the same chunk's samples (when the spec asks for them).
//! - `.tmp/`: files being written; each is fsynced and renamed into place, so `runs/` and
//!   `timeseries/` only ever hold complete files.
//!
//! A chunk is done when its `runs` part exists: that is what `--resume` skips. Chunks are
//! assigned to shards round-robin (chunk K belongs to shard K mod N), so N processes writing
//! into shared storage make one table.
//!
//! Results do not depend on the thread count: every run is computed independently and chunks
//! are collected in order.

use crate::columns::Record;
use crate::error::{Error, ParamError};
use crate::lanes::{simulate_group, LaneWorkspace};
use crate::metrics::{simulate_with, Sampler, SolverSettings, Status, Workspace};
use crate::model::Cylinder;
use crate::sink::{self, TimeSeries};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Runs per parallel work item without time series: 16 batches of [`crate::lanes::LANES`].
const BATCH_GROUP: usize = 64;

/// Runs per chunk without time series.
pub const CHUNK_RUNS: usize = 4096;
/// Runs per chunk with time series (each run carries t_end/sample_dt samples).
pub const CHUNK_RUNS_TIMESERIES: usize = 32;

/// Everything the runner needs to know about a plan.
pub struct Job<'a> {
    /// The valid run ids of the whole plan, in order.
    pub ids: Vec<u64>,
    /// The case of a run id.
    pub case: &'a (dyn Fn(u64) -> Result<Cylinder, ParamError> + Sync),
    pub settings: SolverSettings,
    /// Sampling step of the time series, if the spec asks for one.
    pub sample_dt: Option<f64>,
    pub spec_toml: String,
    pub spec_sha256: String,
    pub spec_name: String,
    /// The spec's file name, for messages.
    pub spec_file: String,
    /// Runs per part file, if the spec sets it.
    pub chunk_runs: Option<usize>,
}

/// Which part of the plan this process runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    pub fn owns(&self, chunk: usize) -> bool {
        chunk % self.count == self.index
    }
}

/// How a run goes.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out: PathBuf,
    pub threads: Option<usize>,
    pub resume: bool,
    pub force: bool,
    pub shard: Shard,
    pub progress: Progress,
}

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// Nothing.
    Quiet,
    /// An indicatif bar on a TTY, plain periodic lines otherwise.
    Auto,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub runs_planned: u64,
    pub runs_done: u64,
    pub runs_skipped: u64,
    pub failures: u64,
    pub chunks_written: usize,
    pub seconds: f64,
    pub out: PathBuf,
}

impl Summary {
    pub fn throughput(&self) -> f64 {
        self.runs_done as f64 / self.seconds.max(1e-9)
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "runs: {} done ({} already present, {} in this shard's plan), failures: {}",
            self.runs_done, self.runs_skipped, self.runs_planned, self.failures
        )?;
        writeln!(f, "wall time: {:.2} s, throughput: {:.0} runs/s", self.seconds, self.throughput())?;
        write!(f, "dataset: {} ({} part files written)", self.out.join("runs").display(), self.chunks_written)
    }
}

/// The manifest stored as `DIR/hydrosweep.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    pub hydrosweep_version: String,
    pub model_version: String,
    pub spec_name: String,
    pub spec_file: String,
    pub spec_sha256: String,
    pub spec_toml: String,
    /// The shard count of the last `run` that wrote here (1 without `--shard`).
    pub shards: usize,
    pub runs: u64,
    pub chunk_runs: usize,
    pub chunks: usize,
    pub timeseries: bool,
}

pub const MANIFEST: &str = "hydrosweep.json";

/// The part file of chunk K. Nine digits: names sort in chunk order up to 10⁹ parts.
pub fn part_name(chunk: usize) -> String {
    format!("part-{chunk:09}.parquet")
}

/// The chunk index of a part file name, if it is one.
pub fn parse_part_name(name: &str) -> Option<usize> {
    name.strip_prefix("part-")?.strip_suffix(".parquet")?.parse().ok()
}

/// Chunks whose `runs` part exists.
pub fn done_chunks(out: &Path) -> Result<std::collections::BTreeSet<usize>, Error> {
    let dir = out.join("runs");
    let mut done = std::collections::BTreeSet::new();
    if !dir.exists() {
        return Ok(done);
    }
    for e in std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))? {
        let e = e.map_err(|e| Error::io(&dir, e))?;
        if let Some(k) = parse_part_name(&e.file_name().to_string_lossy()) {
            done.insert(k);
        }
    }
    Ok(done)
}

pub fn read_manifest(out: &Path) -> Result<Option<Manifest>, Error> {
    let path = out.join(MANIFEST);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| Error::Output { path, message: format!("not a hydrosweep manifest: {e}") }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::io(path, e)),
    }
}

/// Write `bytes` to `out/rel` atomically through this process's private temporary directory.
fn write_atomic(private_tmp: &Path, out: &Path, rel: &str, bytes: &[u8]) -> Result<(), Error> {
    use std::io::Write;
    let tmp = private_tmp.join(rel.replace('/', "_"));
    let dest = out.join(rel);
    let mut f = std::fs::File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
    f.write_all(bytes).and_then(|_| f.sync_all()).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, &dest).map_err(|e| Error::io(&dest, e))
}

/// This process's own temporary directory, `DIR/.tmp/<host>-<pid>-<random>`: unique across
/// the hosts and pods of a cluster (where every process may be pid 1), removed when the run
/// ends. The shared `DIR/.tmp` itself is never removed, so shards never race on it. A process
/// killed with SIGKILL leaves its directory behind; nothing under `runs/` refers to it.
fn private_tmp(out: &Path) -> Result<tempfile::TempDir, Error> {
    let shared = out.join(".tmp");
    std::fs::create_dir_all(&shared).map_err(|e| Error::io(&shared, e))?;
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "host".into());
    let prefix = format!("{}-{}-", host.trim().replace(['/', ' '], "_"), std::process::id());
    tempfile::Builder::new().prefix(&prefix).tempdir_in(&shared).map_err(|e| Error::io(&shared, e))
}

/// Prepare `out` for a run: refuse a non-empty directory without `--resume`, refuse a different
/// spec without `--force` (which then discards the old parts), write the manifest. A shard of N
/// joins a dataset of the same spec split into the same N shards without `--resume` while none
/// of its own parts is there (shards started by hand at once into one directory).
fn prepare_dir(job: &Job<'_>, opts: &RunOptions, manifest: &Manifest) -> Result<tempfile::TempDir, Error> {
    let out = &opts.out;
    if out.exists() && !out.is_dir() {
        return Err(Error::flag("--out", format!("{} exists and is not a directory", out.display())));
    }
    // Entries a dataset (or a shard starting beside us) may have; anything else is the user's.
    let ours = |name: &str| matches!(name, MANIFEST | "runs" | "timeseries" | ".tmp");
    let mut foreign = false;
    let mut non_empty = false;
    if out.is_dir() {
        for e in std::fs::read_dir(out).map_err(|e| Error::io(out, e))? {
            let e = e.map_err(|e| Error::io(out, e))?;
            non_empty = true;
            foreign |= !ours(&e.file_name().to_string_lossy());
        }
    }
    if non_empty {
        let existing = read_manifest(out)?;
        // The same spec, cut the same way, by the same model: only then may parts be mixed.
        let same_spec = existing.as_ref().map(|m| {
            m.spec_sha256 == job.spec_sha256 && m.chunk_runs == manifest.chunk_runs && m.model_version == manifest.model_version
        });
        match same_spec {
            Some(false) if !opts.force => {
                let m = existing.expect("manifest present");
                return Err(Error::flag(
                    "--out",
                    format!(
                        "{} holds a dataset of a different spec or model ({} with sha256 {}, model version {}, \
                         {} runs per part); this spec has sha256 {} (model version {}, {} runs per part). \
                         Use another --out, or --force to discard the old dataset",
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
                for sub in ["runs", "timeseries", ".tmp"] {
                    let p = out.join(sub);
                    if p.exists() {
                        std::fs::remove_dir_all(&p).map_err(|e| Error::io(&p, e))?;
                    }
                }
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
    let tmp = private_tmp(out)?;
    // Every shard of a dataset writes the same manifest; rewrite it only when it changes.
    let text = serde_json::to_string_pretty(manifest).expect("manifest serialises");
    if std::fs::read_to_string(out.join(MANIFEST)).ok().as_deref() != Some(text.as_str()) {
        write_atomic(tmp.path(), out, MANIFEST, text.as_bytes())?;
    }
    Ok(tmp)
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
    records: Vec<Record>,
    series: Option<TimeSeries>,
}

/// Run the job into `opts.out`.
pub fn run(job: &Job<'_>, opts: &RunOptions) -> Result<Summary, Error> {
    let chunk = chunk_runs(job);
    let n_chunks = job.ids.len().div_ceil(chunk);
    let manifest = Manifest {
        hydrosweep_version: env!("CARGO_PKG_VERSION").to_string(),
        model_version: sink::MODEL_VERSION.to_string(),
        spec_name: job.spec_name.clone(),
        spec_file: job.spec_file.clone(),
        shards: opts.shard.count,
        spec_sha256: job.spec_sha256.clone(),
        spec_toml: job.spec_toml.clone(),
        runs: job.ids.len() as u64,
        chunk_runs: chunk,
        chunks: n_chunks,
        timeseries: job.sample_dt.is_some(),
    };
    if n_chunks > 999_999_999 {
        return Err(Error::Spec(crate::spec::SpecError {
            file: job.spec_file.clone(),
            line: None,
            key: Some("output.chunk_runs".into()),
            message: format!("{n_chunks} part files would be needed; raise chunk_runs (at most 999,999,999 parts)"),
        }));
    }
    let threads = opts.threads.unwrap_or(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::flag("--threads", e.to_string()))?;
    let tmp_dir = prepare_dir(job, opts, &manifest)?;
    let done = done_chunks(&opts.out)?;
    let mine: Vec<usize> = (0..n_chunks).filter(|&k| opts.shard.owns(k)).collect();
    let todo: Vec<usize> = mine.iter().copied().filter(|k| !done.contains(k)).collect();
    let runs_of = |k: usize| &job.ids[k * chunk..((k + 1) * chunk).min(job.ids.len())];
    let planned: u64 = mine.iter().map(|&k| runs_of(k).len() as u64).sum();
    let todo_runs: u64 = todo.iter().map(|&k| runs_of(k).len() as u64).sum();

    let failures = AtomicU64::new(0);
    let done_runs = AtomicU64::new(0);
    let progress = ProgressShow::new(opts.progress, todo_runs);
    let start = Instant::now();
    let meta_runs = sink::runs_metadata(Some(&job.spec_toml), Some(&job.spec_sha256));
    let meta_ts = sink::file_metadata(Some(&job.spec_toml), Some(&job.spec_sha256), TimeSeries::units_json());

    // The writer thread: parts are written while the next chunk computes (bounded: 2 in flight).
    let (tx, rx) = mpsc::sync_channel::<ChunkOut>(1);
    let out_dir = opts.out.clone();
    let private = tmp_dir.path().to_path_buf();
    let writer = std::thread::spawn(move || -> Result<usize, Error> {
        let mut written = 0;
        for c in rx {
            let name = part_name(c.index);
            if let Some(ts) = c.series {
                let tmp = private.join(format!("timeseries-{name}"));
                sink::write_parquet_atomic(&tmp, TimeSeries::schema(), &[ts.batch()], meta_ts.clone())?;
                let dest = out_dir.join("timeseries").join(&name);
                std::fs::rename(&tmp, &dest).map_err(|e| Error::io(&dest, e))?;
            }
            let tmp = private.join(format!("runs-{name}"));
            sink::write_parquet_atomic(&tmp, sink::runs_schema(), &[sink::runs_batch(&c.records)], meta_runs.clone())?;
            let dest = out_dir.join("runs").join(&name);
            std::fs::rename(&tmp, &dest).map_err(|e| Error::io(&dest, e))?;
            written += 1;
        }
        Ok(written)
    });

    let count = |rec: &Record| {
        if rec.output.status == Status::Failed {
            failures.fetch_add(1, Ordering::Relaxed);
        }
        let n = done_runs.fetch_add(1, Ordering::Relaxed) + 1;
        progress.update(n, failures.load(Ordering::Relaxed));
    };
    let mut send_failed = false;
    for &k in &todo {
        let ids = runs_of(k);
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
            // Groups of BATCH_GROUP consecutive runs, batched through SIMD lanes. The groups
            // are fixed slices of the chunk, so results do not depend on the thread count.
            None => ids
                .par_chunks(BATCH_GROUP)
                .map_init(LaneWorkspace::default, |ws, group| {
                    let cases: Vec<Cylinder> = group.iter().map(|&id| planned_case(job, id)).collect();
                    let refs: Vec<&Cylinder> = cases.iter().collect();
                    let outs = simulate_group(&refs, &job.settings, ws);
                    group
                        .iter()
                        .zip(cases)
                        .zip(outs)
                        .map(|((&run_id, cylinder), output)| {
                            let rec = Record { run_id, cylinder, output };
                            count(&rec);
                            (rec, None)
                        })
                        .collect::<Vec<_>>()
                })
                .flatten_iter()
                .collect(),
        });
        let mut records = Vec::with_capacity(results.len());
        let mut series = job.sample_dt.map(|_| TimeSeries::default());
        for (rec, ts) in results {
            records.push(rec);
            if let (Some(all), Some(mut one)) = (series.as_mut(), ts) {
                all.append(&mut one);
            }
        }
        if tx.send(ChunkOut { index: k, records, series }).is_err() {
            send_failed = true;
            break;
        }
    }
    drop(tx);
    let written = writer.join().expect("writer thread does not panic");
    progress.finish(done_runs.load(Ordering::Relaxed), failures.load(Ordering::Relaxed));
    let written = written?;
    debug_assert!(!send_failed);
    drop(tmp_dir);
    Ok(Summary {
        runs_planned: planned,
        runs_done: done_runs.load(Ordering::Relaxed),
        runs_skipped: planned - todo_runs,
        failures: failures.load(Ordering::Relaxed),
        chunks_written: written,
        seconds: start.elapsed().as_secs_f64(),
        out: opts.out.clone(),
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

/// Progress: an indicatif bar on a terminal, plain lines every few seconds otherwise.
struct ProgressShow {
    bar: Option<indicatif::ProgressBar>,
    plain: Option<std::sync::Mutex<(Instant, Instant)>>,
    total: u64,
}

impl ProgressShow {
    fn new(mode: Progress, total: u64) -> Self {
        use std::io::IsTerminal;
        if mode == Progress::Quiet {
            return ProgressShow { bar: None, plain: None, total };
        }
        if std::io::stderr().is_terminal() {
            let bar = indicatif::ProgressBar::new(total);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:40.cyan/blue} {pos}/{len} runs  {rate}  ETA {eta}  {msg}")
                    .expect("valid template")
                    .with_key("rate", |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{:.0} runs/s", state.per_sec());
                    }),
            );
            bar.set_message("failures: 0");
            ProgressShow { bar: Some(bar), plain: None, total }
        } else {
            let now = Instant::now();
            ProgressShow { bar: None, plain: Some(std::sync::Mutex::new((now, now))), total }
        }
    }

    fn update(&self, done: u64, failures: u64) {
        if let Some(bar) = &self.bar {
            bar.set_position(done);
            if failures > 0 {
                bar.set_message(format!("failures: {failures}"));
            }
        } else if let Some(m) = &self.plain {
            if let Ok(mut g) = m.try_lock() {
                let (start, last) = *g;
                if last.elapsed() >= Duration::from_secs(5) {
                    g.1 = Instant::now();
                    let el = start.elapsed().as_secs_f64();
                    let rate = done as f64 / el.max(1e-9);
                    let eta = (self.total.saturating_sub(done)) as f64 / rate.max(1e-9);
                    eprintln!("progress: {done}/{} runs, {rate:.0} runs/s, ETA {eta:.0} s, failures: {failures}", self.total);
                }
            }
        }
    }

    fn finish(&self, done: u64, failures: u64) {
        if let Some(bar) = &self.bar {
            bar.set_position(done);
            bar.finish_with_message(format!("failures: {failures}"));
        }
    }
}

/// One shard's counts in [`status`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ShardStatus {
    pub planned: u64,
    pub done: u64,
    pub failed: u64,
}

/// What a dataset directory holds against its plan.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetStatus {
    pub spec_name: String,
    pub spec_sha256: String,
    pub shards: Vec<ShardStatus>,
}

/// Rows and failures of one runs part file.
pub fn count_part(path: &Path) -> Result<(u64, u64), Error> {
    use arrow::array::{Array, AsArray};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::arrow::ProjectionMask;
    let out = |message: String| Error::Output { path: path.to_path_buf(), message };
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| out(e.to_string()))?;
    let idx = builder
        .schema()
        .index_of("status")
        .map_err(|_| out("no `status` column: not a hydrosweep runs file".into()))?;
    let mask = ProjectionMask::roots(builder.parquet_schema(), [idx]);
    let reader = builder.with_projection(mask).build().map_err(|e| out(e.to_string()))?;
    let (mut rows, mut failed) = (0u64, 0u64);
    for batch in reader {
        let batch = batch.map_err(|e| out(e.to_string()))?;
        let col = batch.column(0);
        rows += col.len() as u64;
        let strings = arrow::compute::cast(col, &arrow::datatypes::DataType::Utf8).map_err(|e| out(e.to_string()))?;
        failed += strings.as_string::<i32>().iter().filter(|s| *s == Some("failed")).count() as u64;
    }
    Ok((rows, failed))
}

/// Compare a dataset directory with the plan in its manifest.
pub fn status(out: &Path) -> Result<DatasetStatus, Error> {
    let m = read_manifest(out)?.ok_or_else(|| Error::Output {
        path: out.to_path_buf(),
        message: format!("no {MANIFEST}: not a hydrosweep dataset (is this the --out of `hydrosweep run`?)"),
    })?;
    let spec = crate::spec::Spec::parse(&m.spec_toml, &m.spec_file)?;
    let plan = crate::plan::Plan::new(spec, true)?;
    let n = plan.len() as usize;
    let bad = |message: String| Error::Output { path: out.join(MANIFEST), message };
    if m.chunk_runs == 0 || m.runs != n as u64 {
        return Err(bad(format!(
            "inconsistent manifest: {} runs in {}-run parts, but its spec plans {n} runs",
            m.runs, m.chunk_runs
        )));
    }
    let done = done_chunks(out)?;
    let mut shards = vec![ShardStatus::default(); m.shards.max(1)];
    let n_chunks = n.div_ceil(m.chunk_runs);
    for k in 0..n_chunks {
        let size = (((k + 1) * m.chunk_runs).min(n) - k * m.chunk_runs) as u64;
        let sh = &mut shards[k % m.shards.max(1)];
        sh.planned += size;
        if done.contains(&k) {
            let path = out.join("runs").join(part_name(k));
            let (rows, failed) = count_part(&path)?;
            if rows != size {
                return Err(Error::Output { path, message: format!("holds {rows} rows; its chunk has {size} runs") });
            }
            sh.done += rows;
            sh.failed += failed;
        }
    }
    Ok(DatasetStatus { spec_name: m.spec_name, spec_sha256: m.spec_sha256, shards })
}
