//! The Parquet sink: Arrow schemas with units, record batches from runs and time series, and
//! atomic part files (write to a temporary name, fsync, rename), so a reader never sees a
//! partial file.

use super::atomic;
use super::columns::{columns, units_json, Cell, ColType, Record};
use super::error::DatasetError;
use arrow::array::{ArrayRef, BooleanBuilder, Float64Builder, StringBuilder, StringDictionaryBuilder, UInt64Builder};
use arrow::datatypes::{DataType, Field, Int32Type, Schema, SchemaRef};
use arrow::record_batch::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::collections::HashMap;
use std::fs::File;
use std::path::Path;
use std::sync::Arc;

/// The version of the model the data comes from; bump it when results change meaning.
/// "2": the docs/MODEL.md (Model extensions) keys (17 more input columns); the paper model's values unchanged.
/// "3": the events of the paper model (x extrema; |v| extrema; pressure extrema before the stop)
/// are located by Newton on DOP853's dense polynomials (issue #12) instead of Illinois: on the
/// bench workload f_sim moves by ≤ 7e-14 and zeta_sim by ≤ 8e-12 relative, the pressure
/// extremes by ≤ 7e-14 and v_max by ≤ 3e-16; the other columns are unchanged.
/// "4": a step-size cap from each case's linear hold frequency (ω·h ≤ 0.75 after the stop,
/// ≤ 0.55 before; none with friction or end stops, whose values are unchanged): rejected steps
/// fall from 101 to 2 per bench transient and every error against the rtol 1e-12 reference
/// shrinks (zeta_sim 5.2e-3 → 3.1e-3, x_amplitude 5.5e-5 → 4.8e-6 on the whole workload).
/// "5": the default method is the Taylor series of order 22 for the paper model
/// (`ode::taylor`, issue #12; the extension terms keep DOP853 and their values): 190 steps per
/// bench transient instead of 810, and every error against the rtol 1e-12 DOP853 reference
/// shrinks (every 3rd case of the bench workload, batched: f_sim 6.5e-10, zeta_sim 3.4e-4,
/// x_amplitude 5.2e-7, against 6.4e-9, 1.1e-3 and 2.9e-6).
/// "6": each batched lane is a run of its own (its own steps: a run's outputs no longer depend
/// on its lane mates and equal `hydrosweep case` bit for bit), and the Taylor series' roots are
/// found by Halley from the predicted root in single runs too (issue #19): the paper model's
/// values move in the last bits, within every accuracy bound; DOP853's are unchanged.
/// "7": the hard regimes (issue #19): the x extrema counted by MODEL.md choice 12 (end gap,
/// noise floor), the Taylor method's pressure tolerances relative to the static pressure and
/// its step angle from the known damping below ζ = 1e-8, the end stops' release located as a
/// state event; the paper model's and the bench's values unchanged.
/// "8": the Taylor method's rtol scaled by ζ/3e-7 for 1e-8 ≤ ζ < 3e-7 of the linearized hold
/// (MODEL.md, Solver: tolerance from the known damping); every default dataset unchanged.
/// "9": with seal friction, f_sim leaves out the last maximum of x when the piston stuck there
/// (MODEL.md, "What the simulated columns mean with extension terms"), and such runs say so in
/// `message`; the right-hand side's tanh is the project's own (`model::physics::real`), so the
/// values of runs with friction move within their integration error. The paper model's values
/// are unchanged.
/// "10": with seal friction, the creep filter and the stuck test read |v| where it peaks inside
/// a step too, not at the step starts only, and a dip of v inside one step (ends of one sign,
/// the interior extremum of v of the other) is two turning points (MODEL.md, "Model
/// extensions"), so whether a turning point is kept depends on the motion, not on the step
/// sequence. Runs with friction can change
/// their extrema; every other run is unchanged bit for bit.
/// "11" (issue 29): the drift floor of the counted extrema (a half-swing below 0.1 of the one
/// before it ends them); with end stops the Runge–Kutta step is capped by the contact's time
/// scale and the tolerances scaled by 0.02; a run with fewer than a maximum and a minimum after
/// the stop has x_center = x(t_end), x_amplitude = its overshoot past it (0 without one) and,
/// without any extremum, t_settle = 0, where all three were NaN; seal friction scales the
/// Runge–Kutta tolerances by 0.1; below ζ 1e-8 the Taylor method's damping scaling takes the
/// absolute tolerances too. Every default dataset (paper model, ζ ≥ 4.4e-7) and the paper bench
/// workload are unchanged bit for bit; runs with friction move within their old error.
pub const MODEL_VERSION: &str = "11";

