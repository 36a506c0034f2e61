//! The standard benchmark workload and its measurement (`hydrosweep bench`).
//!
//! Workload: H = linspace(0.2, 9.8, 49) × the 3 built-in oils × hoist/lower × bore {0.25, 0.3,
//! 0.35} × k_delta {2e3, 2e4, 4e4} × k_l {0.5, 1, 1.5}: 7,938 transients, the same grid as
//! `sweeps/bench.toml`.

use crate::model::{Cylinder, Direction, OilCatalog, ParamError, Params, BUILTIN_OILS};
use crate::simulate::{simulate_par, simulate_with, RunOutput, SolverSettings, Status, Workspace};
use crate::study::values::linspace;
use rayon::prelude::*;
use std::time::Instant;

/// The 7,938 parameter sets of the standard workload, in the order of `sweeps/bench.toml`
/// (H outermost, then oil, direction, bore, k_delta, k_l).
pub fn workload() -> Vec<Params> {
    let mut out = Vec::with_capacity(7938);
    for h in linspace(0.2, 9.8, 49) {
        for (oil, ..) in BUILTIN_OILS {
            for direction in [Direction::Hoist, Direction::Lower] {
                for bore in [0.25, 0.3, 0.35] {
                    for k_delta in [2e3, 2e4, 4e4] {
                        for k_l in [0.5, 1.0, 1.5] {
                            let mut p = Params::new(h, direction);
                            p.oil = oil.to_string();
                            p.bore = bore;
                            p.k_delta = k_delta;
                            p.k_l = k_l;
                            out.push(p);
                        }
                    }
                }
            }
        }
    }
    out
}

/// The workload resolved, repeated or cut to `runs` transients.
pub fn workload_cases(runs: Option<usize>) -> Vec<Cylinder> {
    workload_cases_with(runs, &[]).expect("the bench workload is valid")
}

/// A `--set` override of the workload that is not valid: the key and value as given, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}={value}: {}{err}", case.as_ref().map(|c| format!("{c}: ")).unwrap_or_default())]
pub struct OverrideError {
    /// The key as given.
    pub key: String,
    /// The value as given.
    pub value: String,
    /// The first workload case it makes invalid, when the value is valid by itself but not
    /// with that case's other keys (e.g. `t_move` putting a stop outside the stroke).
    pub case: Option<String>,
    /// The model's own message, which names the key and its range.
    pub err: ParamError,
}

/// The workload with `overrides` (key, value as text, as `--set` gives them: numbers are
/// parsed, strings kept) applied over every case in order, resolved, repeated or cut to `runs`
/// transients. Every case is validated by the model's own checks.
// (The error carries the whole ParamError with its context; it is returned once per command.)
#[allow(clippy::result_large_err)]
pub fn workload_cases_with(runs: Option<usize>, overrides: &[(String, String)]) -> Result<Vec<Cylinder>, OverrideError> {
    let oils = OilCatalog::default();
    let mut base = Vec::with_capacity(7938);
    let mut params = workload();
    if overrides.is_empty() {
        // Nothing to validate: resolve only the cases the runs take (the workload repeats).
        params.truncate(runs.unwrap_or(usize::MAX).max(1));
    }
    for mut p in params {
        for (k, v) in overrides {
            p.set_str(k, v).map_err(|err| OverrideError { key: k.clone(), value: v.clone(), case: None, err })?;
        }
        let cyl = p.resolve(&oils).map_err(|err| {
            // Name the override the model's message is about, else the last one.
            let (key, alone) = match &err {
                ParamError::OutOfRange { key, value, .. } => {
                    (key.clone(), crate::model::params::key_spec(key).map(|s| !s.range.contains(*value)).unwrap_or(false))
                }
                ParamError::NonFinite { key, .. } => (key.clone(), true),
                _ => (String::new(), false),
            };
            let given = overrides.iter().rev().find(|(k, _)| *k == key);
            let (k, v) = given.or(overrides.last()).cloned().unwrap_or_default();
            if alone && given.is_some() {
                // Invalid by itself, whatever the case: no case to name.
                return OverrideError { key: k, value: v, case: None, err };
            }
            let case = format!(
                "bench case H = {}, {}, {}, bore = {}, k_delta = {}, k_l = {}",
                p.h.unwrap_or(f64::NAN),
                p.direction.map(|d| d.as_str()).unwrap_or("?"),
                p.oil,
                p.bore,
                p.k_delta,
                p.k_l
            );
            OverrideError { key: k, value: v, case: Some(case), err }
        })?;
        base.push(cyl);
    }
    let n = runs.unwrap_or(base.len());
    Ok(base.iter().cycle().take(n).cloned().collect())
}

