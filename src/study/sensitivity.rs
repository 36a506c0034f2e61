//! The sensitivity designs of a spec's `[sensitivity]` table: Saltelli/Sobol', Morris and local,
//! as [`Design`]s, so they run through the same runner as grids (resume, shards, lanes).
//!
//! Row order is SALib's (`crate::sensitivity::sample`): for Sobol' each base point j gives
//! A_j, AB_j,1 … AB_j,D, [BA_j,1 … BA_j,D], B_j, so run_id = j·(2D+2) + k (or j·(D+2) + k),
//! and the first N·step runs of a 2N design are the N design (extend N with `--resume`).
//!
//! Every sampled point is resolved at plan time: a design whose ranges can produce an invalid
//! case is rejected before running (dropping points would break a pick-freeze design), naming the
//! factors involved and the first bad sample.

use super::design::{Design, RowTag};
use super::grid::{thousands, MAX_RUNS};
use super::pce::PceSample;
use super::spec::{FactorSpec, ModelKind, SaMethod, Spec, SpecError};
use crate::model::{KeyValue, OilCatalog, ParamError, Params, Value};
use crate::sensitivity::{FactorValue, LocalDesign, MorrisDesign, RowMeta, SobolDesign};
use rayon::prelude::*;
use std::fmt::Write as _;

/// The unit-cube (or, for `local`, factor-space) design behind a sensitivity study.
#[derive(Debug, Clone)]
pub enum SaDesign {
    /// Saltelli's pick-freeze design on a scrambled Sobol' sequence.
    Sobol(SobolDesign),
    /// Morris trajectories.
    Morris(MorrisDesign),
    /// Central differences around `[base]`.
    Local(LocalDesign),
    /// A scrambled Sobol' sample for a polynomial chaos expansion.
    Pce(PceSample),
}

/// A sensitivity study's runs.
#[derive(Debug, Clone)]
pub struct SensitivityDesign {
    design: SaDesign,
    factors: Vec<FactorSpec>,
    /// The names of the indices (groups, or the factors).
    index_names: Vec<String>,
    base: Params,
    model: ModelKind,
    oils: OilCatalog,
}

/// Runs validated per parallel task at plan time.
const CHECK_CHUNK: u64 = 1 << 14;

impl SensitivityDesign {
    /// Build the design of `spec` (which has a `[sensitivity]` table) and validate every point.
    /// `yes` lifts the [`MAX_RUNS`] limit.
    pub fn new(spec: &Spec, yes: bool) -> Result<SensitivityDesign, SpecError> {
        let sa = spec.sensitivity.as_ref().expect("a sensitivity spec");
        let at = |m: String| spec.error(sa.line, Some("sensitivity".into()), m);
        let d = sa.factors.len();
        let base = spec.base_params();
        let design = match &sa.method {
            SaMethod::Sobol { n, second_order, seed, replicates } => {
                let des = SobolDesign::with_replicates(d, *n, *second_order, *seed, *replicates).map_err(|e| at(e.to_string()))?;
                SaDesign::Sobol(match sa.group_of_factors() {
                    Some(g) => des.with_groups(g).map_err(|e| at(e.to_string()))?,
                    None => des,
                })
            }
            SaMethod::Morris { r, levels, seed } => SaDesign::Morris(MorrisDesign::new(d, *r, *levels, *seed).map_err(|e| at(e.to_string()))?),
            SaMethod::Pce { n, seed, replicates } => SaDesign::Pce(PceSample::with_replicates(d, *n, *seed, *replicates).map_err(|e| at(e.to_string()))?),
            SaMethod::Local { factors, step } => {
                // The point is [base] over the model defaults, resolved.
                let case = base.resolve(&spec.oils).map_err(|e| at(format!("the local point ([base] over the defaults) is not a valid case: {e}")))?;
                let values = factors
                    .iter()
                    .map(|k| match case.inputs.get(k) {
                        Some(KeyValue::Num(x)) => x,
                        _ => f64::NAN,
                    })
                    .collect();
                SaDesign::Local(LocalDesign::new(factors.clone(), values, *step).map_err(|e| at(e.to_string()))?)
            }
        };
        let me = SensitivityDesign { design, factors: sa.factors.clone(), index_names: sa.index_names(), base, model: spec.model.clone(), oils: spec.oils.clone() };
        let total = me.total();
        if total > MAX_RUNS && !yes {
            return Err(at(format!(
                "the design has {} runs, more than the limit of {}; pass `yes` (--yes) to run it anyway",
                thousands(total),
                thousands(MAX_RUNS)
            )));
        }
        if me.model == ModelKind::Cylinder {
            me.check_points(spec)?;
        }
        Ok(me)
    }