fn field(name: &str, ty: DataType, nullable: bool, unit: &str) -> Field {
    Field::new(name, ty, nullable).with_metadata(HashMap::from([("unit".to_string(), unit.to_string())]))
}

/// The schema of `runs/*.parquet`: every output column, with its unit as field metadata.
pub fn runs_schema() -> SchemaRef {
    static SCHEMA: std::sync::OnceLock<SchemaRef> = std::sync::OnceLock::new();
    SCHEMA
        .get_or_init(|| {
            let fields: Vec<Field> = columns()
                .iter()
                .map(|c| {
                    let ty = match c.ty {
                        ColType::F64 => DataType::Float64,
                        ColType::Bool => DataType::Boolean,
                        ColType::U64 => DataType::UInt64,
                        ColType::Dict => DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8)),
                        ColType::Str => DataType::Utf8,
                    };
                    field(c.name, ty, false, c.unit)
                })
                .collect();
            Arc::new(Schema::new(fields))
        })
        .clone()
}

/// One record batch of runs, in the order given.
pub fn runs_batch(records: &[Record]) -> RecordBatch {
    let n = records.len();
    let arrays: Vec<ArrayRef> = columns()
        .iter()
        .map(|c| -> ArrayRef {
            let g = Record::getter(c.name);
            match c.ty {
                ColType::F64 => {
                    let mut b = Float64Builder::with_capacity(n);
                    for r in records {
                        match r.get(g) {
                            Cell::F64(x) => b.append_value(x),
                            other => unreachable!("column {} holds {other:?}", c.name),
                        }
                    }
                    Arc::new(b.finish())
                }
                ColType::U64 => {
                    let mut b = UInt64Builder::with_capacity(n);
                    for r in records {
                        match r.get(g) {
                            Cell::U64(x) => b.append_value(x),
                            other => unreachable!("column {} holds {other:?}", c.name),
                        }
                    }
                    Arc::new(b.finish())
                }
                ColType::Bool => {
                    let mut b = BooleanBuilder::with_capacity(n);
                    for r in records {
                        match r.get(g) {
                            Cell::Bool(x) => b.append_value(x),
                            other => unreachable!("column {} holds {other:?}", c.name),
                        }
                    }
                    Arc::new(b.finish())
                }
                ColType::Dict => {
                    let mut b = StringDictionaryBuilder::<Int32Type>::new();
                    for r in records {
                        match r.get(g) {
                            Cell::Str(s) => {
                                b.append_value(s);
                            }
                            other => unreachable!("column {} holds {other:?}", c.name),
                        }
                    }
                    Arc::new(b.finish())
                }
                ColType::Str => {
                    let mut b = StringBuilder::with_capacity(n, 0);
                    for r in records {
                        match r.get(g) {
                            Cell::Str(s) => b.append_value(s),
                            other => unreachable!("column {} holds {other:?}", c.name),
                        }
                    }
                    Arc::new(b.finish())
                }
            }
        })
        .collect();
    RecordBatch::try_new(runs_schema(), arrays).expect("runs batch matches its schema")
}

