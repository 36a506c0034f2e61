//! # The design envelope of a grid dataset (`hydrosweep envelope DIR`)
//!
//! Above [`crate::dataset`] and [`crate::study`], beside [`crate::analyze`]. A grid study's
//! varying keys are split in two: the **design keys** (`[envelope] design = ["bore", "rod"]` in
//! the spec, or [`Options::design`]) and the **operating conditions** (every other varying key:
//! `H`, `direction`, ...). Each combination of design-key values that occurs in the plan is one
//! design; its runs are its operating conditions. For every design the envelope holds the worst
//! value of each criterion column over its conditions ([`crate::study::criteria`]: `max`-only
//! criteria the largest value, `min`-only the smallest, two-sided the least margin), where it
//! occurs (`run_id` and the operating keys), its margin and whether it passes; the failed runs;
//! and `feasible`: every criterion passes at every condition and no run failed.
//!
//! - **Failed runs** (`status` not `ok`) are left out of the worst values and counted in
//!   `n_failed`; a design with a failed run is never feasible (nothing can be said of that
//!   condition). An `ok` run whose criterion value is NaN (undefined metric) is the worst
//!   value: NaN passes no limit.
//! - **Ties** go to the lowest `run_id`.
//! - **Without `[criteria]`** the worst of the standard outputs: the largest `x_amplitude`, the
//!   lowest `p_lower_min` and `p_upper_min`, the smallest `resonance_margin` (when the spec has
//!   bands); `feasible` then only says that no run failed.
//! - `cavitating_share`: the share of a design's `ok` runs with `cavitation = true`.
//! - `binding`, `binding_margin` (with criteria): the criterion with the least margin relative
//!   to its threshold (margin / |threshold|; the plain margin for a threshold of 0), and that
//!   relative margin: ≥ 0 passes, < 0 fails by that fraction of the threshold.
//! - The dataset must be complete (every planned run present, exit 3 otherwise) and readable
//!   (a damaged part file is an error naming it, exit 1). The file is written atomically.

use crate::analyze::load::{id_ranges, part_files};
use crate::dataset::parquet::{file_metadata, units_json_of, write_parquet_atomic};
use crate::dataset::{DatasetError, MANIFEST};
use crate::study::criteria::Criterion;
use crate::study::{Plan, Spec, SpecError};
use arrow::array::{Array, ArrayRef, AsArray, BooleanArray, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema, UInt64Type};
use arrow::record_batch::RecordBatch;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ProjectionMask;
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The sub-directory of a dataset the envelope is written to.
pub const ENVELOPE_DIR: &str = "envelope";

/// The file name of the envelope table.
pub const ENVELOPE_FILE: &str = "envelope.parquet";

/// How many nearest misses the text lists.
pub const SHOW_MISSES: usize = 10;

/// Envelope options.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Options {
    /// Design keys over the spec's `[envelope] design` (`--design`).
    pub design: Option<Vec<String>>,
    /// A spec file whose `[criteria]` and `[envelope]` replace those of the dataset's spec
    /// (`--spec`): it must plan the same runs (the same plan sha256), so criteria can be
    /// changed after the run.
    pub spec: Option<PathBuf>,
}

/// What can go wrong in an envelope beyond reading files.
#[derive(Debug, thiserror::Error)]
pub enum EnvelopeError {
    /// No design keys: neither `[envelope]` in the spec nor `--design`.
    #[error(
        "{dir}: the dataset's spec has no [envelope] table; add `[envelope] design = [\"bore\", \"rod\"]` (any of its varying keys: {varying}) \
         to the spec and run it again, or give them here with --design {example}"
    )]
    NoDesign {
        /// The dataset.
        dir: PathBuf,
        /// The varying keys of the plan.
        varying: String,
        /// A `--design` example.
        example: String,
    },
    /// Design keys that are not varying keys of the plan.
    #[error("--design: {0}")]
    BadDesign(String),
    /// `--spec` names a spec that plans other runs than the dataset's.
    #[error("--spec {file}: it plans other runs than the dataset's spec ({dataset_spec}); only [criteria], [envelope], names, comments and layout may differ")]
    OtherPlan {
        /// The spec given.
        file: String,
        /// The dataset's spec file.
        dataset_spec: String,
    },
    /// The dataset is a sensitivity study.
    #[error("{dir}: a sensitivity dataset; `envelope` needs a [[grid]] study (use `hydrosweep analyze` here)")]
    NotGrid {
        /// The dataset.
        dir: PathBuf,
    },
    /// Runs are missing.
    #[error(
        "{dir}: incomplete: {missing} of {planned} planned runs are missing (run_id {ids}); an envelope over part of the conditions \
         would call designs feasible that are not; run `hydrosweep status {dir}` and finish it with `hydrosweep run SPEC --out {dir} --resume`"
    )]
    Incomplete {
        /// The dataset.
        dir: PathBuf,
        /// Missing runs.
        missing: u64,
        /// Planned runs.
        planned: u64,
        /// The first missing run_ids, as ranges.
        ids: String,
    },
    /// Ctrl-C or SIGTERM arrived before the envelope was written: nothing was written.
    #[error("{dir}: interrupted; no envelope file was written")]
    Interrupted {
        /// The dataset.
        dir: PathBuf,
    },
    /// A dataset file could not be read or written.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// The dataset's spec (from its manifest) does not build a plan.
    #[error(transparent)]
    Spec(#[from] SpecError),
}

