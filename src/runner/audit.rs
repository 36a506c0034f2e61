//! The dataset's accuracy audit (docs/MODEL.md, "The accuracy audit"): after the runs, a sample
//! of them is integrated again at reference settings ([`crate::simulate::audit`]) and every
//! default output's error is written in units of its bound to `DIR/audit.parquet` (a shard:
//! `DIR/audit-shard-I-of-N.parquet`, its own runs), with a checksum record in `DIR/.index/`.
//!
//! The sample is a function of the plan alone: ranks spread evenly over the plan (so over its
//! blocks and, in grid order, over every axis), the same on every shard, each shard auditing
//! those in its own chunks. A run is re-run at the dataset's own settings for the comparison
//! (a run's outputs do not depend on its batch, so this is the row the dataset holds).

use super::{Job, RunOptions, Shard};
use crate::dataset::index::sha256_file;
use crate::dataset::DatasetError;
use crate::error::Error;
use crate::simulate::audit::{self as check, Audit};
use crate::simulate::Workspace;
use arrow::array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The default audit size of a plan of `runs` runs: one run in 1,000, at least 8 (all of a
/// plan smaller than that). An audited run costs about 20-60 runs at the default settings
/// (the reference and its check at rtol 1e-12 and 1e-13), so this is 2-6 % of the sweep.
pub fn default_count(runs: u64) -> u64 {
    runs.div_ceil(1000).max(8).min(runs)
}

/// The plan ranks of an audit of `n` runs out of `runs`: the middle of each of n equal slices.
pub fn ranks(runs: u64, n: u64) -> Vec<u64> {
    let n = n.min(runs);
    (0..n).map(|j| ((2 * j + 1) as u128 * runs as u128 / (2 * n) as u128) as u64).collect()
}

/// Whether `name` is an audit file's name (`audit.parquet`, `audit-shard-I-of-N.parquet`).
pub fn is_audit_file(name: &str) -> bool {
    name == "audit.parquet"
        || name.strip_prefix("audit-shard-").and_then(|r| r.strip_suffix(".parquet")).and_then(|r| r.split_once("-of-")).is_some_and(|(i, n)| {
            !i.is_empty() && !n.is_empty() && i.bytes().all(|b| b.is_ascii_digit()) && n.bytes().all(|b| b.is_ascii_digit())
        })
}

/// The audit's file in `out` for `shard`.
pub fn file_name(shard: Shard) -> String {
    if shard.count > 1 {
        format!("audit-shard-{}-of-{}.parquet", shard.index, shard.count)
    } else {
        "audit.parquet".to_string()
    }
}

/// What an audit found.
#[derive(Debug, Clone, PartialEq)]
pub struct AuditSummary {
    /// Runs audited.
    pub runs: usize,
    /// The largest ratio of error to bound (infinite when a reference did not converge).
    pub worst: f64,
    /// The worst ratio per output, in [`check::OUTPUTS`] order.
    pub per_output: Vec<(&'static str, f64)>,
    /// One line per run and output over its bound (or per run whose reference did not converge).
    pub misses: Vec<String>,
    /// The file written.
    pub path: PathBuf,
    /// Wall time of the audit, s.
    pub seconds: f64,
}

impl AuditSummary {
    /// Every ratio at most 1.
    pub fn passed(&self) -> bool {
        self.worst <= 1.0
    }
}

impl std::fmt::Display for AuditSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let per: Vec<String> = self.per_output.iter().map(|(o, w)| format!("{o} {w:.2e}")).collect();
        write!(
            f,
            "accuracy audit: {} runs re-run at reference settings in {:.2} s, worst ratio to bound {:.3e} ({}); {}",
            self.runs,
            self.seconds,
            self.worst,
            per.join(", "),
            self.path.display()
        )?;
        if !self.misses.is_empty() {
            write!(f, "\naccuracy audit: {} miss(es) of a MODEL.md bound:", self.misses.len())?;
            for m in self.misses.iter().take(20) {
                write!(f, "\n  {m}")?;
            }
            if self.misses.len() > 20 {
                write!(f, "\n  … and {} more (every row is in {})", self.misses.len() - 20, self.path.display())?;
            }
        }
        Ok(())
    }
}