/// Samples of the time series, long format: one row per (run_id, t).
#[derive(Debug, Default, Clone)]
pub struct TimeSeries {
    /// The run each sample belongs to.
    pub run_id: Vec<u64>,
    /// Sample time, s.
    pub t: Vec<f64>,
    /// Position x, m.
    pub x: Vec<f64>,
    /// Velocity v, m/s.
    pub v: Vec<f64>,
    /// Lower-chamber pressure p_L (gauge), Pa.
    pub p_lower: Vec<f64>,
    /// Upper-chamber pressure p_U (gauge), Pa.
    pub p_upper: Vec<f64>,
}

impl TimeSeries {
    /// Append one sample of run `run_id` at time `t` (s), with state `y` = (x, v, p_L, p_U).
    pub fn push(&mut self, run_id: u64, t: f64, y: &[f64; 4]) {
        self.run_id.push(run_id);
        self.t.push(t);
        self.x.push(y[0]);
        self.v.push(y[1]);
        self.p_lower.push(y[2]);
        self.p_upper.push(y[3]);
    }

    /// The number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Move every sample of `other` to the end of `self`, leaving `other` empty.
    pub fn append(&mut self, other: &mut TimeSeries) {
        self.run_id.append(&mut other.run_id);
        self.t.append(&mut other.t);
        self.x.append(&mut other.x);
        self.v.append(&mut other.v);
        self.p_lower.append(&mut other.p_lower);
        self.p_upper.append(&mut other.p_upper);
    }

    /// Each column's name and unit, in column order.
    pub const UNITS: [(&'static str, &'static str); 6] =
        [("run_id", "-"), ("t", "s"), ("x", "m"), ("v", "m/s"), ("p_lower", "Pa"), ("p_upper", "Pa")];

    /// The schema of `timeseries/*.parquet`, with each column's unit as field metadata.
    pub fn schema() -> SchemaRef {
        let fields: Vec<Field> = Self::UNITS
            .iter()
            .map(|(n, u)| field(n, if *n == "run_id" { DataType::UInt64 } else { DataType::Float64 }, false, u))
            .collect();
        Arc::new(Schema::new(fields))
    }

    /// The column units as a JSON object (name → unit), for the file metadata.
    pub fn units_json() -> String {
        let map: serde_json::Map<String, serde_json::Value> =
            Self::UNITS.iter().map(|(n, u)| (n.to_string(), serde_json::Value::String(u.to_string()))).collect();
        serde_json::Value::Object(map).to_string()
    }

    /// Consume the samples into one record batch of [`TimeSeries::schema`].
    pub fn batch(self) -> RecordBatch {
        use arrow::array::{Float64Array, UInt64Array};
        let arrays: Vec<ArrayRef> = vec![
            Arc::new(UInt64Array::from(self.run_id)),
            Arc::new(Float64Array::from(self.t)),
            Arc::new(Float64Array::from(self.x)),
            Arc::new(Float64Array::from(self.v)),
            Arc::new(Float64Array::from(self.p_lower)),
            Arc::new(Float64Array::from(self.p_upper)),
        ];
        RecordBatch::try_new(Self::schema(), arrays).expect("time series batch matches its schema")
    }
}

/// The provenance columns of a sampling design's runs, appended to a runs batch:
/// `sa_sample` (uint64), `sa_matrix` (dictionary string), `sa_factor` (dictionary string, null
/// where no factor was swapped, moved or perturbed). One entry per row of `batch`.
pub fn with_design_columns(batch: RecordBatch, samples: &[u64], matrices: &[&str], factors: &[Option<&str>]) -> RecordBatch {
    let dict = || DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8));
    let mut fields: Vec<Field> = batch.schema().fields().iter().map(|f| f.as_ref().clone()).collect();
    fields.push(field("sa_sample", DataType::UInt64, false, "-"));
    fields.push(field("sa_matrix", dict(), false, "-"));
    fields.push(field("sa_factor", dict(), true, "-"));
    let mut columns = batch.columns().to_vec();
    columns.push(Arc::new(arrow::array::UInt64Array::from(samples.to_vec())));
    let mut m = StringDictionaryBuilder::<Int32Type>::new();
    for s in matrices {
        m.append_value(s);
    }
    columns.push(Arc::new(m.finish()));
    let mut f = StringDictionaryBuilder::<Int32Type>::new();
    for s in factors {
        f.append_option(*s);
    }
    columns.push(Arc::new(f.finish()));
    RecordBatch::try_new(Arc::new(Schema::new(fields)), columns).expect("design columns match the batch")
}