impl EnvelopeError {
    /// 2 for bad input, 3 for an incomplete dataset, 1 for unreadable or damaged files, 130
    /// when interrupted.
    pub fn exit_code(&self) -> i32 {
        match self {
            EnvelopeError::NoDesign { .. } | EnvelopeError::BadDesign(_) | EnvelopeError::OtherPlan { .. } | EnvelopeError::NotGrid { .. } | EnvelopeError::Spec(_) => 2,
            EnvelopeError::Incomplete { .. } => 3,
            EnvelopeError::Dataset(_) => 1,
            EnvelopeError::Interrupted { .. } => 130,
        }
    }
}

/// A value of a key in the runs table.
#[derive(Debug, Clone, PartialEq)]
pub enum KeyVal {
    /// A number.
    Num(f64),
    /// A string (`direction`, `oil`, `hold`).
    Str(String),
}

impl KeyVal {
    fn cmp(&self, other: &KeyVal) -> std::cmp::Ordering {
        match (self, other) {
            (KeyVal::Num(a), KeyVal::Num(b)) => a.total_cmp(b),
            (KeyVal::Str(a), KeyVal::Str(b)) => a.cmp(b),
            (KeyVal::Num(_), KeyVal::Str(_)) => std::cmp::Ordering::Less,
            (KeyVal::Str(_), KeyVal::Num(_)) => std::cmp::Ordering::Greater,
        }
    }

    fn hash_key(&self) -> (u64, String) {
        match self {
            KeyVal::Num(x) => (x.to_bits(), String::new()),
            KeyVal::Str(s) => (u64::MAX, s.clone()),
        }
    }

    fn json(&self) -> serde_json::Value {
        match self {
            KeyVal::Num(x) => num_json(*x),
            KeyVal::Str(s) => serde_json::Value::String(s.clone()),
        }
    }
}

impl std::fmt::Display for KeyVal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            // 12 significant digits: 5.000000000000001 (a linspace value) reads 5.
            KeyVal::Num(x) => write!(f, "{}", format!("{x:.12e}").parse::<f64>().unwrap_or(*x)),
            KeyVal::Str(s) => write!(f, "{s:?}"),
        }
    }
}

fn num_json(x: f64) -> serde_json::Value {
    serde_json::Number::from_f64(x).map(serde_json::Value::Number).unwrap_or(serde_json::Value::Null)
}

/// What the envelope takes the worst of, per column.
#[derive(Debug, Clone, PartialEq)]
pub enum Sense {
    /// A criterion of the spec: the value with the least margin.
    Criterion(Criterion),
    /// No criterion: the largest value (e.g. `x_amplitude`).
    Largest,
    /// No criterion: the smallest value (e.g. `p_upper_min`).
    Smallest,
}

/// One column of the envelope and how its worst value is chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// The output column.
    pub column: String,
    /// How the worst is chosen.
    pub sense: Sense,
}

impl Target {
    /// Whether `b` is strictly worse than `a` (NaN is the worst; ties keep `a`).
    fn worse(&self, a: f64, b: f64) -> bool {
        if a.is_nan() {
            return false;
        }
        if b.is_nan() {
            return true;
        }
        match &self.sense {
            Sense::Largest => b > a,
            Sense::Smallest => b < a,
            Sense::Criterion(c) => c.margin(b) < c.margin(a),
        }
    }

    /// The criterion, if this target is one.
    pub fn criterion(&self) -> Option<&Criterion> {
        match &self.sense {
            Sense::Criterion(c) => Some(c),
            _ => None,
        }
    }
}

/// The margin of `value` to the binding limit of `c`, relative to that limit's threshold
/// (margin / |threshold|; the plain margin when the threshold is 0). NaN for NaN.
pub fn relative_margin(c: &Criterion, value: f64) -> f64 {
    let mut best = f64::INFINITY;
    for l in c.limits() {
        let m = l.margin(value);
        if m.is_nan() {
            return f64::NAN;
        }
        let r = if l.threshold == 0.0 { m } else { m / l.threshold.abs() };
        best = best.min(r);
    }
    best
}

/// The worst value of one target over one design's conditions.
#[derive(Debug, Clone, PartialEq)]
pub struct Worst {
    /// The worst value (NaN when a run's value is NaN, or the design has no `ok` run).
    pub value: f64,
    /// The run where it occurs (`None` when the design has no `ok` run).
    pub run_id: Option<u64>,
    /// The operating keys' values at that run, in [`Envelope::operating_keys`] order.
    pub at: Vec<KeyVal>,
    /// With a criterion: the margin of the worst value in the column's unit (≥ 0 passes).
    pub margin: Option<f64>,
    /// With a criterion: whether every condition passes it.
    pub pass: Option<bool>,
}