/// Audit this shard's share of the plan's sample and write it. `None` when the audit is off
/// (`[solver] audit = 0`) or the plan is a test function.
pub(super) fn run(job: &Job<'_>, opts: &RunOptions, chunk: usize, pool: &rayon::ThreadPool) -> Result<Option<AuditSummary>, Error> {
    let n = job.audit.unwrap_or_else(|| default_count(job.runs));
    if n == 0 || job.function.is_some() {
        return Ok(None);
    }
    let mine: Vec<u64> = ranks(job.runs, n)
        .into_iter()
        .filter(|&r| opts.shard.owns((r / chunk as u64) as usize))
        .filter_map(|r| (job.ids)(r, 1).first().copied())
        .collect();
    let start = std::time::Instant::now();
    // A run that failed is a row with status = failed, which says so itself: not audited.
    let audits: Vec<(u64, Option<Audit>)> = pool.install(|| {
        mine.par_iter()
            .map_init(Workspace::default, |ws, &id| {
                let a = (job.case)(id).ok().and_then(|cyl| {
                    let run = crate::simulate::simulate_with(&cyl, &job.settings, ws, None);
                    (run.status == crate::simulate::Status::Ok).then(|| check::audit_of(&cyl, run, ws))
                });
                (id, a)
            })
            .collect()
    });
    let path = opts.out.join(file_name(opts.shard));
    write(&path, &audits).map_err(Error::Dataset)?;
    let mut per_output: Vec<(&'static str, f64)> = check::OUTPUTS.iter().map(|&(o, _)| (o, 0.0)).collect();
    let mut misses = Vec::new();
    let mut worst = 0.0f64;
    for (id, a) in &audits {
        let Some(a) = a else { continue };
        if !a.converged {
            worst = f64::INFINITY;
            misses.push(format!("run {id}: the reference did not converge ({} at rtol {:e} and {:e} disagree, or failed): not vouched for", a.reference_method, a.reference_rtol, a.check_rtol));
        }
        for (k, c) in a.checks.iter().enumerate() {
            per_output[k].1 = per_output[k].1.max(c.ratio);
            worst = worst.max(c.ratio);
            if c.ratio > 1.0 {
                misses.push(format!("run {id}: {} = {} against the reference's {}: {:.3}x its bound {:e}", c.output, c.value, c.reference, c.ratio, c.bound));
            }
        }
    }
    let runs = audits.iter().filter(|(_, a)| a.is_some()).count();
    Ok(Some(AuditSummary { runs, worst, per_output, misses, path, seconds: start.elapsed().as_secs_f64() }))
}

/// Remove the audit of `shard` from `out` (and its record): a run that writes into the dataset
/// makes it stale, and the run writes it again once its shard is complete.
pub(super) fn remove(out: &Path, shard: Shard) -> Result<(), Error> {
    let path = out.join(file_name(shard));
    for p in [record_path(&path), path] {
        if std::fs::symlink_metadata(&p).is_ok_and(|m| m.file_type().is_file()) {
            std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
        }
    }
    Ok(())
}

/// `DIR/audit*.parquet`: one row per audited run and output; then its checksum record.
fn write(path: &Path, audits: &[(u64, Option<Audit>)]) -> Result<(), DatasetError> {
    let (mut id, mut output, mut value, mut refv, mut error, mut bound, mut ratio, mut conv) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut method, mut r_ref, mut r_check) = (Vec::new(), Vec::new(), Vec::new());
    for (run_id, a) in audits {
        let Some(a) = a else { continue };
        for c in &a.checks {
            id.push(*run_id);
            output.push(c.output);
            value.push(c.value);
            refv.push(c.reference);
            error.push(c.error);
            bound.push(c.bound);
            ratio.push(c.ratio);
            conv.push(a.converged);
            method.push(a.reference_method);
            r_ref.push(a.reference_rtol);
            r_check.push(a.check_rtol);
        }
    }
    let schema = Arc::new(Schema::new(vec![
        Field::new("run_id", DataType::UInt64, false),
        Field::new("output", DataType::Utf8, false),
        Field::new("value", DataType::Float64, false),
        Field::new("reference", DataType::Float64, false),
        Field::new("error", DataType::Float64, false),
        Field::new("bound", DataType::Float64, false),
        Field::new("ratio", DataType::Float64, false),
        Field::new("reference_converged", DataType::Boolean, false),
        Field::new("reference_method", DataType::Utf8, false),
        Field::new("reference_rtol", DataType::Float64, false),
        Field::new("check_rtol", DataType::Float64, false),
    ]));
    let columns: Vec<ArrayRef> = vec![
        Arc::new(UInt64Array::from(id)),
        Arc::new(StringArray::from(output)),
        Arc::new(Float64Array::from(value)),
        Arc::new(Float64Array::from(refv)),
        Arc::new(Float64Array::from(error)),
        Arc::new(Float64Array::from(bound)),
        Arc::new(Float64Array::from(ratio)),
        Arc::new(BooleanArray::from(conv)),
        Arc::new(StringArray::from(method)),
        Arc::new(Float64Array::from(r_ref)),
        Arc::new(Float64Array::from(r_check)),
    ];
    let batch = RecordBatch::try_new(schema.clone(), columns).map_err(|e| DatasetError::format(path, e.to_string()))?;
    crate::dataset::parquet::write_parquet_atomic(path, schema, &[batch], Vec::new())?;
    let (bytes, sha256) = sha256_file(path)?;
    let record = serde_json::json!({ "file": path.file_name().map(|n| n.to_string_lossy().to_string()), "bytes": bytes, "sha256": sha256 });
    let rec = record_path(path);
    crate::dataset::layout::create_real_dir(rec.parent().expect("in .index"))?;
    crate::dataset::atomic::write_atomic(&rec, |mut f| {
        use std::io::Write;
        f.write_all(record.to_string().as_bytes()).map_err(|e| DatasetError::io(&rec, e))?;
        Ok(f)
    })
}

