//! `DIR/sensitivity/indices.parquet` and `convergence.parquet`: Arrow schemas and atomic
//! writes, with the dataset's provenance metadata.

use super::estimate::{ConvergenceRow, IndexRow};
use crate::dataset::parquet::{file_metadata, write_parquet_atomic};
use crate::dataset::DatasetError;
use arrow::array::{ArrayRef, Float64Array, StringDictionaryBuilder, UInt64Array};
use arrow::datatypes::{DataType, Field, Int32Type, Schema, SchemaRef};
use arrow::record_batch::RecordBatch;
use parquet::file::metadata::KeyValue;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

fn dict() -> DataType {
    DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8))
}

fn field(name: &str, ty: DataType, nullable: bool, unit: &str) -> Field {
    Field::new(name, ty, nullable).with_metadata(HashMap::from([("unit".to_string(), unit.to_string())]))
}

fn dict_array<'a>(values: impl Iterator<Item = Option<&'a str>>) -> ArrayRef {
    let mut b = StringDictionaryBuilder::<Int32Type>::new();
    for v in values {
        match v {
            Some(s) => {
                b.append_value(s);
            }
            None => b.append_null(),
        }
    }
    Arc::new(b.finish())
}

fn units(names: &[&str]) -> String {
    let map: serde_json::Map<String, serde_json::Value> =
        names.iter().map(|n| (n.to_string(), serde_json::Value::String("-".into()))).collect();
    serde_json::Value::Object(map).to_string()
}

/// The schema of `indices.parquet`.
pub fn indices_schema() -> SchemaRef {
    Arc::new(Schema::new(vec![
        field("output", dict(), false, "-"),
        field("method", dict(), false, "-"),
        field("index", dict(), false, "-"),
        field("factor", dict(), false, "-"),
        field("factor2", dict(), true, "-"),
        field("value", DataType::Float64, false, "-"),
        field("conf", DataType::Float64, false, "-"),
        field("conf_low", DataType::Float64, false, "-"),
        field("conf_high", DataType::Float64, false, "-"),
        field("n_used", DataType::UInt64, false, "-"),
        field("trusted", DataType::Boolean, false, "-"),
    ]))
}

/// The schema of `convergence.parquet`.
pub fn convergence_schema() -> SchemaRef {
    Arc::new(Schema::new(vec![
        field("output", dict(), false, "-"),
        field("index", dict(), false, "-"),
        field("factor", dict(), false, "-"),
        field("factor2", dict(), true, "-"),
        field("n", DataType::UInt64, false, "-"),
        field("value", DataType::Float64, false, "-"),
        field("conf", DataType::Float64, false, "-"),
        field("n_used", DataType::UInt64, false, "-"),
    ]))
}

fn metadata(spec_toml: &str, spec_sha256: &str, names: &[&str], options_json: &str, constant: &[String]) -> Vec<KeyValue> {
    let mut kv = file_metadata(Some(spec_toml), Some(spec_sha256), units(names));
    kv.push(KeyValue::new("hydrosweep.analyze".to_string(), options_json.to_string()));
    kv.push(KeyValue::new("hydrosweep.constant_outputs".to_string(), serde_json::to_string(constant).expect("JSON of strings")));
    kv
}

/// Write `rows` as `path`, atomically. `constant` (the outputs that were constant over their
/// used rows, whose rows hold zeros that mean nothing) goes into the file's metadata as
/// `hydrosweep.constant_outputs`, a JSON list.
pub fn write_indices(path: &Path, rows: &[IndexRow], spec_toml: &str, spec_sha256: &str, options_json: &str, constant: &[String]) -> Result<(), DatasetError> {
    let schema = indices_schema();
    let f64s = |g: fn(&IndexRow) -> f64| -> ArrayRef { Arc::new(Float64Array::from_iter_values(rows.iter().map(g))) };
    let arrays: Vec<ArrayRef> = vec![
        dict_array(rows.iter().map(|r| Some(r.output.as_str()))),
        dict_array(rows.iter().map(|r| Some(r.method))),
        dict_array(rows.iter().map(|r| Some(r.index))),
        dict_array(rows.iter().map(|r| Some(r.factor.as_str()))),
        dict_array(rows.iter().map(|r| r.factor2.as_deref())),
        f64s(|r| r.value),
        f64s(|r| r.conf),
        f64s(|r| r.conf_low),
        f64s(|r| r.conf_high),
        Arc::new(UInt64Array::from_iter_values(rows.iter().map(|r| r.n_used))),
        Arc::new(arrow::array::BooleanArray::from(rows.iter().map(|r| r.trusted).collect::<Vec<bool>>())),
    ];
    let batch = RecordBatch::try_new(schema.clone(), arrays).expect("indices batch matches its schema");
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    write_atomic(path, schema.clone(), batch, metadata(spec_toml, spec_sha256, &names, options_json, constant))
}