/// One design: the values of the design keys and what its conditions give.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignRow {
    /// The design keys' values, in [`Envelope::design_keys`] order.
    pub design: Vec<KeyVal>,
    /// The design's runs (operating conditions), failed ones included.
    pub n_conditions: u64,
    /// Runs whose `status` is not `ok`.
    pub n_failed: u64,
    /// Per target, in [`Envelope::targets`] order.
    pub worst: Vec<Worst>,
    /// Share of the `ok` runs with `cavitation = true` (NaN without an `ok` run).
    pub cavitating_share: f64,
    /// With criteria: the criterion column with the least relative margin.
    pub binding: Option<String>,
    /// With criteria: that relative margin ([`relative_margin`]).
    pub binding_margin: f64,
    /// Every criterion passes at every condition and no run failed.
    pub feasible: bool,
}

/// The result of [`envelope`].
#[derive(Debug, Clone)]
pub struct Envelope {
    /// The dataset directory.
    pub dataset: PathBuf,
    /// The spec's name.
    pub spec_name: String,
    /// The design keys.
    pub design_keys: Vec<String>,
    /// The operating keys (the other varying keys).
    pub operating_keys: Vec<String>,
    /// The columns, with their sense.
    pub targets: Vec<Target>,
    /// Whether the targets are the spec's criteria (else the standard outputs).
    pub with_criteria: bool,
    /// The designs, sorted by their design-key values.
    pub rows: Vec<DesignRow>,
    /// Runs read.
    pub runs: u64,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// The dataset's accuracy audit: runs audited and the worst ratio to bound (`None`: none).
    pub audit: Option<(usize, f64)>,
}

/// A column of the runs table as read.
#[derive(Debug, Clone)]
enum Col {
    Num(Vec<f64>),
    Str(Vec<String>),
}

impl Col {
    fn val(&self, i: usize) -> KeyVal {
        match self {
            Col::Num(v) => KeyVal::Num(v[i]),
            Col::Str(v) => KeyVal::Str(v[i].clone()),
        }
    }
}

/// The runs table: run_id, ok, and the named columns (booleans as 0/1, dictionaries as strings).
struct Table {
    run_id: Vec<u64>,
    ok: Vec<bool>,
    cols: HashMap<String, Col>,
}

fn read_table(dir: &Path, names: &[String]) -> Result<Table, EnvelopeError> {
    let parts = part_files(dir).map_err(|e| match e {
        crate::analyze::AnalyzeError::Dataset(d) => EnvelopeError::Dataset(d),
        other => EnvelopeError::Dataset(DatasetError::format(dir.join("runs"), other.to_string())),
    })?;
    let mut t = Table { run_id: Vec::new(), ok: Vec::new(), cols: HashMap::new() };
    for path in &parts {
        let path = path.as_path();
        let fmt = |m: String| EnvelopeError::from(DatasetError::format(path, m));
        let file = std::fs::File::open(path).map_err(|e| DatasetError::io(path, e))?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| fmt(e.to_string()))?;
        let schema = builder.schema().clone();
        let mut roots = Vec::new();
        for w in ["run_id", "status"].into_iter().chain(names.iter().map(String::as_str)) {
            roots.push(schema.index_of(w).map_err(|_| fmt(format!("no `{w}` column")))?);
        }
        roots.sort();
        roots.dedup();
        let mask = ProjectionMask::roots(builder.parquet_schema(), roots);
        let reader = builder.with_projection(mask).build().map_err(|e| fmt(e.to_string()))?;
        for batch in reader {
            let batch = batch.map_err(|e| fmt(e.to_string()))?;
            let col = |name: &str| batch.column_by_name(name).expect("projected column").clone();
            let ids = col("run_id");
            let ids = ids.as_primitive_opt::<UInt64Type>().ok_or_else(|| fmt("`run_id` is not uint64".into()))?;
            t.run_id.extend(ids.values().iter().copied());
            let status = arrow::compute::cast(&col("status"), &DataType::Utf8).map_err(|e| fmt(e.to_string()))?;
            t.ok.extend(status.as_string::<i32>().iter().map(|s| s == Some("ok")));
            for n in names {
                let c = col(n);
                let entry = match c.data_type() {
                    DataType::Float64 => {
                        let f = c.as_primitive::<arrow::datatypes::Float64Type>();
                        let v: Vec<f64> = f.iter().map(|v| v.unwrap_or(f64::NAN)).collect();
                        (Col::Num(v), true)
                    }
                    DataType::Boolean => {
                        let b = c.as_boolean();
                        (Col::Num(b.iter().map(|v| v.map(|b| b as u8 as f64).unwrap_or(f64::NAN)).collect()), true)
                    }
                    DataType::Utf8 | DataType::Dictionary(_, _) => {
                        let s = arrow::compute::cast(&c, &DataType::Utf8).map_err(|e| fmt(e.to_string()))?;
                        (Col::Str(s.as_string::<i32>().iter().map(|v| v.unwrap_or("").to_string()).collect()), false)
                    }
                    other => return Err(fmt(format!("column `{n}` is {other}, not a number, boolean or string"))),
                };
                match (t.cols.get_mut(n), entry.0) {
                    (None, c) => {
                        t.cols.insert(n.clone(), c);
                    }
                    (Some(Col::Num(dst)), Col::Num(src)) => dst.extend(src),
                    (Some(Col::Str(dst)), Col::Str(src)) => dst.extend(src),
                    _ => return Err(fmt(format!("column `{n}` changes type between part files"))),
                }
            }
        }
    }
    Ok(t)
}

