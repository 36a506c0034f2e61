//! `DIR/sensitivity/distribution.parquet`: the distribution of every output over the dataset's
//! sample of the factor distributions, with the exceedance probability of every `[criteria]`
//! limit (the math and what each interval assumes: [`crate::sensitivity::distribution`]).
//!
//! **Which rows.** Sobol' (Saltelli) datasets: the A rows (one per base point, the first D
//! coordinates of the scrambled Sobol' points), not the AB/BA mixes or B; PCE datasets: every
//! run. Morris and local datasets are skipped with a note: their points are a grid of steps,
//! not a sample of the factor distribution.
//!
//! **Which intervals.** A Saltelli dataset with R ≥ 2 replicates: Student t over the R replicate
//! estimates of each statistic ([`crate::sensitivity::distribution::distribution_replicated`]),
//! which cover at their level; one scrambled sequence (a PCE dataset, `replicates = 1`): the
//! independent-draw intervals, conservative on QMC points.

use crate::dataset::parquet::{file_metadata, write_parquet_atomic};
use crate::dataset::DatasetError;
use crate::sensitivity::distribution::{distribution_replicated, ExceedSide};
use crate::sensitivity::{Matrix, SensitivityError};
use crate::study::criteria::{Criterion, Side};
use crate::study::sensitivity::{SaDesign, SensitivityDesign};
use crate::study::Design as _;
use arrow::array::{ArrayRef, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use arrow::record_batch::RecordBatch;
use parquet::file::metadata::KeyValue;
use serde::Serialize;
use std::path::Path;
use std::sync::Arc;

/// One row of `distribution.parquet`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DistRow {
    /// The output column.
    pub output: String,
    /// `mean`, `sd`, `q01` … `q99`, `min`, `max`, `p_exceed`.
    pub statistic: &'static str,
    /// A `p_exceed` row's threshold (NaN otherwise; null in JSON).
    pub threshold: f64,
    /// `above` (P(x > max)) or `below` (P(x < min)) for `p_exceed`, else None.
    pub side: Option<&'static str>,
    /// The estimate.
    pub value: f64,
    /// Lower bound of the interval (NaN: none).
    pub conf_low: f64,
    /// Upper bound.
    pub conf_high: f64,
    /// Sample points with a finite value.
    pub n_used: u64,
}

/// The sample's randomized-QMC replicates: the replicate of each run of [`sample_runs`] and
/// their number R (a Saltelli design's A row of base point j belongs to replicate j mod R;
/// a PCE design's run j to replicate j mod R).
pub fn sample_replicates(sens: &SensitivityDesign, runs: &[u64]) -> (Vec<usize>, usize) {
    match sens.design() {
        SaDesign::Sobol(s) if s.replicates() > 1 => {
            let layout = s.layout();
            (runs.iter().map(|&id| layout.replicate(sens.meta(id).sample as usize)).collect(), layout.replicates)
        }
        SaDesign::Pce(p) if p.replicates() > 1 => (runs.iter().map(|&id| p.replicate(id)).collect(), p.replicates() as usize),
        _ => (vec![0; runs.len()], 1),
    }
}

/// What the intervals of a sample with `replicates` replicates are, for the report.
pub fn interval_kind(replicates: usize) -> String {
    if replicates > 1 {
        format!("Student t over the {replicates} replicate estimates (randomized QMC); order-statistic / Clopper-Pearson where a replicate has under 5 points in the tail")
    } else {
        "independent-draw intervals (t, kurtosis-corrected sd, order statistics, Clopper-Pearson); on one scrambled Sobol' sequence they are conservative".to_string()
    }
}

/// The run ids that are a sample of the factor distribution, or why there are none.
pub fn sample_runs(sens: &SensitivityDesign) -> Result<Vec<u64>, String> {
    match sens.design() {
        SaDesign::Sobol(_) | SaDesign::Pce(_) => Ok((0..sens.total()).filter(|&id| sens.meta(id).matrix == Matrix::A).collect()),
        SaDesign::Morris(_) => Err("a Morris design's points are trajectories on a level grid, not a sample of the factor distribution; no distribution is computed".into()),
        SaDesign::Local(_) => Err("a local design's points are finite-difference steps, not a sample of the factor distribution; no distribution is computed".into()),
    }
}

/// The limits of `criteria` on `output`, as (threshold, side).
pub fn limits_of(criteria: &[Criterion], output: &str) -> Vec<(f64, ExceedSide)> {
    criteria
        .iter()
        .filter(|c| c.column == output)
        .flat_map(|c| c.limits())
        .map(|l| (l.threshold, match l.side {
            Side::Above => ExceedSide::Above,
            Side::Below => ExceedSide::Below,
        }))
        .collect()
}

/// The rows of one output: `y` in run_id order (failed runs NaN), `runs` the sample's run ids,
/// `replicate` / `replicates` from [`sample_replicates`].
pub fn output_rows(
    output: &str,
    y: &[f64],
    runs: &[u64],
    (replicate, replicates): (&[usize], usize),
    limits: &[(f64, ExceedSide)],
    conf: f64,
) -> Result<Vec<DistRow>, SensitivityError> {
    let x: Vec<f64> = runs.iter().map(|&id| y[id as usize]).collect();
    Ok(distribution_replicated(output, &x, replicate, replicates, conf, limits)?
        .into_iter()
        .map(|s| DistRow {
            output: output.to_string(),
            statistic: s.statistic,
            threshold: s.threshold,
            side: s.side.map(ExceedSide::as_str),
            value: s.value,
            conf_low: s.conf_low,
            conf_high: s.conf_high,
            n_used: s.n_used,
        })
        .collect())
}

