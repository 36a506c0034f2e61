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
//! n must be a TOML integer ≥ 1 (n = 1 gives `[a]`). An axis may hold at most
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

/// The plausible natural frequencies of a hoist's gate and structure, Hz: a `[resonance]` band
/// outside it is refused (unless `allow_implausible`), with a mHz hint.
pub const BAND_PLAUSIBLE_HZ: (f64, f64) = (0.01, 1000.0);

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
    /// Line of `sample_dt` in the spec, when it is written there (for messages; not part of the
    /// plan).
    pub sample_dt_line: Option<usize>,
    /// Line of `chunk_runs` in the spec, when it is written there (for messages; not part of the
    /// plan).
    pub chunk_runs_line: Option<usize>,
}

impl Default for OutputSettings {
    fn default() -> Self {
        OutputSettings { timeseries: false, sample_dt: 0.001, chunk_runs: None, sample_dt_line: None, chunk_runs_line: None }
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
    /// `[solver] audit`: how many runs the dataset audits (docs/MODEL.md, "The accuracy
    /// audit"); `None` for the default ([`crate::runner::audit::default_count`]), 0 for none.
    /// Not part of the plan (like the criteria): it changes no run.
    pub audit: Option<u64>,
    /// `[output]`, over [`OutputSettings::default()`].
    pub output: OutputSettings,
    /// The raw TOML text.
    pub text: String,
    /// sha256 of `text`, lowercase hex.
    pub sha256: String,
    /// Line of the `[oils.NAME]` headers, parallel to `custom_oils`.
    pub oil_lines: Vec<usize>,
    /// What is simulated: the cylinder, or an analytic test function of a sensitivity study.
    pub model: ModelKind,
    /// `[sensitivity]` with `[factors]`, when the spec is a sensitivity study (then `grids` is
    /// empty).
    pub sensitivity: Option<SensitivitySpec>,
    /// `[resonance] bands`: the structure's natural-frequency bands, Hz (empty: no resonance
    /// columns).
    pub resonance: Vec<(f64, f64)>,
    /// Line of each band, parallel to `resonance`.
    pub resonance_lines: Vec<usize>,
    /// `[criteria]`: limits on output columns, in spec order (see [`crate::study::criteria`]).
    /// They do not change the plan: [`Spec::canonical`] leaves them out.
    pub criteria: Vec<crate::study::criteria::Criterion>,
    /// `allow_implausible = true`: values outside a key's plausible range are intended.
    pub allow_implausible: bool,
    /// `[envelope] design = [...]`: the design keys of a grid study (every other varying key is
    /// an operating condition). Left out of the plan, like the criteria.
    pub envelope: Option<EnvelopeSpec>,
}

/// `[envelope]`: which varying keys are the design (see `crate::envelope`).
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeSpec {
    /// The design keys, in spec order; each a varying key of the plan.
    pub design: Vec<&'static str>,
    /// Line of `design`.
    pub line: usize,
}

/// What a spec simulates (`model = ...` at the top; default `"cylinder"`).
#[derive(Debug, Clone, PartialEq)]
pub enum ModelKind {
    /// The hoist cylinder (docs/MODEL.md).
    Cylinder,
    /// The Ishigami function y = sin x1 + a sin² x2 + b x3⁴ sin x1 (`a`, `b` in `[base]`;
    /// defaults 7 and 0.1), factors `x1`, `x2`, `x3`: a check of the whole sensitivity pipeline
    /// against analytic indices.
    Ishigami {
        /// a.
        a: f64,
        /// b.
        b: f64,
    },
    /// The Sobol' G function y = Π (|4 x_i − 2| + a_i)/(1 + a_i), factors `x1`..`xk` on [0, 1],
    /// `a = [a_1, …, a_k]` in `[base]`.
    SobolG {
        /// a_i ≥ 0, one per factor.
        a: Vec<f64>,
    },
}

impl ModelKind {
    /// The name used in specs.
    pub fn as_str(&self) -> &'static str {
        match self {
            ModelKind::Cylinder => "cylinder",
            ModelKind::Ishigami { .. } => "ishigami",
            ModelKind::SobolG { .. } => "sobol_g",
        }
    }
    /// The factor names a test function takes (none for the cylinder, whose factors are keys).
    pub fn inputs(&self) -> Vec<String> {
        match self {
            ModelKind::Cylinder => vec![],
            ModelKind::Ishigami { .. } => (1..=3).map(|i| format!("x{i}")).collect(),
            ModelKind::SobolG { a } => (1..=a.len()).map(|i| format!("x{i}")).collect(),
        }
    }
    /// Evaluate a test function at `x` (NaN for the cylinder).
    pub fn eval(&self, x: &[f64]) -> f64 {
        match self {
            ModelKind::Cylinder => f64::NAN,
            ModelKind::Ishigami { a, b } => x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin(),
            ModelKind::SobolG { a } => x.iter().zip(a).map(|(&xi, &ai)| ((4.0 * xi - 2.0).abs() + ai) / (1.0 + ai)).product(),
        }
    }
}

