//! Per-output estimation (in parallel over outputs) and the long-format rows of
//! `indices.parquet` and `convergence.parquet`.

use super::Options;
use crate::sensitivity::{
    local_elasticities, morris_indices, sobol_indices, BootstrapOptions, Estimate, LocalDesign,
    LocalSensitivity, MorrisDesign, MorrisIndices, SensitivityError, SobolDesign, SobolIndices,
};
use rayon::prelude::*;
use serde::Serialize;

/// A borrowed sensitivity design (the estimators need its layout or trajectories).
#[derive(Debug, Clone, Copy)]
pub enum DesignRef<'a> {
    /// Saltelli design.
    Sobol(&'a SobolDesign),
    /// Morris trajectories.
    Morris(&'a MorrisDesign),
    /// Local one-at-a-time design.
    Local(&'a LocalDesign),
}

impl DesignRef<'_> {
    /// `sobol`, `morris` or `local` (the `method` column).
    pub fn method(&self) -> &'static str {
        match self {
            DesignRef::Sobol(_) => "sobol",
            DesignRef::Morris(_) => "morris",
            DesignRef::Local(_) => "local",
        }
    }

    /// Rows of the design.
    pub fn len(&self) -> u64 {
        match self {
            DesignRef::Sobol(d) => d.len(),
            DesignRef::Morris(d) => d.len(),
            DesignRef::Local(d) => d.len(),
        }
    }

    /// Never empty; for API symmetry.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// `(sample, matrix, factor index)` of row `id`, as stored in `sa_*`.
    pub fn meta(&self, id: u64) -> Option<crate::sensitivity::RowMeta> {
        match self {
            DesignRef::Sobol(d) => d.meta(id).ok(),
            DesignRef::Morris(d) => d.meta(id).ok(),
            DesignRef::Local(d) => d.row(id).ok().map(|r| r.meta),
        }
    }
}

/// The estimates of one output.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "method", rename_all = "lowercase")]
pub enum OutputIndices {
    /// Sobol' indices on all base points, and on the prefixes N/8, N/4, N/2, N.
    Sobol {
        /// All base points.
        indices: SobolIndices,
        /// The prefixes, smallest first (the last is `indices`).
        #[serde(skip)]
        convergence: Vec<SobolIndices>,
    },
    /// Morris statistics.
    Morris {
        /// μ, μ*, σ.
        indices: MorrisIndices,
    },
    /// Local elasticities, and the exact ones where the output has a closed form.
    Local {
        /// Central differences.
        indices: LocalSensitivity,
        /// Exact elasticities (θ/y)·dy/dθ, one per factor, for the linear outputs.
        exact: Option<Vec<f64>>,
    },
}

impl OutputIndices {
    /// (used, total) base points / trajectories / factors, and what they are called.
    pub fn usage(&self) -> (usize, usize, &'static str) {
        match self {
            OutputIndices::Sobol { indices, .. } => (indices.n_used, indices.n, "base points"),
            OutputIndices::Morris { indices } => (indices.r_used, indices.r, "trajectories"),
            OutputIndices::Local { indices, .. } => {
                let d = indices.elasticity.len();
                (d - indices.n_failed, d, "factors")
            }
        }
    }

    /// Whether the output was constant over the used rows (Sobol' only; indices are 0).
    pub fn constant(&self) -> bool {
        matches!(self, OutputIndices::Sobol { indices, .. } if indices.constant)
    }
}

/// Estimate every output of `outputs` (name, values in run_id order, failed rows NaN) in
/// parallel. `exact(output, factor)` gives the exact elasticity where there is one (local).
pub fn estimate_all(
    design: DesignRef<'_>,
    factors: &[String],
    outputs: &[(String, Vec<f64>)],
    opts: &Options,
    exact: &(dyn Fn(&str, &str) -> Option<f64> + Sync),
) -> Vec<Result<OutputIndices, SensitivityError>> {
    let boot = BootstrapOptions { resamples: opts.resamples, conf_level: opts.conf_level, seed: opts.seed.unwrap_or(0) };
    outputs
        .par_iter()
        .map(|(name, y)| {
            // Ctrl-C or SIGTERM: the outputs not started yet are skipped (the caller writes nothing).
            if crate::runner::interrupt::requested() {
                return Err(SensitivityError::Interrupted);
            }
            match design {
            DesignRef::Sobol(d) => {
                let indices = sobol_indices(name, d.layout(), y, &boot)?;
                // The prefixes N/8, N/4, N/2 (a prefix with no usable base point is left out;
                // the full set is `indices`).
                let mut convergence = Vec::new();
                if opts.convergence {
                    let step = d.layout().step();
                    let n = y.len() / step;
                    for k in [n / 8, n / 4, n / 2] {
                        if k > 0 && k < n && convergence.last().is_none_or(|c: &SobolIndices| c.n < k) {
                            if let Ok(si) = sobol_indices(name, d.layout(), &y[..k * step], &boot) {
                                convergence.push(si);
                            }
                        }
                    }
                    convergence.push(indices.clone());
                }
                Ok(OutputIndices::Sobol { indices, convergence })
            }
            DesignRef::Morris(d) => Ok(OutputIndices::Morris { indices: morris_indices(name, d, y, &boot)? }),
            DesignRef::Local(d) => {
                let indices = local_elasticities(name, d, y)?;
                let ex: Vec<Option<f64>> = factors.iter().map(|f| exact(name, f)).collect();
                let exact = ex.iter().all(Option::is_some).then(|| ex.into_iter().flatten().collect());
                Ok(OutputIndices::Local { indices, exact })
            }
            }
        })
        .collect()
}