    /// The design.
    pub fn design(&self) -> &SaDesign {
        &self.design
    }

    /// The model.
    pub fn model(&self) -> &ModelKind {
        &self.model
    }

    /// The factors, in design column order.
    pub fn factors(&self) -> &[FactorSpec] {
        &self.factors
    }

    /// The factor names, in design column order.
    pub fn factor_names(&self) -> Vec<String> {
        self.factors.iter().map(|f| f.key.clone()).collect()
    }

    /// The names of the indices, in design order: the factor names, or with Sobol' groups the
    /// group names (the dataset's `sa_factor` of an AB/BA row, the `factor` of an index).
    pub fn index_names(&self) -> Vec<String> {
        self.index_names.clone()
    }

    /// Runs per base point (Sobol': 2D+2 or D+2), per trajectory (Morris: D+1), or all (local).
    pub fn step(&self) -> u64 {
        match &self.design {
            SaDesign::Sobol(s) => s.layout().step() as u64,
            SaDesign::Morris(m) => m.dims() as u64 + 1,
            SaDesign::Local(l) => l.len(),
            SaDesign::Pce(_) => 1,
        }
    }

    /// The provenance of run `id`.
    pub fn meta(&self, id: u64) -> RowMeta {
        match &self.design {
            SaDesign::Sobol(s) => s.meta(id),
            SaDesign::Morris(m) => m.meta(id),
            SaDesign::Local(l) => l.row(id).map(|r| r.meta),
            SaDesign::Pce(p) => p.meta(id),
        }
        .expect("run id inside the design")
    }

    /// The factor values of run `id`, in design column order.
    pub fn values(&self, id: u64) -> Vec<FactorValue> {
        match &self.design {
            SaDesign::Local(l) => l.row(id).expect("run id inside the design").values.into_iter().map(FactorValue::Number).collect(),
            SaDesign::Sobol(_) | SaDesign::Morris(_) | SaDesign::Pce(_) => {
                let mut unit = vec![0.0; self.factors.len()];
                match &self.design {
                    SaDesign::Sobol(s) => s.row_into(id, &mut unit),
                    SaDesign::Morris(m) => m.row_into(id, &mut unit),
                    SaDesign::Pce(p) => p.row_into(id, &mut unit),
                    SaDesign::Local(_) => unreachable!(),
                }
                .expect("run id inside the design");
                self.factors.iter().zip(&unit).map(|(f, &u)| f.factor.ppf(u)).collect()
            }
        }
    }

    /// The numeric factor values of run `id` (a test function's inputs).
    pub fn numbers(&self, id: u64) -> Vec<f64> {
        self.values(id).iter().map(|v| v.as_f64().unwrap_or(f64::NAN)).collect()
    }

    /// Every point resolved, in parallel; the first bad one is the error.
    fn check_points(&self, spec: &Spec) -> Result<(), SpecError> {
        let total = self.total();
        let chunks: Vec<u64> = (0..total.div_ceil(CHECK_CHUNK)).collect();
        let first_bad = chunks
            .par_iter()
            .map(|&c| {
                let (start, end) = (c * CHECK_CHUNK, ((c + 1) * CHECK_CHUNK).min(total));
                (start..end).find_map(|id| self.params(id).resolve(&self.oils).err().map(|e| (id, e)))
            })
            .find_first(|r| r.is_some())
            .flatten();
        match first_bad {
            None => Ok(()),
            Some((id, e)) => {
                let x = self.explain(spec, id, &e);
                Err(SpecError {
                    message: format!(
                        "the factor ranges can produce an invalid case, and a {} design cannot drop points: {}",
                        self.kind(),
                        x.message
                    ),
                    ..x
                })
            }
        }
    }
}

