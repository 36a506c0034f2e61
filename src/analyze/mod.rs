//! # Analysis of a sensitivity dataset (`hydrosweep analyze DIR`)
//!
//! Above [`crate::dataset`] and [`crate::study`]: rebuilds the plan from the dataset's
//! manifest (as `status` does), reads the runs parts ([`load`]), estimates the indices of
//! every output column in parallel ([`estimate`], the math is [`crate::sensitivity`]), and
//! writes `DIR/sensitivity/indices.parquet` and `convergence.parquet` ([`table`]) with the
//! dataset's provenance metadata, atomically.
//!
//! - **Outputs.** By default every measured and linear column of the cylinder model
//!   ([`CYLINDER_OUTPUTS`]), or `y` for the test functions; `Options::outputs` names any
//!   float64 column instead.
//! - **Failed runs.** A row whose `status` is not `ok` counts as NaN in every output; a
//!   base point (trajectory, local factor) with a NaN row is dropped for that output only;
//!   `n_used` is reported per output, with a warning when more than 1 % is dropped.
//! - **An output with nothing left** is reported in [`Report::failed`] and left out of the
//!   files; the others are still analysed and written. [`Report::check`] turns that into an
//!   error (exit 1) when the output was named explicitly (`--outputs`); among the default
//!   outputs it stays a warning (a strongly damped study may have no `zeta_sim` anywhere).
//!   When no output at all can be analysed nothing is written and the call fails.
//! - **Local** studies also get, for `k_hyd`, `f_n_lin`, `f_d_lin` and `zeta_lin`, the exact
//!   elasticity from the closed form of the linear hold ([`exact`]), index `derivative`.
//! - **Convergence** (Sobol'): the indices on the prefixes N/8, N/4, N/2, N.
//! - **Bootstrap** seed: `Options::seed`, else the design's own seed (0 for local designs);
//!   results are identical for a seed whatever the number of threads.

pub mod distribution;
pub mod estimate;
pub mod exact;
pub mod load;
pub mod pce;
pub mod table;

pub use estimate::{ConvergenceRow, DesignRef, IndexRow, OutputIndices};

use crate::dataset::{DatasetError, MANIFEST};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The default outputs of a cylinder study: the linear and measured columns (not the inputs
/// or the derived geometry).
pub const CYLINDER_OUTPUTS: &[&str] = &[
    "k_hyd", "f_n_lin", "f_d_lin", "zeta_lin", "eig1_re", "eig1_im", "eig2_re", "eig2_im", "eig3_re", "eig3_im",
    "x_stop", "f_sim", "zeta_sim", "x_amplitude", "x_center", "position_error", "t_settle", "v_max",
    "p_lower_max", "p_lower_min", "p_upper_max", "p_upper_min", "resonance_margin",
];

/// Share of dropped base points above which a warning is given.
pub const WARN_DROPPED: f64 = 0.01;

/// The sub-directory of a dataset the analysis writes to.
pub const SENSITIVITY_DIR: &str = "sensitivity";

/// Analysis options.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Options {
    /// Bootstrap resamples (below 2: no intervals, NaN).
    pub resamples: usize,
    /// Confidence level in (0, 1).
    pub conf_level: f64,
    /// Bootstrap seed; `None` takes the design's seed.
    pub seed: Option<u64>,
    /// The outputs to analyse; `None` for the model's defaults.
    pub outputs: Option<Vec<String>>,
    /// Whether to compute the convergence table (Sobol').
    pub convergence: bool,
    /// Bytes the bootstrap may hold at once (`--memory-budget`); `None` for
    /// [`crate::runner::limits::DEFAULT_MEMORY_BUDGET`]. Not part of the results' provenance.
    #[serde(skip)]
    pub memory_budget: Option<u64>,
    /// Also fit a polynomial chaos expansion (`--pce`; always on for a `method = "pce"` dataset).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub pce: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options { resamples: 1000, conf_level: 0.95, seed: None, outputs: None, convergence: true, memory_budget: None, pce: false }
    }
}