/// One row of `indices.parquet`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IndexRow {
    /// The output column.
    pub output: String,
    /// `sobol`, `morris` or `local`.
    pub method: &'static str,
    /// `S1`, `ST`, `S2`, `mu`, `mu_star`, `sigma`, `elasticity`, `derivative`.
    pub index: &'static str,
    /// The factor.
    pub factor: String,
    /// The second factor of S2, else None.
    pub factor2: Option<String>,
    /// The estimate.
    pub value: f64,
    /// Bootstrap normal half-width (SALib's `*_conf`); NaN where there is none.
    pub conf: f64,
    /// Lower percentile bound; NaN where there is none.
    pub conf_low: f64,
    /// Upper percentile bound.
    pub conf_high: f64,
    /// Base points (Sobol'), trajectories (Morris) or usable factors (local) of the output.
    pub n_used: u64,
    /// Whether the estimate can be relied on (issue 30): false for every row of an output whose
    /// dropped base points depend on the factors (Sobol') or whose PCE does not represent it
    /// (LOO error above 1e-2, or the constant term alone); the text output says why.
    pub trusted: bool,
}

/// One row of `convergence.parquet`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConvergenceRow {
    /// The output column.
    pub output: String,
    /// `S1`, `ST`, `S2`.
    pub index: &'static str,
    /// The factor.
    pub factor: String,
    /// The second factor of S2.
    pub factor2: Option<String>,
    /// Base points in the prefix.
    pub n: u64,
    /// The estimate on the prefix.
    pub value: f64,
    /// Its bootstrap half-width.
    pub conf: f64,
    /// Base points of the prefix used.
    pub n_used: u64,
}

const NAN: f64 = f64::NAN;

fn row(output: &str, method: &'static str, index: &'static str, factor: &str, factor2: Option<&str>, e: Estimate, n: usize) -> IndexRow {
    IndexRow {
        output: output.to_string(),
        method,
        index,
        factor: factor.to_string(),
        factor2: factor2.map(str::to_string),
        value: e.value,
        conf: e.conf,
        conf_low: e.lo,
        conf_high: e.hi,
        n_used: n as u64,
        trusted: true,
    }
}

fn plain(value: f64) -> Estimate {
    Estimate { value, conf: NAN, lo: NAN, hi: NAN }
}

fn sobol_rows(si: &SobolIndices, factors: &[String]) -> Vec<(&'static str, usize, Option<usize>, Estimate)> {
    let mut v = Vec::new();
    for (i, e) in si.s1.iter().enumerate() {
        v.push(("S1", i, None, *e));
    }
    for (i, e) in si.st.iter().enumerate() {
        v.push(("ST", i, None, *e));
    }
    for p in &si.s2 {
        v.push(("S2", p.i, Some(p.j), p.estimate));
    }
    debug_assert!(v.iter().all(|r| r.1 < factors.len()));
    v
}

/// The rows of `indices.parquet` for one output.
pub fn index_rows(output: &str, r: &OutputIndices, factors: &[String]) -> Vec<IndexRow> {
    let (used, _, _) = r.usage();
    let f = |i: usize| factors[i].as_str();
    match r {
        OutputIndices::Sobol { indices, .. } => sobol_rows(indices, factors)
            .into_iter()
            .map(|(idx, i, j, e)| row(output, "sobol", idx, f(i), j.map(f), e, used))
            .collect(),
        OutputIndices::Morris { indices } => {
            let mut v = Vec::new();
            for i in 0..factors.len() {
                v.push(row(output, "morris", "mu", f(i), None, plain(indices.mu[i]), used));
                v.push(row(output, "morris", "mu_star", f(i), None, indices.mu_star[i], used));
                v.push(row(output, "morris", "sigma", f(i), None, plain(indices.sigma[i]), used));
            }
            v
        }
        OutputIndices::Local { indices, exact } => {
            let mut v = Vec::new();
            for i in 0..factors.len() {
                v.push(row(output, "local", "elasticity", f(i), None, plain(indices.elasticity[i]), used));
                if let Some(ex) = exact {
                    v.push(row(output, "local", "derivative", f(i), None, plain(ex[i]), used));
                }
            }
            v
        }
    }
}

