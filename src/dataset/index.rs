//! The part index, `DIR/.index/<runs|timeseries>/part-KKKKKKKKK.json`: one record per part file,
//! written (atomically) when the part is written and before it is renamed into place, so every
//! part in `runs/` and `timeseries/` has its record. A record holds the sha256 and the size of
//! the part's bytes, its row count and run_id range, and the spec and plan hashes of the
//! dataset it belongs to. [`check_part`] compares a part with its record: a flipped byte, a
//! truncated or zero-length file, a part of another spec copied in, a part with the wrong rows
//! are all found. A part without a record (written by an older hydrosweep, or put there by
//! hand) cannot be vouched for and counts as damaged.
//!
//! arrow-rs 60's Parquet writer does not write page checksums (its page headers carry no CRC),
//! so the sha256 of the whole file is the check.

use super::atomic;
use super::error::DatasetError;
use super::layout::{parse_part_name, part_name};
use arrow::record_batch::RecordBatch;
use parquet::file::metadata::KeyValue;
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::{Path, PathBuf};

/// The index directory in a dataset directory.
pub const INDEX: &str = ".index";

/// Where moved-aside parts go.
pub const DAMAGED: &str = ".damaged";

/// The two tables of a dataset.
pub const TABLES: [&str; 2] = ["runs", "timeseries"];

/// The record of one part file.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PartRecord {
    /// The part's file name.
    pub part: String,
    /// Size of the file, bytes.
    pub bytes: u64,
    /// sha256 of the file's bytes (hex).
    pub sha256: String,
    /// Rows in the file.
    pub rows: u64,
    /// The smallest and largest run_id in the file (none for an empty file).
    pub run_id_min: Option<u64>,
    /// See `run_id_min`.
    pub run_id_max: Option<u64>,
    /// sha256 of the spec text of the run that wrote it.
    pub spec_sha256: String,
    /// sha256 of the spec's canonical plan: the dataset's identity.
    pub plan_sha256: String,
    /// The same without a Sobol' design's n (parts of a smaller n are parts of a larger one;
    /// empty otherwise).
    #[serde(default)]
    pub extend_sha256: String,
}

/// The record file of part `chunk` of table `table` ("runs" or "timeseries").
pub fn record_path(out: &Path, table: &str, chunk: usize) -> PathBuf {
    out.join(INDEX).join(table).join(format!("{}.json", part_name(chunk)))
}

/// The record of a part, if there is one.
pub fn read_record(out: &Path, table: &str, chunk: usize) -> Result<Option<PartRecord>, DatasetError> {
    let path = record_path(out, table, chunk);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).map(Some).map_err(|e| DatasetError::format(&path, format!("not a part record: {e}"))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(DatasetError::io(path, e)),
    }
}