/// The schema of `distribution.parquet`.
pub fn distribution_schema() -> SchemaRef {
    Arc::new(Schema::new(vec![
        Field::new("output", DataType::Utf8, false),
        Field::new("statistic", DataType::Utf8, false),
        Field::new("threshold", DataType::Float64, true),
        Field::new("side", DataType::Utf8, true),
        Field::new("value", DataType::Float64, false),
        Field::new("conf_low", DataType::Float64, false),
        Field::new("conf_high", DataType::Float64, false),
        Field::new("n_used", DataType::UInt64, false),
    ]))
}

/// Write `rows` as `path`, atomically, with the dataset's provenance metadata.
pub fn write_distribution(path: &Path, rows: &[DistRow], spec_toml: &str, spec_sha256: &str, options_json: &str) -> Result<(), DatasetError> {
    let schema = distribution_schema();
    let f64s = |g: fn(&DistRow) -> f64| -> ArrayRef { Arc::new(Float64Array::from_iter_values(rows.iter().map(g))) };
    let arrays: Vec<ArrayRef> = vec![
        Arc::new(StringArray::from_iter_values(rows.iter().map(|r| r.output.as_str()))),
        Arc::new(StringArray::from_iter_values(rows.iter().map(|r| r.statistic))),
        Arc::new(Float64Array::from_iter(rows.iter().map(|r| (r.statistic == "p_exceed").then_some(r.threshold)))),
        Arc::new(StringArray::from_iter(rows.iter().map(|r| r.side))),
        f64s(|r| r.value),
        f64s(|r| r.conf_low),
        f64s(|r| r.conf_high),
        Arc::new(UInt64Array::from_iter_values(rows.iter().map(|r| r.n_used))),
    ];
    let batch = RecordBatch::try_new(schema.clone(), arrays).expect("distribution batch matches its schema");
    write_parquet_atomic(path, schema, &[batch], metadata(spec_toml, spec_sha256, options_json, "distribution"))
}

/// The provenance metadata of an analysis file.
pub fn metadata(spec_toml: &str, spec_sha256: &str, options_json: &str, what: &str) -> Vec<KeyValue> {
    let mut kv = file_metadata(Some(spec_toml), Some(spec_sha256), "{}".to_string());
    kv.push(KeyValue::new("hydrosweep.analyze".to_string(), options_json.to_string()));
    kv.push(KeyValue::new("hydrosweep.table".to_string(), what.to_string()));
    kv
}

/// The distribution section of `analyze`'s text report: one line per output (mean with its
/// interval, sd, q05, q50, q95, min, max) and one per exceedance probability.
pub fn write_text(s: &mut String, r: &super::Report) {
    use super::num;
    use std::fmt::Write as _;
    if let Some(note) = &r.distribution_note {
        let _ = writeln!(s, "\ndistribution: none ({note})");
        return;
    }
    let Some((n, what)) = r.distribution_sample else { return };
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "distribution over {n} sample points ({what}); {}% intervals: {}:",
        r.options.conf_level * 100.0,
        r.distribution_intervals.as_deref().unwrap_or("independent-draw intervals")
    );
    let mut names: Vec<&str> = Vec::new();
    for row in &r.distribution {
        if !names.contains(&row.output.as_str()) {
            names.push(&row.output);
        }
    }
    let w = names.iter().map(|n| n.len()).max().unwrap_or(6).max(6);
    let _ = writeln!(s, "{:<w$}  {:>6}  {:>32}  {:>10}  {:>10}  {:>10}  {:>10}  {:>10}  {:>10}", "output", "n", "mean [lo, hi]", "sd", "q05", "q50", "q95", "min", "max");
    let get = |o: &str, st: &str| r.distribution.iter().find(|x| x.output == o && x.statistic == st);
    for o in &names {
        let v = |st: &str| get(o, st).map_or("-".to_string(), |x| num(x.value));
        let Some(mean) = get(o, "mean") else { continue };
        let m = format!("{} [{}, {}]", num(mean.value), num(mean.conf_low), num(mean.conf_high));
        let _ = writeln!(s, "{:<w$}  {:>6}  {:>32}  {:>10}  {:>10}  {:>10}  {:>10}  {:>10}  {:>10}", o, mean.n_used, m, v("sd"), v("q05"), v("q50"), v("q95"), v("min"), v("max"));
    }
    let p: Vec<&DistRow> = r.distribution.iter().filter(|x| x.statistic == "p_exceed").collect();
    if !p.is_empty() {
        let _ = writeln!(s, "exceedance probabilities of the [criteria] limits:");
        for x in p {
            let op = if x.side == Some("above") { ">" } else { "<" };
            let _ = writeln!(
                s,
                "  P[{} {op} {}] = {} [{}, {}]  ({} points)",
                x.output,
                num(x.threshold),
                num(x.value),
                num(x.conf_low),
                num(x.conf_high),
                x.n_used
            );
        }
    }
}