/// The resonance columns of cylinder runs against structural bands, appended to a runs batch:
/// `resonance_margin` (relative distance of f_d_lin and f_sim to the nearest band, negative
/// inside), `resonance_band` (that band, e.g. `3-4.5 Hz`; null without a margin) and `resonant`
/// (margin ≤ 0). See [`crate::simulate::resonance`].
pub fn with_resonance_columns(batch: RecordBatch, records: &[Record], bands: &[crate::simulate::resonance::Band]) -> RecordBatch {
    use crate::simulate::resonance::{band_name, margin};
    let dict = DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8));
    let mut fields: Vec<Field> = batch.schema().fields().iter().map(|f| f.as_ref().clone()).collect();
    fields.push(field("resonance_margin", DataType::Float64, false, "-"));
    fields.push(field("resonance_band", dict, true, "Hz"));
    fields.push(field("resonant", DataType::Boolean, false, "-"));
    let names: Vec<String> = bands.iter().map(|&b| band_name(b)).collect();
    let (mut m, mut b, mut r) = (Float64Builder::with_capacity(records.len()), StringDictionaryBuilder::<Int32Type>::new(), BooleanBuilder::new());
    for rec in records {
        let (d, i) = margin(rec.output.linear.f_d_lin, rec.output.f_sim, bands);
        m.append_value(d);
        b.append_option(i.map(|i| names[i].as_str()));
        r.append_value(d <= 0.0);
    }
    let mut columns = batch.columns().to_vec();
    columns.push(Arc::new(m.finish()));
    columns.push(Arc::new(b.finish()));
    columns.push(Arc::new(r.finish()));
    RecordBatch::try_new(Arc::new(Schema::new(fields)), columns).expect("resonance columns match the batch")
}

/// The runs batch of an analytic test function (`model = "ishigami"`, `"sobol_g"`): `run_id`,
/// the inputs, `y`, `status` and `message`.
pub fn function_batch(ids: &[u64], inputs: &[String], x: &[Vec<f64>], y: &[f64]) -> RecordBatch {
    let dict = || DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8));
    let mut fields = vec![field("run_id", DataType::UInt64, false, "-")];
    let mut columns: Vec<ArrayRef> = vec![Arc::new(arrow::array::UInt64Array::from(ids.to_vec()))];
    for (i, name) in inputs.iter().enumerate() {
        fields.push(field(name, DataType::Float64, false, "-"));
        columns.push(Arc::new(arrow::array::Float64Array::from(x.iter().map(|r| r[i]).collect::<Vec<f64>>())));
    }
    fields.push(field("y", DataType::Float64, false, "-"));
    columns.push(Arc::new(arrow::array::Float64Array::from(y.to_vec())));
    let mut status = StringDictionaryBuilder::<Int32Type>::new();
    let mut message = StringBuilder::new();
    for v in y {
        status.append_value(if v.is_finite() { "ok" } else { "failed" });
        message.append_value(if v.is_finite() { "" } else { "the function is not finite here" });
    }
    fields.push(field("status", dict(), false, "-"));
    columns.push(Arc::new(status.finish()));
    fields.push(field("message", DataType::Utf8, false, "-"));
    columns.push(Arc::new(message.finish()));
    RecordBatch::try_new(Arc::new(Schema::new(fields)), columns).expect("function batch matches its schema")
}

