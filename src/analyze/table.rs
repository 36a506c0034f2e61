//! `DIR/sensitivity/indices.parquet` and `convergence.parquet`: Arrow schemas and atomic
//! writes, with the dataset's provenance metadata.

use super::estimate::{ConvergenceRow, IndexRow};
use crate::dataset::parquet::{file_metadata, write_parquet_via};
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

fn metadata(spec_toml: &str, spec_sha256: &str, names: &[&str], options_json: &str) -> Vec<KeyValue> {
    let mut kv = file_metadata(Some(spec_toml), Some(spec_sha256), units(names));
    kv.push(KeyValue::new("hydrosweep.analyze".to_string(), options_json.to_string()));
    kv
}

/// Write `rows` as `path`, atomically.
pub fn write_indices(path: &Path, rows: &[IndexRow], spec_toml: &str, spec_sha256: &str, options_json: &str) -> Result<(), DatasetError> {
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
    ];
    let batch = RecordBatch::try_new(schema.clone(), arrays).expect("indices batch matches its schema");
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    write_atomic(path, schema.clone(), batch, metadata(spec_toml, spec_sha256, &names, options_json))
}

/// Write `rows` as `path`, atomically.
pub fn write_convergence(path: &Path, rows: &[ConvergenceRow], spec_toml: &str, spec_sha256: &str, options_json: &str) -> Result<(), DatasetError> {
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
    write_atomic(path, schema.clone(), batch, metadata(spec_toml, spec_sha256, &names, options_json))
}

/// Write through a private temporary directory beside `path` (two `analyze` processes on the
/// same dataset never share a temporary file; the last rename wins, whole).
fn write_atomic(path: &Path, schema: SchemaRef, batch: RecordBatch, metadata: Vec<KeyValue>) -> Result<(), DatasetError> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let tmp = tempfile::Builder::new().prefix(".analyze-").tempdir_in(dir).map_err(|e| DatasetError::io(dir, e))?;
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    write_parquet_via(&tmp.path().join(name), path, schema, &[batch], metadata)
}
