//! The TOML reader of a spec: spans to lines, strict key checking, and every value validated
//! where it is written, so each error names file:line and the dotted key.

use super::{Axis, EnvelopeSpec, FactorSpec, Generator, Grid, ModelKind, OutputSettings, SaMethod, SensitivitySpec, DEFAULT_REPLICATES, Setting, Spec, SpecError};
use crate::sensitivity::{Dist, Factor, FactorValue, DEFAULT_LOCAL_STEP};
use crate::model::params::{key_spec, suggest, KeyKind};
use crate::model::{Oil, OilCatalog, ParamError, Params, Value, BUILTIN_OILS};
use crate::simulate::{MethodKind, SolverSettings};
use crate::study::values::{linspace, logspace, range, MAX_AXIS_VALUES};
use crate::study::criteria::Criterion;
use sha2::{Digest, Sha256};
use std::path::Path;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// 1-based line of each byte offset.
struct Lines {
    starts: Vec<usize>,
}

impl Lines {
    fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        Lines { starts }
    }
    fn line(&self, offset: usize) -> usize {
        self.starts.partition_point(|&s| s <= offset)
    }
}

const TOP_KEYS: &[&str] = &["name", "description", "model", "skip_invalid", "allow_implausible", "base", "grid", "sensitivity", "factors", "resonance", "criteria", "envelope", "oils", "solver", "output"];
const MODELS: &[&str] = &["cylinder", "ishigami", "sobol_g"];
const METHODS: &[&str] = &["sobol", "morris", "local", "pce"];
const DISTRIBUTIONS: &[&str] = &["uniform", "loguniform", "normal", "triangular", "choice"];
const OIL_KEYS: &[&str] = &["density", "viscosity_cst", "bulk_modulus"];
const SOLVER_KEYS: &[&str] = &["method", "rtol", "atol_x", "atol_v", "atol_p", "max_steps", "audit"];
const OUTPUT_KEYS: &[&str] = &["timeseries", "sample_dt", "chunk_runs"];
const GENERATORS: &[&str] = &["linspace", "logspace", "range"];

/// The top-level entries of a spec, each checked for its type ([`Parser::top_level`]).
#[derive(Default)]
struct TopLevel<'a, 'i> {
    /// `name`, with its offset.
    name: Option<(String, usize)>,
    description: Option<String>,
    skip_invalid: bool,
    allow_implausible: bool,
    base: Option<&'a DeTable<'i>>,
    grid: Option<&'a Spanned<DeValue<'i>>>,
    oils: Option<&'a DeTable<'i>>,
    /// A table with the offset of its header (as `model`, `sensitivity`, `factors`, `envelope`).
    solver: Option<(&'a DeTable<'i>, usize)>,
    output: Option<&'a DeTable<'i>>,
    model: Option<(String, usize)>,
    sensitivity: Option<(&'a DeTable<'i>, usize)>,
    factors: Option<(&'a DeTable<'i>, usize)>,
    /// Read as soon as it is met, with the line of each band.
    resonance: Vec<(f64, f64)>,
    resonance_lines: Vec<usize>,
    criteria: Option<&'a DeTable<'i>>,
    envelope: Option<(&'a DeTable<'i>, usize)>,
}

pub(super) struct Parser<'t> {
    text: &'t str,
    file: &'t Path,
    lines: Lines,
}

/// A key as written in a dotted path: bare if it can be, quoted otherwise.
fn path_part(key: &str) -> String {
    if !key.is_empty() && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        key.to_string()
    } else {
        format!("{key:?}")
    }
}

fn unknown_key_message(key: &str, allowed: &[&str]) -> String {
    let hint = suggest(key, allowed.iter().copied()).map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default();
    format!("unknown key `{key}`{hint}; allowed keys: {}", allowed.join(", "))
}

fn parse_float(s: &str) -> f64 {
    let s = s.replace('_', "");
    let (neg, body) = match s.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, s.strip_prefix('+').unwrap_or(&s)),
    };
    let x = match body {
        "nan" => f64::NAN,
        "inf" => f64::INFINITY,
        _ => body.parse::<f64>().unwrap_or(f64::NAN),
    };
    if neg {
        -x
    } else {
        x
    }
}

fn parse_int(v: &toml::de::DeInteger<'_>) -> Option<i128> {
    i128::from_str_radix(&v.as_str().replace('_', ""), v.radix()).ok()
}

/// A TOML number (integer or float) as f64, `None` for any other type.
fn number(v: &DeValue<'_>) -> Option<f64> {
    match v {
        DeValue::Integer(i) => parse_int(i).map(|i| i as f64),
        DeValue::Float(f) => Some(parse_float(f.as_str())),
        _ => None,
    }
}

fn type_name(v: &DeValue<'_>) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a float",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a datetime",
        DeValue::Array(_) => "a list",
        DeValue::Table(_) => "a table",
    }
}

impl<'t> Parser<'t> {
    pub(super) fn new(text: &'t str, file: &'t Path) -> Self {
        Parser { text, file, lines: Lines::new(text) }
    }

    fn err_at(&self, offset: usize, key: impl Into<Option<String>>, message: impl Into<String>) -> SpecError {
        SpecError {
            file: self.file.display().to_string(),
            line: Some(self.lines.line(offset)),
            key: key.into(),
            message: message.into(),
        }
    }

    fn line(&self, offset: usize) -> usize {
        self.lines.line(offset)
    }

    fn table<'a, 'i>(&self, key: &str, v: &'a Spanned<DeValue<'i>>, hint: &str) -> Result<&'a DeTable<'i>, SpecError> {
        match v.get_ref() {
            DeValue::Table(t) => Ok(t),
            other => Err(self.err_at(v.span().start, key.to_string(), format!("expected a table ({hint}), found {}", type_name(other)))),
        }
    }

    fn string(&self, key: &str, v: &Spanned<DeValue<'_>>) -> Result<String, SpecError> {
        match v.get_ref() {
            DeValue::String(s) => Ok(s.to_string()),
            other => Err(self.err_at(v.span().start, key.to_string(), format!("expected a string, found {}", type_name(other)))),
        }
    }

    fn boolean(&self, key: &str, v: &Spanned<DeValue<'_>>) -> Result<bool, SpecError> {
        match v.get_ref() {
            DeValue::Boolean(b) => Ok(*b),
            other => Err(self.err_at(v.span().start, key.to_string(), format!("expected true or false, found {}", type_name(other)))),
        }
    }

    /// A finite number.
    fn finite(&self, key: &str, v: &Spanned<DeValue<'_>>) -> Result<f64, SpecError> {
        let x = number(v.get_ref()).ok_or_else(|| {
            self.err_at(v.span().start, key.to_string(), format!("expected a number, found {}", type_name(v.get_ref())))
        })?;
        if !x.is_finite() {
            return Err(self.err_at(v.span().start, key.to_string(), format!("{x} is not a finite number")));
        }
        Ok(x)
    }

    pub(super) fn run(self) -> Result<Spec, SpecError> {
        let doc = self.document()?;
        let top = self.top_level(doc.get_ref())?;
        let name = self.name(top.name)?;
        // Oils first: base and grids may name them wherever they are in the file.
        let (catalog, custom_oils, oil_lines) = self.oils(top.oils)?;
        let (solver, audit) = match top.solver {
            Some((t, at)) => self.solver(t, at)?,
            None => (SolverSettings::default(), None),
        };
        let output = match top.output {
            Some(t) => self.output(t)?,
            None => OutputSettings::default(),
        };
        let (model, base_settings) = self.model_and_base(top.model, top.base, &catalog)?;
        let (grids, sensitivity) = self.study(top.grid, top.sensitivity, top.factors, &base_settings, &catalog, &model)?;
        let criteria = match top.criteria {
            Some(t) => self.criteria(t, &model)?,
            None => Vec::new(),
        };

        let sha256 = Sha256::digest(self.text.as_bytes()).iter().map(|b| format!("{b:02x}")).collect();
        let mut spec = Spec {
            file: self.file.to_path_buf(),
            name,
            description: top.description,
            skip_invalid: top.skip_invalid,
            base: base_settings,
            grids,
            custom_oils,
            oils: catalog,
            solver,
            audit,
            output,
            text: self.text.to_string(),
            sha256,
            oil_lines,
            model,
            sensitivity,
            resonance: top.resonance,
            resonance_lines: top.resonance_lines,
            criteria,
            allow_implausible: top.allow_implausible,
            envelope: None,
        };
        if let Some((t, at)) = top.envelope {
            spec.envelope = Some(self.envelope(t, at, &spec)?);
        }
        Ok(spec)
    }