/// Default `[sensitivity] replicates` of a Sobol' design (see sweeps/README.md): 8 independent
/// scrambles, whose Student-t interval covers at its nominal level (docs/MODEL.md, coverage).
pub const DEFAULT_REPLICATES: u64 = 8;

/// The sampling method of `[sensitivity]`.
#[derive(Debug, Clone, PartialEq)]
pub enum SaMethod {
    /// Saltelli's pick-freeze design on a scrambled Sobol' sequence.
    Sobol {
        /// Base samples N, a power of 2.
        n: u64,
        /// Also the BA blocks for second-order indices.
        second_order: bool,
        /// Seed of the scrambling.
        seed: u64,
        /// Independently scrambled replicates R (a power of 2, at most n; default
        /// [`DEFAULT_REPLICATES`]): the intervals come from their spread.
        replicates: u64,
    },
    /// Morris' elementary-effects screening.
    Morris {
        /// Trajectories.
        r: u64,
        /// Grid levels p (even).
        levels: u32,
        /// Seed of the trajectories.
        seed: u64,
    },
    /// A scrambled Sobol' sample of the factors (any n) for a polynomial chaos expansion.
    Pce {
        /// Points.
        n: u64,
        /// Seed of the scrambling.
        seed: u64,
        /// Independently scrambled replicates R (run j: point ⌊j/R⌋ of replicate j mod R).
        replicates: u64,
    },
    /// One-at-a-time central differences around `[base]`.
    Local {
        /// The factors, in order.
        factors: Vec<String>,
        /// Relative step h.
        step: f64,
    },
}

/// One `[factors]` entry.
#[derive(Debug, Clone, PartialEq)]
pub struct FactorSpec {
    /// The key (a model key, or `x1`.. for a test function).
    pub key: String,
    /// Its distribution.
    pub factor: crate::sensitivity::Factor,
    /// Line of the key.
    pub line: usize,
}

/// `[sensitivity]` and `[factors]`.
#[derive(Debug, Clone, PartialEq)]
pub struct SensitivitySpec {
    /// The method and its settings.
    pub method: SaMethod,
    /// The factors in file order (for `local`, in the order of `factors = [...]`, their
    /// distributions unused).
    pub factors: Vec<FactorSpec>,
    /// Sobol' factor groups (`[sensitivity] groups = { name = ["a", "b"] }`): (name, factors),
    /// in file order; empty without groups. A factor in no group is a group of its own.
    pub groups: Vec<(String, Vec<String>)>,
    /// Line of the `[sensitivity]` header.
    pub line: usize,
}

