//! The application error: each layer's own error types, aggregated. Every variant carries the
//! context a user needs (the key and its allowed range, the file and line, the path). `anyhow`
//! is used only by the binary.

use thiserror::Error;

pub use crate::dataset::DatasetError;
pub use crate::model::{EigenError, ParamError};
pub use crate::ode::{IntegrateError, SolverOptionError};
pub use crate::analyze::AnalyzeError;
pub use crate::envelope::EnvelopeError;
pub use crate::study::SpecError;

/// Any error of a command. [`Error::exit_code`] is 2 for bad input, 1 for failures of the
/// machine, 3 for an incomplete dataset, 130 for an interrupted run.
#[derive(Debug, Error)]
pub enum Error {
    /// A bad parameter.
    #[error(transparent)]
    Param(#[from] ParamError),

    /// Bad solver settings.
    #[error(transparent)]
    Solver(#[from] SolverOptionError),

    /// A command-line flag with a bad value.
    #[error("{flag}: {message}")]
    Flag {
        /// The flag, e.g. `--shard`.
        flag: String,
        /// What is wrong and what is allowed.
        message: String,
    },

    /// A bad sweep spec: the file, line and key are in the message.
    #[error(transparent)]
    Spec(#[from] SpecError),

    /// A dataset file that could not be written or read.
    #[error(transparent)]
    Dataset(#[from] DatasetError),

    /// An operating-system error on a path.
    #[error("{path}: {err}")]
    Io {
        /// The path.
        path: std::path::PathBuf,
        /// What the system said (not a `source`: the message already holds it, once).
        err: std::io::Error,
    },

    /// `run` was interrupted (Ctrl-C, SIGTERM) and stopped cleanly.
    #[error(
        "interrupted: {runs_saved} runs saved in {parts} part file(s) under {}; resume with `hydrosweep run {} --out {} --resume`",
        out.display(),
        crate::runner::interrupt::shell_quote(spec),
        crate::runner::interrupt::shell_quote(&out.display().to_string())
    )]
    Interrupted {
        /// Runs whose parts are in place.
        runs_saved: u64,
        /// Part files written by this invocation.
        parts: usize,
        /// The dataset directory.
        out: std::path::PathBuf,
        /// The spec file.
        spec: String,
    },

    /// `analyze`: a dataset that cannot be analysed as asked.
    #[error(transparent)]
    Analyze(#[from] AnalyzeError),

    /// `envelope`: a dataset whose envelope cannot be computed as asked.
    #[error(transparent)]
    Envelope(#[from] EnvelopeError),

    /// `status`: the dataset still misses runs.
    #[error("{missing} planned runs are missing")]
    Incomplete {
        /// How many.
        missing: u64,
    },

    /// `run`, `status`: the dataset is complete, but its accuracy audit found a run whose
    /// output misses its MODEL.md bound (or whose reference did not converge): exit 4.
    #[error("the dataset is complete, but its accuracy is not vouched for: the audit ({runs} runs, {path}) has a worst ratio to bound of {worst:.3} (> 1); see docs/MODEL.md, \"The accuracy audit\", and tighten [solver] rtol")]
    AuditMissed {
        /// Runs audited.
        runs: usize,
        /// The worst ratio.
        worst: f64,
        /// The audit file(s).
        path: std::path::PathBuf,
    },
}

impl Error {
    /// 2 for bad input (parameters, flags, specs), 1 for failures of the machine (I/O), 3 for
    /// an incomplete dataset, 4 for a complete dataset whose accuracy audit missed a bound.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Param(_) | Error::Solver(_) | Error::Flag { .. } | Error::Spec(_) => 2,
            Error::Io { .. } | Error::Dataset(_) => 1,
            Error::Incomplete { .. } => 3,
            Error::AuditMissed { .. } => 4,
            Error::Interrupted { .. } => 130,
            Error::Analyze(e) => e.exit_code(),
            Error::Envelope(e) => e.exit_code(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: impl Into<std::path::PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), err: source }
    }

    /// A bad value of command-line flag `flag`.
    pub fn flag(flag: &str, message: impl Into<String>) -> Self {
        Error::Flag { flag: flag.to_string(), message: message.into() }
    }
}
