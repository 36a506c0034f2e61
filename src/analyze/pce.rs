//! `analyze --pce` (and every `method = "pce"` dataset): a sparse polynomial chaos expansion of
//! each output on all the dataset's points ([`crate::sensitivity::pce`]), its Sobol' indices into
//! `indices.parquet` (`method = "pce"`, no interval: conf columns NaN), and the fits into
//! `DIR/sensitivity/pce.parquet` (one row per output) and `pce_terms.parquet` (the kept
//! coefficients, so the surrogate can be evaluated elsewhere).
//!
//! The germ of each factor: Hermite of Φ⁻¹(u) for an untruncated normal, Legendre of 2u − 1
//! for every other factor (exact for a uniform, an isoprobabilistic transform otherwise), u the
//! factor's probability level, which the design stores exactly (the scrambled Sobol' point).

use super::distribution::metadata;
use super::estimate::IndexRow;
use crate::dataset::parquet::write_parquet_atomic;
use crate::dataset::DatasetError;
use crate::sensitivity::pce::{fit_pce_cancellable, germ_coordinate, Germ, PceFit, PceIndices, PceOptions, WARN_LOO};
use crate::sensitivity::{Dist, SensitivityError};
use crate::study::sensitivity::{SaDesign, SensitivityDesign};
use crate::study::Design as _;
use arrow::array::{ArrayRef, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use serde::Serialize;
use std::path::Path;
use std::sync::Arc;

/// The fit of one output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PceOutput {
    /// The expansion.
    pub fit: PceFit,
    /// Its indices.
    pub indices: PceIndices,
}

/// The germ of each factor of `sens`.
pub fn germs(sens: &SensitivityDesign) -> Vec<Germ> {
    sens.factors().iter().map(|f| match f.factor.dist() {
        Dist::Normal { truncate: None, .. } => Germ::Hermite,
        _ => Germ::Legendre,
    }).collect()
}

/// The germ coordinates of every run (row-major), or why the design has none.
pub fn coordinates(sens: &SensitivityDesign) -> Result<Vec<f64>, String> {
    let g = germs(sens);
    let d = g.len();
    let mut unit = vec![0.0; d];
    let mut xi = Vec::with_capacity(sens.total() as usize * d);
    for id in 0..sens.total() {
        let _ = match sens.design() {
            SaDesign::Sobol(s) => s.row_into(id, &mut unit).map_err(|e| e.to_string())?,
            SaDesign::Pce(p) => p.row_into(id, &mut unit).map_err(|e| e.to_string())?,
            SaDesign::Morris(_) | SaDesign::Local(_) => {
                return Err("a PCE needs a sample of the factor distribution (a Sobol' or PCE dataset); Morris and local points are not one".into())
            }
        };
        xi.extend(unit.iter().zip(&g).map(|(&u, &g)| germ_coordinate(g, u)));
    }
    Ok(xi)
}

/// Fit every output, one after the other (each fit is parallel inside; the candidate
/// matrices are large).
///
/// A stop asked for (Ctrl-C, SIGTERM) cancels the fit in progress and every later one
/// ([`SensitivityError::Cancelled`]).
pub fn fit_all(xi: &[f64], germs: &[Germ], outputs: &[(String, Vec<f64>)], opts: &PceOptions) -> Vec<Result<PceOutput, SensitivityError>> {
    #[cfg(not(feature = "fault-injection"))]
    let cancel = crate::runner::interrupt::requested;
    // HYDROSWEEP_FAULT=pce_gate:PATH (test builds only): at the first check inside the first
    // fit, PATH is created and the fit waits (at most 60 s) for a stop to be asked for, so a
    // test can signal a fit that is provably running (tests/trust_root.rs).
    #[cfg(feature = "fault-injection")]
    let gate = std::sync::Once::new();
    #[cfg(feature = "fault-injection")]
    let cancel = || {
        gate.call_once(|| {
            let Some(path) = std::env::var("HYDROSWEEP_FAULT").ok().and_then(|v| v.strip_prefix("pce_gate:").map(std::path::PathBuf::from)) else { return };
            let _ = std::fs::write(&path, b"fitting\n");
            let start = std::time::Instant::now();
            while !crate::runner::interrupt::requested() && start.elapsed().as_secs() < 60 {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
        });
        crate::runner::interrupt::requested()
    };
    outputs
        .iter()
        .map(|(name, y)| {
            let fit = fit_pce_cancellable(name, xi, germs, y, opts, &cancel)?;
            let mut indices = fit.indices();
            // A varying output (degrees were tried) whose fit kept the constant term alone
            // explains none of its variance: its indices are unknown, not 0 (issue 30).
            if constant_only(&fit) {
                indices.s1.iter_mut().chain(indices.st.iter_mut()).for_each(|x| *x = f64::NAN);
                indices.s2.iter_mut().for_each(|p| p.2 = f64::NAN);
            }
            Ok(PceOutput { fit, indices })
        })
        .collect()
}

/// Whether a fit of a varying output kept only the constant term (its indices are then NaN).
pub fn constant_only(fit: &PceFit) -> bool {
    fit.terms.len() == 1 && !fit.tried.is_empty()
}

/// A warning when the fit should not be trusted.
pub fn warning(output: &str, p: &PceOutput) -> Option<String> {
    if constant_only(&p.fit) {
        return Some(format!(
            "output `{output}`: the PCE kept only the constant term on {} points: it explains none of the output's variance, so its indices are NaN (not 0: the factors' influence is unknown, not absent); use more points, or the Saltelli estimates",
            p.fit.n_used
        ));
    }
    (p.fit.loo_error > WARN_LOO).then(|| {
        format!(
            "output `{output}`: the PCE's leave-one-out error is {:.2e} (above {WARN_LOO:.0e}): the expansion (degree {}, {} terms) misses a share of the variance and its indices can be biased; non-smooth outputs (kinks, jumps, regime switches) converge slowly, check against the Saltelli estimates",
            p.fit.loo_error,
            p.fit.degree,
            p.fit.terms.len()
        )
    })
}

/// The `indices.parquet` rows of one output (`method = "pce"`, no interval).
pub fn index_rows(output: &str, p: &PceOutput, factors: &[String]) -> Vec<IndexRow> {
    let row = |index: &'static str, i: usize, j: Option<usize>, value: f64| IndexRow {
        output: output.to_string(),
        method: "pce",
        index,
        factor: factors[i].clone(),
        factor2: j.map(|j| factors[j].clone()),
        value,
        conf: f64::NAN,
        conf_low: f64::NAN,
        conf_high: f64::NAN,
        n_used: p.fit.n_used as u64,
        // A fit that misses a share of the variance (the warning's LOO error) or keeps only
        // the constant term does not rank the factors.
        trusted: !(p.fit.loo_error > WARN_LOO) && !constant_only(&p.fit),
    };
    let mut v = Vec::new();
    for i in 0..factors.len() {
        v.push(row("S1", i, None, p.indices.s1[i]));
    }
    for i in 0..factors.len() {
        v.push(row("ST", i, None, p.indices.st[i]));
    }
    for &(i, j, s) in &p.indices.s2 {
        v.push(row("S2", i, Some(j), s));
    }
    v
}

