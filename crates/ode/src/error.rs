//! The integrator's own errors.

use thiserror::Error;

/// Why a transient could not be integrated to its end.
#[derive(Debug, Clone, Error, PartialEq)]
pub enum IntegrateError {
    /// The step size fell below what the time resolves.
    #[error("step size underflow at t = {t} s (h = {h:e} s)")]
    StepSizeUnderflow {
        /// Time reached, s.
        t: f64,
        /// The step size when it underflowed, s.
        h: f64,
    },

    /// The state stopped being finite.
    #[error("non-finite state at t = {t} s")]
    NonFinite {
        /// Time reached, s.
        t: f64,
    },

    /// The max-steps guard stopped the run.
    #[error("max-steps guard: {max_steps} steps reached at t = {t} s")]
    MaxSteps {
        /// Time reached, s.
        t: f64,
        /// The guard.
        max_steps: u64,
    },

    /// The system left its domain (or an observer stopped the run) for `reason`.
    #[error("{reason} at t = {t} s")]
    Model {
        /// Time reached, s.
        t: f64,
        /// The system's reading of why.
        reason: &'static str,
    },
}

impl IntegrateError {
    /// The time at which integration stopped.
    pub fn t(&self) -> f64 {
        match *self {
            IntegrateError::StepSizeUnderflow { t, .. }
            | IntegrateError::NonFinite { t }
            | IntegrateError::MaxSteps { t, .. }
            | IntegrateError::Model { t, .. } => t,
        }
    }
}

/// Solver settings that are not usable.
#[derive(Debug, Clone, Error, PartialEq)]
#[error("solver setting `{key}` = {value} is outside the allowed range {allowed}")]
pub struct SolverOptionError {
    /// The setting.
    pub key: String,
    /// Its value.
    pub value: f64,
    /// The allowed range.
    pub allowed: String,
}
