//! Measured coverage of the Sobol' intervals on test functions with analytic indices
//! (Ishigami, Sobol' G): the check behind `examples/coverage.rs` and `tests/sensitivity.rs`.
//!
//! For each seed a fresh design ([`SobolDesign::with_replicates`]) is evaluated, the indices
//! are estimated with [`sobol_indices`], and every S1 and ST interval is compared with the
//! analytic value. Over the seeds: the share of intervals that cover (per index and pooled),
//! the RMSE of the point estimates, and the mean half-width relative to 1.96 · RMSE (the
//! half-width a 95 % interval should have).

use rayon::prelude::*;
use serde::Serialize;

use super::analyze::{sobol_indices, BootstrapOptions};
use super::sample::SobolDesign;
use super::SensitivityError;

/// A test function with known indices.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum TestFunction {
    /// Ishigami on [−π, π]³ with a = 7, b = 0.1.
    Ishigami,
    /// Sobol' G on [0, 1]^d with these a_i.
    SobolG(Vec<f64>),
}

impl TestFunction {
    /// The a_i of the usual 8-factor G (0, 1, 4.5, 9, 99, 99, 99, 99).
    pub fn g8() -> Self {
        TestFunction::SobolG(vec![0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0])
    }

    /// A short name.
    pub fn name(&self) -> String {
        match self {
            TestFunction::Ishigami => "ishigami".into(),
            TestFunction::SobolG(a) => format!("sobol_g{}", a.len()),
        }
    }

    /// Number of factors.
    pub fn dims(&self) -> usize {
        match self {
            TestFunction::Ishigami => 3,
            TestFunction::SobolG(a) => a.len(),
        }
    }

    /// The function at unit-cube point `u`.
    pub fn eval(&self, u: &[f64]) -> f64 {
        match self {
            TestFunction::Ishigami => {
                let pi = std::f64::consts::PI;
                let x: Vec<f64> = u.iter().map(|&v| -pi + 2.0 * pi * v).collect();
                x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
            }
            TestFunction::SobolG(a) => u.iter().zip(a).map(|(&x, &ai)| ((4.0 * x - 2.0).abs() + ai) / (1.0 + ai)).product(),
        }
    }

    /// Analytic (S1, ST).
    pub fn analytic(&self) -> (Vec<f64>, Vec<f64>) {
        match self {
            TestFunction::Ishigami => {
                let (a, b) = (7.0f64, 0.1f64);
                let pi = std::f64::consts::PI;
                let v1 = 0.5 * (1.0 + b * pi.powi(4) / 5.0).powi(2);
                let v2 = a * a / 8.0;
                let v13 = b * b * pi.powi(8) * 8.0 / 225.0;
                let v = v1 + v2 + v13;
                (vec![v1 / v, v2 / v, 0.0], vec![(v1 + v13) / v, v2 / v, v13 / v])
            }
            TestFunction::SobolG(a) => {
                let vi: Vec<f64> = a.iter().map(|ai| 1.0 / (3.0 * (1.0 + ai).powi(2))).collect();
                let prod: f64 = vi.iter().map(|v| 1.0 + v).product();
                let v = prod - 1.0;
                (vi.iter().map(|x| x / v).collect(), vi.iter().map(|x| x * prod / (1.0 + x) / v).collect())
            }
        }
    }
}

/// Coverage of one index of one factor over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IndexCoverage {
    /// `S1` or `ST`.
    pub index: &'static str,
    /// Factor position.
    pub factor: usize,
    /// The analytic value.
    pub truth: f64,
    /// Share of seeds whose interval covers `truth`.
    pub coverage: f64,
    /// Root mean square error of the point estimate.
    pub rmse: f64,
    /// Mean half-width of the intervals.
    pub mean_half_width: f64,
}

impl IndexCoverage {
    /// Mean half-width / (z · RMSE), z the normal quantile of the level (1.96 at 95 %).
    pub fn width_ratio(&self, z: f64) -> f64 {
        self.mean_half_width / (z * self.rmse)
    }
}

/// The result of [`measure`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Coverage {
    /// The function's name.
    pub function: String,
    /// Base points N.
    pub n: u64,
    /// Replicates R.
    pub replicates: u64,
    /// Seeds.
    pub seeds: usize,
    /// Nominal level.
    pub level: f64,
    /// Per index and factor, S1 then ST.
    pub per_index: Vec<IndexCoverage>,
}

impl Coverage {
    /// Share of all (seed, index, factor) intervals that cover.
    pub fn pooled(&self) -> f64 {
        self.per_index.iter().map(|c| c.coverage).sum::<f64>() / self.per_index.len() as f64
    }

    /// Mean over indices of the half-width ratio to z · RMSE, over the indices whose RMSE is
    /// not negligible (an index estimated exactly, such as a G factor with a = 99 at large N,
    /// has no width to compare).
    pub fn mean_width_ratio(&self, z: f64) -> f64 {
        let r: Vec<f64> = self.per_index.iter().filter(|c| c.rmse > 1e-12).map(|c| c.width_ratio(z)).collect();
        r.iter().sum::<f64>() / r.len() as f64
    }
}

/// Coverage of the `level` intervals of S1 and ST of `f` over seeds `0..seeds`, N = `n` base
/// points, R = `replicates` (first-order design: no BA rows).
pub fn measure(f: &TestFunction, n: u64, replicates: u64, seeds: u64, level: f64) -> Result<Coverage, SensitivityError> {
    let d = f.dims();
    let opts = BootstrapOptions { resamples: 100, conf_level: level, seed: 0 };
    let (s1, st) = f.analytic();
    let runs: Vec<_> = (0..seeds)
        .into_par_iter()
        .map(|seed| {
            let des = SobolDesign::with_replicates(d, n, false, seed, replicates)?;
            let mut u = vec![0.0; d];
            let y: Vec<f64> = (0..des.len())
                .map(|id| {
                    des.row_into(id, &mut u).expect("inside the design");
                    f.eval(&u)
                })
                .collect();
            sobol_indices(&f.name(), des.layout(), &y, &BootstrapOptions { seed, ..opts })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut per_index = Vec::new();
    for (index, truth) in [("S1", &s1), ("ST", &st)] {
        for (i, &t) in truth.iter().enumerate() {
            let est: Vec<_> = runs.iter().map(|r| if index == "S1" { r.s1[i] } else { r.st[i] }).collect();
            let k = est.len() as f64;
            per_index.push(IndexCoverage {
                index,
                factor: i,
                truth: t,
                coverage: est.iter().filter(|e| (e.value - t).abs() <= e.conf).count() as f64 / k,
                rmse: (est.iter().map(|e| (e.value - t).powi(2)).sum::<f64>() / k).sqrt(),
                mean_half_width: est.iter().map(|e| e.conf).sum::<f64>() / k,
            });
        }
    }
    Ok(Coverage { function: f.name(), n, replicates, seeds: seeds as usize, level, per_index })
}