impl SensitivitySpec {
    /// The names of the indices (design columns of AB/BA): with groups, one per group in order
    /// of its first factor (an ungrouped factor under its own name); else the factor names.
    pub fn index_names(&self) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        for f in &self.factors {
            let n = self.groups.iter().find(|(_, fs)| fs.contains(&f.key)).map(|(g, _)| g.clone()).unwrap_or_else(|| f.key.clone());
            if !names.contains(&n) {
                names.push(n);
            }
        }
        names
    }

    /// With groups, the group index of each factor (numbered as [`Self::index_names`]).
    pub fn group_of_factors(&self) -> Option<Vec<usize>> {
        if self.groups.is_empty() {
            return None;
        }
        let names = self.index_names();
        Some(
            self.factors
                .iter()
                .map(|f| {
                    let n = self.groups.iter().find(|(_, fs)| fs.contains(&f.key)).map(|(g, _)| g.as_str()).unwrap_or(f.key.as_str());
                    names.iter().position(|x| x == n).expect("named above")
                })
                .collect(),
        )
    }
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

    /// The plan this spec describes, as canonical text: the model, `[base]`, the grids or the
    /// sensitivity design, the custom oils, `[solver]` and `[output]`, without names,
    /// descriptions, comments, layout or line numbers. Two specs with the same canonical text
    /// plan the same runs with the same settings, so a dataset's identity is its sha256
    /// ([`Spec::plan_sha256`]). With `without_n`, a Sobol' design's `n` is left out: specs that
    /// differ only in it plan prefixes of one another (extend n with `--resume`).
    pub fn canonical(&self, without_n: bool) -> String {
        use std::fmt::Write as _;
        let mut c = String::new();
        let _ = writeln!(c, "model {:?}", self.model);
        let _ = writeln!(c, "skip_invalid {}", self.skip_invalid);
        for b in &self.base {
            let _ = writeln!(c, "base {} = {:?}", b.key, b.value);
        }
        for g in &self.grids {
            let _ = writeln!(c, "grid {}", g.index);
            for a in &g.axes {
                let _ = writeln!(c, "  {} = {:?}", a.key, a.values);
            }
        }
        if let Some(sa) = &self.sensitivity {
            // One scrambled sequence (replicates = 1) keeps the text of the specs written before
            // replicates existed, so their datasets keep their identity.
            let reps = |r: u64| if r == 1 { String::new() } else { format!(", replicates: {r}") };
            let method = match (&sa.method, without_n) {
                (SaMethod::Sobol { second_order, seed, replicates, .. }, true) => format!("Sobol {{ second_order: {second_order}, seed: {seed}{} }}", reps(*replicates)),
                (SaMethod::Sobol { n, second_order, seed, replicates }, false) => format!("Sobol {{ n: {n}, second_order: {second_order}, seed: {seed}{} }}", reps(*replicates)),
                (SaMethod::Pce { n, seed, replicates }, _) => format!("Pce {{ n: {n}, seed: {seed}{} }}", reps(*replicates)),
                (m, _) => format!("{m:?}"),
            };
            let _ = writeln!(c, "sensitivity {method}");
            for f in &sa.factors {
                let _ = writeln!(c, "  {} = {:?}", f.key, f.factor.dist());
            }
            if !sa.groups.is_empty() {
                let _ = writeln!(c, "  groups {:?}", sa.groups);
            }
        }
        for o in &self.custom_oils {
            let _ = writeln!(c, "oil {o:?}");
        }
        let _ = writeln!(c, "resonance {:?}", self.resonance);
        let _ = writeln!(c, "solver {:?}", self.solver);
        // The settings without their lines, in the text of the settings before lines existed.
        let o = &self.output;
        let _ = writeln!(c, "output OutputSettings {{ timeseries: {:?}, sample_dt: {:?}, chunk_runs: {:?} }}", o.timeseries, o.sample_dt, o.chunk_runs);
        c
    }

    /// sha256 of [`Spec::canonical`] (`without_n` as there), lowercase hex.
    pub fn plan_sha256(&self, without_n: bool) -> String {
        use sha2::{Digest, Sha256};
        Sha256::digest(self.canonical(without_n).as_bytes()).iter().map(|b| format!("{b:02x}")).collect()
    }

    /// A Sobol' design's base samples n, if the spec is one.
    pub fn sobol_n(&self) -> Option<u64> {
        match self.sensitivity.as_ref().map(|s| &s.method) {
            Some(SaMethod::Sobol { n, .. }) => Some(*n),
            _ => None,
        }
    }

    /// Every value the spec writes, against its key's plausible range (the key table): the
    /// `[base]` values, every grid value, the custom oils' properties, and the ends of every
    /// factor's support. The first implausible one is an error at its line, with a hint at the
    /// unit mistake. A no-op with `allow_implausible` or for a test-function model.
    pub fn check_plausible(&self) -> Result<(), SpecError> {
        use crate::model::params::{check_plausible, key_spec};
        if self.allow_implausible || self.model != ModelKind::Cylinder {
            return Ok(());
        }
        let check = |key: &str, x: f64, line: usize, path: String| -> Result<(), SpecError> {
            match key_spec(key) {
                Ok(k) => check_plausible(k, x).map_err(|e| self.error(line, Some(path), e.to_string())),
                Err(_) => Ok(()),
            }
        };
        for b in &self.base {
            if let Value::Num(x) = b.value {
                check(b.key, x, b.line, format!("base.{}", b.key))?;
            }
        }
        for g in &self.grids {
            for a in &g.axes {
                for v in &a.values {
                    if let Value::Num(x) = v {
                        check(a.key, *x, a.line, format!("grid[{}].{}", g.index, a.key))?;
                    }
                }
            }
        }
        // Resonance bands: a hoist's gate and structure have natural frequencies of a fraction of
        // a hertz to some hundreds; thousands are mHz typed for Hz (or a typo).
        for (&(lo, hi), &line) in self.resonance.iter().zip(&self.resonance_lines) {
            if !(lo >= BAND_PLAUSIBLE_HZ.0 && hi <= BAND_PLAUSIBLE_HZ.1) {
                let hint = if hi > BAND_PLAUSIBLE_HZ.1 && hi * 1e-3 <= BAND_PLAUSIBLE_HZ.1 && lo * 1e-3 >= BAND_PLAUSIBLE_HZ.0 {
                    format!(": did you mean mHz? (give Hz: [{lo}, {hi}] mHz = [{}, {}] Hz)", lo * 1e-3, hi * 1e-3)
                } else {
                    String::new()
                };
                return Err(self.error(
                    line,
                    Some("resonance.bands".into()),
                    format!(
                        "[{lo}, {hi}] Hz is outside the plausible range [{}, {}] Hz{hint}; if it is intended, set `allow_implausible = true` at the top of the spec (or pass --allow-implausible)",
                        BAND_PLAUSIBLE_HZ.0, BAND_PLAUSIBLE_HZ.1
                    ),
                ));
            }
        }
        for (o, &line) in self.custom_oils.iter().zip(&self.oil_lines) {
            for (k, x) in [("bulk_modulus", o.bulk_modulus), ("density", o.density), ("viscosity_cst", o.viscosity_cst)] {
                check(k, x, line, format!("oils.{:?}.{k}", o.name))?;
            }
        }
        if let Some(sa) = &self.sensitivity {
            if matches!(sa.method, SaMethod::Local { .. }) {
                return Ok(());
            }
            for f in &sa.factors {
                let path = format!("factors.{}", f.key);
                match f.factor.support() {
                    crate::sensitivity::Support::Interval { lo, hi } => {
                        for x in [lo, hi].into_iter().filter(|x| x.is_finite()) {
                            check(&f.key, x, f.line, path.clone())?;
                        }
                    }
                    crate::sensitivity::Support::Set(values) => {
                        for x in values.iter().filter_map(|v| v.as_f64()) {
                            check(&f.key, x, f.line, path.clone())?;
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// The keys that take more than one value over the plan, in first-appearance order: the
    /// keys of the `[[grid]]` axes whose values (with the `[base]` or default value in blocks
    /// that do not sweep them) are not all equal, or the factors of a sensitivity design.
    pub fn varying_keys(&self) -> Vec<&'static str> {
        if let Some(sa) = &self.sensitivity {
            return sa.factors.iter().filter_map(|f| crate::model::params::key_spec(&f.key).ok().map(|k| k.key)).collect();
        }
        let mut keys: Vec<&'static str> = Vec::new();
        for g in &self.grids {
            for a in &g.axes {
                if !keys.contains(&a.key) {
                    keys.push(a.key);
                }
            }
        }
        keys.retain(|&k| {
            let mut seen: Vec<Value> = Vec::new();
            for g in &self.grids {
                let vals: Vec<Value> = match g.axes.iter().find(|a| a.key == k) {
                    Some(a) => a.values.clone(),
                    // A block that does not sweep the key runs its [base] or default value.
                    None => vec![self.base_setting(k).map(|s| s.value.clone()).unwrap_or_else(|| Value::Str("(default)".into()))],
                };
                for v in vals {
                    if !seen.contains(&v) {
                        seen.push(v);
                    }
                }
            }
            seen.len() > 1
        });
        keys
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