/// Write `rows` as `path`, atomically (`constant` as in [`write_indices`]).
pub fn write_convergence(path: &Path, rows: &[ConvergenceRow], spec_toml: &str, spec_sha256: &str, options_json: &str, constant: &[String]) -> Result<(), DatasetError> {
    let schema = convergence_schema();
    let arrays: Vec<ArrayRef> = vec![
        dict_array(rows.iter().map(|r| Some(r.output.as_str()))),
        dict_array(rows.iter().map(|r| Some(r.index))),
        dict_array(rows.iter().map(|r| Some(r.factor.as_str()))),
        dict_array(rows.iter().map(|r| r.factor2.as_deref())),
        Arc::new(UInt64Array::from_iter_values(rows.iter().map(|r| r.n))),
        Arc::new(Float64Array::from_iter_values(rows.iter().map(|r| r.value))),
        Arc::new(Float64Array::from_iter_values(rows.iter().map(|r| r.conf))),
        Arc::new(UInt64Array::from_iter_values(rows.iter().map(|r| r.n_used))),
    ];
    let batch = RecordBatch::try_new(schema.clone(), arrays).expect("convergence batch matches its schema");
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    write_atomic(path, schema.clone(), batch, metadata(spec_toml, spec_sha256, &names, options_json, constant))
}

/// Write through the one atomic writer (a private temporary directory beside `path`: two
/// `analyze` processes on the same dataset never share a temporary file; the last rename wins,
/// whole).
fn write_atomic(path: &Path, schema: SchemaRef, batch: RecordBatch, metadata: Vec<KeyValue>) -> Result<(), DatasetError> {
    write_parquet_atomic(path, schema, &[batch], metadata)
}

/// An earlier `indices.parquet` or `convergence.parquet`, read back for merging.
#[derive(Debug, Clone, Default)]
pub struct Earlier {
    /// The file's `hydrosweep.spec_sha256`.
    pub spec_sha256: String,
    /// The file's `hydrosweep.analyze` options JSON.
    pub options_json: String,
    /// The file's `hydrosweep.constant_outputs` (JSON list; empty when absent).
    pub constant_outputs: Vec<String>,
    /// Index rows (indices.parquet).
    pub indices: Vec<IndexRow>,
    /// Convergence rows (convergence.parquet).
    pub convergence: Vec<ConvergenceRow>,
}

/// A label read back as the `&'static str` the row types hold (known labels without
/// allocation; anything else, e.g. a method added later, is leaked once per row, which is
/// bounded by the file).
fn label(s: &str) -> &'static str {
    const KNOWN: &[&str] = &["sobol", "morris", "local", "pce", "S1", "ST", "S2", "mu", "mu_star", "sigma", "elasticity", "derivative"];
    KNOWN.iter().find(|k| **k == s).copied().unwrap_or_else(|| Box::leak(s.to_string().into_boxed_str()))
}

fn read_batches(path: &Path) -> Result<(Vec<RecordBatch>, HashMap<String, String>), DatasetError> {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let file = std::fs::File::open(path).map_err(|e| DatasetError::io(path, e))?;
    let b = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| DatasetError::format(path, e.to_string()))?;
    let kv: HashMap<String, String> = b
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|v| v.iter().map(|k| (k.key.clone(), k.value.clone().unwrap_or_default())).collect())
        .unwrap_or_default();
    let reader = b.build().map_err(|e| DatasetError::format(path, e.to_string()))?;
    let batches = reader.collect::<Result<Vec<_>, _>>().map_err(|e| DatasetError::format(path, e.to_string()))?;
    Ok((batches, kv))
}

fn col_strings(path: &Path, b: &RecordBatch, name: &str) -> Result<Vec<Option<String>>, DatasetError> {
    use arrow::array::{Array, AsArray};
    let c = b.column_by_name(name).ok_or_else(|| DatasetError::format(path, format!("no `{name}` column")))?;
    let s = arrow::compute::cast(c, &DataType::Utf8).map_err(|e| DatasetError::format(path, e.to_string()))?;
    let s = s.as_string::<i32>();
    Ok((0..s.len()).map(|i| (!s.is_null(i)).then(|| s.value(i).to_string())).collect())
}