fn to_value(v: FactorValue) -> Value {
    match v {
        FactorValue::Number(x) => Value::Num(x),
        FactorValue::Text(s) => Value::Str(s),
    }
}

impl Design for SensitivityDesign {
    fn kind(&self) -> &'static str {
        match self.design {
            SaDesign::Sobol(_) => "sobol",
            SaDesign::Morris(_) => "morris",
            SaDesign::Local(_) => "local",
            SaDesign::Pce(_) => "pce",
        }
    }

    fn total(&self) -> u64 {
        match &self.design {
            SaDesign::Sobol(s) => s.len(),
            SaDesign::Morris(m) => m.len(),
            SaDesign::Local(l) => l.len(),
            SaDesign::Pce(p) => p.len(),
        }
    }

    fn is_valid(&self, run_id: u64) -> bool {
        run_id < self.total()
    }

    /// Model defaults, `[base]`, then the factor values (for a test function: the defaults).
    fn params(&self, run_id: u64) -> Params {
        let mut p = self.base.clone();
        if self.model == ModelKind::Cylinder {
            for (f, v) in self.factors.iter().zip(self.values(run_id)) {
                p.set(&f.key, to_value(v)).expect("factor values are validated at parse time");
            }
        }
        p
    }

    fn point(&self, run_id: u64) -> Vec<(&'static str, Value)> {
        let keys = crate::model::KEYS;
        self.factors
            .iter()
            .zip(self.values(run_id))
            .map(|(f, v)| (keys.iter().find(|k| k.key == f.key).map(|k| k.key).unwrap_or("x"), to_value(v)))
            .collect()
    }

    fn explain(&self, spec: &Spec, run_id: u64, err: &ParamError) -> SpecError {
        let related = err.related_keys();
        let involved: Vec<&str> = related.iter().copied().filter(|k| self.factors.iter().any(|f| f.key == *k)).collect();
        let (line, key) = match involved.first().and_then(|k| self.factors.iter().find(|f| f.key == *k)) {
            Some(f) => (f.line, format!("factors.{}", f.key)),
            None => match related.iter().find_map(|k| spec.base_setting(k)) {
                Some(s) => (s.line, format!("base.{}", s.key)),
                None => (spec.sensitivity.as_ref().map(|s| s.line).unwrap_or(1), "sensitivity".to_string()),
            },
        };
        let meta = self.meta(run_id);
        let names = self.factor_names();
        let values: Vec<String> = names.iter().zip(self.values(run_id)).map(|(k, v)| format!("{k} = {v}")).collect();
        let names = &self.index_names;
        spec.error(
            line,
            Some(key),
            format!(
                "run {run_id} (sample {}, matrix {}{}; {}): {err}{}",
                meta.sample,
                meta.matrix.as_str(),
                meta.factor.map(|i| format!(", factor {}", names[i])).unwrap_or_default(),
                values.join(", "),
                if involved.is_empty() { String::new() } else { format!("; factors involved: {}", involved.join(", ")) }
            ),
        )
    }

    fn describe(&self, spec: &Spec, out: &mut String) {
        let total = self.total();
        let _ = match &self.design {
            SaDesign::Sobol(s) => writeln!(
                out,
                "runs: {} (sensitivity: sobol, n = {} base samples x {} runs per base point{}, seed {}, {} replicates of {} points)",
                thousands(total),
                s.n(),
                self.step(),
                if s.second_order() { ", second order" } else { "" },
                s.seed(),
                s.replicates(),
                s.n() / s.replicates()
            ),
            SaDesign::Morris(m) => writeln!(
                out,
                "runs: {} (sensitivity: morris, r = {} trajectories x {} points, {} levels, seed {})",
                thousands(total),
                m.trajectories(),
                self.step(),
                m.levels(),
                m.seed()
            ),
            SaDesign::Local(l) => writeln!(out, "runs: {} (sensitivity: local, relative step {})", thousands(total), l.step()),
            SaDesign::Pce(p) => writeln!(out, "runs: {} (sensitivity: pce, n = {} scrambled Sobol' points, seed {}, {} replicates)", thousands(total), p.len(), p.seed(), p.replicates()),
        };
        let _ = writeln!(out, "model: {}", self.model.as_str());
        if spec.base.is_empty() {
            let _ = writeln!(out, "base: model defaults");
        } else {
            let b: Vec<String> = spec.base.iter().map(|x| format!("{} = {}", x.key, x.value)).collect();
            let _ = writeln!(out, "base: {}", b.join(", "));
        }
        if let Some(sa) = spec.sensitivity.as_ref().filter(|s| !s.groups.is_empty()) {
            for (g, fs) in &sa.groups {
                let _ = writeln!(out, "  group {g}: {} (moved together; one index)", fs.join(", "));
            }
        }
        let width = self.factors.iter().map(|f| f.key.len()).max().unwrap_or(0);
        for (i, f) in self.factors.iter().enumerate() {
            match &self.design {
                SaDesign::Local(l) => {
                    let _ = writeln!(out, "  factor {:width$}  at {}", f.key, l.base()[i]);
                }
                _ => {
                    let _ = writeln!(out, "  factor {:width$}  {}", f.key, dist_spec(f.factor.dist()));
                    if let (crate::sensitivity::Dist::Choice { values, .. }, Some(p)) = (f.factor.dist(), f.factor.probabilities()) {
                        let ps: Vec<String> = values.iter().zip(&p).map(|(v, p)| format!("{v}: {p:.4}")).collect();
                        let _ = writeln!(out, "  {:width$}         probabilities (weights are relative): {}", "", ps.join(", "));
                    }
                }
            }
        }
    }

    fn tag(&self, run_id: u64) -> Option<RowTag> {
        let m = self.meta(run_id);
        Some(RowTag { sample: m.sample, matrix: m.matrix.as_str(), factor: m.factor.map(|i| self.index_names[i].clone()) })
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

/// A distribution as spec text, e.g. `{ uniform = [0.2, 9.8] }`, `{ normal = [1.5e9, 1e8], truncate = [1e9, 2e9] }`.
pub fn dist_spec(d: &crate::sensitivity::Dist) -> String {
    use crate::sensitivity::Dist;
    use crate::study::criteria::spec_num as n;
    let list = |xs: &[f64]| xs.iter().map(|&x| n(x)).collect::<Vec<_>>().join(", ");
    match d {
        Dist::Uniform { a, b } => format!("{{ uniform = [{}] }}", list(&[*a, *b])),
        Dist::LogUniform { a, b } => format!("{{ loguniform = [{}] }}", list(&[*a, *b])),
        Dist::Normal { mu, sigma, truncate: None } => format!("{{ normal = [{}] }}", list(&[*mu, *sigma])),
        Dist::Normal { mu, sigma, truncate: Some((lo, hi)) } => format!("{{ normal = [{}], truncate = [{}] }}", list(&[*mu, *sigma]), list(&[*lo, *hi])),
        Dist::Triangular { a, mode, b } => format!("{{ triangular = [{}] }}", list(&[*a, *mode, *b])),
        Dist::Choice { values, weights } => {
            let v = values
                .iter()
                .map(|v| match v {
                    crate::sensitivity::FactorValue::Number(x) => n(*x),
                    crate::sensitivity::FactorValue::Text(s) => format!("{s:?}"),
                })
                .collect::<Vec<_>>()
                .join(", ");
            match weights {
                None => format!("{{ choice = [{v}] }}"),
                Some(w) => format!("{{ choice = [{v}], weights = [{}] }}", list(w)),
            }
        }
    }
}
