//! Typed errors. Every variant carries the context a user needs: the key and its allowed range,
//! the run id, the time. `anyhow` is used only by the binary.

use thiserror::Error;

/// A parameter set that cannot be simulated.
#[derive(Debug, Clone, Error, PartialEq)]
pub enum ParamError {
    #[error("unknown parameter `{key}`{}", suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default())]
    UnknownKey { key: String, suggestion: Option<String> },

    #[error("parameter `{key}` is required")]
    Missing { key: &'static str },

    #[error("parameter `{key}`: {value} is not {expected}")]
    WrongType { key: String, value: String, expected: &'static str },

    #[error("parameter `{key}` = {value} is not a finite number")]
    NonFinite { key: String, value: f64 },

    #[error("parameter `{key}` = {value} is outside the allowed range {allowed}: {why}")]
    OutOfRange { key: String, value: f64, allowed: String, why: String },

    #[error("parameter `{key}` = {value:?}: allowed values are {allowed}")]
    BadValue { key: String, value: String, allowed: String },

    #[error(
        "parameter `H` = {h}: the nominal stop position x_nominal = H + s*speed*(t_move - t_ramp) = {x_nominal} \
         is outside the allowed range [0, stroke = {stroke}]; change `H`, `speed`, `t_move` or `direction`"
    )]
    StopOutsideStroke { x_nominal: f64, h: f64, stroke: f64 },

    #[error("parameter `oil`: unknown oil {name:?}; known oils: {}", known.iter().map(|k| format!("{k:?}")).collect::<Vec<_>>().join(", "))]
    UnknownOil { name: String, known: Vec<String> },
}

impl ParamError {
    /// The parameter this error is about.
    pub fn key(&self) -> &str {
        match self {
            ParamError::UnknownKey { key, .. }
            | ParamError::WrongType { key, .. }
            | ParamError::NonFinite { key, .. }
            | ParamError::OutOfRange { key, .. }
            | ParamError::BadValue { key, .. } => key,
            ParamError::Missing { key } => key,
            ParamError::StopOutsideStroke { .. } => "H",
            ParamError::UnknownOil { .. } => "oil",
        }
    }
}

/// Why a transient could not be integrated to its end.
#[derive(Debug, Clone, Error, PartialEq)]
pub enum IntegrateError {
    #[error("step size underflow at t = {t} s (h = {h:e} s)")]
    StepSizeUnderflow { t: f64, h: f64 },

    #[error("non-finite state at t = {t} s")]
    NonFinite { t: f64 },

    #[error("max-steps guard: {max_steps} steps reached at t = {t} s")]
    MaxSteps { t: f64, max_steps: u64 },

    #[error("{reason} at t = {t} s")]
    Model { t: f64, reason: &'static str },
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

/// The eigen decomposition failed (faer's `EvdError` has no `Display`, so it is wrapped here).
#[derive(Debug, Clone, Error, PartialEq)]
#[error("eigenvalue computation did not converge: {0}")]
pub struct EigenError(pub String);

/// Solver settings that are not usable.
#[derive(Debug, Clone, Error, PartialEq)]
#[error("solver setting `{key}` = {value} is outside the allowed range {allowed}")]
pub struct SolverOptionError {
    pub key: String,
    pub value: f64,
    pub allowed: String,
}

/// Any error of a command. [`Error::exit_code`] is 2 for bad input, 1 for everything else.
#[derive(Debug, Error)]
pub enum Error {
    #[error(transparent)]
    Param(#[from] ParamError),

    #[error(transparent)]
    Solver(#[from] SolverOptionError),

    /// A command-line flag with a bad value.
    #[error("{flag}: {message}")]
    Flag { flag: String, message: String },

    /// A bad sweep spec: the file, line and key are in the message.
    #[error(transparent)]
    Spec(#[from] crate::spec::SpecError),

    #[error("{path}: {source}")]
    Io { path: std::path::PathBuf, source: std::io::Error },

    #[error("{path}: {message}")]
    Output { path: std::path::PathBuf, message: String },

    /// `status`: the dataset still misses runs.
    #[error("{missing} planned runs are missing")]
    Incomplete { missing: u64 },
}

impl Error {
    /// 2 for bad input (parameters, flags, specs), 1 for failures of the machine (I/O).
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Param(_) | Error::Solver(_) | Error::Flag { .. } | Error::Spec(_) => 2,
            Error::Io { .. } | Error::Output { .. } => 1,
            Error::Incomplete { .. } => 3,
        }
    }

    pub fn io(path: impl Into<std::path::PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }

    pub fn flag(flag: &str, message: impl Into<String>) -> Self {
        Error::Flag { flag: flag.to_string(), message: message.into() }
    }
}
