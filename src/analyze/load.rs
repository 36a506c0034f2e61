//! Reading a sensitivity dataset's runs table into per-column `f64` vectors, in `run_id`
//! order, with the completeness and provenance checks the estimators rely on.

use super::AnalyzeError;
use crate::dataset::layout::parse_part_name;
use crate::dataset::DatasetError;
use arrow::array::{Array, AsArray};
use arrow::datatypes::{DataType, Float64Type, UInt64Type};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ProjectionMask;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The provenance columns of a sensitivity runs table.
pub const SA_COLUMNS: [&str; 3] = ["sa_sample", "sa_matrix", "sa_factor"];

/// The runs of a dataset, in `run_id` order.
#[derive(Debug, Clone, Default)]
pub struct Runs {
    /// `run_id` of each row.
    pub run_id: Vec<u64>,
    /// Whether the row's `status` is `ok`.
    pub ok: Vec<bool>,
    /// The requested numeric columns, by name.
    pub columns: BTreeMap<String, Vec<f64>>,
    /// `sa_sample`, `sa_matrix`, `sa_factor` when present.
    pub sa_sample: Option<Vec<u64>>,
    /// `sa_matrix` labels.
    pub sa_matrix: Option<Vec<String>>,
    /// `sa_factor` names (None for null).
    pub sa_factor: Option<Vec<Option<String>>>,
}

impl Runs {
    /// Rows.
    pub fn len(&self) -> usize {
        self.run_id.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.run_id.is_empty()
    }

    /// Column `name` as stored (null as NaN). A failed run keeps the columns it has: its
    /// linear columns (k_hyd, f_d_lin, ...) are computed before the transient and are finite,
    /// its measured columns are NaN. An estimator uses every row where the output is finite,
    /// so a failed transient does not cost the linear outputs any base point (issue 20).
    pub fn output(&self, name: &str) -> Option<Vec<f64>> {
        self.columns.get(name).cloned()
    }
}

/// The part files of `DIR/runs`, in chunk (= run_id) order, each first compared with its
/// checksum record ([`crate::dataset::index::verify_files`]): a damaged dataset is refused.
pub fn part_files(dir: &Path) -> Result<Vec<PathBuf>, AnalyzeError> {
    let runs = dir.join("runs");
    if !runs.exists() {
        return Ok(Vec::new());
    }
    let mut parts: Vec<(usize, PathBuf)> = Vec::new();
    for e in std::fs::read_dir(&runs).map_err(|e| DatasetError::io(&runs, e))? {
        let e = e.map_err(|e| DatasetError::io(&runs, e))?;
        if let Some(k) = parse_part_name(&e.file_name().to_string_lossy()) {
            parts.push((k, e.path()));
        }
    }
    parts.sort();
    let parts: Vec<PathBuf> = parts.into_iter().map(|(_, p)| p).collect();
    // The manifest's seal and its plan first (`crate::stored`): the records are checked against it.
    let (m, _plan) = crate::stored::open(dir)?;
    crate::dataset::index::verify_files(dir, &m, "runs", &parts)?;
    Ok(parts)
}

/// Float64 column names and types of the runs schema (from the first part).
pub fn schema_columns(part: &Path) -> Result<Vec<(String, DataType)>, AnalyzeError> {
    let file = std::fs::File::open(part).map_err(|e| DatasetError::io(part, e))?;
    let b = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| DatasetError::format(part, e.to_string()))?;
    Ok(b.schema().fields().iter().map(|f| (f.name().clone(), f.data_type().clone())).collect())
}

fn strings(path: &Path, col: &dyn Array) -> Result<Vec<Option<String>>, AnalyzeError> {
    let s = arrow::compute::cast(col, &DataType::Utf8).map_err(|e| DatasetError::format(path, e.to_string()))?;
    Ok(s.as_string::<i32>().iter().map(|v| v.map(str::to_string)).collect())
}

