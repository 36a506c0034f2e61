//! Estimators: Sobol' indices (with bootstrap CIs and convergence), Morris elementary-effect
//! statistics, local elasticities.
//!
//! One file per method, as SALib's `analyze/`: [`sobol`] (of a [`super::sample::saltelli`]
//! design), [`morris`], [`local`]; the interval machinery they share ([`BootstrapOptions`],
//! [`Estimate`], the resampling) is here.
//!
//! Outputs come in `run_id` order, one `f64` per row; a failed run is given as NaN (any
//! non-finite value counts as failed). A base point (Sobol') or trajectory (Morris) with any
//! failed row is dropped **for that output only**; the result reports `n_used`, and the caller
//! decides whether the dropped share warrants a warning. When nothing is left the error names
//! the output.
//!
//! Bootstrap resample b draws its indices from its own stream (seed, b), and resamples are
//! evaluated independently (in parallel with rayon) and collected in order, so intervals are
//! identical for a seed whatever the number of threads. Unlike SALib, a seed of 0 is a seed
//! like any other (SALib's `seed=0` silently falls back to numpy's global RNG).

use serde::Serialize;

use super::dist::norm_ppf;
use super::distribution::quantile_sorted;
use super::rng::SplitMix64;
use super::SensitivityError;

pub mod local;
pub mod morris;
pub mod sobol;

pub use local::{local_elasticities, LocalSensitivity};
pub use morris::{morris_indices, MorrisIndices};
pub use sobol::{sobol_convergence, sobol_indices, PairEstimate, SobolIndices};

/// Bootstrap settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BootstrapOptions {
    /// Number of resamples (SALib's `num_resamples`, default 100); below 2 the interval
    /// fields are NaN.
    pub resamples: usize,
    /// Confidence level in (0, 1) (default 0.95).
    pub conf_level: f64,
    /// Seed of the resampling streams.
    pub seed: u64,
}

impl Default for BootstrapOptions {
    fn default() -> Self {
        BootstrapOptions { resamples: 100, conf_level: 0.95, seed: 0 }
    }
}

impl BootstrapOptions {
    fn check(&self) -> Result<(), SensitivityError> {
        if !(self.conf_level > 0.0 && self.conf_level < 1.0) {
            return Err(SensitivityError::InvalidOption {
                name: "conf_level",
                reason: format!("{} must lie in (0, 1)", self.conf_level),
            });
        }
        Ok(())
    }

    /// The normal quantile Z = Φ⁻¹(½ + level/2) of the half-widths.
    pub fn z(&self) -> f64 {
        norm_ppf(0.5 + self.conf_level / 2.0)
    }
}

/// A point estimate with its bootstrap uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// The estimate from all used samples.
    pub value: f64,
    /// Normal-approximation half-width, Z · sd(bootstrap estimates) with ddof 1 — SALib's
    /// `*_conf` convention.
    pub conf: f64,
    /// Lower percentile bound of the bootstrap estimates, quantile (1 − level)/2 (linear
    /// interpolation, numpy's default).
    pub lo: f64,
    /// Upper percentile bound, quantile (1 + level)/2.
    pub hi: f64,
}

impl Estimate {
    fn from_boot(value: f64, boot: &mut [f64], opts: &BootstrapOptions) -> Self {
        if boot.len() < 2 || boot.iter().any(|x| !x.is_finite()) {
            return Estimate { value, conf: f64::NAN, lo: f64::NAN, hi: f64::NAN };
        }
        let n = boot.len() as f64;
        let mean = boot.iter().sum::<f64>() / n;
        let var = boot.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
        boot.sort_by(|a, b| a.total_cmp(b));
        let a = 1.0 - opts.conf_level;
        Estimate {
            value,
            conf: opts.z() * var.sqrt(),
            lo: quantile_sorted(boot, a / 2.0),
            hi: quantile_sorted(boot, 1.0 - a / 2.0),
        }
    }

    /// The randomized-QMC interval: `value ± t · sd(reps) / √R` with Student's t quantile of
    /// R − 1 degrees of freedom at (1 + level)/2, `reps` the estimates of the R independent
    /// replicates (NaN with fewer than 2).
    fn from_replicates(value: f64, reps: &[f64], opts: &BootstrapOptions) -> Self {
        let r = reps.len();
        if r < 2 || reps.iter().any(|x| !x.is_finite()) {
            return Estimate { value, conf: f64::NAN, lo: f64::NAN, hi: f64::NAN };
        }
        let rf = r as f64;
        let mean = reps.iter().sum::<f64>() / rf;
        let var = reps.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (rf - 1.0);
        let conf = student_t_ppf(0.5 + opts.conf_level / 2.0, rf - 1.0) * (var / rf).sqrt();
        Estimate { value, conf, lo: value - conf, hi: value + conf }
    }

    fn exact(value: f64) -> Self {
        Estimate { value, conf: 0.0, lo: value, hi: value }
    }

    /// Whether `x` lies within `value ± conf`.
    pub fn normal_covers(&self, x: f64) -> bool {
        (x - self.value).abs() <= self.conf
    }

    /// Whether `x` lies within `[lo, hi]`.
    pub fn percentile_covers(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }
}

/// Student's t quantile at probability `p` with `dof` degrees of freedom.
pub fn student_t_ppf(p: f64, dof: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    StudentsT::new(0.0, 1.0, dof).expect("dof > 0").inverse_cdf(p)
}

fn resample_indices(rng: &mut SplitMix64, m: usize) -> Vec<usize> {
    (0..m).map(|_| rng.below(m as u64) as usize).collect()
}