/// Write `pce.parquet` (output, degree, q_norm, candidates, terms, loo_error, n_used, n, mean,
/// variance) and `pce_terms.parquet` (output, term, alpha as "a1,a2,…", degree, coef).
pub fn write_fits(dir: &Path, fits: &[(String, PceOutput)], factors: &[String], spec_toml: &str, spec_sha256: &str, options_json: &str) -> Result<Vec<std::path::PathBuf>, DatasetError> {
    let u = |f: &dyn Fn(&PceOutput) -> u64| -> ArrayRef { Arc::new(UInt64Array::from_iter_values(fits.iter().map(|(_, p)| f(p)))) };
    let x = |f: &dyn Fn(&PceOutput) -> f64| -> ArrayRef { Arc::new(Float64Array::from_iter_values(fits.iter().map(|(_, p)| f(p)))) };
    let schema = Arc::new(Schema::new(vec![
        Field::new("output", DataType::Utf8, false),
        Field::new("degree", DataType::UInt64, false),
        Field::new("q_norm", DataType::Float64, false),
        Field::new("candidates", DataType::UInt64, false),
        Field::new("terms", DataType::UInt64, false),
        Field::new("loo_error", DataType::Float64, false),
        Field::new("n_used", DataType::UInt64, false),
        Field::new("n", DataType::UInt64, false),
        Field::new("mean", DataType::Float64, false),
        Field::new("variance", DataType::Float64, false),
    ]));
    let arrays: Vec<ArrayRef> = vec![
        Arc::new(StringArray::from_iter_values(fits.iter().map(|(o, _)| o.as_str()))),
        u(&|p| p.fit.degree as u64),
        x(&|p| p.fit.q_norm),
        u(&|p| p.fit.candidates as u64),
        u(&|p| p.fit.terms.len() as u64),
        x(&|p| p.fit.loo_error),
        u(&|p| p.fit.n_used as u64),
        u(&|p| p.fit.n as u64),
        x(&|p| p.indices.mean),
        x(&|p| p.indices.variance),
    ];
    let batch = RecordBatch::try_new(schema.clone(), arrays).expect("pce batch matches its schema");
    let mut kv = metadata(spec_toml, spec_sha256, options_json, "pce");
    kv.push(parquet::file::metadata::KeyValue::new("hydrosweep.pce_factors".to_string(), factors.join(",")));
    let fit_path = dir.join("pce.parquet");
    write_parquet_atomic(&fit_path, schema, &[batch], kv.clone())?;

    let mut out = Vec::new();
    let mut term = Vec::new();
    let mut alpha = Vec::new();
    let mut degree = Vec::new();
    let mut coef = Vec::new();
    for (o, p) in fits {
        for (k, t) in p.fit.terms.iter().enumerate() {
            out.push(o.as_str());
            term.push(k as u64);
            alpha.push(t.alpha.iter().map(|a| a.to_string()).collect::<Vec<_>>().join(","));
            degree.push(t.alpha.iter().sum::<u32>() as u64);
            coef.push(t.coef);
        }
    }
    let schema = Arc::new(Schema::new(vec![
        Field::new("output", DataType::Utf8, false),
        Field::new("term", DataType::UInt64, false),
        Field::new("alpha", DataType::Utf8, false),
        Field::new("degree", DataType::UInt64, false),
        Field::new("coef", DataType::Float64, false),
    ]));
    let arrays: Vec<ArrayRef> = vec![
        Arc::new(StringArray::from_iter_values(out)),
        Arc::new(UInt64Array::from_iter_values(term)),
        Arc::new(StringArray::from_iter_values(alpha)),
        Arc::new(UInt64Array::from_iter_values(degree)),
        Arc::new(Float64Array::from_iter_values(coef)),
    ];
    let batch = RecordBatch::try_new(schema.clone(), arrays).expect("pce terms batch matches its schema");
    let terms_path = dir.join("pce_terms.parquet");
    write_parquet_atomic(&terms_path, schema, &[batch], kv)?;
    Ok(vec![fit_path, terms_path])
}
