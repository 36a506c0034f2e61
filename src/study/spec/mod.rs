//! Sweep specs: the TOML file that describes a design-space study, parsed and strictly validated.
//!
//! A spec is read with [`Spec::from_file`] (or [`Spec::parse`] for text) and turned into a
//! lazily decoded run list by [`crate::study::Plan`]. `sweeps/README.md` is the user reference;
//! this is the summary.
//!
//! ```toml
//! name = "example"                 # required, non-empty
//! description = "what and why"     # optional
//! skip_invalid = false             # optional: drop invalid grid points instead of failing
//!
//! [base]                           # fixed values over the model defaults (any parameter key)
//! t_end = 15
//! oil = "ISO VG32"
//!
//! [[grid]]                         # a Cartesian product; keys in file order, first outermost
//! H = { linspace = [0.2, 9.8, 49] }
//! direction = ["hoist", "lower"]
//! bore = [0.25, 0.3, 0.35]
//!
//! [[grid]]                         # another block, appended after the first
//! H = [5]
//! direction = ["hoist"]
//! k_delta = { logspace = [2e3, 4e4, 5] }
//!
//! [oils."My oil"]                  # a custom oil, usable by name in [base] and grids
//! density = 870.0
//! viscosity_cst = 32.0
//! bulk_modulus = 1.5e9
//!
//! [solver]                         # over SolverSettings::default()
//! method = "dop853"
//! rtol = 2e-8
//!
//! [output]
//! timeseries = false
//! sample_dt = 0.001
//! ```
//!
//! ## Grid values
//! A grid value is a non-empty list (numbers, TOML integers included, or strings for `oil` and
//! `direction`) or one generator:
//! - `{ linspace = [a, b, n] }`: n points from a to b inclusive, a + (b − a)·i/(n − 1), the last
//!   exactly b (the formula of [`crate::study::values::linspace`]);
//! - `{ logspace = [a, b, n] }`: a and b are the END VALUES (not exponents), a, b > 0:
//!   a·(b/a)^(i/(n − 1)), the first exactly a and the last exactly b;
//! - `{ range = [a, b, step] }`: a + i·step for i = 0, 1, … while it does not pass b; b is
//!   included when it is hit to within 1e-9·|step| (and is then exactly b). A zero step, or one
//!   whose sign does not lead from a to b, is an error.
//!
//! n must be a TOML integer ≥ 1 (n = 1 gives [a]). An axis may hold at most
//! [`MAX_AXIS_VALUES`] values.
//!
//! ## Run ids
//! Inside a `[[grid]]` block the product runs over the keys in file order with the FIRST key
//! OUTERMOST, as nested loops written in that order (the last key varies fastest). The plan is
//! the concatenation of the blocks in file order, and `run_id` is the 0-based index of a point in
//! that full product. It depends only on the spec text, so it is stable and identical on every
//! machine. With `skip_invalid = true` the invalid points are dropped but the remaining points
//! keep their index in the full product (the ids have gaps), so a point has the same id whether
//! or not skipping is on.
//!
//! ## Choices (where the format could go either way)
//! - A spec needs at least one `[[grid]]` block. An EMPTY `[[grid]]` block (no keys) is the empty
//!   product: exactly one run of `[base]`; that is how a single run is written.
//! - A key may not be both in `[base]` and in a `[[grid]]` block: the grid would silently
//!   override the base value. Different blocks may sweep the same key.
//! - Every block must get `H` and `direction` from itself or from `[base]`.
//! - A custom oil may not reuse a built-in oil's name (that would silently change what
//!   "ISO VG32" means in the results).
//! - `[solver] max_steps` accepts an integer or an integral float (`1e6`).
//!
//! ## Errors
//! Every [`SpecError`] names the file, the 1-based line, and the key (dotted, e.g.
//! `grid[0].rod`, `base.H`, `oils."My oil".density`), plus the allowed values or range where
//! there is one, and a `did you mean` suggestion for unknown keys. Missing top-level keys are
//! reported at line 1; a missing field of a table at the line of its header.

mod reader;

use crate::model::{Oil, OilCatalog, Params, Value};
use crate::simulate::SolverSettings;
use std::fmt;
use std::path::{Path, PathBuf};
use reader::Parser;

pub use crate::study::values::MAX_AXIS_VALUES;

/// A bad sweep spec: where (file, line), which key, and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct SpecError {
    /// The file as the caller named it.
    pub file: String,
    /// 1-based line; `None` only when the file could not be read.
    pub line: Option<usize>,
    /// The dotted key, e.g. `grid[0].rod`.
    pub key: Option<String>,
    /// What is wrong, with the allowed values or range where there is one.
    pub message: String,
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        f.write_str(": ")?;
        if let Some(key) = &self.key {
            write!(f, "key `{key}`: ")?;
        }
        f.write_str(&self.message)
    }
}