/// One timed pass over the cases.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Worker threads of the pool.
    pub threads: usize,
    /// Transients simulated.
    pub transients: usize,
    /// Wall time of the pass, s.
    pub seconds: f64,
    /// Right-hand-side evaluations, summed over the transients (a batched transient counts its batch's).
    pub n_rhs: u64,
    /// Accepted steps, summed over the transients (a batched transient counts its batch's).
    pub n_steps: u64,
    /// Rejected steps, summed over the transients (a batched transient counts its batch's).
    pub n_rejected: u64,
    /// Transients whose status is `failed`.
    pub failures: usize,
}

impl Measurement {
    /// Transients per second of wall time.
    pub fn transients_per_s(&self) -> f64 {
        self.transients as f64 / self.seconds
    }
    /// Right-hand-side evaluations per second of wall time.
    pub fn rhs_per_s(&self) -> f64 {
        self.n_rhs as f64 / self.seconds
    }
    /// Mean accepted steps per transient.
    pub fn steps_per_transient(&self) -> f64 {
        self.n_steps as f64 / self.transients as f64
    }
}

/// Simulate every case on a pool of `threads` workers and time it, with the batched (SIMD
/// lanes) path. The statistics count, for every transient, the steps of the run it was part of.
pub fn measure(cases: &[Cylinder], settings: &SolverSettings, threads: usize) -> Measurement {
    measure_with(cases, settings, threads, true)
}

/// [`measure`] with the batched path (`lanes`) or one transient at a time.
pub fn measure_with(cases: &[Cylinder], settings: &SolverSettings, threads: usize, batched: bool) -> Measurement {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
    let tally = |out: &RunOutput| (out.stats.n_rhs, out.stats.n_steps, out.stats.n_rejected, (out.status == Status::Failed) as usize);
    let add = |a: (u64, u64, u64, usize), b: (u64, u64, u64, usize)| (a.0 + b.0, a.1 + b.1, a.2 + b.2, a.3 + b.3);
    pool.install(|| {
        let start = Instant::now();
        let (n_rhs, n_steps, n_rejected, failures) = if batched {
            simulate_par(cases, settings, |c| c, |_, _, out| tally(&out)).into_iter().fold((0, 0, 0, 0), add)
        } else {
            cases
                .par_iter()
                .with_min_len(16)
                .map_init(Workspace::default, |ws, cyl| tally(&simulate_with(cyl, settings, ws, None)))
                .reduce(|| (0, 0, 0, 0), add)
        };
        Measurement { threads, transients: cases.len(), seconds: start.elapsed().as_secs_f64(), n_rhs, n_steps, n_rejected, failures }
    })
}

/// The median (by wall time) of `repeat` measurements.
pub fn median_of(repeat: usize, mut f: impl FnMut() -> Measurement) -> Measurement {
    let mut v: Vec<Measurement> = (0..repeat.max(1)).map(|_| f()).collect();
    v.sort_by(|a, b| a.seconds.total_cmp(&b.seconds));
    v[v.len() / 2]
}

/// Largest relative deviation of each metric from a reference solution, over a set of cases.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Accuracy {
    /// Relative deviation of `f_sim`.
    pub f_sim: f64,
    /// Relative deviation of `zeta_sim`.
    pub zeta_sim: f64,
    /// Relative deviation of `x_amplitude`.
    pub x_amplitude: f64,
    /// Deviation of `x_center`, relative to the reference `x_amplitude` (the swing).
    pub x_center: f64,
    /// Largest deviation of the four pressure extremes, relative to the reference chamber's largest |p|.
    pub p_extremes: f64,
    /// Relative deviation of `v_max`.
    pub v_max: f64,
}

