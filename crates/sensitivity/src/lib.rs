//! # Sensitivity analysis: designs and estimators (the math core of issue 9)
//!
//! Self-contained: nothing here depends on the rest of the crate. The spec, plan, runner and
//! dataset layers map factors through these designs and feed the outputs back to the
//! estimators.
//!
//! - [`SobolSequence`] — scrambled (LMS + digital shift), seeded Sobol' points with random
//!   access, Joe–Kuo direction numbers for up to [`MAX_DIMS`] dimensions, values in the open
//!   cube (0, 1)^d.
//! - [`Factor`] / [`Dist`] — uniform, log-uniform, (truncated) normal, triangular and choice
//!   factors, validated, with inverse CDFs ([`Factor::ppf`]) and supports.
//! - Designs ([`sample`], one file per method as SALib's `sample/`), lazy and random-access (`row(run_id)`, `len()`), in SALib's row order:
//!   [`SobolDesign`] (Saltelli blocks `A, AB_1..AB_D, [BA_1..BA_D], B` per base point,
//!   `run_id = j·(2D+2)+k` or `j·(D+2)+k`, prefix-stable in N), [`MorrisDesign`] (r
//!   trajectories of D + 1 points on a p-level grid), [`LocalDesign`] (base point and ±h
//!   relative perturbations, default h = [`DEFAULT_LOCAL_STEP`]).
//! - Estimators ([`analyze`], one file per method as SALib's `analyze/`): [`sobol_indices`] (S1, ST, S2 exactly as `SALib.analyze.sobol.analyze`, with
//!   seeded, thread-count-independent bootstrap CIs), [`sobol_convergence`] (prefixes N/8 …
//!   N), [`morris_indices`] (μ, μ*, σ as `SALib.analyze.morris.analyze`),
//!   [`local_elasticities`] (central differences).
//!
//! Failed runs are NaN in the output vectors; the estimators drop the affected base point
//! (trajectory) for that output only and report how many were used.
//!
//! ```
//! use hydrosweep_sensitivity::*;
//!
//! // y = x0 + 2 x1 on the unit square: S1 = [0.2, 0.8], no interaction.
//! let design = SobolDesign::new(2, 1024, false, 7).unwrap();
//! let y: Vec<f64> = (0..design.len())
//!     .map(|id| {
//!         let u = design.row(id).unwrap().unit;
//!         u[0] + 2.0 * u[1]
//!     })
//!     .collect();
//! let si = sobol_indices("y", design.layout(), &y, &BootstrapOptions::default()).unwrap();
//! assert!((si.s1[0].value - 0.2).abs() < 0.01 && (si.s1[1].value - 0.8).abs() < 0.01);
//! assert!((si.st[1].value - 0.8).abs() < 0.01);
//! ```

#![warn(missing_docs)]

pub mod analyze;

/// The rounding threshold of an output's spread (issue 30, docs/SENSITIVITY.md): an output
/// whose standard deviation over the used rows is at most this fraction of its |mean| is
/// constant. Its variations are the last bits of a computation (f_n_lin taking 3 values 1 ulp
/// apart with H fixed: relative sd 2e-16), not an influence of any factor, so it is reported as
/// constant and never ranked, by the same rule as an exactly constant output.
pub const ROUNDING_SD: f64 = 1e-12;

/// Whether an output of standard deviation `sd` about `mean` is constant ([`ROUNDING_SD`]).
pub fn is_constant(sd: f64, mean: f64) -> bool {
    !(sd > ROUNDING_SD * mean.abs()) || !sd.is_finite()
}
pub mod coverage;
pub mod dist;
pub mod distribution;
pub mod pce;
mod rng;
pub mod sample;
pub mod sobol_seq;

pub use analyze::{
    local_elasticities, morris_indices, sobol_convergence, sobol_indices, student_t_ppf, BootstrapOptions,
    Estimate, LocalSensitivity, MorrisIndices, PairEstimate, SobolIndices,
};
pub use dist::{Dist, Factor, FactorValue, Support};
pub use sample::{
    replicate_seed, LocalDesign, LocalRow, Matrix, MorrisDesign, Row, RowMeta, SaltelliLayout, Side, SobolDesign,
    Trajectory, DEFAULT_LOCAL_STEP,
};
pub use sobol_seq::{SobolSequence, MAX_DIMS};

/// Errors of the sensitivity module; each names what it is about.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensitivityError {
    /// The caller asked the computation to stop (a signal): no result.
    #[error("output `{output}`: cancelled")]
    Cancelled {
        /// The output being computed.
        output: String,
    },
    /// A factor's distribution (or local base value) is invalid.
    #[error("factor `{factor}`: {reason}")]
    InvalidFactor {
        /// The factor's name.
        factor: String,
        /// What is wrong.
        reason: String,
    },
    /// A design's parameters are invalid.
    #[error("invalid sensitivity design: {reason}")]
    InvalidDesign {
        /// What is wrong.
        reason: String,
    },
    /// More Sobol' dimensions than direction numbers are embedded for.
    #[error(
        "a Sobol' sequence of dimension {dims} was requested; dimensions 1 to {max} are \
         supported (a Saltelli design needs 2 per factor)"
    )]
    TooManyDimensions {
        /// Requested dimension.
        dims: usize,
        /// Largest supported dimension.
        max: usize,
    },
    /// A row index past the end of a design.
    #[error("row {id} is outside the design of {len} rows")]
    RowOutOfRange {
        /// Requested row.
        id: u64,
        /// Rows in the design.
        len: u64,
    },
    /// The estimation was stopped (Ctrl-C or SIGTERM) before this output was started.
    #[error("interrupted before this output was estimated")]
    Interrupted,
    /// An output vector of the wrong length for the design.
    #[error("output `{output}`: {got} values, expected {expected}")]
    LengthMismatch {
        /// The output's name.
        output: String,
        /// Values given.
        got: usize,
        /// What was expected.
        expected: String,
    },
    /// Every base point (trajectory, or the local base run) of an output has a failed row.
    #[error(
        "output `{output}`: all {n} base points (or trajectories) contain a failed or \
         non-finite run; no indices can be estimated"
    )]
    NoValidSamples {
        /// The output's name.
        output: String,
        /// Base points (trajectories) in the analysed rows.
        n: usize,
    },
    /// An analysis option is invalid.
    #[error("option `{name}`: {reason}")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
}
