//! The model's own error: a parameter set that cannot be simulated.

use thiserror::Error;

/// A parameter set that cannot be simulated. Every variant names the key.
#[derive(Debug, Clone, Error, PartialEq)]
pub enum ParamError {
    /// A key that is not in the key table.
    #[error("unknown parameter `{key}`{}", suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default())]
    UnknownKey {
        /// The key as given.
        key: String,
        /// The nearest known key.
        suggestion: Option<String>,
    },

    /// A required key is not set.
    #[error("parameter `{key}` is required")]
    Missing {
        /// The key.
        key: &'static str,
    },

    /// A value of the wrong type.
    #[error("parameter `{key}`: {value} is not {expected}")]
    WrongType {
        /// The key.
        key: String,
        /// The value as given.
        value: String,
        /// What the key takes.
        expected: &'static str,
    },

    /// A number that is NaN or infinite.
    #[error("parameter `{key}` = {value} is not a finite number")]
    NonFinite {
        /// The key.
        key: String,
        /// The value.
        value: f64,
    },

    /// A number outside its allowed range.
    #[error("parameter `{key}` = {value} is outside the allowed range {allowed}: {why}")]
    OutOfRange {
        /// The key.
        key: String,
        /// The value.
        value: f64,
        /// The allowed range.
        allowed: String,
        /// Why.
        why: String,
    },

    /// A string that is not one of the allowed values.
    #[error("parameter `{key}` = {value:?}: allowed values are {allowed}")]
    BadValue {
        /// The key.
        key: String,
        /// The value.
        value: String,
        /// The allowed values.
        allowed: String,
    },

    /// A value that is allowed but no real hoist cylinder has: almost surely a unit mistake.
    #[error(
        "parameter `{key}` = {value} {unit} is outside the plausible range [{}, {}] {unit}{hint}; \
         if it is intended, set `allow_implausible = true` at the top of the spec (or pass --allow-implausible)",
        short(*lo),
        short(*hi)
    )]
    Implausible {
        /// The key.
        key: String,
        /// The value.
        value: f64,
        /// Its unit.
        unit: String,
        /// The plausible range.
        lo: f64,
        /// The plausible range.
        hi: f64,
        /// A guess at the mistake, e.g. ": did you mean millimetres?", or empty.
        hint: String,
    },

    /// The nominal stop position falls outside the stroke.
    #[error(
        "parameter `H` = {h}: the nominal stop position x_nominal = H + s*speed*(t_move - t_ramp) = {x_nominal} \
         is outside the allowed range [0, stroke = {stroke}]; change `H`, `speed`, `t_move` or `direction`{hint}"
    )]
    StopOutsideStroke {
        /// x_nom, m.
        x_nominal: f64,
        /// H, m.
        h: f64,
        /// S, m.
        stroke: f64,
        /// A guess at a unit slip of `speed` (m/min or mm/s typed for m/s), or empty.
        hint: String,
    },

    /// An oil name that is neither built in nor defined.
    #[error("parameter `oil`: unknown oil {name:?}; known oils: {}", known.iter().map(|k| format!("{k:?}")).collect::<Vec<_>>().join(", "))]
    UnknownOil {
        /// The name.
        name: String,
        /// The oils known.
        known: Vec<String>,
    },
}

/// A number as people write it: 0.01, 5, 1e7.
fn short(x: f64) -> String {
    if x != 0.0 && (x.abs() >= 1e5 || x.abs() < 1e-3) {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

impl ParamError {
    /// The parameter this error is about.
    pub fn key(&self) -> &str {
        match self {
            ParamError::UnknownKey { key, .. }
            | ParamError::WrongType { key, .. }
            | ParamError::NonFinite { key, .. }
            | ParamError::OutOfRange { key, .. }
            | ParamError::BadValue { key, .. }
            | ParamError::Implausible { key, .. } => key,
            ParamError::Missing { key } => key,
            ParamError::StopOutsideStroke { .. } => "H",
            ParamError::UnknownOil { .. } => "oil",
        }
    }

    /// Every key that may have caused this error, most likely first: the key itself, the other
    /// keys of a check between keys, and `oil` for a property that defaults to the oil's. A
    /// spec reader points at the first of them that the user wrote.
    pub fn related_keys(&self) -> Vec<&str> {
        use super::params::{CROSS_CHECKS, FROM_OIL, KEYS};
        if let ParamError::StopOutsideStroke { .. } = self {
            return vec!["H", "direction", "speed", "t_move", "t_ramp", "stroke"];
        }
        let key = self.key();
        if let Some((_, keys)) = CROSS_CHECKS.iter().find(|(k, _)| *k == key) {
            return keys.to_vec();
        }
        if FROM_OIL.contains(&key) {
            return vec![key, "oil"];
        }
        if KEYS.iter().any(|k| k.key == key) {
            vec![key]
        } else {
            vec![]
        }
    }
}