    /// The TOML document, a syntax error at its line (with the offending key when it is one).
    fn document(&self) -> Result<Spanned<DeTable<'t>>, SpecError> {
        DeTable::parse(self.text).map_err(|e| {
            let offset = e.span().map(|s| s.start).unwrap_or(0);
            let key = e
                .span()
                .and_then(|s| self.text.get(s))
                .filter(|k| !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-'))
                .map(str::to_string);
            self.err_at(offset, key, format!("TOML syntax error: {}", e.message()))
        })
    }

    /// The top-level keys, each checked for its type in file order (unknown keys refused); the
    /// tables are read later, in the order [`Parser::run`] needs them, except `[resonance]`.
    fn top_level<'a, 'i>(&self, root: &'a DeTable<'i>) -> Result<TopLevel<'a, 'i>, SpecError> {
        let mut top = TopLevel::default();
        for (k, v) in root.iter() {
            let key: &str = k.get_ref();
            match key {
                "name" => top.name = Some((self.string(key, v)?, v.span().start)),
                "description" => top.description = Some(self.string(key, v)?),
                "skip_invalid" => top.skip_invalid = self.boolean(key, v)?,
                "allow_implausible" => top.allow_implausible = self.boolean(key, v)?,
                "base" => top.base = Some(self.table(key, v, "write [base]")?),
                "grid" => top.grid = Some(v),
                "oils" => top.oils = Some(self.table(key, v, "write [oils.NAME] tables")?),
                "solver" => top.solver = Some((self.table(key, v, "write [solver]")?, v.span().start)),
                "output" => top.output = Some(self.table(key, v, "write [output]")?),
                "model" => top.model = Some((self.string(key, v)?, v.span().start)),
                "sensitivity" => top.sensitivity = Some((self.table(key, v, "write [sensitivity]")?, v.span().start)),
                "factors" => top.factors = Some((self.table(key, v, "write [factors]")?, v.span().start)),
                "resonance" => (top.resonance, top.resonance_lines) = self.resonance(self.table(key, v, "write [resonance] with bands = [[lo, hi], ...]")?, v.span().start)?,
                "criteria" => top.criteria = Some(self.table(key, v, "write [criteria] with column = { min = ..., max = ... }")?),
                "envelope" => top.envelope = Some((self.table(key, v, "write [envelope] with design = [\"bore\", \"rod\"]")?, v.span().start)),
                other => return Err(self.err_at(k.span().start, path_part(other), unknown_key_message(other, TOP_KEYS))),
            }
        }
        Ok(top)
    }

    /// `name = "..."`: present and not blank.
    fn name(&self, name: Option<(String, usize)>) -> Result<String, SpecError> {
        match name {
            None => Err(self.err_at(0, "name".to_string(), "missing: every spec needs a `name = \"...\"` at the top")),
            Some((n, at)) if n.trim().is_empty() => Err(self.err_at(at, "name".to_string(), "must not be empty")),
            Some((n, _)) => Ok(n),
        }
    }

    /// `[oils.NAME]` tables: the catalog with the custom oils defined, the custom oils, and the
    /// line of each.
    fn oils(&self, oils: Option<&DeTable<'_>>) -> Result<(OilCatalog, Vec<Oil>, Vec<usize>), SpecError> {
        let mut catalog = OilCatalog::default();
        let mut custom_oils = Vec::new();
        let mut oil_lines = Vec::new();
        let Some(oils) = oils else {
            return Ok((catalog, custom_oils, oil_lines));
        };
        for (k, v) in oils.iter() {
            let oil_name: &str = k.get_ref();
            let path = format!("oils.{}", path_part(oil_name));
            let t = self.table(&path, v, "write [oils.NAME] with density, viscosity_cst, bulk_modulus")?;
            if BUILTIN_OILS.iter().any(|(b, ..)| *b == oil_name) {
                return Err(self.err_at(
                    k.span().start,
                    path,
                    format!("{oil_name:?} is a built-in oil and cannot be redefined; give the custom oil another name"),
                ));
            }
            let [density, viscosity_cst, bulk_modulus] = self.oil_fields(&path, t, v.span().start)?;
            let oil = Oil { name: oil_name.to_string(), density, viscosity_cst, bulk_modulus };
            catalog.define(oil.clone()).map_err(|e| self.err_at(v.span().start, path.clone(), e.to_string()))?;
            custom_oils.push(oil);
            oil_lines.push(self.line(v.span().start));
        }
        Ok((catalog, custom_oils, oil_lines))
    }

    /// The fields of one custom oil, in [`OIL_KEYS`] order: each present, finite and positive.
    fn oil_fields(&self, path: &str, t: &DeTable<'_>, at: usize) -> Result<[f64; 3], SpecError> {
        let mut fields: [Option<f64>; 3] = [None; 3];
        for (fk, fv) in t.iter() {
            let field: &str = fk.get_ref();
            let fpath = format!("{path}.{}", path_part(field));
            let Some(i) = OIL_KEYS.iter().position(|&o| o == field) else {
                return Err(self.err_at(fk.span().start, fpath, unknown_key_message(field, OIL_KEYS)));
            };
            let x = self.finite(&fpath, fv)?;
            if x <= 0.0 {
                return Err(self.err_at(fv.span().start, fpath, format!("{x} is outside the allowed range (0, inf): oil properties must be positive")));
            }
            fields[i] = Some(x);
        }
        for (i, f) in fields.iter().enumerate() {
            if f.is_none() {
                return Err(self.err_at(at, format!("{path}.{}", OIL_KEYS[i]), format!("missing: a custom oil needs all of {}", OIL_KEYS.join(", "))));
            }
        }
        Ok(fields.map(Option::unwrap))
    }

    /// `model = "..."` and its `[base]`: a test function's constants, or the cylinder's base
    /// parameter settings.
    fn model_and_base(&self, model: Option<(String, usize)>, base: Option<&DeTable<'_>>, catalog: &OilCatalog) -> Result<(ModelKind, Vec<Setting>), SpecError> {
        let model = self.model(model)?;
        if model == ModelKind::Cylinder {
            let settings = match base {
                Some(base) => self.base_settings(base, catalog)?,
                None => Vec::new(),
            };
            return Ok((model, settings));
        }
        let model = match base {
            Some(base) => self.test_function_base(model, base)?,
            None => model,
        };
        if let ModelKind::SobolG { a } = &model {
            if a.is_empty() {
                return Err(self.err_at(0, "base.a".to_string(), "missing: model = \"sobol_g\" needs `a = [a_1, ..., a_k]` in [base] (one a_i >= 0 per factor)"));
            }
        }
        Ok((model, Vec::new()))
    }

    /// The model named by `model = "..."` (the cylinder without it), test functions with their
    /// default constants.
    fn model(&self, model: Option<(String, usize)>) -> Result<ModelKind, SpecError> {
        let Some((m, at)) = model else {
            return Ok(ModelKind::Cylinder);
        };
        match m.as_str() {
            "cylinder" => Ok(ModelKind::Cylinder),
            "ishigami" => Ok(ModelKind::Ishigami { a: 7.0, b: 0.1 }),
            "sobol_g" => Ok(ModelKind::SobolG { a: Vec::new() }),
            other => {
                let hint = suggest(other, MODELS.iter().copied()).map(|s| format!(" (did you mean {s:?}?)")).unwrap_or_default();
                Err(self.err_at(at, "model".to_string(), format!("unknown model {other:?}{hint}; allowed: {}", MODELS.join(", "))))
            }
        }
    }