/// What can go wrong in an analysis beyond reading files.
#[derive(Debug, thiserror::Error)]
pub enum AnalyzeError {
    /// The dataset's spec has no `[sensitivity]` design.
    #[error("{dir}: not a sensitivity dataset (its spec has no [sensitivity] table); `analyze` needs a Sobol', Morris or local study")]
    NotSensitivity {
        /// The dataset.
        dir: PathBuf,
    },
    /// Runs are missing.
    #[error(
        "{dir}: incomplete: {missing} of {planned} planned runs are missing (run_id {ids}); run `hydrosweep status {dir}` \
         and finish it with `hydrosweep run SPEC --out {dir} --resume`"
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
    /// An unknown or non-numeric output was requested.
    #[error("{0}")]
    BadOutput(String),
    /// An option out of range.
    #[error("{name}: {reason}")]
    BadOption {
        /// The option.
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// `--pce` on a dataset whose points are not a sample of the factors.
    #[error("{dir}: --pce: {reason}")]
    PceNotApplicable {
        /// The dataset.
        dir: PathBuf,
        /// Why.
        reason: String,
    },
    /// Outputs named explicitly could not be analysed (the others were written).
    #[error("{}", .0.iter().map(|(_, m)| m.as_str()).collect::<Vec<_>>().join("; "))]
    OutputsFailed(Vec<(String, String)>),
    /// A dataset file could not be read or written.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// The dataset's spec (from its manifest) does not build a plan.
    #[error(transparent)]
    Spec(#[from] crate::study::SpecError),
    /// Ctrl-C or SIGTERM: stopped before anything was written.
    #[error("interrupted: the analysis of {dir} stopped before writing anything; nothing under {dir}/sensitivity was changed")]
    Interrupted {
        /// The dataset.
        dir: PathBuf,
    },
}

impl AnalyzeError {
    /// 2 for bad input, 3 for an incomplete dataset, 1 when the data leave nothing to estimate.
    pub fn exit_code(&self) -> i32 {
        match self {
            AnalyzeError::NotSensitivity { .. } | AnalyzeError::BadOutput(_) | AnalyzeError::BadOption { .. } | AnalyzeError::PceNotApplicable { .. } => 2,
            AnalyzeError::Incomplete { .. } => 3,
            AnalyzeError::OutputsFailed(_) | AnalyzeError::Dataset(_) => 1,
            AnalyzeError::Spec(_) => 2,
            AnalyzeError::Interrupted { .. } => 130,
        }
    }
}

/// Base points per Sobol' replicate below which `analyze` warns that the intervals rest on too
/// few points (issue 30; the measured coverage of docs/SENSITIVITY.md is at 32 and more).
pub const MIN_POINTS_PER_REPLICATE: u64 = 32;

/// The result of [`analyze`].
#[derive(Debug, Clone)]
pub struct Report {
    /// The dataset directory.
    pub dataset: PathBuf,
    /// The spec's name.
    pub spec_name: String,
    /// `cylinder`, `ishigami` or `sobol_g`.
    pub model: String,
    /// `sobol`, `morris`, `local` or `pce`.
    pub method: &'static str,
    /// Sobol': independently scrambled replicates R of the design (intervals from their
    /// spread when R ≥ 2, else the bootstrap); 0 for other methods.
    pub replicates: u64,
    /// Rows analysed.
    pub runs: u64,
    /// Rows whose status is not `ok`.
    pub failed_runs: u64,
    /// Factor names, in design order (with Sobol' groups: the group names).
    pub factors: Vec<String>,
    /// Whether `factors` are Sobol' factor groups.
    pub grouped: bool,
    /// The options used (`seed` resolved).
    pub options: Options,
    /// Estimates per output, in output order.
    pub outputs: Vec<(String, OutputIndices)>,
    /// Outputs that could not be analysed: (output, why).
    pub failed: Vec<(String, String)>,
    /// Warnings (dropped shares over 1 %, skipped outputs).
    pub warnings: Vec<String>,
    /// Whether the outputs were named explicitly.
    pub explicit_outputs: bool,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Outputs of an earlier `indices.parquet` (same dataset, same options) kept in the
    /// files beside the ones analysed now.
    pub kept: Vec<String>,
    /// The distribution of every output (and every `[criteria]` column) over the sample points.
    pub distribution: Vec<distribution::DistRow>,
    /// Sample points the distribution is over, and which rows they are.
    pub distribution_sample: Option<(u64, &'static str)>,
    /// What the distribution's intervals are (replicate t or independent-draw).
    pub distribution_intervals: Option<String>,
    /// Why there is no distribution (Morris, local), if so.
    pub distribution_note: Option<String>,
    /// The PCE fits, per output.
    pub pce: Vec<(String, pce::PceOutput)>,
    /// The dataset's accuracy audit: runs audited and the worst ratio to bound (`None`: none).
    pub audit: Option<(usize, f64)>,
    /// Outputs whose Saltelli indices are not to be relied on, with why (issue 30: the dropped
    /// base points depend on the factors): their `indices.parquet` rows carry `trusted = false`.
    pub untrusted: Vec<(String, String)>,
}

impl Report {
    /// Err when an explicitly named output could not be analysed (exit 1).
    pub fn check(&self) -> Result<(), AnalyzeError> {
        if self.explicit_outputs && !self.failed.is_empty() {
            return Err(AnalyzeError::OutputsFailed(self.failed.clone()));
        }
        Ok(())
    }

    /// The rows of one Saltelli/Morris/local output, `trusted` as [`Report::untrusted`] says.
    fn sobol_rows(&self, o: &str, r: &OutputIndices) -> Vec<IndexRow> {
        let trusted = !self.untrusted.iter().any(|(u, _)| u == o);
        let mut rows = estimate::index_rows(o, r, &self.factors);
        rows.iter_mut().for_each(|x| x.trusted = trusted);
        rows
    }

    /// The long-format rows of every analysed output.
    pub fn index_rows(&self) -> Vec<IndexRow> {
        let mut rows: Vec<IndexRow> = self.outputs.iter().flat_map(|(o, r)| self.sobol_rows(o, r)).collect();
        rows.extend(self.pce.iter().flat_map(|(o, p)| pce::index_rows(o, p, &self.factors)));
        rows
    }

    /// The report as JSON: the header, the indices in long format, failures and warnings.
    pub fn json(&self) -> String {
        let outputs: Vec<serde_json::Value> = self
            .outputs
            .iter()
            .map(|(o, r)| {
                let (used, n, unit) = r.usage();
                serde_json::json!({
                    "output": o, "n": n, "n_used": used, "counts": unit, "constant": r.constant(),
                    "indices": self.sobol_rows(o, r),
                })
            })
            .collect();
        let doc = serde_json::json!({
            "dataset": self.dataset, "spec_name": self.spec_name, "model": self.model,
            "method": self.method, "replicates": self.replicates, "runs": self.runs, "failed_runs": self.failed_runs,
            "factors": self.factors, "grouped": self.grouped, "options": self.options, "outputs": outputs,
            "failed": self.failed.iter().map(|(o, m)| serde_json::json!({"output": o, "error": m})).collect::<Vec<_>>(),
            "warnings": self.warnings, "files": self.files, "kept_outputs": self.kept,
            "audit": self.audit.map(|(n, w)| serde_json::json!({"runs": n, "worst_ratio": if w.is_finite() { serde_json::json!(w) } else { serde_json::Value::Null }})),
        });
        let mut doc = doc;
        doc["distribution"] = serde_json::json!({
            "sample_points": self.distribution_sample.map(|s| s.0),
            "rows": self.distribution_sample.map(|s| s.1),
            "intervals": self.distribution_intervals,
            "note": self.distribution_note,
            "statistics": self.distribution,
        });
        if !self.pce.is_empty() {
            doc["pce"] = self
                .pce
                .iter()
                .map(|(o, p)| {
                    serde_json::json!({
                        "output": o, "degree": p.fit.degree, "q_norm": p.fit.q_norm, "candidates": p.fit.candidates,
                        "terms": p.fit.terms.len(), "loo_error": p.fit.loo_error, "degrees_tried": p.fit.tried,
                        "n_used": p.fit.n_used, "n": p.fit.n, "germs": p.fit.germs, "mean": p.indices.mean, "variance": p.indices.variance,
                        "indices": pce::index_rows(o, p, &self.factors),
                    })
                })
                .collect();
        }
        serde_json::to_string_pretty(&doc).expect("JSON of plain values") + "\n"
    }

    /// A readable table per output, factors ranked by ST (Sobol'), μ* (Morris) or
    /// |elasticity| (local).
    pub fn text(&self) -> String {
        let mut s = String::new();
        let o = &self.options;
        let _ = writeln!(
            s,
            "dataset: {} (spec {}, model {}, {} study of {} {}, {} runs, {} failed)",
            self.dataset.display(),
            self.spec_name,
            self.model,
            self.method,
            self.factors.len(),
            if self.grouped { "factor groups" } else { "factors" },
            self.runs,
            self.failed_runs
        );
        if self.model == "cylinder" {
            let _ = writeln!(s, "{}", crate::dataset::audit::audit_line(self.audit).0);
        }
        if self.method == "sobol" && self.replicates >= 2 {
            let _ = writeln!(
                s,
                "intervals: {}% over {} independently scrambled replicates (Student t with {} degrees of freedom; [lo, hi] = value ± conf)",
                o.conf_level * 100.0,
                self.replicates,
                self.replicates - 1
            );
        } else if self.method != "local" && self.method != "pce" {
            let _ = writeln!(
                s,
                "bootstrap: {} resamples, {}% intervals (± is the normal half-width, [lo, hi] the percentile bounds), seed {}",
                o.resamples,
                o.conf_level * 100.0,
                o.seed.unwrap_or(0)
            );
        }
        let w = self.factors.iter().map(|f| f.len()).max().unwrap_or(6).max(6);
        for (name, r) in &self.outputs {
            let (used, n, unit) = r.usage();
            let _ = writeln!(s);
            if r.constant() {
                // Nothing varies, so there is nothing to rank: the zeros in indices.parquet mean
                // "no variance", not "no influence" (listed in its hydrosweep.constant_outputs).
                let _ = writeln!(s, "== {name}: constant over the {used} of {n} {unit} used: no variance to apportion, not ranked");
                continue;
            }
            let _ = writeln!(s, "== {name}: {used} of {n} {unit} used");
            if let Some((_, why)) = self.untrusted.iter().find(|(u, _)| u == name) {
                let _ = writeln!(s, "   NOT TRUSTED (trusted = false in indices.parquet): {why}; the indices describe only where the output exists");
            }
            match r {
                OutputIndices::Sobol { indices, .. } => {
                    let mut order: Vec<usize> = (0..self.factors.len()).collect();
                    order.sort_by(|&a, &b| indices.st[b].value.total_cmp(&indices.st[a].value));
                    let _ = writeln!(s, "{:<w$}  {:>34}  {:>34}", "factor", "S1 ± conf [lo, hi]", "ST ± conf [lo, hi]");
                    for i in order {
                        let _ = writeln!(s, "{:<w$}  {:>34}  {:>34}", self.factors[i], est(&indices.s1[i]), est(&indices.st[i]));
                    }
                    if !indices.s2.is_empty() {
                        let mut pairs: Vec<_> = indices.s2.iter().collect();
                        pairs.sort_by(|a, b| b.estimate.value.abs().total_cmp(&a.estimate.value.abs()));
                        let _ = writeln!(s, "S2, largest first:");
                        for p in pairs.iter().take(5) {
                            let pair = format!("{} × {}", self.factors[p.i], self.factors[p.j]);
                            let _ = writeln!(s, "  {:<width$}  {:>34}", pair, est(&p.estimate), width = 2 * w + 3);
                        }
                    }
                }
                OutputIndices::Morris { indices } => {
                    let mut order: Vec<usize> = (0..self.factors.len()).collect();
                    order.sort_by(|&a, &b| indices.mu_star[b].value.total_cmp(&indices.mu_star[a].value));
                    let _ = writeln!(s, "{:<w$}  {:>32}  {:>12}  {:>12}", "factor", "mu_star ± conf [lo, hi]", "mu", "sigma");
                    for i in order {
                        let _ = writeln!(
                            s,
                            "{:<w$}  {:>32}  {:>12}  {:>12}",
                            self.factors[i],
                            est(&indices.mu_star[i]),
                            num(indices.mu[i]),
                            num(indices.sigma[i])
                        );
                    }
                }
                OutputIndices::Local { indices, exact } => {
                    let _ = writeln!(s, "y0 = {}", num(indices.y0));
                    let mut order: Vec<usize> = (0..self.factors.len()).collect();
                    order.sort_by(|&a, &b| indices.elasticity[b].abs().total_cmp(&indices.elasticity[a].abs()));
                    let _ = writeln!(s, "{:<w$}  {:>12}  {:>12}  {:>12}", "factor", "elasticity", "exact", "dy/dθ");
                    for i in order {
                        let ex = exact.as_ref().map(|e| num(e[i])).unwrap_or_else(|| "-".into());
                        let _ = writeln!(
                            s,
                            "{:<w$}  {:>12}  {:>12}  {:>12}",
                            self.factors[i],
                            num(indices.elasticity[i]),
                            ex,
                            num(indices.derivative[i])
                        );
                    }
                }
            }
        }
        if !self.pce.is_empty() {
            let _ = writeln!(s);
            let _ = writeln!(s, "polynomial chaos expansion (sparse, corrected leave-one-out error; indices without intervals):");
            for (name, p) in &self.pce {
                let f = &p.fit;
                let _ = writeln!(
                    s,
                    "== {name} (pce): degree {}, {} of {} terms, LOO error {:.2e}, {} of {} points",
                    f.degree,
                    f.terms.len(),
                    f.candidates,
                    f.loo_error,
                    f.n_used,
                    f.n
                );
                if pce::constant_only(f) || f.loo_error > crate::sensitivity::pce::WARN_LOO {
                    let _ = writeln!(
                        s,
                        "   NOT TRUSTED (trusted = false in indices.parquet): {}; use the Saltelli estimates (method = \"sobol\")",
                        if pce::constant_only(f) { "the fit kept only the constant term".to_string() } else { format!("its LOO error {:.2e} is above {:.0e}", f.loo_error, crate::sensitivity::pce::WARN_LOO) }
                    );
                }
                let mut order: Vec<usize> = (0..self.factors.len()).collect();
                order.sort_by(|&a, &b| p.indices.st[b].total_cmp(&p.indices.st[a]));
                let _ = writeln!(s, "{:<w$}  {:>12}  {:>12}", "factor", "S1", "ST");
                for i in order {
                    let _ = writeln!(s, "{:<w$}  {:>12}  {:>12}", self.factors[i], num(p.indices.s1[i]), num(p.indices.st[i]));
                }
            }
        }
        distribution::write_text(&mut s, self);
        for (o, m) in &self.failed {
            let _ = writeln!(s, "\n== {o}: not analysed: {m}");
        }
        if !self.files.is_empty() {
            let _ = writeln!(s);
            for f in &self.files {
                let _ = writeln!(s, "wrote {}", f.display());
            }
            if !self.kept.is_empty() {
                let _ = writeln!(s, "kept the earlier indices of {} (same dataset and options)", self.kept.join(", "));
            }
        }
        s
    }
}

fn num(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x == 0.0 {
        "0".into()
    } else if x.abs() >= 1e-3 && x.abs() < 1e5 {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

fn est(e: &crate::sensitivity::Estimate) -> String {
    if e.conf.is_nan() {
        num(e.value)
    } else {
        format!("{} ± {} [{}, {}]", num(e.value), num(e.conf), num(e.lo), num(e.hi))
    }
}

fn check_options(opts: &Options) -> Result<(), AnalyzeError> {
    if !(opts.conf_level > 0.0 && opts.conf_level < 1.0) {
        return Err(AnalyzeError::BadOption { name: "conf", reason: format!("{} is outside the allowed range (0, 1)", opts.conf_level) });
    }
    Ok(())
}

/// Which columns to analyse: the explicit list (checked against the float64 columns of the
/// runs table) or the model's defaults present in it.
fn choose_outputs(opts: &Options, schema: &[(String, arrow::datatypes::DataType)], model: &str) -> Result<Vec<String>, AnalyzeError> {
    use arrow::datatypes::DataType;
    let numeric: Vec<&str> = schema
        .iter()
        .filter(|(n, t)| *t == DataType::Float64 && !n.starts_with("sa_"))
        .map(|(n, _)| n.as_str())
        .collect();
    match &opts.outputs {
        Some(list) => {
            if list.is_empty() {
                return Err(AnalyzeError::BadOutput("no output named".into()));
            }
            for o in list {
                if !numeric.contains(&o.as_str()) {
                    let kind = schema.iter().find(|(n, _)| n == o).map(|(_, t)| format!(" is {t}, not a numeric (float64) column"));
                    let hint = numeric
                        .iter()
                        .map(|c| (strsim::jaro_winkler(o, c), *c))
                        .max_by(|a, b| a.0.total_cmp(&b.0))
                        .filter(|(s, _)| *s > 0.8)
                        .map(|(_, c)| format!("; did you mean `{c}`?"))
                        .unwrap_or_default();
                    return Err(AnalyzeError::BadOutput(format!(
                        "`{o}`{}{hint} (numeric columns: {})",
                        kind.unwrap_or_else(|| " is not a column of the runs table".into()),
                        numeric.join(", ")
                    )));
                }
            }
            let mut seen = Vec::new();
            for o in list {
                if !seen.contains(o) {
                    seen.push(o.clone());
                }
            }
            Ok(seen)
        }
        None if model == "cylinder" => {
            Ok(CYLINDER_OUTPUTS.iter().filter(|c| numeric.contains(c)).map(|c| c.to_string()).collect())
        }
        None => Ok(vec!["y".to_string()]),
    }
}

/// Analyse the sensitivity dataset in `dir` and write `dir/sensitivity/*.parquet`.
pub fn analyze(dir: &Path, opts: &Options) -> Result<Report, AnalyzeError> {
    use crate::study::sensitivity::SaDesign;
    use crate::study::spec::ModelKind;
    use crate::study::Design as _;
    check_options(opts)?;
    // The manifest's seal, its spec parsed, its plan rebuilt and compared (`crate::stored`).
    let (m, mut spec) = crate::stored::read(dir)?;
    let legacy = legacy_single_scramble(&mut spec, &m.plan_sha256);
    let plan = crate::stored::plan_of(dir, spec)?;
    crate::stored::check_plan(dir, &m, &plan)?;
    let sens = plan.sensitivity().ok_or_else(|| AnalyzeError::NotSensitivity { dir: dir.to_path_buf() })?;
    let factors = sens.index_names();
    // The Saltelli, Morris and local estimators; a PCE dataset has only the expansion.
    let design = match sens.design() {
        SaDesign::Sobol(d) => Some(DesignRef::Sobol(d)),
        SaDesign::Morris(d) => Some(DesignRef::Morris(d)),
        SaDesign::Local(d) => Some(DesignRef::Local(d)),
        SaDesign::Pce(_) => None,
    };
    let want_pce = opts.pce || design.is_none();
    if want_pce && sens.index_names() != sens.factor_names() {
        return Err(AnalyzeError::PceNotApplicable {
            dir: dir.to_path_buf(),
            reason: "the design has factor groups; the PCE gives indices per factor, not per group: analyze without --pce, or without groups".to_string(),
        });
    }
    let xi = if want_pce {
        Some(pce::coordinates(sens).map_err(|reason| AnalyzeError::PceNotApplicable { dir: dir.to_path_buf(), reason })?)
    } else {
        None
    };
    let model = match &plan.spec().model {
        ModelKind::Cylinder => "cylinder",
        ModelKind::Ishigami { .. } => "ishigami",
        ModelKind::SobolG { .. } => "sobol_g",
    };
    let parts = load::part_files(dir)?;
    let planned = sens.total();
    let first = parts.first().ok_or_else(|| AnalyzeError::Incomplete {
        dir: dir.to_path_buf(),
        missing: planned,
        planned,
        ids: format!("0..={} (no part file)", planned.saturating_sub(1)),
    })?;
    let schema = load::schema_columns(first)?;
    let names = choose_outputs(opts, &schema, model)?;
    if let Some(d) = design {
        check_bootstrap_memory(d, factors.len(), names.len(), opts)?;
    }
    let interrupted = || crate::runner::interrupt::requested().then(|| AnalyzeError::Interrupted { dir: dir.to_path_buf() });
    // The distribution also covers every [criteria] column of the runs table.
    let criteria = plan.spec().criteria.clone();
    let mut dist_names = names.clone();
    for c in &criteria {
        let numeric = schema.iter().any(|(n, t)| n == &c.column && *t == arrow::datatypes::DataType::Float64);
        if numeric && !dist_names.contains(&c.column) {
            dist_names.push(c.column.clone());
        }
    }
    let runs = load::read_runs(dir, &dist_names)?;
    load::check_complete(dir, &runs, planned)?;
    check_provenance(dir, &runs, sens, &factors)?;

    let mut options = opts.clone();
    options.pce = want_pce;
    options.seed = Some(opts.seed.unwrap_or(match sens.design() {
        SaDesign::Sobol(d) => d.seed(),
        SaDesign::Morris(d) => d.seed(),
        SaDesign::Local(_) => 0,
        SaDesign::Pce(p) => p.seed(),
    }));
    let base = match (design, model) {
        (Some(DesignRef::Local(_)), "cylinder") => plan.case(0).ok(),
        _ => None,
    };
    let exact = |output: &str, factor: &str| base.as_ref().and_then(|c| exact::exact_elasticity(c, output, factor));
    let outputs: Vec<(String, Vec<f64>)> =
        names.iter().map(|n| (n.clone(), runs.output(n).expect("read above"))).collect();
    if let Some(e) = interrupted() {
        return Err(e);
    }
    let results = match design {
        Some(design) => estimate::estimate_all(design, &factors, &outputs, &options, &exact),
        None => Vec::new(),
    };
    // Ctrl-C or SIGTERM during the estimation (each output checks before it starts): no file.
    if let Some(e) = interrupted() {
        return Err(e);
    }

    let mut report = Report {
        dataset: dir.to_path_buf(),
        spec_name: m.spec_name.clone(),
        model: model.to_string(),
        method: design.map_or("pce", |d| d.method()),
        replicates: match design {
            Some(DesignRef::Sobol(d)) => d.replicates(),
            _ => 0,
        },
        runs: runs.len() as u64,
        failed_runs: runs.ok.iter().filter(|ok| !**ok).count() as u64,
        factors: factors.clone(),
        grouped: matches!(design, Some(DesignRef::Sobol(d)) if d.groups().is_some()),
        options,
        outputs: Vec::new(),
        failed: Vec::new(),
        warnings: Vec::new(),
        explicit_outputs: opts.outputs.is_some(),
        files: Vec::new(),
        kept: Vec::new(),
        distribution: Vec::new(),
        distribution_sample: None,
        distribution_intervals: None,
        distribution_note: None,
        pce: Vec::new(),
        audit: crate::dataset::audit::read_worst(dir)?,
        untrusted: Vec::new(),
    };
    if let Some(w) = crate::dataset::audit::audit_line(report.audit).1 {
        report.warnings.push(w);
    }
    if legacy {
        report.warnings.push(
            "this Sobol' dataset was written before replicates existed: one scrambled sequence (replicates = 1), so its \
             intervals are SALib's bootstrap, which treats the quasi-random points as independent and overstates the error \
             (often several times); rerun with the current spec (replicates = 8 by default) for intervals that mean their level"
                .to_string(),
        );
    }
    // Too few base points per replicate, or one replicate asked for (issue 30, item 3;
    // docs/SENSITIVITY.md): intervals that are valid in form but rest on too little.
    if let Some(DesignRef::Sobol(d)) = design {
        let (n, r) = (d.n(), d.replicates());
        if r >= 2 && n / r < MIN_POINTS_PER_REPLICATE {
            report.warnings.push(format!(
                "n = {n} base points over {r} replicates is {} per replicate, below {MIN_POINTS_PER_REPLICATE}: each replicate's estimate rests on \
                 a handful of points and the Student t has {} degree(s) of freedom, so the intervals are wide and their coverage \
                 was not measured at this size; use n ≥ {} (n is doubled by `run --resume` with the larger n, nothing recomputed)",
                n / r,
                r - 1,
                MIN_POINTS_PER_REPLICATE * r
            ));
        }
        if r == 1 && !legacy {
            report.warnings.push(
                "replicates = 1: the intervals are SALib's bootstrap, which treats the quasi-random points as independent and \
                 overstates the error (often several times); replicates ≥ 2 (8 by default) give randomized-QMC intervals of \
                 measured coverage"
                    .to_string(),
            );
        }
    }
    // Outputs with the same dropped share (typically: every output loses the base points of
    // the failed runs) share one warning line.
    let mut dropped: Vec<((usize, usize, &'static str), Vec<String>)> = Vec::new();
    for (name, r) in names.iter().zip(results) {
        match r {
            Ok(r) => {
                let (used, n, unit) = r.usage();
                if (n - used) as f64 / n as f64 > WARN_DROPPED {
                    match dropped.iter_mut().find(|(k, _)| *k == (used, n, unit)) {
                        Some((_, v)) => v.push(name.clone()),
                        None => dropped.push(((used, n, unit), vec![name.clone()])),
                    }
                }
                report.outputs.push((name.clone(), r));
            }
            Err(e) => {
                if !report.explicit_outputs {
                    report.warnings.push(format!("output `{name}` skipped: {e}"));
                }
                report.failed.push((name.clone(), e.to_string()));
            }
        }
    }
    if let Some(xi) = &xi {
        let germs = pce::germs(sens);
        for (name, r) in names.iter().zip(pce::fit_all(xi, &germs, &outputs, &crate::sensitivity::pce::PceOptions::default())) {
            match r {
                Ok(p) => {
                    report.warnings.extend(pce::warning(name, &p));
                    report.pce.push((name.clone(), p));
                }
                // A stop asked for during the fits: nothing is written (exit 130).
                Err(crate::sensitivity::SensitivityError::Cancelled { .. }) => {
                    return Err(AnalyzeError::Interrupted { dir: dir.to_path_buf() });
                }
                Err(e) => {
                    let msg = format!("pce: {e}");
                    if !report.explicit_outputs {
                        report.warnings.push(format!("output `{name}` skipped by the PCE: {e}"));
                    }
                    if !report.failed.iter().any(|(o, _)| o == name) {
                        report.failed.push((name.clone(), msg));
                    }
                }
            }
        }
    }
    if let Some(e) = interrupted() {
        return Err(e);
    }
    for ((used, n, unit), outs) in dropped {
        let which = if outs.len() == 1 { format!("output `{}`", outs[0]) } else { format!("outputs {}", outs.join(", ")) };
        let y = &outputs.iter().find(|(o, _)| *o == outs[0]).expect("an analysed output").1;
        let bias = match design {
            Some(DesignRef::Sobol(d)) => match failure_dependence(d, y, &factors) {
                Some(why) => {
                    // Not ranked with confidence: every row of these outputs is untrusted.
                    for o in &outs {
                        report.untrusted.push((o.clone(), format!("the dropped base points depend on the factors ({why})")));
                    }
                    format!(
                        "; the dropped base points depend on the factors ({why}), so these indices describe only the region where \
                         the output exists and are biased against the full ranges; their rows carry trusted = false"
                    )
                }
                None => "; no dependence of the dropped base points on any factor is detectable (chi-square over fifths of each \
                         range, Bonferroni at 1e-3), but dropping rows biases the indices whenever the failure region depends on the factors"
                    .to_string(),
            },
            _ => "; dropping rows biases the indices whenever the failure region depends on the factors".to_string(),
        };
        report.warnings.push(format!(
            "{which}: {} of {n} {unit} ({:.1} %) dropped for failed or NaN runs; {used} used{bias}",
            n - used,
            (n - used) as f64 / n as f64 * 100.0
        ));
    }
    if report.outputs.is_empty() && report.pce.is_empty() {
        return Err(AnalyzeError::OutputsFailed(report.failed));
    }

    // The distribution over the sample points.
    match distribution::sample_runs(sens) {
        Ok(sample) => {
            let what = if design.is_some() { "the A rows (one per base point)" } else { "every run" };
            report.distribution_sample = Some((sample.len() as u64, what));
            let (rep, nrep) = distribution::sample_replicates(sens, &sample);
            report.distribution_intervals = Some(distribution::interval_kind(nrep));
            let mut short: Vec<((u64, u64), Vec<String>)> = Vec::new();
            for name in &dist_names {
                let y = runs.output(name).expect("read above");
                let limits = distribution::limits_of(&criteria, name);
                match distribution::output_rows(name, &y, &sample, (&rep, nrep), &limits, opts.conf_level) {
                    Ok(rows) => {
                        let used = rows.first().map_or(0, |r| r.n_used);
                        let n = sample.len() as u64;
                        if (n - used) as f64 / n as f64 > WARN_DROPPED {
                            match short.iter_mut().find(|(k, _)| *k == (used, n)) {
                                Some((_, v)) => v.push(name.clone()),
                                None => short.push(((used, n), vec![name.clone()])),
                            }
                        }
                        report.distribution.extend(rows);
                    }
                    Err(e) => report.warnings.push(format!("distribution of `{name}` skipped: {e}")),
                }
            }
            for ((used, n), outs) in short {
                report.warnings.push(format!(
                    "distribution of {}: {} of {n} sample points ({:.1} %) are failed or NaN runs and left out; the statistics are those of the rest, biased if the failures depend on the factors",
                    outs.join(", "),
                    n - used,
                    (n - used) as f64 / n as f64 * 100.0
                ));
            }
        }
        Err(note) => report.distribution_note = Some(note),
    }

    let out = dir.join(SENSITIVITY_DIR);
    crate::dataset::layout::create_real_dir(&out)?;
    let opts_json = serde_json::to_string(&report.options).expect("JSON of plain values");
    let mut rows = report.index_rows();
    let mut conv: Vec<ConvergenceRow> = if report.method == "sobol" && report.options.convergence {
        report.outputs.iter().flat_map(|(o, r)| estimate::convergence_rows(o, r, &report.factors)).collect()
    } else {
        Vec::new()
    };
    let mut constant: Vec<String> = report.outputs.iter().filter(|(_, r)| r.constant()).map(|(o, _)| o.clone()).collect();
    let path = out.join("indices.parquet");
    let conv_path = out.join("convergence.parquet");
    // An earlier analysis of the same dataset with the same options keeps the outputs not
    // analysed now (`--outputs x` adds or refreshes x, it does not drop the others).
    if path.is_file() {
        match table::read_earlier(&path, &conv_path) {
            Ok(e) if e.spec_sha256 == m.spec_sha256 && same_options(&e.options_json, &report.options) => {
                let kept: Vec<String> = {
                    let mut v: Vec<String> = Vec::new();
                    for r in &e.indices {
                        if !names.contains(&r.output) && !v.contains(&r.output) {
                            v.push(r.output.clone());
                        }
                    }
                    v
                };
                if !kept.is_empty() {
                    let mut merged: Vec<IndexRow> = e.indices.into_iter().filter(|r| kept.contains(&r.output)).collect();
                    merged.append(&mut rows);
                    rows = merged;
                    if !conv.is_empty() || report.method == "sobol" && report.options.convergence {
                        let mut mc: Vec<ConvergenceRow> = e.convergence.into_iter().filter(|r| kept.contains(&r.output)).collect();
                        mc.append(&mut conv);
                        conv = mc;
                    }
                    let mut c: Vec<String> = e.constant_outputs.into_iter().filter(|o| kept.contains(o)).collect();
                    c.append(&mut constant);
                    constant = c;
                    report.kept = kept;
                }
            }
            Ok(e) => {
                let outs: std::collections::BTreeSet<&str> = e.indices.iter().map(|r| r.output.as_str()).filter(|o| !names.iter().any(|n| n == o)).collect();
                if !outs.is_empty() {
                    report.warnings.push(format!(
                        "{} held {} other output(s) ({}) from an analysis of {}; replaced, not merged",
                        path.display(),
                        outs.len(),
                        outs.into_iter().collect::<Vec<_>>().join(", "),
                        if e.spec_sha256 != m.spec_sha256 { "another spec (the dataset changed)" } else { "other options (--resamples, --conf, --seed or --no-convergence)" }
                    ));
                }
            }
            Err(err) => report.warnings.push(format!("{}: unreadable ({err}); replaced", path.display())),
        }
    }
    // The last check before any file: a stop asked for during the distribution or the merge.
    if crate::runner::interrupt::requested() {
        return Err(AnalyzeError::Interrupted { dir: dir.to_path_buf() });
    }
    table::write_indices(&path, &rows, &m.spec_toml, &m.spec_sha256, &opts_json, &constant)?;
    report.files.push(path);
    if report.method == "sobol" && report.options.convergence {
        table::write_convergence(&conv_path, &conv, &m.spec_toml, &m.spec_sha256, &opts_json, &constant)?;
        report.files.push(conv_path);
    }
    if report.distribution_sample.is_some() {
        let path = out.join("distribution.parquet");
        distribution::write_distribution(&path, &report.distribution, &m.spec_toml, &m.spec_sha256, &opts_json)?;
        report.files.push(path);
    }
    if !report.pce.is_empty() {
        let files = pce::write_fits(&out, &report.pce, &report.factors, &m.spec_toml, &m.spec_sha256, &opts_json)?;
        report.files.extend(files);
    }
    Ok(report)
}

/// Refuse `--resamples` whose bootstrap values, held at once by the outputs estimated in
/// parallel, would not fit the memory budget (exit 2, with the largest count that fits).
fn check_bootstrap_memory(design: DesignRef<'_>, d: usize, outputs: usize, opts: &Options) -> Result<(), AnalyzeError> {
    use crate::runner::limits;
    let d = d as u64;
    let (per, vectors) = match design {
        DesignRef::Sobol(s) => (2 * d + if s.layout().second_order { d * d.saturating_sub(1) / 2 } else { 0 }, 3),
        DesignRef::Morris(_) => (d, 1),
        DesignRef::Local(_) => return Ok(()),
    };
    let parallel = (rayon::current_num_threads().min(outputs.max(1))) as u64;
    let budget = opts.memory_budget.unwrap_or(limits::DEFAULT_MEMORY_BUDGET);
    let need = limits::bootstrap_bytes(opts.resamples as u64, per, vectors, parallel);
    if need > budget {
        let max = budget / limits::bootstrap_bytes(1, per, vectors, parallel).max(1);
        return Err(AnalyzeError::BadOption {
            name: "--resamples",
            reason: format!(
                "{} resamples of {d} factors, {parallel} output(s) at once, need about {} of memory, more than the budget of {} (--memory-budget); allowed: --resamples in [0, {max}], or a larger --memory-budget",
                opts.resamples,
                limits::show_bytes(need),
                limits::show_bytes(budget)
            ),
        });
    }
    Ok(())
}

/// Whether an earlier file's options JSON are `opts` (the outputs aside).
fn same_options(earlier_json: &str, opts: &Options) -> bool {
    let Ok(mut a) = serde_json::from_str::<serde_json::Value>(earlier_json) else { return false };
    let mut b = serde_json::to_value(opts).expect("JSON of plain values");
    for v in [&mut a, &mut b] {
        if let Some(o) = v.as_object_mut() {
            o.remove("outputs");
        }
    }
    a == b
}

/// Bins per factor of the failure-dependence test (`failure_dependence`, docs/SENSITIVITY.md).
pub const FAILURE_BINS: usize = 5;

/// The family-wise false-alarm level of the failure-dependence test, Bonferroni-split over the
/// factors (`failure_dependence`).
pub const FAILURE_ALPHA: f64 = 1e-3;

/// Whether the base points an output loses (any row non-finite) depend on the factors (issue
/// 30, item 2): for each factor, the base points' unit coordinate (A row) in [`FAILURE_BINS`]
/// equal bins, and a chi-square test of homogeneity of the failure rate over the bins (4
/// degrees of freedom; p = e^(−χ²/2)(1 + χ²/2)), Bonferroni over the factors at a family-wise
/// [`FAILURE_ALPHA`]. It sees non-monotone shapes (failures at both ends of a range, none in the
/// middle), which the mean coordinate it replaces did not. `Some` names each dependent factor
/// with its failure rate per bin.
fn failure_dependence(design: &crate::sensitivity::SobolDesign, y: &[f64], factors: &[String]) -> Option<String> {
    let step = design.layout().step();
    let n = y.len() / step;
    let failed: Vec<bool> = (0..n).map(|j| y[j * step..(j + 1) * step].iter().any(|v| !v.is_finite())).collect();
    let k = failed.iter().filter(|&&f| f).count();
    if k == 0 || k == n {
        return None;
    }
    let d = factors.len();
    let mut total = vec![[0usize; FAILURE_BINS]; d];
    let mut dropped = vec![[0usize; FAILURE_BINS]; d];
    for (j, &f) in failed.iter().enumerate() {
        let (a, _) = design.base_point(j as u64);
        for i in 0..d {
            let b = ((a[i] * FAILURE_BINS as f64) as usize).min(FAILURE_BINS - 1);
            total[i][b] += 1;
            if f {
                dropped[i][b] += 1;
            }
        }
    }
    let p = k as f64 / n as f64;
    let hits: Vec<String> = (0..d)
        .filter_map(|i| {
            let chi2: f64 = (0..FAILURE_BINS)
                .filter(|&b| total[i][b] > 0)
                .map(|b| {
                    let e = total[i][b] as f64 * p;
                    let dev = dropped[i][b] as f64 - e;
                    dev * dev / (e * (1.0 - p))
                })
                .sum();
            let p_value = (-chi2 / 2.0).exp() * (1.0 + chi2 / 2.0);
            (p_value < FAILURE_ALPHA / d as f64).then(|| {
                let rates: Vec<String> =
                    (0..FAILURE_BINS).map(|b| format!("{:.0} %", 100.0 * dropped[i][b] as f64 / total[i][b].max(1) as f64)).collect();
                format!("{}: failure rate by fifth of its range {} (chi-square {chi2:.1}, p = {p_value:.1e})", factors[i], rates.join(", "))
            })
        })
        .collect();
    (!hits.is_empty()).then(|| hits.join("; "))
}

/// A dataset written before `[sensitivity] replicates` existed has one scrambled sequence; its
/// spec (without the key) now parses to the default replicates, a different design. When the
/// manifest's plan sha256 is that of the spec with `replicates = 1`, take that design and
/// return true.
fn legacy_single_scramble(spec: &mut crate::study::Spec, manifest_plan_sha256: &str) -> bool {
    use crate::study::spec::SaMethod;
    if manifest_plan_sha256.is_empty() || spec.plan_sha256(false) == manifest_plan_sha256 {
        return false;
    }
    let Some(sa) = spec.sensitivity.as_mut() else { return false };
    let SaMethod::Sobol { replicates, .. } = &mut sa.method else { return false };
    let before = *replicates;
    *replicates = 1;
    if spec.plan_sha256(false) == manifest_plan_sha256 {
        return true;
    }
    if let Some(SaMethod::Sobol { replicates, .. }) = spec.sensitivity.as_mut().map(|s| &mut s.method) {
        *replicates = before;
    }
    false
}

/// Every row's `sa_sample`, `sa_matrix` and `sa_factor` must be the design's: a dataset that
/// does not match the spec in its manifest is an error, not silently wrong indices.
fn check_provenance(dir: &Path, runs: &load::Runs, design: &crate::study::sensitivity::SensitivityDesign, factors: &[String]) -> Result<(), AnalyzeError> {
    let (Some(sample), Some(matrix), Some(factor)) = (&runs.sa_sample, &runs.sa_matrix, &runs.sa_factor) else {
        return Err(DatasetError::format(dir.join("runs"), "no sa_sample/sa_matrix/sa_factor columns: not written by a sensitivity run").into());
    };
    for (k, &id) in runs.run_id.iter().enumerate() {
        let meta = design.meta(id); // run_id checked against the design length
        let want_factor = meta.factor.map(|i| factors[i].as_str());
        if sample[k] != meta.sample || matrix[k] != meta.matrix.as_str() || factor[k].as_deref() != want_factor {
            return Err(DatasetError::format(
                dir.join("runs"),
                format!(
                    "run_id {id}: sa_sample/sa_matrix/sa_factor = {}/{}/{} but the design of the spec in {MANIFEST} has {}/{}/{}",
                    sample[k],
                    matrix[k],
                    factor[k].as_deref().unwrap_or("null"),
                    meta.sample,
                    meta.matrix.as_str(),
                    want_factor.unwrap_or("null")
                ),
            )
            .into());
        }
    }
    Ok(())
}
