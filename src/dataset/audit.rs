//! The accuracy audit's files (docs/MODEL.md, "The accuracy audit"): `DIR/audit.parquet` (a
//! shard: `DIR/audit-shard-I-of-N.parquet`), one row per audited run and output, with a sha256
//! record in `DIR/.index/`; written through the one atomic writer, read back and checked by every
//! reader (`status`, `analyze`, `envelope`). Which runs are audited, and running them, is the
//! runner's (`runner::audit`).

use super::index::sha256_file;
use super::DatasetError;
use crate::simulate::audit::Audit;
use arrow::array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Whether `name` is an audit file's name (`audit.parquet`, `audit-shard-I-of-N.parquet`).
pub fn is_audit_file(name: &str) -> bool {
    name == "audit.parquet"
        || name.strip_prefix("audit-shard-").and_then(|r| r.strip_suffix(".parquet")).and_then(|r| r.split_once("-of-")).is_some_and(|(i, n)| {
            !i.is_empty() && !n.is_empty() && i.bytes().all(|b| b.is_ascii_digit()) && n.bytes().all(|b| b.is_ascii_digit())
        })
}

/// The audit's file name for shard `index` of `count` (`audit.parquet` unsharded).
pub fn file_name(index: usize, count: usize) -> String {
    if count > 1 {
        format!("audit-shard-{index}-of-{count}.parquet")
    } else {
        "audit.parquet".to_string()
    }
}

/// Remove the audit of shard `index` of `count` from `out` (and its record): a run that writes into the dataset
/// makes it stale, and the run writes it again once its shard is complete.
pub fn remove(out: &Path, index: usize, count: usize) -> Result<(), DatasetError> {
    let path = out.join(file_name(index, count));
    for p in [record_path(&path), path] {
        if std::fs::symlink_metadata(&p).is_ok_and(|m| m.file_type().is_file()) {
            std::fs::remove_file(&p).map_err(|e| DatasetError::io(&p, e))?;
        }
    }
    Ok(())
}

/// `DIR/audit*.parquet`: one row per audited run and output; then its checksum record.
pub fn write(path: &Path, audits: &[(u64, Option<Audit>)]) -> Result<(), DatasetError> {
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
    super::parquet::write_parquet_atomic(path, schema, &[batch], Vec::new())?;
    let (bytes, sha256) = sha256_file(path)?;
    let record = serde_json::json!({ "file": path.file_name().map(|n| n.to_string_lossy().to_string()), "bytes": bytes, "sha256": sha256 });
    let rec = record_path(path);
    super::layout::create_real_dir(rec.parent().expect("in .index"))?;
    super::atomic::write_atomic(&rec, |mut f| {
        use std::io::Write;
        f.write_all(record.to_string().as_bytes()).map_err(|e| DatasetError::io(&rec, e))?;
        Ok(f)
    })
}

/// The checksum record of audit file `path`: `DIR/.index/<name>.json`.
pub fn record_path(path: &Path) -> PathBuf {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    dir.join(super::index::INDEX).join(format!("{name}.json"))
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