    /// The cylinder's `[base]`: one value per parameter key, in file order.
    fn base_settings(&self, base: &DeTable<'_>, catalog: &OilCatalog) -> Result<Vec<Setting>, SpecError> {
        let mut settings = Vec::new();
        for (k, v) in base.iter() {
            let key: &str = k.get_ref();
            let path = format!("base.{}", path_part(key));
            let spec = key_spec(key).map_err(|e| self.err_at(k.span().start, path.clone(), unknown_param(e)))?;
            let value = match v.get_ref() {
                DeValue::Array(_) | DeValue::Table(_) => {
                    return Err(self.err_at(
                        v.span().start,
                        path,
                        format!(
                            "expected a single {} in [base], found {}; to sweep `{key}`, put the list in a [[grid]] block",
                            kind_name(spec.kind),
                            type_name(v.get_ref())
                        ),
                    ))
                }
                _ => self.value(&path, spec.key, v, catalog)?,
            };
            settings.push(Setting { key: spec.key, value, line: self.line(k.span().start) });
        }
        Ok(settings)
    }

    /// The kind of study: `[[grid]]` blocks (the cylinder only) or one `[sensitivity]` table
    /// with its `[factors]`, never both, never neither.
    fn study(
        &self,
        grid: Option<&Spanned<DeValue<'_>>>,
        sensitivity: Option<(&DeTable<'_>, usize)>,
        factors: Option<(&DeTable<'_>, usize)>,
        base: &[Setting],
        catalog: &OilCatalog,
        model: &ModelKind,
    ) -> Result<(Vec<Grid>, Option<SensitivitySpec>), SpecError> {
        if let (Some(_), Some((_, at))) = (grid, &sensitivity) {
            return Err(self.err_at(*at, "sensitivity".to_string(), "a spec has either [[grid]] blocks or one [sensitivity] table, never both"));
        }
        if let (Some((_, at)), None) = (&factors, &sensitivity) {
            return Err(self.err_at(*at, "factors".to_string(), "[factors] belongs to a sensitivity study: add a [sensitivity] table (method = \"sobol\", \"morris\" or \"local\")"));
        }
        match (grid, sensitivity) {
            (_, Some((t, at))) => Ok((Vec::new(), Some(self.sensitivity(t, at, factors, base, catalog, model)?))),
            (Some(g), None) if *model == ModelKind::Cylinder => Ok((self.grids(g, base, catalog)?, None)),
            (_, None) if *model != ModelKind::Cylinder => Err(self.err_at(
                0,
                "sensitivity".to_string(),
                format!("missing: model = {:?} is a sensitivity test function and needs a [sensitivity] table with [factors]", model.as_str()),
            )),
            (_, None) => Err(self.err_at(
                0,
                "grid".to_string(),
                "missing: a spec needs at least one [[grid]] block (an empty [[grid]] block is one run of [base]) or a [sensitivity] table",
            )),
        }
    }

    /// `[envelope] design = ["bore", "rod"]`: parameter keys, each varying over the grid.
    fn envelope(&self, t: &DeTable<'_>, header: usize, spec: &Spec) -> Result<EnvelopeSpec, SpecError> {
        let mut design = None;
        for (k, v) in t.iter() {
            let key: &str = k.get_ref();
            if key != "design" {
                return Err(self.err_at(k.span().start, format!("envelope.{}", path_part(key)), unknown_key_message(key, &["design"])));
            }
            design = Some(v);
        }
        let Some(v) = design else {
            return Err(self.err_at(header, "envelope.design".to_string(), "missing: give the design keys, e.g. design = [\"bore\", \"rod\"]"));
        };
        let path = "envelope.design".to_string();
        if spec.sensitivity.is_some() {
            return Err(self.err_at(v.span().start, path, "[envelope] is for [[grid]] studies (a design per combination of the design keys' grid values), not a [sensitivity] table"));
        }
        let varying = spec.varying_keys();
        let DeValue::Array(items) = v.get_ref() else {
            return Err(self.err_at(v.span().start, path, format!("expected a list of key names such as [\"bore\", \"rod\"], found {}", type_name(v.get_ref()))));
        };
        if items.is_empty() {
            return Err(self.err_at(v.span().start, path, format!("empty list: name at least one varying key; allowed: {}", varying.join(", "))));
        }
        let mut keys: Vec<&'static str> = Vec::new();
        for item in items.iter() {
            let name = self.string(&path, item)?;
            let at = item.span().start;
            let ks = key_spec(&name).map_err(|e| self.err_at(at, path.clone(), unknown_param(e)))?;
            if !varying.contains(&ks.key) {
                let hint = suggest(&name, varying.iter().copied()).map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default();
                return Err(self.err_at(
                    at,
                    path.clone(),
                    format!("`{name}` does not vary in this plan{hint}; a design key must be a key of a [[grid]] block with more than one value; allowed: {}", varying.join(", ")),
                ));
            }
            if keys.contains(&ks.key) {
                return Err(self.err_at(at, path.clone(), format!("`{name}` is named twice")));
            }
            keys.push(ks.key);
        }
        Ok(EnvelopeSpec { design: keys, line: self.line(v.span().start) })
    }

    /// `[criteria]`: `column = { min = x, max = y }` per output column (see [`crate::study::criteria`]).
    fn criteria(&self, t: &DeTable<'_>, model: &ModelKind) -> Result<Vec<Criterion>, SpecError> {
        let allowed: Vec<String> = match model {
            ModelKind::Cylinder => crate::dataset::columns::criterion_columns().iter().map(|s| s.to_string()).collect(),
            _ => vec!["y".to_string()],
        };
        let allowed_refs: Vec<&str> = allowed.iter().map(String::as_str).collect();
        let mut out = Vec::new();
        for (k, v) in t.iter() {
            let column: &str = k.get_ref();
            let path = format!("criteria.{}", path_part(column));
            if !allowed_refs.contains(&column) {
                let hint = suggest(column, allowed_refs.iter().copied()).map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default();
                return Err(self.err_at(
                    k.span().start,
                    path,
                    format!("`{column}` is not a numeric output column{hint}; allowed: {}", allowed.join(", ")),
                ));
            }
            let DeValue::Table(limits) = v.get_ref() else {
                return Err(self.err_at(
                    v.span().start,
                    path,
                    format!("expected an inline table such as `{column} = {{ max = 3e-3 }}` or `{{ min = 0.05 }}`, found {}", type_name(v.get_ref())),
                ));
            };
            let (mut min, mut max) = (None, None);
            for (lk, lv) in limits.iter() {
                let lkey: &str = lk.get_ref();
                let lpath = format!("{path}.{}", path_part(lkey));
                let x = match number(lv.get_ref()) {
                    Some(x) if x.is_finite() => x,
                    Some(x) => return Err(self.err_at(lv.span().start, lpath, format!("{x} is outside the allowed range: a finite number"))),
                    None => return Err(self.err_at(lv.span().start, lpath, format!("expected a number, found {}", type_name(lv.get_ref())))),
                };
                match lkey {
                    "min" => min = Some(x),
                    "max" => max = Some(x),
                    other => return Err(self.err_at(lk.span().start, lpath, unknown_key_message(other, &["min", "max"]))),
                }
            }
            match (min, max) {
                (None, None) => return Err(self.err_at(v.span().start, path, "an empty criterion: give `min`, `max` or both")),
                (Some(lo), Some(hi)) if lo > hi => {
                    return Err(self.err_at(v.span().start, path, format!("min = {lo} is above max = {hi}: allowed min <= max")))
                }
                _ => {}
            }
            out.push(Criterion { column: column.to_string(), min, max, line: self.line(k.span().start) });
        }
        Ok(out)
    }

    /// One scalar value for `key`, checked by `Params::set` and against the oil catalog.
    fn value(&self, path: &str, key: &'static str, v: &Spanned<DeValue<'_>>, oils: &OilCatalog) -> Result<Value, SpecError> {
        let at = v.span().start;
        let value = match v.get_ref() {
            DeValue::String(s) => Value::Str(s.to_string()),
            DeValue::Integer(_) | DeValue::Float(_) => {
                let x = number(v.get_ref()).unwrap_or(f64::NAN);
                if !x.is_finite() {
                    return Err(self.err_at(at, path.to_string(), format!("{x} is not a finite number")));
                }
                Value::Num(x)
            }
            other => {
                let kind = key_spec(key).map(|k| k.kind).unwrap_or(KeyKind::Number);
                return Err(self.err_at(at, path.to_string(), format!("expected {}, found {}", kind_name(kind), type_name(other))));
            }
        };
        let mut scratch = Params::default();
        scratch.set(key, value.clone()).map_err(|e| self.err_at(at, path.to_string(), e.to_string()))?;
        if let Value::Str(name) = &value {
            if key == "oil" {
                oils.get(name).map_err(|e| self.err_at(at, path.to_string(), e.to_string()))?;
            }
        }
        Ok(value)
    }

    fn grids(&self, g: &Spanned<DeValue<'_>>, base: &[Setting], oils: &OilCatalog) -> Result<Vec<Grid>, SpecError> {
        let items = match g.get_ref() {
            DeValue::Array(a) if a.iter().all(|t| t.get_ref().is_table()) => a,
            other => {
                return Err(self.err_at(
                    g.span().start,
                    "grid".to_string(),
                    format!("expected an array of tables, found {}: write each block as [[grid]] (double brackets)", type_name(other)),
                ))
            }
        };
        if items.is_empty() {
            return Err(self.err_at(g.span().start, "grid".to_string(), "empty list: a spec needs at least one [[grid]] block"));
        }
        let mut grids = Vec::new();
        for (index, item) in items.iter().enumerate() {
            let DeValue::Table(t) = item.get_ref() else { unreachable!() };
            let block = format!("grid[{index}]");
            let mut axes = Vec::new();
            for (k, v) in t.iter() {
                let key: &str = k.get_ref();
                let path = format!("{block}.{}", path_part(key));
                let spec = key_spec(key).map_err(|e| self.err_at(k.span().start, path.clone(), unknown_param(e)))?;
                if let Some(b) = base.iter().find(|s| s.key == spec.key) {
                    return Err(self.err_at(
                        k.span().start,
                        path,
                        format!(
                            "`{key}` is also set in [base] (line {}); a key is either fixed in [base] or swept in a grid, not both",
                            b.line
                        ),
                    ));
                }
                let (values, generator) = self.axis(&path, spec.key, spec.kind, v, oils)?;
                if values.len() > MAX_AXIS_VALUES {
                    return Err(self.err_at(
                        v.span().start,
                        path,
                        format!("{} values, more than the limit of {MAX_AXIS_VALUES} per axis", values.len()),
                    ));
                }
                axes.push(Axis { key: spec.key, values, generator, line: self.line(k.span().start) });
            }
            for required in ["H", "direction"] {
                if !axes.iter().any(|a| a.key == required) && !base.iter().any(|s| s.key == required) {
                    return Err(self.err_at(
                        item.span().start,
                        format!("{block}.{required}"),
                        format!("missing: `{required}` is required; set it in this [[grid]] block or in [base]"),
                    ));
                }
            }
            grids.push(Grid { index, line: self.line(item.span().start), axes });
        }
        unify_rounding(&mut grids);
        Ok(grids)
    }

    fn axis(
        &self,
        path: &str,
        key: &'static str,
        kind: KeyKind,
        v: &Spanned<DeValue<'_>>,
        oils: &OilCatalog,
    ) -> Result<(Vec<Value>, Generator), SpecError> {
        let at = v.span().start;
        match v.get_ref() {
            DeValue::Array(items) => {
                if items.is_empty() {
                    return Err(self.err_at(at, path.to_string(), format!("empty list: give at least one {}", kind_name(kind))));
                }
                let values = items
                    .iter()
                    .map(|item| match item.get_ref() {
                        DeValue::Array(_) | DeValue::Table(_) => Err(self.err_at(
                            item.span().start,
                            path.to_string(),
                            format!("list items must be {}s, found {}", kind_name(kind), type_name(item.get_ref())),
                        )),
                        _ => self.value(path, key, item, oils),
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                Ok((values, Generator::List))
            }
            DeValue::Table(t) => {
                if kind != KeyKind::Number {
                    return Err(self.err_at(at, path.to_string(), format!("generators are for numeric keys; `{key}` takes a list of strings")));
                }
                let mut entries = t.iter();
                let (Some((gk, gv)), None) = (entries.next(), entries.next()) else {
                    return Err(self.err_at(
                        at,
                        path.to_string(),
                        format!("a generator table has exactly one key, one of: {}", GENERATORS.join(", ")),
                    ));
                };
                let gen: &str = gk.get_ref();
                let gpath = format!("{path}.{}", path_part(gen));
                if !GENERATORS.contains(&gen) {
                    return Err(self.err_at(gk.span().start, gpath, unknown_key_message(gen, GENERATORS)));
                }
                let args = match gv.get_ref() {
                    DeValue::Array(a) if a.len() == 3 => a,
                    _ => {
                        let form = if gen == "range" { "[a, b, step]" } else { "[a, b, n]" };
                        return Err(self.err_at(gv.span().start, gpath, format!("expected a list of three numbers {form}")));
                    }
                };
                let a = self.finite(&gpath, &args[0])?;
                let b = self.finite(&gpath, &args[1])?;
                let (values, generator) = if gen == "range" {
                    let step = self.finite(&gpath, &args[2])?;
                    let v = range(a, b, step).map_err(|m| self.err_at(args[2].span().start, gpath.clone(), m))?;
                    (v, Generator::Range { a, b, step })
                } else {
                    let n = match args[2].get_ref() {
                        DeValue::Integer(i) => parse_int(i),
                        _ => None,
                    };
                    let n = match n {
                        Some(n) if n >= 1 && n <= MAX_AXIS_VALUES as i128 => n as usize,
                        Some(n) => {
                            return Err(self.err_at(
                                args[2].span().start,
                                gpath,
                                format!("n = {n} is outside the allowed range [1, {MAX_AXIS_VALUES}]"),
                            ))
                        }
                        None => {
                            return Err(self.err_at(
                                args[2].span().start,
                                gpath,
                                format!("n must be an integer >= 1 (write 5, not 5.0), found {}", self.text[args[2].span()].trim()),
                            ))
                        }
                    };
                    if gen == "linspace" {
                        (linspace(a, b, n), Generator::Linspace { a, b, n })
                    } else {
                        if !(a > 0.0 && b > 0.0) {
                            return Err(self.err_at(
                                args[0].span().start,
                                gpath,
                                format!("a = {a}, b = {b}: logspace end values must be in (0, inf) (they are values, not exponents)"),
                            ));
                        }
                        (logspace(a, b, n), Generator::Logspace { a, b, n })
                    }
                };
                // Each value goes through the same check as a list item.
                let mut scratch = Params::default();
                for &x in &values {
                    scratch.set(key, Value::Num(x)).map_err(|e| self.err_at(at, path.to_string(), e.to_string()))?;
                }
                Ok((values.into_iter().map(Value::Num).collect(), generator))
            }
            other => Err(self.err_at(
                at,
                path.to_string(),
                format!(
                    "expected a list or a generator ({{ linspace = [a, b, n] }}, {{ logspace = [a, b, n] }}, {{ range = [a, b, step] }}), found {}; \
                     write `{key} = [{}]` for one value, or set it in [base]",
                    type_name(other),
                    self.text[v.span()].trim()
                ),
            )),
        }
    }

    /// `[base]` of a test-function model: `a` and `b` (Ishigami), `a = [...]` (Sobol' G).
    fn test_function_base(&self, model: ModelKind, base: &DeTable<'_>) -> Result<ModelKind, SpecError> {
        let mut model = model;
        for (k, v) in base.iter() {
            let key: &str = k.get_ref();
            let path = format!("base.{}", path_part(key));
            match (&mut model, key) {
                (ModelKind::Ishigami { a, .. }, "a") => *a = self.finite(&path, v)?,
                (ModelKind::Ishigami { b, .. }, "b") => *b = self.finite(&path, v)?,
                (ModelKind::SobolG { a }, "a") => {
                    let DeValue::Array(items) = v.get_ref() else {
                        return Err(self.err_at(v.span().start, path, format!("expected a list of numbers a_i >= 0, found {}", type_name(v.get_ref()))));
                    };
                    for item in items {
                        let x = self.finite(&path, item)?;
                        if x < 0.0 {
                            return Err(self.err_at(item.span().start, path, format!("{x} is outside the allowed range [0, inf)")));
                        }
                        a.push(x);
                    }
                    if a.is_empty() || a.len() > 100 {
                        return Err(self.err_at(v.span().start, path, format!("{} values: the list needs 1 to 100 values", a.len())));
                    }
                }
                (m, other) => {
                    let allowed: &[&str] = if matches!(m, ModelKind::Ishigami { .. }) { &["a", "b"] } else { &["a"] };
                    return Err(self.err_at(k.span().start, path, format!("{} (model = {:?})", unknown_key_message(other, allowed), m.as_str())));
                }
            }
        }
        Ok(model)
    }

    /// `[resonance] bands = [[lo, hi], ...]`: the structure's natural-frequency bands, Hz, and
    /// the line of each.
    fn resonance(&self, t: &DeTable<'_>, header: usize) -> Result<(Vec<(f64, f64)>, Vec<usize>), SpecError> {
        let (mut bands, mut lines) = (Vec::new(), Vec::new());
        for (k, v) in t.iter() {
            let key: &str = k.get_ref();
            if key != "bands" {
                return Err(self.err_at(k.span().start, format!("resonance.{}", path_part(key)), unknown_key_message(key, &["bands"])));
            }
            let DeValue::Array(items) = v.get_ref() else {
                return Err(self.err_at(v.span().start, "resonance.bands".to_string(), format!("expected a list of [lo, hi] pairs in Hz, found {}", type_name(v.get_ref()))));
            };
            for item in items {
                let bad = |m: String| self.err_at(item.span().start, "resonance.bands".to_string(), m);
                let DeValue::Array(pair) = item.get_ref() else {
                    return Err(bad(format!("expected [lo, hi] in Hz, found {}", type_name(item.get_ref()))));
                };
                if pair.len() != 2 {
                    return Err(bad(format!("expected [lo, hi] (2 numbers), found {} values", pair.len())));
                }
                let (lo, hi) = (self.finite("resonance.bands", &pair[0])?, self.finite("resonance.bands", &pair[1])?);
                if !(lo > 0.0 && hi > lo) {
                    return Err(bad(format!("[{lo}, {hi}] is not a band: allowed 0 < lo < hi (Hz)")));
                }
                bands.push((lo, hi));
                lines.push(self.line(item.span().start));
            }
        }
        if bands.is_empty() {
            return Err(self.err_at(header, "resonance.bands".to_string(), "missing or empty: give bands = [[lo, hi], ...] in Hz"));
        }
        Ok((bands, lines))
    }

    /// A non-negative TOML integer (an integral float such as `1e3` too) in [lo, hi].
    /// An integer in `[lo, hi]`. A TOML integer is checked (and echoed in the error) exactly,
    /// never through an f64 (so `n = 99999999999999999` is not shown as `1e17`).
    fn uint(&self, path: &str, v: &Spanned<DeValue<'_>>, lo: u64, hi: u64) -> Result<u64, SpecError> {
        if let DeValue::Integer(i) = v.get_ref() {
            if let Some(n) = parse_int(i) {
                if n < lo as i128 || n > hi as i128 {
                    return Err(self.err_at(v.span().start, path.to_string(), format!("{n} is outside the allowed range: an integer in [{lo}, {hi}]")));
                }
                return Ok(n as u64);
            }
        }
        let x = self.finite(path, v)?;
        if x.fract() != 0.0 || x < lo as f64 || x > hi as f64 {
            return Err(self.err_at(v.span().start, path.to_string(), format!("{x} is outside the allowed range: an integer in [{lo}, {hi}]")));
        }
        Ok(x as u64)
    }

    /// `[sensitivity]` and `[factors]`.
    fn sensitivity(
        &self,
        t: &DeTable<'_>,
        header: usize,
        factors: Option<(&DeTable<'_>, usize)>,
        base: &[Setting],
        oils: &OilCatalog,
        model: &ModelKind,
    ) -> Result<SensitivitySpec, SpecError> {
        let get = |k: &str| t.iter().find(|(key, _)| key.get_ref() == k).map(|(key, v)| (key.span().start, v));
        let Some((_, mv)) = get("method") else {
            return Err(self.err_at(header, "sensitivity.method".to_string(), format!("missing: one of {}", METHODS.join(", "))));
        };
        let m = self.string("sensitivity.method", mv)?;
        let allowed: &[&str] = match m.as_str() {
            "sobol" => &["method", "n", "second_order", "seed", "replicates", "groups"],
            "morris" => &["method", "r", "levels", "seed"],
            "local" => &["method", "factors", "step"],
            "pce" => &["method", "n", "seed", "replicates"],
            other => {
                let hint = suggest(other, METHODS.iter().copied()).map(|s| format!(" (did you mean {s:?}?)")).unwrap_or_default();
                return Err(self.err_at(mv.span().start, "sensitivity.method".to_string(), format!("unknown method {other:?}{hint}; allowed: {}", METHODS.join(", "))));
            }
        };
        for (k, _) in t.iter() {
            let key: &str = k.get_ref();
            if !allowed.contains(&key) {
                return Err(self.err_at(k.span().start, format!("sensitivity.{}", path_part(key)), format!("{} (method = {m:?})", unknown_key_message(key, allowed))));
            }
        }
        let seed = match get("seed") {
            Some((_, v)) => self.uint("sensitivity.seed", v, 0, 1 << 53)?,
            None => 0,
        };
        let method = match m.as_str() {
            "sobol" => {
                let Some((_, nv)) = get("n") else {
                    return Err(self.err_at(header, "sensitivity.n".to_string(), "missing: the number of base samples, a power of 2 (e.g. n = 1024)"));
                };
                let n = self.uint("sensitivity.n", nv, 2, 1 << 30)?;
                if !n.is_power_of_two() {
                    return Err(self.err_at(nv.span().start, "sensitivity.n".to_string(), format!("{n} is not a power of 2 (allowed: 2, 4, 8, ..., 2^30): Sobol' prefixes are balanced only at powers of 2")));
                }
                let second_order = match get("second_order") {
                    Some((_, v)) => self.boolean("sensitivity.second_order", v)?,
                    None => true,
                };
                let replicates = match get("replicates") {
                    Some((_, v)) => {
                        let r = self.uint("sensitivity.replicates", v, 1, 1 << 30)?;
                        if !r.is_power_of_two() || r > n {
                            return Err(self.err_at(v.span().start, "sensitivity.replicates".to_string(), format!("{r} is outside the allowed range: a power of 2 from 1 to n = {n} (each replicate gets n / replicates base points)")));
                        }
                        r
                    }
                    None => {
                        if n < DEFAULT_REPLICATES {
                            return Err(self.err_at(nv.span().start, "sensitivity.n".to_string(), format!("{n} is below the default replicates = {DEFAULT_REPLICATES} (independent scrambles, each with n / replicates base points): use n >= {DEFAULT_REPLICATES} or set replicates (a power of 2 up to n)")));
                        }
                        DEFAULT_REPLICATES
                    }
                };
                SaMethod::Sobol { n, second_order, seed, replicates }
            }
            "morris" => {
                let Some((_, rv)) = get("r") else {
                    return Err(self.err_at(header, "sensitivity.r".to_string(), "missing: the number of trajectories (e.g. r = 50)"));
                };
                let r = self.uint("sensitivity.r", rv, 2, 1 << 24)?;
                let levels = match get("levels") {
                    Some((_, v)) => {
                        let l = self.uint("sensitivity.levels", v, 2, 1000)?;
                        if l % 2 != 0 {
                            return Err(self.err_at(v.span().start, "sensitivity.levels".to_string(), format!("{l} is odd: Morris levels must be even (Δ = p/(2(p−1)))")));
                        }
                        l as u32
                    }
                    None => 4,
                };
                SaMethod::Morris { r, levels, seed }
            }
            "pce" => {
                let Some((_, nv)) = get("n") else {
                    return Err(self.err_at(header, "sensitivity.n".to_string(), "missing: the number of points of the PCE experimental design (e.g. n = 256)"));
                };
                let n = self.uint("sensitivity.n", nv, 8, 1 << 30)?;
                let replicates = match get("replicates") {
                    Some((_, v)) => {
                        let r = self.uint("sensitivity.replicates", v, 1, 1 << 30)?;
                        if !r.is_power_of_two() || r > n {
                            return Err(self.err_at(v.span().start, "sensitivity.replicates".to_string(), format!("{r} is outside the allowed range: a power of 2 from 1 to n = {n} (run j is point j / replicates of replicate j mod replicates)")));
                        }
                        r
                    }
                    None => DEFAULT_REPLICATES,
                };
                SaMethod::Pce { n, seed, replicates }
            }
            _ => {
                let Some((_, fv)) = get("factors") else {
                    return Err(self.err_at(header, "sensitivity.factors".to_string(), "missing: the factors to differentiate, e.g. factors = [\"H\", \"bore\"]"));
                };
                let DeValue::Array(items) = fv.get_ref() else {
                    return Err(self.err_at(fv.span().start, "sensitivity.factors".to_string(), format!("expected a list of keys, found {}", type_name(fv.get_ref()))));
                };
                let mut names = Vec::new();
                for item in items {
                    let name = self.string("sensitivity.factors", item)?;
                    let spec = key_spec(&name).map_err(|e| self.err_at(item.span().start, "sensitivity.factors".to_string(), unknown_param(e)))?;
                    if spec.kind != KeyKind::Number {
                        return Err(self.err_at(item.span().start, "sensitivity.factors".to_string(), format!("`{name}` is not numeric: a local derivative needs a number key")));
                    }
                    if names.contains(&name) {
                        return Err(self.err_at(item.span().start, "sensitivity.factors".to_string(), format!("`{name}` is named twice")));
                    }
                    names.push(name);
                }
                if names.is_empty() {
                    return Err(self.err_at(fv.span().start, "sensitivity.factors".to_string(), "empty: name at least one factor"));
                }
                let step = match get("step") {
                    Some((_, v)) => {
                        let x = self.finite("sensitivity.step", v)?;
                        if !(x > 0.0 && x < 0.5) {
                            return Err(self.err_at(v.span().start, "sensitivity.step".to_string(), format!("{x} is outside the allowed range (0, 0.5)")));
                        }
                        x
                    }
                    None => DEFAULT_LOCAL_STEP,
                };
                if model != &ModelKind::Cylinder {
                    return Err(self.err_at(mv.span().start, "sensitivity.method".to_string(), format!("method = \"local\" is for the cylinder model, not model = {:?}", model.as_str())));
                }
                if let Some((_, at)) = factors {
                    return Err(self.err_at(at, "factors".to_string(), "method = \"local\" takes its point from [base] and its factors from [sensitivity] factors = [...]; remove [factors]"));
                }
                let line = self.line(header);
                let factors = names
                    .iter()
                    .map(|n| FactorSpec { key: n.clone(), factor: Factor::new(n.clone(), Dist::Uniform { a: 0.0, b: 1.0 }).expect("a valid placeholder"), line })
                    .collect();
                return Ok(SensitivitySpec { method: SaMethod::Local { factors: names, step }, factors, groups: Vec::new(), line });
            }
        };
        let Some((ft, fat)) = factors else {
            return Err(self.err_at(header, "factors".to_string(), "missing: a [factors] table with at least one factor, e.g. H = { uniform = [0.5, 9.5] }"));
        };
        let inputs = model.inputs();
        let mut out = Vec::new();
        for (k, v) in ft.iter() {
            let key: &str = k.get_ref();
            let path = format!("factors.{}", path_part(key));
            let kind = if model == &ModelKind::Cylinder {
                let spec = key_spec(key).map_err(|e| self.err_at(k.span().start, path.clone(), unknown_param(e)))?;
                if let Some(b) = base.iter().find(|s| s.key == spec.key) {
                    return Err(self.err_at(
                        k.span().start,
                        path,
                        format!("`{key}` is also set in [base] (line {}); a key is either fixed in [base] or a factor, not both", b.line),
                    ));
                }
                spec.kind
            } else {
                if !inputs.iter().any(|i| i == key) {
                    return Err(self.err_at(k.span().start, path, format!("{} (model = {:?})", unknown_key_message(key, &inputs.iter().map(String::as_str).collect::<Vec<_>>()), model.as_str())));
                }
                KeyKind::Number
            };
            let factor = self.factor(&path, key, kind, v, oils)?;
            if let SaMethod::Morris { levels, .. } = &method {
                if let Some(why) = morris_refusal(&factor, *levels) {
                    return Err(self.err_at(k.span().start, path, why));
                }
            }
            out.push(FactorSpec { key: key.to_string(), factor, line: self.line(k.span().start) });
        }
        if out.is_empty() {
            return Err(self.err_at(fat, "factors".to_string(), "empty: give at least one factor"));
        }
        if model != &ModelKind::Cylinder && out.len() != inputs.len() {
            let missing: Vec<&String> = inputs.iter().filter(|i| !out.iter().any(|f| &f.key == *i)).collect();
            return Err(self.err_at(fat, "factors".to_string(), format!("model = {:?} takes the factors {}: missing {}", model.as_str(), inputs.join(", "), missing.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", "))));
        }
        let groups = match get("groups") {
            Some((_, gv)) => self.groups(gv, &out)?,
            None => Vec::new(),
        };
        Ok(SensitivitySpec { method, factors: out, groups, line: self.line(header) })
    }

    /// `groups = { name = ["factor", ...], ... }` (Sobol'): every named factor exists and is in
    /// one group only, a group has at least one factor, a group's name is not the name of a
    /// factor outside it.
    fn groups(&self, gv: &Spanned<DeValue<'_>>, factors: &[FactorSpec]) -> Result<Vec<(String, Vec<String>)>, SpecError> {
        let DeValue::Table(t) = gv.get_ref() else {
            return Err(self.err_at(gv.span().start, "sensitivity.groups".to_string(), format!("expected a table of groups, e.g. groups = {{ oil_props = [\"density\", \"viscosity\"] }}, found {}", type_name(gv.get_ref()))));
        };
        let names: Vec<&str> = factors.iter().map(|f| f.key.as_str()).collect();
        let mut out: Vec<(String, Vec<String>)> = Vec::new();
        for (k, v) in t.iter() {
            let g: &str = k.get_ref();
            let path = format!("sensitivity.groups.{}", path_part(g));
            let DeValue::Array(items) = v.get_ref() else {
                return Err(self.err_at(v.span().start, path, format!("expected a list of factor names, found {}", type_name(v.get_ref()))));
            };
            let mut members = Vec::new();
            for item in items {
                let f = self.string(&path, item)?;
                if !names.contains(&f.as_str()) {
                    return Err(self.err_at(item.span().start, path, format!("`{f}` is not a factor (factors: {})", names.join(", "))));
                }
                if let Some((other, _)) = out.iter().find(|(_, m)| m.contains(&f)).or(members.contains(&f).then_some(&(g.to_string(), Vec::new()))) {
                    return Err(self.err_at(item.span().start, path, format!("`{f}` is already in group `{other}`: a factor belongs to one group")));
                }
                members.push(f);
            }
            if members.is_empty() {
                return Err(self.err_at(v.span().start, path, "empty: a group needs at least one factor"));
            }
            if names.contains(&g) && !members.iter().any(|m| m == g) {
                return Err(self.err_at(k.span().start, path, format!("`{g}` is the name of a factor outside this group: name the group differently")));
            }
            out.push((g.to_string(), members));
        }
        Ok(out)
    }

    /// One `[factors]` entry: `{ uniform = [a, b] }`, `{ loguniform = [a, b] }`,
    /// `{ normal = [mu, sigma], truncate = [lo, hi] }`, `{ triangular = [a, mode, b] }`,
    /// `{ choice = [...], weights = [...] }`.
    fn factor(&self, path: &str, key: &str, kind: KeyKind, v: &Spanned<DeValue<'_>>, oils: &OilCatalog) -> Result<Factor, SpecError> {
        let at = v.span().start;
        let DeValue::Table(t) = v.get_ref() else {
            return Err(self.err_at(at, path.to_string(), format!("expected a distribution such as {{ uniform = [a, b] }}, found {}; distributions: {}", type_name(v.get_ref()), DISTRIBUTIONS.join(", "))));
        };
        let nums = |name: &str, v: &Spanned<DeValue<'_>>, n: Option<usize>| -> Result<Vec<f64>, SpecError> {
            let p = format!("{path}.{name}");
            let DeValue::Array(items) = v.get_ref() else {
                return Err(self.err_at(v.span().start, p, format!("expected a list of numbers, found {}", type_name(v.get_ref()))));
            };
            let xs = items.iter().map(|i| self.finite(&p, i)).collect::<Result<Vec<f64>, _>>()?;
            if let Some(n) = n {
                if xs.len() != n {
                    return Err(self.err_at(v.span().start, p, format!("expected {n} numbers, found {}", xs.len())));
                }
            }
            Ok(xs)
        };
        let mut dist: Option<(Dist, usize)> = None;
        let mut truncate = None;
        let mut weights = None;
        for (k, fv) in t.iter() {
            let name: &str = k.get_ref();
            let d = match name {
                "uniform" => {
                    let x = nums(name, fv, Some(2))?;
                    Dist::Uniform { a: x[0], b: x[1] }
                }
                "loguniform" => {
                    let x = nums(name, fv, Some(2))?;
                    Dist::LogUniform { a: x[0], b: x[1] }
                }
                "normal" => {
                    let x = nums(name, fv, Some(2))?;
                    Dist::Normal { mu: x[0], sigma: x[1], truncate: None }
                }
                "triangular" => {
                    let x = nums(name, fv, Some(3))?;
                    Dist::Triangular { a: x[0], mode: x[1], b: x[2] }
                }
                "choice" => {
                    let p = format!("{path}.choice");
                    let DeValue::Array(items) = fv.get_ref() else {
                        return Err(self.err_at(fv.span().start, p, format!("expected a list of values, found {}", type_name(fv.get_ref()))));
                    };
                    let mut values = Vec::new();
                    for item in items {
                        let value = if kind == KeyKind::Number { Value::Num(self.finite(&p, item)?) } else { Value::Str(self.string(&p, item)?) };
                        // A model key's value is checked as in [base] (an oil must exist).
                        if let Ok(ks) = key_spec(key) {
                            self.value(&p, ks.key, item, oils)?;
                        }
                        values.push(match value {
                            Value::Num(x) => FactorValue::Number(x),
                            Value::Str(s) => FactorValue::Text(s),
                        });
                    }
                    Dist::Choice { values, weights: None }
                }
                "truncate" => {
                    let x = nums(name, fv, Some(2))?;
                    truncate = Some(((x[0], x[1]), k.span().start));
                    continue;
                }
                "weights" => {
                    weights = Some((nums(name, fv, None)?, k.span().start));
                    continue;
                }
                other => return Err(self.err_at(k.span().start, format!("{path}.{}", path_part(other)), unknown_key_message(other, &[DISTRIBUTIONS, &["truncate", "weights"]].concat()))),
            };
            if let Some((_, first)) = &dist {
                return Err(self.err_at(k.span().start, path.to_string(), format!("two distributions (line {} and this one): give exactly one of {}", self.line(*first), DISTRIBUTIONS.join(", "))));
            }
            dist = Some((d, k.span().start));
        }
        let Some((mut d, _)) = dist else {
            return Err(self.err_at(at, path.to_string(), format!("no distribution: give one of {}", DISTRIBUTIONS.join(", "))));
        };
        match (&mut d, truncate) {
            (Dist::Normal { truncate: t, .. }, Some((lohi, _))) => *t = Some(lohi),
            (_, Some((_, tat))) => return Err(self.err_at(tat, format!("{path}.truncate"), "`truncate` goes only with `normal`")),
            _ => {}
        }
        match (&mut d, weights) {
            (Dist::Choice { weights: w, .. }, Some((ws, _))) => *w = Some(ws),
            (_, Some((_, wat))) => return Err(self.err_at(wat, format!("{path}.weights"), "`weights` goes only with `choice`")),
            _ => {}
        }
        if kind != KeyKind::Number && !matches!(d, Dist::Choice { .. }) {
            return Err(self.err_at(at, path.to_string(), format!("`{key}` takes strings: use {{ choice = [...] }}")));
        }
        Factor::new(key.to_string(), d).map_err(|e| self.err_at(at, path.to_string(), e.to_string()))
    }

    fn solver(&self, t: &DeTable<'_>, header: usize) -> Result<(SolverSettings, Option<u64>), SpecError> {
        let mut s = SolverSettings::default();
        let mut audit = None;
        let mut lines: Vec<(&'static str, usize)> = Vec::new();
        for (k, v) in t.iter() {
            let key: &str = k.get_ref();
            let path = format!("solver.{}", path_part(key));
            let Some(&known) = SOLVER_KEYS.iter().find(|&&s| s == key) else {
                return Err(self.err_at(k.span().start, path, unknown_key_message(key, SOLVER_KEYS)));
            };
            lines.push((known, v.span().start));
            match known {
                "method" => {
                    let m = self.string(&path, v)?;
                    s.method = MethodKind::parse(&m).ok_or_else(|| {
                        let hint = suggest(&m, MethodKind::ALL.iter().copied()).map(|s| format!(" (did you mean {s:?}?)")).unwrap_or_default();
                        self.err_at(v.span().start, path.clone(), format!("unknown method {m:?}{hint}; allowed: {}", MethodKind::ALL.join(", ")))
                    })?;
                }
                "audit" => {
                    let x = self.finite(&path, v)?;
                    if !(x >= 0.0 && x.fract() == 0.0 && x <= 1e6) {
                        return Err(self.err_at(v.span().start, path, format!("{x} is outside the allowed range: an integer in [0, 1000000] (0 turns the audit off)")));
                    }
                    audit = Some(x as u64);
                }
                "max_steps" => {
                    let x = self.finite(&path, v)?;
                    if !(x >= 1.0 && x.fract() == 0.0 && x <= 9.007_199_254_740_992e15) {
                        return Err(self.err_at(v.span().start, path, format!("{x} is outside the allowed range: an integer in [1, 2^53]")));
                    }
                    s.max_steps = x as u64;
                }
                _ => {
                    let x = self.finite(&path, v)?;
                    match known {
                        "rtol" => s.rtol = x,
                        "atol_x" => s.atol_x = x,
                        "atol_v" => s.atol_v = x,
                        _ => s.atol_p = x,
                    }
                }
            }
        }
        // The tolerance rule: an atol left unset follows rtol (`SolverSettings::at_rtol`).
        if lines.iter().any(|(k, _)| *k == "rtol") {
            let scaled = SolverSettings::at_rtol(s.rtol);
            let set = |k: &str| lines.iter().any(|(l, _)| *l == k);
            if !set("atol_x") {
                s.atol_x = scaled.atol_x;
            }
            if !set("atol_v") {
                s.atol_v = scaled.atol_v;
            }
            if !set("atol_p") {
                s.atol_p = scaled.atol_p;
            }
        }
        s.validate().map_err(|e| {
            let key = match e.key.as_str() {
                "atol[0]" => "atol_x",
                "atol[1]" => "atol_v",
                "atol[2]" | "atol[3]" => "atol_p",
                "rtol" => "rtol",
                _ => "max_steps",
            };
            let at = lines.iter().find(|(k, _)| *k == key).map(|&(_, at)| at).unwrap_or(header);
            self.err_at(at, format!("solver.{key}"), format!("{} is outside the allowed range {}", e.value, e.allowed))
        })?;
        Ok((s, audit))
    }

    fn output(&self, t: &DeTable<'_>) -> Result<OutputSettings, SpecError> {
        let mut o = OutputSettings::default();
        for (k, v) in t.iter() {
            let key: &str = k.get_ref();
            let path = format!("output.{}", path_part(key));
            match key {
                "timeseries" => o.timeseries = self.boolean(&path, v)?,
                "sample_dt" => {
                    let x = self.finite(&path, v)?;
                    if x <= 0.0 {
                        return Err(self.err_at(v.span().start, path, format!("{x} is outside the allowed range (0, inf) s")));
                    }
                    o.sample_dt = x;
                    o.sample_dt_line = Some(self.line(k.span().start));
                }
                "chunk_runs" => {
                    o.chunk_runs = Some(self.uint(&path, v, 1, 1_000_000)? as usize);
                    o.chunk_runs_line = Some(self.line(k.span().start));
                }
                other => return Err(self.err_at(k.span().start, path, unknown_key_message(other, OUTPUT_KEYS))),
            }
        }
        Ok(o)
    }
}

/// Grid values of one key that differ only by rounding (two overlapping linspaces give 0.4 and
/// 0.39999999999999997) are one value: every value of such a group (sorted, each within a
/// relative [`ROUNDING`] of the group's smallest value) becomes the one with the shortest decimal
/// text (0.4; the first met in the spec on a tie). Values that are equal, or farther apart, are
/// left exactly as written. O(n log n) in the number of values (a grid axis may hold millions).
fn unify_rounding(grids: &mut [Grid]) {
    use std::collections::HashMap;
    let close = |a: f64, b: f64| a == b || (a - b).abs() <= ROUNDING * a.abs().max(b.abs());
    // Every numeric value of each key, with the rank of its first appearance.
    let mut values: HashMap<&'static str, Vec<(f64, usize)>> = HashMap::new();
    let mut rank = 0usize;
    for g in grids.iter() {
        for a in &g.axes {
            let v = values.entry(a.key).or_default();
            for x in &a.values {
                if let Value::Num(x) = x {
                    v.push((*x, rank));
                    rank += 1;
                }
            }
        }
    }
    let mut replace: HashMap<&'static str, HashMap<u64, f64>> = HashMap::new();
    for (key, mut v) in values {
        v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        v.dedup_by(|later, first| later.0.to_bits() == first.0.to_bits()); // keeps the first rank
        let mut map: HashMap<u64, f64> = HashMap::new();
        let mut start = 0;
        while start < v.len() {
            let mut end = start + 1;
            while end < v.len() && close(v[start].0, v[end].0) {
                end += 1;
            }
            if end - start > 1 {
                let group = &v[start..end];
                let rep = group.iter().min_by_key(|(x, r)| (format!("{x}").len(), *r)).expect("a group has members").0;
                for (x, _) in group {
                    if x.to_bits() != rep.to_bits() {
                        map.insert(x.to_bits(), rep);
                    }
                }
            }
            start = end;
        }
        if !map.is_empty() {
            replace.insert(key, map);
        }
    }
    if replace.is_empty() {
        return;
    }
    for g in grids.iter_mut() {
        for a in g.axes.iter_mut() {
            let Some(map) = replace.get(a.key) else { continue };
            for v in a.values.iter_mut() {
                if let Value::Num(x) = v {
                    if let Some(rep) = map.get(&x.to_bits()) {
                        *x = *rep;
                    }
                }
            }
        }
    }
}

/// The relative difference below which two grid values of a key are one value (a few ulps).
pub const ROUNDING: f64 = 1e-12;

/// Why a factor cannot be part of a Morris design, if it cannot. Morris moves each factor by
/// Δ = p/(2(p−1)) on the p-level grid {0, 1/(p−1), …, 1} of the unit interval and divides by
/// Δ: a choice factor's values are not such a grid (3 oils on 4 levels are drawn 25 / 21 / 54 %
/// and one pair is never stepped), and an untruncated normal has no value at levels 0 and 1
/// (its ±∞ tails; clamped, they would sit at ±8.2 σ). Both are refused with what to do.
fn morris_refusal(f: &Factor, levels: u32) -> Option<String> {
    match f.dist() {
        Dist::Choice { values, .. } => Some(format!(
            "a `choice` factor ({} values) cannot be a Morris factor: Morris steps each factor by Δ = {levels}/(2·{}) on a {levels}-level grid of \
             the unit interval, which does not map onto {} discrete values (some would be drawn more often, some pairs never stepped); \
             fix it in [base], run one Morris study per value, or use method = \"sobol\"",
            values.len(),
            levels - 1,
            values.len()
        )),
        Dist::Normal { mu, sigma, truncate: None } => Some(format!(
            "an untruncated normal cannot be a Morris factor: the Morris grid reaches the ends of the unit interval, where the normal is ±∞ \
             (clamped, levels 0 and 1 would be mu ∓ 8.2 sigma = {} and {}); add a truncation, e.g. truncate = [{}, {}] (mu ± 3 sigma)",
            mu - 8.2 * sigma,
            mu + 8.2 * sigma,
            mu - 3.0 * sigma,
            mu + 3.0 * sigma
        )),
        _ => None,
    }
}

/// `key_spec`'s error, with the list of parameter keys; a setting of [output] or [solver] put
/// among the parameters (e.g. `chunk_runs` in [base]) is told where it belongs.
fn unknown_param(e: ParamError) -> String {
    if let ParamError::UnknownKey { key, .. } = &e {
        for (table, keys) in [("output", OUTPUT_KEYS), ("solver", SOLVER_KEYS)] {
            if keys.contains(&key.as_str()) {
                return format!("`{key}` is not a model parameter: it is a setting of the [{table}] table; move it under [{table}]");
            }
        }
    }
    let keys: Vec<&str> = crate::model::KEYS.iter().map(|k| k.key).collect();
    format!("{e}; parameter keys: {}", keys.join(", "))
}

fn kind_name(kind: KeyKind) -> &'static str {
    match kind {
        KeyKind::Number => "number",
        KeyKind::Direction => "string, \"hoist\" or \"lower\",",
        KeyKind::Oil => "string naming an oil",
        KeyKind::Hold => "string, \"locked\" or \"rod_vented\",",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn big_integers_are_echoed_exactly() {
        for (key, body) in [
            ("output.chunk_runs", "[base]\ndirection = \"hoist\"\n[[grid]]\nH = [1]\n[output]\nchunk_runs = 99999999999999999\n"),
            ("output.chunk_runs", "[base]\ndirection = \"hoist\"\n[[grid]]\nH = [1]\n[output]\nchunk_runs = 1_000_001\n"),
        ] {
            let e = crate::study::Spec::parse(&format!("name = \"x\"\n{body}"), "x.toml").unwrap_err();
            assert_eq!(e.key.as_deref(), Some(key), "{e}");
            let digits: String = body.rsplit("= ").next().unwrap().trim().replace('_', "");
            assert!(e.message.starts_with(&digits), "{digits} not echoed exactly: {e}");
            assert!(!e.message.contains("e1") && !e.message.contains("e+"), "{e}");
        }
    }

    #[test]
    fn an_output_or_solver_setting_among_the_parameters_is_told_where_it_belongs() {
        for (table, body) in [("base", "[base]\ndirection = \"hoist\"\nchunk_runs = 8\n[[grid]]\nH = [1, 2]\n"), ("grid[0]", "[base]\ndirection = \"hoist\"\n[[grid]]\nH = [1, 2]\nchunk_runs = [8]\n")] {
            let e = crate::study::Spec::parse(&format!("name = \"x\"\n{body}"), "x.toml").unwrap_err();
            assert_eq!(e.key.as_deref(), Some(format!("{table}.chunk_runs").as_str()), "{e}");
            assert!(e.message.contains("[output]"), "{table}: {e}");
        }
        let e = crate::study::Spec::parse("name = \"x\"\n[base]\ndirection = \"hoist\"\nrtol = 1e-6\n[[grid]]\nH = [1]\n", "x.toml").unwrap_err();
        assert!(e.message.contains("[solver]"), "{e}");
    }

    #[test]
    fn lines_are_one_based() {
        let l = Lines::new("a\nb\n\nc");
        assert_eq!(l.line(0), 1);
        assert_eq!(l.line(1), 1);
        assert_eq!(l.line(2), 2);
        assert_eq!(l.line(4), 3);
        assert_eq!(l.line(5), 4);
    }

    #[test]
    fn range_endpoints() {
        assert_eq!(range(0.0, 1.0, 0.25).unwrap(), vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        let v = range(0.2, 9.8, 0.2).unwrap();
        assert_eq!(v.len(), 49);
        assert_eq!(*v.last().unwrap(), 9.8);
        assert_eq!(range(0.0, 1.0, 0.3).unwrap().len(), 4);
        assert_eq!(range(1.0, 0.0, -0.5).unwrap(), vec![1.0, 0.5, 0.0]);
        assert_eq!(range(1.0, 1.0, 0.5).unwrap(), vec![1.0]);
        assert!(range(0.0, 1.0, -0.1).is_err());
        assert!(range(0.0, 1.0, 0.0).is_err());
    }

    #[test]
    fn float_literals() {
        assert!(parse_float("nan").is_nan());
        assert!(parse_float("-nan").is_nan());
        assert_eq!(parse_float("+inf"), f64::INFINITY);
        assert_eq!(parse_float("-inf"), f64::NEG_INFINITY);
        assert_eq!(parse_float("1_000.5"), 1000.5);
        assert_eq!(parse_float("-2e-3"), -2e-3);
    }
}