/// Read `run_id`, `status`, the `sa_*` columns (when present) and the numeric columns
/// `names` of every part, in part order (each checked by [`part_files`]).
pub fn read_runs(dir: &Path, names: &[String]) -> Result<Runs, AnalyzeError> {
    let parts = part_files(dir)?;
    let mut runs = Runs::default();
    for n in names {
        runs.columns.insert(n.clone(), Vec::new());
    }
    let mut sa_sample = Vec::new();
    let mut sa_matrix = Vec::new();
    let mut sa_factor = Vec::new();
    let mut has_sa = None;
    for path in &parts {
        let path = path.as_path();
        let fmt = |m: String| AnalyzeError::from(DatasetError::format(path, m));
        let file = std::fs::File::open(path).map_err(|e| DatasetError::io(path, e))?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| fmt(e.to_string()))?;
        let schema = builder.schema().clone();
        let idx = |name: &str| schema.index_of(name).ok();
        let this_sa = SA_COLUMNS.iter().all(|c| idx(c).is_some());
        if *has_sa.get_or_insert(this_sa) != this_sa {
            return Err(fmt("the parts disagree on the sa_* columns".into()));
        }
        let mut wanted: Vec<&str> = vec!["run_id", "status"];
        if this_sa {
            wanted.extend(SA_COLUMNS);
        }
        wanted.extend(names.iter().map(String::as_str));
        let mut roots = Vec::new();
        for w in &wanted {
            roots.push(idx(w).ok_or_else(|| fmt(format!("no `{w}` column")))?);
        }
        roots.sort();
        roots.dedup();
        let mask = ProjectionMask::roots(builder.parquet_schema(), roots);
        let reader = builder.with_projection(mask).build().map_err(|e| fmt(e.to_string()))?;
        for batch in reader {
            let batch = batch.map_err(|e| fmt(e.to_string()))?;
            let col = |name: &str| batch.column_by_name(name).expect("projected column");
            let ids = col("run_id");
            let ids = ids.as_primitive_opt::<UInt64Type>().ok_or_else(|| fmt("`run_id` is not uint64".into()))?;
            runs.run_id.extend(ids.values().iter().copied());
            for s in strings(path, col("status").as_ref())? {
                runs.ok.push(s.as_deref() == Some("ok"));
            }
            for n in names {
                let c = col(n);
                let f = c
                    .as_primitive_opt::<Float64Type>()
                    .ok_or_else(|| fmt(format!("column `{n}` is {}, not float64", c.data_type())))?;
                let dest = runs.columns.get_mut(n).expect("inserted above");
                dest.extend(f.iter().map(|v| v.unwrap_or(f64::NAN)));
            }
            if this_sa {
                let s = col("sa_sample");
                let s = s.as_primitive_opt::<UInt64Type>().ok_or_else(|| fmt("`sa_sample` is not uint64".into()))?;
                sa_sample.extend(s.values().iter().copied());
                sa_matrix.extend(strings(path, col("sa_matrix").as_ref())?.into_iter().map(Option::unwrap_or_default));
                sa_factor.extend(strings(path, col("sa_factor").as_ref())?);
            }
        }
    }
    if has_sa == Some(true) {
        runs.sa_sample = Some(sa_sample);
        runs.sa_matrix = Some(sa_matrix);
        runs.sa_factor = Some(sa_factor);
    }
    Ok(runs)
}

/// Compact ranges of sorted ids: `3, 7..=9, 12` (at most `max` items, then `…`).
pub fn id_ranges(ids: &[u64], max: usize) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j] + 1 {
            j += 1;
        }
        if out.len() == max {
            out.push("…".into());
            break;
        }
        out.push(if j > i { format!("{}..={}", ids[i], ids[j]) } else { ids[i].to_string() });
        i = j + 1;
    }
    out.join(", ")
}

/// Check that the rows are exactly run_ids `0..planned`, in order.
pub fn check_complete(dir: &Path, runs: &Runs, planned: u64) -> Result<(), AnalyzeError> {
    if runs.run_id.iter().copied().eq(0..planned) {
        return Ok(());
    }
    let mut present = vec![false; planned as usize];
    for (k, &id) in runs.run_id.iter().enumerate() {
        if id >= planned || present[id as usize] || (k > 0 && id <= runs.run_id[k - 1]) {
            return Err(DatasetError::format(
                dir.join("runs"),
                format!("run_id {id} at row {k} is out of order, duplicated or beyond the {planned} planned runs"),
            )
            .into());
        }
        present[id as usize] = true;
    }
    let missing: Vec<u64> = (0..planned).filter(|&id| !present[id as usize]).collect();
    Err(AnalyzeError::Incomplete {
        dir: dir.to_path_buf(),
        missing: missing.len() as u64,
        planned,
        ids: id_ranges(&missing, 8),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn ranges() {
        assert_eq!(super::id_ranges(&[1, 2, 3, 7, 9, 10], 8), "1..=3, 7, 9..=10");
        assert_eq!(super::id_ranges(&[1, 3, 5], 2), "1, 3, …");
    }
}