/// The rows of `convergence.parquet` for one output (Sobol' only).
pub fn convergence_rows(output: &str, r: &OutputIndices, factors: &[String]) -> Vec<ConvergenceRow> {
    let OutputIndices::Sobol { convergence, .. } = r else { return Vec::new() };
    let mut v = Vec::new();
    for si in convergence {
        for (idx, i, j, e) in sobol_rows(si, factors) {
            v.push(ConvergenceRow {
                output: output.to_string(),
                index: idx,
                factor: factors[i].clone(),
                factor2: j.map(|j| factors[j].clone()),
                n: si.n as u64,
                value: e.value,
                conf: e.conf,
                n_used: si.n_used as u64,
            });
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_per_method_and_nan_dropping() {
        let names: Vec<String> = vec!["a".into(), "b".into()];
        let sd = SobolDesign::new(2, 64, true, 1).unwrap();
        let mut y: Vec<f64> = (0..sd.len()).map(|id| { let u = sd.row(id).unwrap().unit; u[0] + 2.0 * u[1] }).collect();
        y[3] = f64::NAN; // base point 0
        let outs = vec![("y".to_string(), y), ("nan".to_string(), vec![f64::NAN; sd.len() as usize])];
        let opts = Options { resamples: 10, ..Default::default() };
        let none = |_: &str, _: &str| None;
        let r = estimate_all(DesignRef::Sobol(&sd), &names, &outs, &opts, &none);
        let ok = r[0].as_ref().unwrap();
        assert_eq!(ok.usage(), (63, 64, "base points"));
        assert!(r[1].as_ref().unwrap_err().to_string().contains("`nan`"));
        let rows = index_rows("y", ok, &names);
        assert_eq!(rows.len(), 2 + 2 + 1);
        assert_eq!((rows[4].index, rows[4].factor.as_str(), rows[4].factor2.as_deref()), ("S2", "a", Some("b")));
        assert!(rows.iter().all(|r| r.n_used == 63 && r.conf.is_finite()));
        let conv = convergence_rows("y", ok, &names);
        assert_eq!(conv.iter().map(|c| c.n).collect::<std::collections::BTreeSet<_>>().into_iter().collect::<Vec<_>>(), vec![8, 16, 32, 64]);

        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("indices.parquet");
        super::super::table::write_indices(&p, &rows, "name = \"x\"", "abc", "{}", &[]).unwrap();
        let f = std::fs::File::open(&p).unwrap();
        let b = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f).unwrap();
        assert_eq!(b.metadata().file_metadata().num_rows(), 5);

        let md = MorrisDesign::new(2, 5, 4, 1).unwrap();
        let y: Vec<f64> = (0..md.len()).map(|id| 3.0 * md.row(id).unwrap().unit[1]).collect();
        let r = estimate_all(DesignRef::Morris(&md), &names, &[("y".into(), y)], &opts, &none);
        let rows = index_rows("y", r[0].as_ref().unwrap(), &names);
        assert_eq!(rows.len(), 6);
        assert!((rows[4].value - 3.0).abs() < 1e-12 && rows[4].index == "mu_star" && rows[4].factor == "b");

        let ld = LocalDesign::new(names.clone(), vec![2.0, 3.0], 1e-3).unwrap();
        let y: Vec<f64> = (0..ld.len()).map(|id| { let v = ld.row(id).unwrap().values; v[0] * v[0] * v[1] }).collect();
        let exact = |o: &str, f: &str| (o == "y").then(|| if f == "a" { 2.0 } else { 1.0 });
        let r = estimate_all(DesignRef::Local(&ld), &names, &[("y".into(), y)], &opts, &exact);
        let rows = index_rows("y", r[0].as_ref().unwrap(), &names);
        assert_eq!(rows.iter().map(|r| r.index).collect::<Vec<_>>(), ["elasticity", "derivative", "elasticity", "derivative"]);
        assert!((rows[0].value - rows[1].value).abs() < 1e-5 && (rows[2].value - 1.0).abs() < 1e-9);
    }
}