/// The targets of a spec: its criteria, else the standard outputs.
pub fn targets(spec: &Spec) -> (Vec<Target>, bool) {
    if !spec.criteria.is_empty() {
        let t = spec.criteria.iter().map(|c| Target { column: c.column.clone(), sense: Sense::Criterion(c.clone()) }).collect();
        return (t, true);
    }
    let mut t = vec![
        Target { column: "x_amplitude".into(), sense: Sense::Largest },
        Target { column: "p_lower_min".into(), sense: Sense::Smallest },
        Target { column: "p_upper_min".into(), sense: Sense::Smallest },
    ];
    if !spec.resonance.is_empty() {
        t.push(Target { column: "resonance_margin".into(), sense: Sense::Smallest });
    }
    (t, false)
}

/// The design keys: `opts.design` over the spec's `[envelope]`, each a varying key.
fn design_keys(dir: &Path, spec: &Spec, opts: &Options) -> Result<Vec<String>, EnvelopeError> {
    let varying = spec.varying_keys();
    let Some(list) = &opts.design else {
        return match &spec.envelope {
            Some(e) => Ok(e.design.iter().map(|s| s.to_string()).collect()),
            None => Err(EnvelopeError::NoDesign {
                dir: dir.to_path_buf(),
                varying: varying.join(", "),
                example: varying.iter().filter(|k| !matches!(**k, "H" | "direction")).take(2).copied().collect::<Vec<_>>().join(","),
            }),
        };
    };
    let mut keys = Vec::new();
    for k in list {
        if !varying.contains(&k.as_str()) {
            let hint = crate::model::params::suggest(k, varying.iter().copied()).map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default();
            return Err(EnvelopeError::BadDesign(format!(
                "`{k}` is not a varying key of the dataset's plan{hint}; allowed: {}",
                varying.join(", ")
            )));
        }
        if keys.contains(k) {
            return Err(EnvelopeError::BadDesign(format!("`{k}` is named twice")));
        }
        keys.push(k.clone());
    }
    if keys.is_empty() {
        return Err(EnvelopeError::BadDesign(format!("no key named; allowed: {}", varying.join(", "))));
    }
    Ok(keys)
}