/// The `{column: unit}` JSON of a schema, from each field's `unit` metadata.
pub fn units_json_of(schema: &Schema) -> String {
    let map: serde_json::Map<String, serde_json::Value> = schema
        .fields()
        .iter()
        .map(|f| (f.name().clone(), serde_json::Value::String(f.metadata().get("unit").cloned().unwrap_or_else(|| "-".into()))))
        .collect();
    serde_json::Value::Object(map).to_string()
}

/// File-level key-value metadata of every part file.
pub fn file_metadata(spec_toml: Option<&str>, spec_sha256: Option<&str>, units_json: String) -> Vec<KeyValue> {
    let mut kv = vec![
        KeyValue::new("hydrosweep.version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        KeyValue::new("hydrosweep.model_version".to_string(), MODEL_VERSION.to_string()),
        KeyValue::new("hydrosweep.units".to_string(), units_json),
    ];
    if let Some(t) = spec_toml {
        kv.push(KeyValue::new("hydrosweep.spec_toml".to_string(), t.to_string()));
    }
    if let Some(s) = spec_sha256 {
        kv.push(KeyValue::new("hydrosweep.spec_sha256".to_string(), s.to_string()));
    }
    kv
}

/// The default metadata for a runs file.
pub fn runs_metadata(spec_toml: Option<&str>, spec_sha256: Option<&str>) -> Vec<KeyValue> {
    file_metadata(spec_toml, spec_sha256, units_json())
}

/// Write `batches` as one Parquet file (zstd, no dictionary for the f64 columns, the metadata on
/// the file and on the Arrow schema) into `file`, and hand the file back for the atomic writer
/// to fsync and rename.
pub(crate) fn write_parquet(file: File, tmp: &Path, schema: SchemaRef, batches: &[RecordBatch], metadata: Vec<KeyValue>) -> Result<File, DatasetError> {
    let mut props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(3).expect("zstd level 3 is valid")))
        .set_max_row_group_row_count(Some(1 << 20))
        .set_key_value_metadata(Some(metadata.clone()));
    // No dictionary for the floating-point columns: their values are nearly all distinct (the
    // outputs, a Sobol' design's inputs), so the writer would build each page's dictionary
    // only to fall back to plain encoding; zstd alone gives smaller files (measured: a
    // 24,576-run grid 3.2 → 2.6 MB, a Sobol' study of the same size 5.5 → 4.6 MB), faster.
    for f in schema.fields() {
        if f.data_type() == &DataType::Float64 {
            props = props.set_column_dictionary_enabled(parquet::schema::types::ColumnPath::from(f.name().as_str()), false);
        }
    }
    let props = props.build();
    let out = |e: parquet::errors::ParquetError| DatasetError::format(tmp, e.to_string());
    // The key-values also go on the Arrow schema, so readers that look there (pyarrow's
    // `read_schema(...).metadata`) see them too.
    let schema = Arc::new(schema.as_ref().clone().with_metadata(
        metadata.iter().map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default())).collect::<HashMap<String, String>>(),
    ));
    let mut writer = ArrowWriter::try_new(file, schema, Some(props)).map_err(out)?;
    for b in batches {
        writer.write(b).map_err(out)?;
    }
    writer.into_inner().map_err(out)
}

/// Write a Parquet file to `dest` atomically through the temporary file `tmp`.
pub fn write_parquet_via(tmp: &Path, dest: &Path, schema: SchemaRef, batches: &[RecordBatch], metadata: Vec<KeyValue>) -> Result<(), DatasetError> {
    atomic::write_via(tmp, dest, |f| write_parquet(f, tmp, schema, batches, metadata))
}

/// Write a Parquet file to `path` atomically on its own, through a private temporary
/// directory beside it ([`atomic::write_atomic`]).
pub fn write_parquet_atomic(path: &Path, schema: SchemaRef, batches: &[RecordBatch], metadata: Vec<KeyValue>) -> Result<(), DatasetError> {
    atomic::write_atomic(path, |f| write_parquet(f, path, schema, batches, metadata))
}