fn col_f64(path: &Path, b: &RecordBatch, name: &str) -> Result<Vec<f64>, DatasetError> {
    use arrow::array::AsArray;
    use arrow::datatypes::Float64Type;
    let c = b.column_by_name(name).ok_or_else(|| DatasetError::format(path, format!("no `{name}` column")))?;
    let f = c.as_primitive_opt::<Float64Type>().ok_or_else(|| DatasetError::format(path, format!("`{name}` is not float64")))?;
    Ok(f.values().to_vec())
}

fn col_u64(path: &Path, b: &RecordBatch, name: &str) -> Result<Vec<u64>, DatasetError> {
    use arrow::array::AsArray;
    use arrow::datatypes::UInt64Type;
    let c = b.column_by_name(name).ok_or_else(|| DatasetError::format(path, format!("no `{name}` column")))?;
    let f = c.as_primitive_opt::<UInt64Type>().ok_or_else(|| DatasetError::format(path, format!("`{name}` is not uint64")))?;
    Ok(f.values().to_vec())
}

/// Read an earlier `indices.parquet` (and `convergence.parquet` beside it, when present).
pub fn read_earlier(indices: &Path, convergence: &Path) -> Result<Earlier, DatasetError> {
    let (batches, kv) = read_batches(indices)?;
    let mut e = Earlier {
        spec_sha256: kv.get("hydrosweep.spec_sha256").cloned().unwrap_or_default(),
        options_json: kv.get("hydrosweep.analyze").cloned().unwrap_or_default(),
        constant_outputs: kv.get("hydrosweep.constant_outputs").and_then(|s| serde_json::from_str(s).ok()).unwrap_or_default(),
        ..Default::default()
    };
    let need = |v: Option<String>, name: &str| v.ok_or_else(|| DatasetError::format(indices, format!("null in `{name}`")));
    for b in &batches {
        let (o, m, ix, f, f2) = (
            col_strings(indices, b, "output")?,
            col_strings(indices, b, "method")?,
            col_strings(indices, b, "index")?,
            col_strings(indices, b, "factor")?,
            col_strings(indices, b, "factor2")?,
        );
        let (v, c, lo, hi, n) =
            (col_f64(indices, b, "value")?, col_f64(indices, b, "conf")?, col_f64(indices, b, "conf_low")?, col_f64(indices, b, "conf_high")?, col_u64(indices, b, "n_used")?);
        // `trusted` (issue 30); a file written before it has every row trusted.
        let trusted: Vec<bool> = match b.column_by_name("trusted") {
            None => vec![true; b.num_rows()],
            Some(c) => {
                use arrow::array::AsArray;
                c.as_boolean_opt().ok_or_else(|| DatasetError::format(indices, "`trusted` is not boolean"))?.iter().map(|x| x.unwrap_or(true)).collect()
            }
        };
        for k in 0..b.num_rows() {
            e.indices.push(IndexRow {
                output: need(o[k].clone(), "output")?,
                method: label(&need(m[k].clone(), "method")?),
                index: label(&need(ix[k].clone(), "index")?),
                factor: need(f[k].clone(), "factor")?,
                factor2: f2[k].clone(),
                value: v[k],
                conf: c[k],
                conf_low: lo[k],
                conf_high: hi[k],
                n_used: n[k],
                trusted: trusted[k],
            });
        }
    }
    if convergence.is_file() {
        let (batches, _) = read_batches(convergence)?;
        let need = |v: Option<String>, name: &str| v.ok_or_else(|| DatasetError::format(convergence, format!("null in `{name}`")));
        for b in &batches {
            let (o, ix, f, f2) =
                (col_strings(convergence, b, "output")?, col_strings(convergence, b, "index")?, col_strings(convergence, b, "factor")?, col_strings(convergence, b, "factor2")?);
            let (n, v, c, nu) = (col_u64(convergence, b, "n")?, col_f64(convergence, b, "value")?, col_f64(convergence, b, "conf")?, col_u64(convergence, b, "n_used")?);
            for k in 0..b.num_rows() {
                e.convergence.push(ConvergenceRow {
                    output: need(o[k].clone(), "output")?,
                    index: label(&need(ix[k].clone(), "index")?),
                    factor: need(f[k].clone(), "factor")?,
                    factor2: f2[k].clone(),
                    n: n[k],
                    value: v[k],
                    conf: c[k],
                    n_used: nu[k],
                });
            }
        }
    }
    Ok(e)
}