/// Compute the envelope of the grid dataset in `dir` and write `dir/envelope/envelope.parquet`.
pub fn envelope(dir: &Path, opts: &Options) -> Result<Envelope, EnvelopeError> {
    // The manifest's seal, its spec parsed, its plan rebuilt and compared (`crate::stored`);
    // criteria from --spec replace the stored ones afterwards (they are outside the plan hash).
    let (m, mut spec) = crate::stored::read(dir)?;
    if let Some(file) = &opts.spec {
        let other = Spec::from_file(file)?;
        if other.plan_sha256(false) != spec.plan_sha256(false) {
            return Err(EnvelopeError::OtherPlan { file: file.display().to_string(), dataset_spec: m.spec_file.clone() });
        }
        spec.criteria = other.criteria;
        spec.envelope = other.envelope;
    }
    if spec.sensitivity.is_some() {
        return Err(EnvelopeError::NotGrid { dir: dir.to_path_buf() });
    }
    let design = design_keys(dir, &spec, opts)?;
    let operating: Vec<String> = spec.varying_keys().into_iter().map(str::to_string).filter(|k| !design.contains(k)).collect();
    let (targets, with_criteria) = targets(&spec);
    let plan = crate::stored::plan_of(dir, spec)?;
    crate::stored::check_plan(dir, &m, &plan)?;

    let mut names: Vec<String> = Vec::new();
    for n in design.iter().chain(&operating).chain(targets.iter().map(|t| &t.column)).chain(std::iter::once(&"cavitation".to_string())) {
        if !names.contains(n) {
            names.push(n.clone());
        }
    }
    let interrupted = || crate::runner::interrupt::requested().then(|| EnvelopeError::Interrupted { dir: dir.to_path_buf() });
    let table = read_table(dir, &names)?;
    check_complete(dir, &table, &plan)?;
    if let Some(e) = interrupted() {
        return Err(e);
    }

    // Group the rows by their design-key values.
    let mut groups: HashMap<Vec<(u64, String)>, Vec<usize>> = HashMap::new();
    let mut order: Vec<Vec<(u64, String)>> = Vec::new();
    for i in 0..table.run_id.len() {
        let key: Vec<(u64, String)> = design.iter().map(|k| table.cols[k].val(i).hash_key()).collect();
        groups
            .entry(key.clone())
            .or_insert_with(|| {
                order.push(key);
                Vec::new()
            })
            .push(i);
    }
    let cav = match &table.cols["cavitation"] {
        Col::Num(v) => v,
        Col::Str(_) => unreachable!("cavitation is read as a number"),
    };
    let mut rows: Vec<DesignRow> = Vec::with_capacity(order.len());
    for key in &order {
        let members = &groups[key];
        let first = members[0];
        let ok: Vec<usize> = members.iter().copied().filter(|&i| table.ok[i]).collect();
        let mut worst = Vec::with_capacity(targets.len());
        for t in &targets {
            let Col::Num(col) = &table.cols[&t.column] else {
                return Err(DatasetError::format(dir.join("runs"), format!("column `{}` is not numeric", t.column)).into());
            };
            let mut best: Option<usize> = None;
            for &i in &ok {
                match best {
                    None => best = Some(i),
                    Some(b) if t.worse(col[b], col[i]) => best = Some(i),
                    _ => {}
                }
            }
            let value = best.map(|i| col[i]).unwrap_or(f64::NAN);
            let (margin, pass) = match t.criterion() {
                Some(c) => (Some(c.margin(value)), Some(c.passes(value))),
                None => (None, None),
            };
            worst.push(Worst {
                value,
                run_id: best.map(|i| table.run_id[i]),
                at: best.map(|i| operating.iter().map(|k| table.cols[k].val(i)).collect()).unwrap_or_default(),
                margin,
                pass,
            });
        }
        let n_failed = (members.len() - ok.len()) as u64;
        let cavitating_share = if ok.is_empty() { f64::NAN } else { ok.iter().filter(|&&i| cav[i] > 0.5).count() as f64 / ok.len() as f64 };
        let (mut binding, mut binding_margin) = (None, f64::NAN);
        if with_criteria {
            let mut least = f64::INFINITY;
            for (t, w) in targets.iter().zip(&worst) {
                let r = relative_margin(t.criterion().expect("criteria targets"), w.value);
                let r_cmp = if r.is_nan() { f64::NEG_INFINITY } else { r };
                if binding.is_none() || r_cmp < least {
                    least = r_cmp;
                    binding = Some(t.column.clone());
                    binding_margin = r;
                }
            }
        }
        let feasible = n_failed == 0 && worst.iter().all(|w| w.pass != Some(false));
        rows.push(DesignRow {
            design: design.iter().map(|k| table.cols[k].val(first)).collect(),
            n_conditions: members.len() as u64,
            n_failed,
            worst,
            cavitating_share,
            binding,
            binding_margin,
            feasible,
        });
    }
    rows.sort_by(|a, b| a.design.iter().zip(&b.design).map(|(x, y)| x.cmp(y)).find(|o| o.is_ne()).unwrap_or(std::cmp::Ordering::Equal));

    let mut env = Envelope {
        dataset: dir.to_path_buf(),
        spec_name: m.spec_name.clone(),
        design_keys: design,
        operating_keys: operating,
        targets,
        with_criteria,
        rows,
        runs: table.run_id.len() as u64,
        files: Vec::new(),
        audit: crate::dataset::audit::read_worst(dir)?,
    };
    if let Some(e) = interrupted() {
        return Err(e);
    }
    let out = dir.join(ENVELOPE_DIR);
    crate::dataset::layout::create_real_dir(&out)?;
    let path = out.join(ENVELOPE_FILE);
    env.write(&path, &table, &m.spec_toml, &m.spec_sha256)?;
    env.files.push(path);
    Ok(env)
}

/// Every planned run present exactly once, in order.
fn check_complete(dir: &Path, t: &Table, plan: &Plan) -> Result<(), EnvelopeError> {
    if t.run_id.iter().copied().eq(plan.run_ids()) {
        return Ok(());
    }
    let mut seen = std::collections::BTreeSet::new();
    for (k, &id) in t.run_id.iter().enumerate() {
        if !plan.is_valid(id) || !seen.insert(id) || (k > 0 && id <= t.run_id[k - 1]) {
            return Err(DatasetError::format(
                dir.join("runs"),
                format!("run_id {id} at row {k} is out of order, duplicated or not a run of the plan in {MANIFEST}"),
            )
            .into());
        }
    }
    let missing: Vec<u64> = plan.run_ids().filter(|id| !seen.contains(id)).collect();
    Err(EnvelopeError::Incomplete { dir: dir.to_path_buf(), missing: missing.len() as u64, planned: plan.len(), ids: id_ranges(&missing, 8) })
}