impl Accuracy {
    /// The bounds of issue #2: f_sim 1e-6; amplitude, centre, pressure extremes, v_max 1e-4;
    /// zeta_sim 1e-2 (relative; pressures relative to the chamber's largest |p|, the centre relative to the swing).
    pub fn within_bounds(&self) -> bool {
        self.f_sim <= 1e-6
            && self.x_amplitude <= 1e-4
            && self.x_center <= 1e-4
            && self.p_extremes <= 1e-4
            && self.v_max <= 1e-4
            && self.zeta_sim <= 1e-2
    }
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / b.abs()
    }
}

/// Compare `settings` against `reference` on `cases`, in parallel. A NaN in either (or a
/// failed run) counts as an infinite error.
pub fn accuracy(cases: &[Cylinder], settings: &SolverSettings, reference: &SolverSettings) -> Accuracy {
    cases
        .par_iter()
        .map_init(Workspace::default, |ws, cyl| {
            let a = simulate_with(cyl, settings, ws, None);
            let b = simulate_with(cyl, reference, ws, None);
            compare(&a, &b)
        })
        .reduce(Accuracy::default, Accuracy::max)
}

/// The batched path ([`simulate_par`] over all of `cases`, in order, so each case runs
/// in its natural batch) against `reference`, on every `stride`-th case.
pub fn accuracy_batched(cases: &[Cylinder], settings: &SolverSettings, reference: &SolverSettings, stride: usize) -> Accuracy {
    let outs: Vec<RunOutput> = simulate_par(cases, settings, |c| c, |_, _, out| out);
    (0..cases.len())
        .step_by(stride.max(1))
        .collect::<Vec<_>>()
        .par_iter()
        .map_init(Workspace::default, |ws, &k| compare(&outs[k], &simulate_with(&cases[k], reference, ws, None)))
        .reduce(Accuracy::default, Accuracy::max)
}

impl Accuracy {
    /// The larger of each deviation.
    pub fn max(self, b: Accuracy) -> Accuracy {
        Accuracy {
            f_sim: self.f_sim.max(b.f_sim),
            zeta_sim: self.zeta_sim.max(b.zeta_sim),
            x_amplitude: self.x_amplitude.max(b.x_amplitude),
            x_center: self.x_center.max(b.x_center),
            p_extremes: self.p_extremes.max(b.p_extremes),
            v_max: self.v_max.max(b.v_max),
        }
    }
}

/// The deviations of run `a` from reference run `b`.
pub fn compare(a: &RunOutput, b: &RunOutput) -> Accuracy {
    let e = |x: f64, y: f64| {
        let r = rel(x, y);
        if r.is_nan() { f64::INFINITY } else { r }
    };
    Accuracy {
        f_sim: e(a.f_sim, b.f_sim),
        zeta_sim: e(a.zeta_sim, b.zeta_sim),
        x_amplitude: e(a.x_amplitude, b.x_amplitude),
        // The centre sits metres from 0 while the swing is millimetres: measure its error
        // against the swing (x_amplitude), as the pressures are measured against their scale.
        x_center: {
            let r = (a.x_center - b.x_center).abs() / b.x_amplitude.abs();
            if r.is_nan() { f64::INFINITY } else { r }
        },
        // Gauge pressures can sit near zero: measure their error against the chamber's
        // pressure scale (its largest |p|), not against the value itself.
        p_extremes: {
            let sl = b.p_lower_max.abs().max(b.p_lower_min.abs());
            let su = b.p_upper_max.abs().max(b.p_upper_min.abs());
            let d = |x: f64, y: f64, s: f64| {
                let r = (x - y).abs() / s;
                if r.is_nan() { f64::INFINITY } else { r }
            };
            d(a.p_lower_max, b.p_lower_max, sl)
                .max(d(a.p_lower_min, b.p_lower_min, sl))
                .max(d(a.p_upper_max, b.p_upper_max, su))
                .max(d(a.p_upper_min, b.p_upper_min, su))
        },
        v_max: e(a.v_max, b.v_max),
    }
}