/// The checksum record of audit file `path`: `DIR/.index/<name>.json`.
pub fn record_path(path: &Path) -> PathBuf {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    dir.join(crate::dataset::index::INDEX).join(format!("{name}.json"))
}

/// The dataset's accuracy audit as a reader reports it: a line for the header, and a warning
/// when a ratio exceeds 1 (docs/MODEL.md, "The accuracy audit").
pub fn audit_line(audit: Option<(usize, f64)>) -> (String, Option<String>) {
    match audit {
        None => ("accuracy audit: none in the dataset (off, written before model version 11, or not yet written)".to_string(), None),
        Some((n, w)) if w <= 1.0 => (format!("accuracy audit: {n} runs re-run at reference settings, worst ratio to bound {w:.3e}: within every bound"), None),
        Some((n, w)) => (
            format!("accuracy audit: {n} runs re-run at reference settings, worst ratio to bound {w:.3e}: NOT within its bounds"),
            Some(format!(
                "the dataset's accuracy audit has a run whose output misses its MODEL.md bound (worst ratio {w:.3e} over {n} audited runs; audit.parquet): its numbers are not vouched for; rerun with a tighter [solver] rtol"
            )),
        ),
    }
}

/// Check the audit files of dataset `out` against their records and read their worst ratio:
/// `None` when there is none; an error when a file does not match its record.
pub fn read_worst(out: &Path) -> Result<Option<(usize, f64)>, DatasetError> {
    let mut found = None;
    let Ok(rd) = std::fs::read_dir(out) else { return Ok(None) };
    let mut files: Vec<PathBuf> = rd
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.file_name().is_some_and(|n| is_audit_file(&n.to_string_lossy())))
        .collect();
    files.sort();
    for p in files {
        let rec_path = record_path(&p);
        let text = std::fs::read_to_string(&rec_path).map_err(|e| DatasetError::io(&rec_path, e))?;
        let rec: serde_json::Value = serde_json::from_str(&text).map_err(|e| DatasetError::format(&rec_path, e.to_string()))?;
        let (bytes, sha) = sha256_file(&p)?;
        if rec["bytes"].as_u64() != Some(bytes) || rec["sha256"].as_str() != Some(sha.as_str()) {
            return Err(DatasetError::format(&p, format!("does not match its checksum record {}: the audit is damaged; `run SPEC --resume` writes it again", rec_path.display())));
        }
        let file = std::fs::File::open(&p).map_err(|e| DatasetError::io(&p, e))?;
        let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
            .and_then(|b| b.build())
            .map_err(|e| DatasetError::format(&p, e.to_string()))?;
        let (mut runs, mut worst) = found.unwrap_or((0usize, 0.0f64));
        let mut ids = std::collections::BTreeSet::new();
        for batch in reader {
            let batch = batch.map_err(|e| DatasetError::format(&p, e.to_string()))?;
            let col = |name: &str| batch.column_by_name(name).cloned();
            let (Some(id), Some(ratio), Some(conv)) = (col("run_id"), col("ratio"), col("reference_converged")) else {
                return Err(DatasetError::format(&p, "lacks the run_id, ratio or reference_converged column"));
            };
            let id = id.as_any().downcast_ref::<UInt64Array>().ok_or_else(|| DatasetError::format(&p, "run_id is not u64"))?;
            let ratio = ratio.as_any().downcast_ref::<Float64Array>().ok_or_else(|| DatasetError::format(&p, "ratio is not f64"))?;
            let conv = conv.as_any().downcast_ref::<BooleanArray>().ok_or_else(|| DatasetError::format(&p, "reference_converged is not bool"))?;
            for k in 0..batch.num_rows() {
                ids.insert(id.value(k));
                worst = worst.max(if conv.value(k) { ratio.value(k) } else { f64::INFINITY });
            }
        }
        runs += ids.len();
        found = Some((runs, worst));
    }
    Ok(found)
}