impl Envelope {
    /// The envelope's column names and types, in file order.
    fn write(&self, path: &Path, table: &Table, spec_toml: &str, spec_sha256: &str) -> Result<(), DatasetError> {
        let unit_of = |k: &str| crate::model::params::key_spec(k).map(|s| s.unit.to_string()).unwrap_or_else(|_| "-".into());
        let col_unit = |c: &str| {
            crate::dataset::columns().iter().find(|x| x.name == c).map(|x| x.unit.to_string()).unwrap_or_else(|| "-".into())
        };
        let field = |name: String, ty: DataType, nullable: bool, unit: String| {
            Field::new(name, ty, nullable).with_metadata(HashMap::from([("unit".to_string(), unit)]))
        };
        let is_str = |k: &str| matches!(table.cols.get(k), Some(Col::Str(_)));
        let keyvals = |vals: Vec<Option<&KeyVal>>, s: bool| -> ArrayRef {
            if s {
                Arc::new(StringArray::from(vals.iter().map(|v| v.map(|v| match v { KeyVal::Str(s) => s.clone(), KeyVal::Num(x) => x.to_string() })).collect::<Vec<_>>()))
            } else {
                Arc::new(Float64Array::from(vals.iter().map(|v| v.and_then(|v| match v { KeyVal::Num(x) => Some(*x), KeyVal::Str(_) => None })).collect::<Vec<_>>()))
            }
        };
        let mut fields = Vec::new();
        let mut arrays: Vec<ArrayRef> = Vec::new();
        for (j, k) in self.design_keys.iter().enumerate() {
            let s = is_str(k);
            fields.push(field(k.clone(), if s { DataType::Utf8 } else { DataType::Float64 }, false, unit_of(k)));
            arrays.push(keyvals(self.rows.iter().map(|r| Some(&r.design[j])).collect(), s));
        }
        fields.push(field("n_conditions".into(), DataType::UInt64, false, "-".into()));
        arrays.push(Arc::new(UInt64Array::from_iter_values(self.rows.iter().map(|r| r.n_conditions))));
        fields.push(field("n_failed".into(), DataType::UInt64, false, "-".into()));
        arrays.push(Arc::new(UInt64Array::from_iter_values(self.rows.iter().map(|r| r.n_failed))));
        for (i, t) in self.targets.iter().enumerate() {
            let c = &t.column;
            fields.push(field(format!("worst_{c}"), DataType::Float64, false, col_unit(c)));
            arrays.push(Arc::new(Float64Array::from_iter_values(self.rows.iter().map(|r| r.worst[i].value))));
            fields.push(field(format!("worst_{c}_run_id"), DataType::UInt64, true, "-".into()));
            arrays.push(Arc::new(UInt64Array::from(self.rows.iter().map(|r| r.worst[i].run_id).collect::<Vec<_>>())));
            for (j, k) in self.operating_keys.iter().enumerate() {
                let s = is_str(k);
                fields.push(field(format!("worst_{c}_{k}"), if s { DataType::Utf8 } else { DataType::Float64 }, true, unit_of(k)));
                arrays.push(keyvals(self.rows.iter().map(|r| r.worst[i].at.get(j)).collect(), s));
            }
            if t.criterion().is_some() {
                fields.push(field(format!("margin_{c}"), DataType::Float64, false, col_unit(c)));
                arrays.push(Arc::new(Float64Array::from_iter_values(self.rows.iter().map(|r| r.worst[i].margin.unwrap_or(f64::NAN)))));
                fields.push(field(format!("pass_{c}"), DataType::Boolean, false, "-".into()));
                arrays.push(Arc::new(BooleanArray::from(self.rows.iter().map(|r| r.worst[i].pass.unwrap_or(false)).collect::<Vec<_>>())));
            }
        }
        fields.push(field("cavitating_share".into(), DataType::Float64, false, "-".into()));
        arrays.push(Arc::new(Float64Array::from_iter_values(self.rows.iter().map(|r| r.cavitating_share))));
        if self.with_criteria {
            fields.push(field("binding".into(), DataType::Utf8, true, "-".into()));
            arrays.push(Arc::new(StringArray::from(self.rows.iter().map(|r| r.binding.clone()).collect::<Vec<_>>())));
            fields.push(field("binding_margin".into(), DataType::Float64, false, "-".into()));
            arrays.push(Arc::new(Float64Array::from_iter_values(self.rows.iter().map(|r| r.binding_margin))));
        }
        fields.push(field("feasible".into(), DataType::Boolean, false, "-".into()));
        arrays.push(Arc::new(BooleanArray::from(self.rows.iter().map(|r| r.feasible).collect::<Vec<_>>())));
        let schema = Arc::new(Schema::new(fields));
        let batch = RecordBatch::try_new(schema.clone(), arrays).expect("envelope batch matches its schema");
        let mut meta = file_metadata(Some(spec_toml), Some(spec_sha256), units_json_of(&schema));
        meta.push(parquet::file::metadata::KeyValue::new("hydrosweep.envelope".to_string(), self.meta_json().to_string()));
        write_parquet_atomic(path, schema, &[batch], meta)
    }

    fn meta_json(&self) -> serde_json::Value {
        serde_json::json!({
            "design_keys": self.design_keys,
            "operating_keys": self.operating_keys,
            "criteria": self.targets.iter().filter_map(|t| t.criterion().map(|c| c.to_spec())).collect::<Vec<_>>(),
            "targets": self.targets.iter().map(|t| serde_json::json!({"column": t.column, "sense": match &t.sense {
                Sense::Criterion(_) => "criterion", Sense::Largest => "largest", Sense::Smallest => "smallest" }})).collect::<Vec<_>>(),
        })
    }

    /// The feasible designs, in design order.
    pub fn feasible(&self) -> Vec<&DesignRow> {
        self.rows.iter().filter(|r| r.feasible).collect()
    }

    /// The infeasible designs, nearest first: without failed runs before those with, then by
    /// the binding relative margin, largest (least negative) first.
    pub fn misses(&self) -> Vec<&DesignRow> {
        let mut v: Vec<&DesignRow> = self.rows.iter().filter(|r| !r.feasible).collect();
        let key = |r: &DesignRow| if r.binding_margin.is_nan() { f64::NEG_INFINITY } else { r.binding_margin };
        v.sort_by(|a, b| (a.n_failed > 0).cmp(&(b.n_failed > 0)).then(key(b).total_cmp(&key(a))));
        v
    }