/// `[output]`: what to write besides the run table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputSettings {
    /// Write each run's sampled time series.
    pub timeseries: bool,
    /// Sampling step of the time series, s.
    pub sample_dt: f64,
    /// Runs per part file (default: 4096, or 32 with time series).
    pub chunk_runs: Option<usize>,
}

impl Default for OutputSettings {
    fn default() -> Self {
        OutputSettings { timeseries: false, sample_dt: 0.001, chunk_runs: None }
    }
}

/// A fixed value from `[base]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// The parameter key.
    pub key: &'static str,
    /// Its value.
    pub value: Value,
    /// Line of the key.
    pub line: usize,
}

/// How an axis's values were written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Generator {
    /// An explicit list.
    List,
    /// `{ linspace = [a, b, n] }`.
    Linspace {
        /// The first value.
        a: f64,
        /// The last value.
        b: f64,
        /// The number of points.
        n: usize,
    },
    /// `{ logspace = [a, b, n] }` (end values, not exponents).
    Logspace {
        /// The first value.
        a: f64,
        /// The last value.
        b: f64,
        /// The number of points.
        n: usize,
    },
    /// `{ range = [a, b, step] }`.
    Range {
        /// The first value.
        a: f64,
        /// The bound the values do not pass.
        b: f64,
        /// The increment.
        step: f64,
    },
}

/// One key of a `[[grid]]` block and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The parameter key swept.
    pub key: &'static str,
    /// Its values, in order.
    pub values: Vec<Value>,
    /// How the values were written.
    pub generator: Generator,
    /// Line of the key.
    pub line: usize,
}

/// One `[[grid]]` block.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// 0-based position among the blocks.
    pub index: usize,
    /// Line of the `[[grid]]` header.
    pub line: usize,
    /// In file order: the first is the outermost loop.
    pub axes: Vec<Axis>,
}

impl Grid {
    /// The number of points of this block (1 for an empty block), `None` on u64 overflow.
    pub fn count(&self) -> Option<u64> {
        self.axes.iter().try_fold(1u64, |acc, a| acc.checked_mul(a.values.len() as u64))
    }
}

/// A parsed, validated sweep spec.
#[derive(Debug, Clone)]
pub struct Spec {
    /// The file as the caller named it (used in every message).
    pub file: PathBuf,
    /// The spec's `name`.
    pub name: String,
    /// The optional `description`.
    pub description: Option<String>,
    /// Drop invalid grid points instead of failing (`skip_invalid`).
    pub skip_invalid: bool,
    /// `[base]`, in file order.
    pub base: Vec<Setting>,
    /// The `[[grid]]` blocks, in file order.
    pub grids: Vec<Grid>,
    /// The `[oils.NAME]` definitions, in file order.
    pub custom_oils: Vec<Oil>,
    /// Built-in oils plus the custom ones.
    pub oils: OilCatalog,
    /// `[solver]` applied over [`SolverSettings::default()`].
    pub solver: SolverSettings,
    /// `[output]`, over [`OutputSettings::default()`].
    pub output: OutputSettings,
    /// The raw TOML text.
    pub text: String,
    /// sha256 of `text`, lowercase hex.
    pub sha256: String,
    /// Line of the `[oils.NAME]` headers, parallel to `custom_oils`.
    pub oil_lines: Vec<usize>,
}

impl Spec {
    /// Read and parse a spec file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Spec, SpecError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| SpecError {
            file: path.display().to_string(),
            line: None,
            key: None,
            message: format!("cannot read the spec: {e}"),
        })?;
        Spec::parse(&text, path)
    }

    /// Parse spec text; `file` names it in messages.
    pub fn parse(text: &str, file: impl AsRef<Path>) -> Result<Spec, SpecError> {
        Parser::new(text, file.as_ref()).run()
    }

    /// An error about this spec.
    pub fn error(&self, line: usize, key: Option<String>, message: impl Into<String>) -> SpecError {
        SpecError { file: self.file.display().to_string(), line: Some(line), key, message: message.into() }
    }

    /// The `[base]` setting of `key`, if any.
    pub fn base_setting(&self, key: &str) -> Option<&Setting> {
        self.base.iter().find(|s| s.key == key)
    }

    /// Model defaults with `[base]` applied.
    pub fn base_params(&self) -> Params {
        let mut p = Params::default();
        for s in &self.base {
            p.set(s.key, s.value.clone()).expect("[base] values are validated at parse time");
        }
        p
    }
}