/// Size and sha256 (hex) of a file's bytes.
pub fn sha256_file(path: &Path) -> Result<(u64, String), DatasetError> {
    let mut f = std::fs::File::open(path).map_err(|e| DatasetError::io(path, e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut n = 0u64;
    loop {
        let k = f.read(&mut buf).map_err(|e| DatasetError::io(path, e))?;
        if k == 0 {
            break;
        }
        n += k as u64;
        h.update(&buf[..k]);
    }
    Ok((n, h.finalize().iter().map(|b| format!("{b:02x}")).collect()))
}

/// What a writer of a dataset stamps on each part's record.
#[derive(Debug, Clone)]
pub struct Stamp {
    /// The dataset directory.
    pub out: PathBuf,
    /// sha256 of the spec text.
    pub spec_sha256: String,
    /// sha256 of the canonical plan.
    pub plan_sha256: String,
    /// The same without a Sobol' design's n (empty otherwise).
    pub extend_sha256: String,
}

/// Write `batch` as part `chunk` of `table` atomically through `tmp` (a file in the writer's
/// private temporary directory), with its record written before the part is renamed into place.
pub fn write_part(stamp: &Stamp, table: &str, chunk: usize, tmp: &Path, batch: &RecordBatch, metadata: Vec<KeyValue>) -> Result<(), DatasetError> {
    use arrow::array::AsArray;
    let name = part_name(chunk);
    let dest = stamp.out.join(table).join(&name);
    let (run_id_min, run_id_max) = match batch.column_by_name("run_id").and_then(|c| c.as_primitive_opt::<arrow::datatypes::UInt64Type>()) {
        Some(ids) if !ids.is_empty() => (arrow::compute::min(ids), arrow::compute::max(ids)),
        _ => (None, None),
    };
    let rows = batch.num_rows() as u64;
    atomic::write_via(tmp, &dest, |f| {
        let mut f = super::parquet::write_parquet(f, tmp, batch.schema(), std::slice::from_ref(batch), metadata)?;
        std::io::Write::flush(&mut f).map_err(|e| DatasetError::io(tmp, e))?;
        let (bytes, sha256) = sha256_file(tmp)?;
        let record = PartRecord {
            part: name.clone(),
            bytes,
            sha256,
            rows,
            run_id_min,
            run_id_max,
            spec_sha256: stamp.spec_sha256.clone(),
            plan_sha256: stamp.plan_sha256.clone(),
            extend_sha256: stamp.extend_sha256.clone(),
        };
        let dest = record_path(&stamp.out, table, chunk);
        let dir = dest.parent().expect("a record has a directory");
        super::layout::create_real_dir(&stamp.out.join(INDEX))?;
        super::layout::create_real_dir(dir)?;
        let text = serde_json::to_string_pretty(&record).expect("a record serialises");
        let rtmp = tmp.with_extension("record");
        atomic::write_bytes(&rtmp, &dest, text.as_bytes())?;
        Ok(f)
    })
}

/// What a part must be, besides matching its record.
#[derive(Debug, Clone, Copy)]
pub struct Expect<'a> {
    /// The plan hash of the dataset (from its manifest; empty for manifests older than it,
    /// then `spec_sha256` is compared).
    pub plan_sha256: &'a str,
    /// The dataset's plan hash without a Sobol' design's n (empty otherwise): a part of the
    /// same design at another n is one of this dataset (its rows and run_ids are checked).
    pub extend_sha256: &'a str,
    /// sha256 of the spec text (compared only when `plan_sha256` is empty).
    pub spec_sha256: &'a str,
    /// Rows the part must hold (a runs part), if known.
    pub rows: Option<u64>,
    /// The chunk's first and last run_id: a runs part spans exactly these, a time-series part
    /// lies within them.
    pub ids: Option<(u64, u64)>,
}

/// Why a part cannot be trusted, or `Ok` when it matches its record and what is expected.
/// `full` hashes the file (a byte flip is found only so); without it only the size, the record
/// and the expectations are compared.
pub fn check_part(out: &Path, table: &str, chunk: usize, expect: &Expect<'_>, full: bool) -> Result<(), String> {
    let path = out.join(table).join(part_name(chunk));
    let rec = match read_record(out, table, chunk) {
        Ok(Some(r)) => r,
        Ok(None) => return Err("no checksum record in .index/ (written by an older hydrosweep or put there by hand): cannot be verified".into()),
        Err(e) => return Err(e.to_string()),
    };
    let meta = std::fs::metadata(&path).map_err(|e| format!("cannot be read: {e}"))?;
    let same_dataset = if expect.plan_sha256.is_empty() {
        rec.spec_sha256 == expect.spec_sha256
    } else {
        rec.plan_sha256 == expect.plan_sha256 || (!expect.extend_sha256.is_empty() && rec.extend_sha256 == expect.extend_sha256)
    };
    if !same_dataset {
        return Err(format!("belongs to another spec (plan sha256 {}, this dataset's is {})", rec.plan_sha256, expect.plan_sha256));
    }
    if rec.part != part_name(chunk) {
        return Err(format!("its record is that of {}", rec.part));
    }
    if meta.len() != rec.bytes {
        return Err(format!("{} bytes, its record says {} (truncated or overwritten)", meta.len(), rec.bytes));
    }
    if let Some(rows) = expect.rows {
        if rec.rows != rows {
            return Err(format!("holds {} rows; its chunk has {rows} runs", rec.rows));
        }
    }
    if let Some((lo, hi)) = expect.ids {
        let ok = match (rec.run_id_min, rec.run_id_max) {
            (Some(a), Some(b)) if expect.rows.is_some() => a == lo && b == hi,
            (Some(a), Some(b)) => a >= lo && b <= hi,
            _ => rec.rows == 0 && expect.rows.is_none(),
        };
        if !ok {
            return Err(format!("run_ids {:?}..={:?}; its chunk is {lo}..={hi}", rec.run_id_min, rec.run_id_max));
        }
    }
    if full {
        let (bytes, sha) = sha256_file(&path).map_err(|e| e.to_string())?;
        if bytes != rec.bytes || sha != rec.sha256 {
            return Err(format!("sha256 {sha} differs from its record's {} (the bytes changed)", rec.sha256));
        }
    }
    Ok(())
}

/// Entries of `out/<table>` that are not part `k` of a plan of `n_chunks` parts, by exact name.
pub fn strays(out: &Path, table: &str, n_chunks: usize) -> Result<Vec<PathBuf>, DatasetError> {
    let dir = out.join(table);
    let mut v = Vec::new();
    let Ok(rd) = std::fs::read_dir(&dir) else { return Ok(v) };
    for e in rd {
        let e = e.map_err(|e| DatasetError::io(&dir, e))?;
        let name = e.file_name().to_string_lossy().to_string();
        let planned = parse_part_name(&name).is_some_and(|k| k < n_chunks && part_name(k) == name);
        if !planned {
            v.push(e.path());
        }
    }
    v.sort();
    Ok(v)
}

/// Move `path` (a file or directory in `out/<table>`) and, for a part, its record into
/// `out/.damaged/<table>/`, under a free name. Returns where it went.
pub fn move_aside(out: &Path, table: &str, path: &Path) -> Result<PathBuf, DatasetError> {
    let dir = out.join(DAMAGED).join(table);
    super::layout::create_real_dir(&out.join(DAMAGED))?;
    super::layout::create_real_dir(&dir)?;
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let mut dest = dir.join(&name);
    let mut i = 1;
    while dest.exists() {
        dest = dir.join(format!("{name}.{i}"));
        i += 1;
    }
    std::fs::rename(path, &dest).map_err(|e| DatasetError::io(path, e))?;
    if let Some(k) = parse_part_name(&name).filter(|&k| part_name(k) == name) {
        let rec = record_path(out, table, k);
        if rec.exists() {
            let _ = std::fs::rename(&rec, dest.with_file_name(format!("{}.json", dest.file_name().unwrap_or_default().to_string_lossy())));
        }
    }
    Ok(dest)
}

/// Check every part file `parts` of `out/<table>` (a reader's list) against its record, hashing
/// each, and against the manifest's plan (a part index beyond its parts, a runs part whose row
/// count is not its chunk's): every damaged one is named, with why, in one error.
pub fn verify_files(out: &Path, manifest: &super::Manifest, table: &str, parts: &[PathBuf]) -> Result<(), DatasetError> {
    let chunk = manifest.chunk_runs as u64;
    // Rows of chunk k of the manifest's plan (a runs part; a time-series part has one row a sample).
    let rows_of = |k: usize| (table == "runs" && chunk > 0).then(|| manifest.runs.saturating_sub(k as u64 * chunk).min(chunk));
    let mut bad = Vec::new();
    for p in parts {
        let name = p.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        let why = match parse_part_name(&name).filter(|&k| part_name(k) == name) {
            Some(k) if chunk > 0 && k >= manifest.chunks => Some(format!("not a part of this plan (its {} parts are part-000000000 to {})", manifest.chunks, part_name(manifest.chunks.saturating_sub(1)))),
            Some(k) => {
                let expect = Expect { plan_sha256: &manifest.plan_sha256, extend_sha256: &manifest.extend_sha256, spec_sha256: &manifest.spec_sha256, rows: rows_of(k), ids: None };
                check_part(out, table, k, &expect, true).err()
            }
            None => Some("not a part name of this layout (a stray file)".into()),
        };
        if let Some(why) = why {
            bad.push(format!("{}: {why}", p.display()));
        }
    }
    if bad.is_empty() {
        return Ok(());
    }
    Err(DatasetError::format(
        out,
        format!(
            "{} damaged part file(s), refusing to read the dataset:\n  {}\n(`hydrosweep status {} --verify` lists every one; `hydrosweep run SPEC --out {} --resume` moves them aside and recomputes them)",
            bad.len(),
            bad.join("\n  "),
            out.display(),
            out.display()
        ),
    ))
}