    fn design_text(&self, r: &DesignRow) -> String {
        self.design_keys.iter().zip(&r.design).map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", ")
    }

    fn at_text(&self, w: &Worst) -> String {
        match w.run_id {
            None => "no ok run".into(),
            Some(id) if self.operating_keys.is_empty() => format!("run {id}"),
            Some(id) => format!(
                "run {id}: {}",
                self.operating_keys.iter().zip(&w.at).map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", ")
            ),
        }
    }

    /// The readable answer: feasible designs first, then the nearest misses with the
    /// criterion that fails and by how much.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let n_cond: BTreeMap<u64, usize> = self.rows.iter().fold(BTreeMap::new(), |mut m, r| {
            *m.entry(r.n_conditions).or_insert(0) += 1;
            m
        });
        let conds = if n_cond.len() == 1 { format!("{} operating conditions each", n_cond.keys().next().unwrap()) } else { "differing numbers of operating conditions".into() };
        let _ = writeln!(
            s,
            "dataset: {} (spec {}, {} runs): {} designs over {} ({conds}{})",
            self.dataset.display(),
            self.spec_name,
            self.runs,
            self.rows.len(),
            self.design_keys.join(" x "),
            if self.operating_keys.is_empty() { String::new() } else { format!(" over {}", self.operating_keys.join(", ")) }
        );
        let (line, warning) = crate::dataset::audit::audit_line(self.audit);
        let _ = writeln!(s, "{line}");
        if let Some(w) = warning {
            let _ = writeln!(s, "warning: {w}");
        }
        if !self.with_criteria {
            let _ = writeln!(s, "no [criteria] in the spec: the worst of the standard outputs per design (feasible only means that no run failed)");
            let _ = writeln!(s);
            for r in &self.rows {
                let _ = writeln!(s, "{}{}", self.design_text(r), if r.n_failed > 0 { format!("  ({} runs failed)", r.n_failed) } else { String::new() });
                for (t, w) in self.targets.iter().zip(&r.worst) {
                    let what = if t.sense == Sense::Largest { "largest" } else { "smallest" };
                    let _ = writeln!(s, "  {what} {} = {} ({})", t.column, num(w.value), self.at_text(w));
                }
                let _ = writeln!(s, "  cavitating share = {:.3}", r.cavitating_share);
            }
        } else {
            let crit: Vec<String> = self.targets.iter().filter_map(|t| t.criterion().map(|c| c.to_spec())).collect();
            let _ = writeln!(s, "criteria (inclusive: a value on a limit passes): {}", crit.join(", "));
            let feasible = self.feasible();
            let _ = writeln!(s);
            let _ = writeln!(s, "feasible designs: {} of {}", feasible.len(), self.rows.len());
            for r in &feasible {
                let b = r.binding.as_deref().unwrap_or("-");
                let i = self.targets.iter().position(|t| t.column == b).unwrap_or(0);
                let w = &r.worst[i];
                let c = self.targets[i].criterion().expect("criteria targets");
                let _ = writeln!(
                    s,
                    "  {}: least margin {b} = {} at {}: {} inside {}{}",
                    self.design_text(r),
                    num(w.value),
                    self.at_text(w),
                    num(w.margin.unwrap_or(f64::NAN)),
                    limits_text(c),
                    pct(c, w.value)
                );
            }
            let misses = self.misses();
            if !misses.is_empty() {
                let _ = writeln!(s);
                let _ = writeln!(s, "nearest misses ({} shown of {} infeasible designs):", misses.len().min(SHOW_MISSES), misses.len());
                for r in misses.iter().take(SHOW_MISSES) {
                    let mut why = Vec::new();
                    if r.n_failed > 0 {
                        why.push(format!("{} of {} runs failed", r.n_failed, r.n_conditions));
                    }
                    for (t, w) in self.targets.iter().zip(&r.worst) {
                        if w.pass == Some(false) {
                            let c = t.criterion().expect("criteria targets");
                            why.push(format!(
                                "{} = {} at {} fails {} by {}{}",
                                t.column,
                                num(w.value),
                                self.at_text(w),
                                limits_text(c),
                                num(-w.margin.unwrap_or(f64::NAN)),
                                pct(c, w.value)
                            ));
                        }
                    }
                    let _ = writeln!(s, "  {}: {}", self.design_text(r), why.join("; "));
                }
            }
        }
        if !self.files.is_empty() {
            let _ = writeln!(s);
            for f in &self.files {
                let _ = writeln!(s, "wrote {}", f.display());
            }
        }
        s
    }

    /// The envelope as JSON: the header and one object per design (NaN as null).
    pub fn json(&self) -> String {
        let rows: Vec<serde_json::Value> = self
            .rows
            .iter()
            .map(|r| {
                let mut o = serde_json::Map::new();
                for (k, v) in self.design_keys.iter().zip(&r.design) {
                    o.insert(k.clone(), v.json());
                }
                o.insert("n_conditions".into(), r.n_conditions.into());
                o.insert("n_failed".into(), r.n_failed.into());
                for (t, w) in self.targets.iter().zip(&r.worst) {
                    let c = &t.column;
                    o.insert(format!("worst_{c}"), num_json(w.value));
                    o.insert(format!("worst_{c}_run_id"), w.run_id.map(Into::into).unwrap_or(serde_json::Value::Null));
                    for (j, k) in self.operating_keys.iter().enumerate() {
                        o.insert(format!("worst_{c}_{k}"), w.at.get(j).map(KeyVal::json).unwrap_or(serde_json::Value::Null));
                    }
                    if let (Some(m), Some(p)) = (w.margin, w.pass) {
                        o.insert(format!("margin_{c}"), num_json(m));
                        o.insert(format!("pass_{c}"), p.into());
                    }
                }
                o.insert("cavitating_share".into(), num_json(r.cavitating_share));
                if self.with_criteria {
                    o.insert("binding".into(), r.binding.clone().map(Into::into).unwrap_or(serde_json::Value::Null));
                    o.insert("binding_margin".into(), num_json(r.binding_margin));
                }
                o.insert("feasible".into(), r.feasible.into());
                serde_json::Value::Object(o)
            })
            .collect();
        let mut doc = self.meta_json();
        let d = doc.as_object_mut().expect("an object");
        d.insert("dataset".into(), serde_json::json!(self.dataset));
        d.insert("spec_name".into(), self.spec_name.clone().into());
        d.insert("runs".into(), self.runs.into());
        d.insert("audit".into(), self.audit.map(|(n, w)| serde_json::json!({"runs": n, "worst_ratio": if w.is_finite() { serde_json::json!(w) } else { serde_json::Value::Null }})).unwrap_or(serde_json::Value::Null));
        d.insert("designs".into(), rows.into());
        d.insert("feasible".into(), self.feasible().iter().map(|r| serde_json::Value::Object(self.design_keys.iter().cloned().zip(r.design.iter().map(KeyVal::json)).collect())).collect::<Vec<_>>().into());
        d.insert("files".into(), serde_json::json!(self.files));
        serde_json::to_string_pretty(&doc).expect("JSON of plain values") + "\n"
    }
}

fn num(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x == 0.0 {
        "0".into()
    } else if x.abs() >= 1e-3 && x.abs() < 1e7 {
        let t = format!("{x:.6}");
        let t = t.trim_end_matches('0').trim_end_matches('.');
        t.to_string()
    } else {
        format!("{x:.4e}")
    }
}

/// ` (2.5 % of the limit)`: the relative margin, when the binding threshold is not 0.
fn pct(c: &Criterion, value: f64) -> String {
    let r = relative_margin(c, value);
    let zero = c.limits().iter().any(|l| l.threshold == 0.0 && (l.margin(value) - c.margin(value)).abs() == 0.0);
    if r.is_nan() || zero {
        String::new()
    } else {
        format!(" ({:.2} % of the limit)", r.abs() * 100.0)
    }
}

/// `min = 0.05`, `max = 0.003`, `min = 2, max = 9`.
fn limits_text(c: &Criterion) -> String {
    let mut v = Vec::new();
    if let Some(t) = c.min {
        v.push(format!("min = {}", num(t)));
    }
    if let Some(t) = c.max {
        v.push(format!("max = {}", num(t)));
    }
    v.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_margin_of_the_binding_limit() {
        let c = Criterion { column: "resonance_margin".into(), min: Some(0.05), max: None, line: 1 };
        assert!((relative_margin(&c, 0.06) - 0.2).abs() < 1e-12);
        assert_eq!(relative_margin(&c, 0.05), 0.0);
        let two = Criterion { column: "f_d_lin".into(), min: Some(2.0), max: Some(10.0), line: 1 };
        // 9.5: margin 0.5 to max (5 % of 10), 7.5 to min (375 %): the max binds.
        assert!((relative_margin(&two, 9.5) - 0.05).abs() < 1e-12);
        let zero = Criterion { column: "p_upper_min".into(), min: Some(0.0), max: None, line: 1 };
        assert_eq!(relative_margin(&zero, -3.0), -3.0);
        assert!(relative_margin(&c, f64::NAN).is_nan());
    }

    #[test]
    fn worst_is_nan_first_then_by_sense() {
        let big = Target { column: "x_amplitude".into(), sense: Sense::Largest };
        assert!(big.worse(1.0, 2.0) && !big.worse(2.0, 1.0) && !big.worse(1.0, 1.0));
        assert!(big.worse(1.0, f64::NAN) && !big.worse(f64::NAN, 5.0));
        let small = Target { column: "p_upper_min".into(), sense: Sense::Smallest };
        assert!(small.worse(1.0, -2.0) && !small.worse(-2.0, 1.0));
        let c = Target { column: "f_d_lin".into(), sense: Sense::Criterion(Criterion { column: "f_d_lin".into(), min: Some(2.0), max: Some(9.0), line: 1 }) };
        assert!(c.worse(5.0, 8.9) && c.worse(8.9, 2.05) && !c.worse(2.05, 8.9));
    }
}
