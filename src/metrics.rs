//! One run: integrate the transient, measure it (MODEL.md, "Simulated") and attach the linear
//! analysis. Extrema and crossings come from the integrator's continuous output, located by root
//! finding inside the step, never from step ends alone.
//!
//! Events tracked on every accepted step:
//! - **x extrema** (post-stop window only): sign changes of v.
//! - **pressure extrema** (whole record): dp_L/dt = E/(x+L0)·(s u v_s − v) and
//!   dp_U/dt = E/(S−x+L0)·(v − s u v_s), so both pressures are stationary where v = s u v_s.
//! - **|v| extrema** (whole record): sign changes of the acceleration dv/dt, Eq. (1).

use crate::error::{IntegrateError, SolverOptionError};
use crate::integrate::{self, Dop853, Dopri5, Method, Options, Stats, StepData, StepView};
use crate::linear::{self, Linear};
use crate::model::{Cylinder, ValvePiece, N_STATE, PL, PU, V, X};
use std::f64::consts::PI;

/// The Runge–Kutta pair to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MethodKind {
    /// Dormand–Prince 5(4).
    Dopri5,
    /// Dormand–Prince 8(5,3).
    Dop853,
}

impl MethodKind {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "dopri5" => Some(MethodKind::Dopri5),
            "dop853" => Some(MethodKind::Dop853),
            _ => None,
        }
    }
    pub fn as_str(self) -> &'static str {
        match self {
            MethodKind::Dopri5 => "dopri5",
            MethodKind::Dop853 => "dop853",
        }
    }
    pub const ALL: &'static [&'static str] = &["dopri5", "dop853"];
}

/// Solver settings of a run: the method and its tolerances.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SolverSettings {
    pub method: MethodKind,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance on x, m.
    pub atol_x: f64,
    /// Absolute tolerance on v, m/s.
    pub atol_v: f64,
    /// Absolute tolerance on both pressures, Pa.
    pub atol_p: f64,
    /// The max-steps guard.
    pub max_steps: u64,
}

impl Default for SolverSettings {
    /// The fastest combination found to meet the accuracy bounds of issue #2 on the bench
    /// workload (measured with `examples/tune.rs`; checked by `tests/accuracy.rs`): DOP853 at
    /// rtol 2e-8 with atol = rtol × (0.1 m, 0.01 m/s, 1e6 Pa). DOPRI5 needs rtol ≤ 1e-9 for the
    /// zeta_sim bound and then takes about 6× the steps.
    fn default() -> Self {
        SolverSettings { method: MethodKind::Dop853, rtol: 2e-8, atol_x: 2e-9, atol_v: 2e-10, atol_p: 2e-2, max_steps: 1_000_000 }
    }
}

impl SolverSettings {
    /// The same method at tight tolerances (a reference solution).
    pub fn reference(method: MethodKind) -> Self {
        SolverSettings { method, rtol: 1e-12, atol_x: 1e-14, atol_v: 1e-14, atol_p: 1e-6, max_steps: 50_000_000 }
    }

    pub fn options(&self) -> Options<N_STATE> {
        Options { rtol: self.rtol, atol: [self.atol_x, self.atol_v, self.atol_p, self.atol_p], max_steps: self.max_steps, h_max: f64::INFINITY }
    }

    pub fn validate(&self) -> Result<(), SolverOptionError> {
        self.options().validate()
    }
}

/// `ok` or `failed`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Ok,
    Failed,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Failed => "failed",
        }
    }
}

/// The simulated and derived output columns of one run (MODEL.md, "Output columns").
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    pub linear: Linear,
    pub x_stop: f64,
    pub f_sim: f64,
    pub zeta_sim: f64,
    pub x_amplitude: f64,
    pub x_center: f64,
    pub position_error: f64,
    pub t_settle: f64,
    pub v_max: f64,
    pub p_lower_max: f64,
    pub p_lower_min: f64,
    pub p_upper_max: f64,
    pub p_upper_min: f64,
    pub cavitation: bool,
    pub status: Status,
    /// Why the run failed; empty when it did not.
    pub message: String,
    pub stats: Stats,
}

/// An extremum of x in the post-stop window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremum {
    pub t: f64,
    pub x: f64,
    pub is_max: bool,
}

/// Reusable buffers for runs on one worker thread: nothing is allocated per run once warm.
#[derive(Debug, Default)]
pub struct Workspace {
    pub extrema: Vec<Extremum>,
}

/// Simulate one case with fresh buffers and no time series.
pub fn simulate(cyl: &Cylinder, settings: &SolverSettings) -> RunOutput {
    simulate_with(cyl, settings, &mut Workspace::default(), None)
}

/// A sampler for the time series: the sampling step and a sink for (t, state).
pub struct Sampler<'a> {
    pub dt: f64,
    pub sink: &'a mut dyn FnMut(f64, &[f64; N_STATE]),
}

/// Simulate one case. A failure (step-size underflow, non-finite state, the max-steps guard, a
/// chamber volume reaching zero, an eigen failure) is reported in `status` and `message`; the
/// measured columns are then NaN.
pub fn simulate_with(cyl: &Cylinder, settings: &SolverSettings, ws: &mut Workspace, sampler: Option<Sampler<'_>>) -> RunOutput {
    let (linear, eigen_error) = match linear::analyse(cyl) {
        Ok(l) => (l, None),
        Err(e) => (nan_linear(cyl), Some(e.to_string())),
    };
    let (result, stats) = match settings.method {
        MethodKind::Dopri5 => run_transient::<Dopri5<N_STATE>>(cyl, settings, ws, sampler),
        MethodKind::Dop853 => run_transient::<Dop853<N_STATE>>(cyl, settings, ws, sampler),
    };
    match (result, eigen_error) {
        (Ok(tracker), None) => tracker.finish(cyl, &ws.extrema, stats, linear),
        (Err(err), _) => failed(err.to_string(), stats, linear),
        (Ok(_), Some(msg)) => failed(msg, stats, linear),
    }
}

pub(crate) fn nan_linear(cyl: &Cylinder) -> Linear {
    let nan = f64::NAN;
    Linear { k_hyd: linear::hydraulic_stiffness(cyl), f_n_lin: nan, f_d_lin: nan, zeta_lin: nan, eig: [faer::c64::new(nan, nan); 3] }
}

pub(crate) fn failed(message: String, stats: Stats, linear: Linear) -> RunOutput {
    let nan = f64::NAN;
    RunOutput {
        linear,
        x_stop: nan,
        f_sim: nan,
        zeta_sim: nan,
        x_amplitude: nan,
        x_center: nan,
        position_error: nan,
        t_settle: nan,
        v_max: nan,
        p_lower_max: nan,
        p_lower_min: nan,
        p_upper_max: nan,
        p_upper_min: nan,
        cavitation: false,
        status: Status::Failed,
        message,
        stats,
    }
}

/// What [`Tracker::observe`] needs of one accepted step of one transient: the step's data and
/// its continuous output. A single run's [`StepView`] gives it directly; a lane of a batched run
/// (`crate::lanes`) gives its lane's slice.
pub(crate) trait LaneStep {
    fn data(&self) -> &StepData<N_STATE>;
    fn piece(&self) -> ValvePiece;
    fn cylinder(&self) -> &Cylinder;
    fn dense(&mut self, t: f64) -> [f64; N_STATE];
    fn dense_component(&mut self, t: f64, i: usize) -> f64;
}

impl<M: Method<N_STATE>> LaneStep for StepView<'_, Cylinder, M, N_STATE> {
    #[inline(always)]
    fn data(&self) -> &StepData<N_STATE> {
        self.data
    }
    #[inline(always)]
    fn piece(&self) -> ValvePiece {
        *self.piece
    }
    #[inline(always)]
    fn cylinder(&self) -> &Cylinder {
        self.system()
    }
    #[inline(always)]
    fn dense(&mut self, t: f64) -> [f64; N_STATE] {
        StepView::dense(self, t)
    }
    #[inline(always)]
    fn dense_component(&mut self, t: f64, i: usize) -> f64 {
        StepView::dense_component(self, t, i)
    }
}

/// Running extremes over the whole record, and the post-stop x extrema in the workspace.
pub(crate) struct Tracker {
    t_move: f64,
    x_stop: f64,
    x_end: f64,
    v_abs_max: f64,
    pl: (f64, f64),
    pu: (f64, f64),
}

impl Tracker {
    pub(crate) fn new(t_move: f64, y0: &[f64; N_STATE]) -> Self {
        let mut tr = Tracker { t_move, x_stop: f64::NAN, x_end: y0[X], v_abs_max: 0.0, pl: (f64::INFINITY, f64::NEG_INFINITY), pu: (f64::INFINITY, f64::NEG_INFINITY) };
        tr.include(y0);
        tr
    }

    #[inline]
    fn include(&mut self, y: &[f64; N_STATE]) {
        self.v_abs_max = self.v_abs_max.max(y[V].abs());
        self.pl = (self.pl.0.min(y[PL]), self.pl.1.max(y[PL]));
        self.pu = (self.pu.0.min(y[PU]), self.pu.1.max(y[PU]));
    }

    /// Look at one accepted step.
    #[inline]
    pub(crate) fn observe<L: LaneStep>(&mut self, step: &mut L, extrema: &mut Vec<Extremum>) {
        let d = *step.data();
        let piece: ValvePiece = step.piece();
        self.include(&d.y1);
        if d.t1 == self.t_move {
            self.x_stop = d.y1[X];
        }
        self.x_end = d.y1[X];

        let cyl = step.cylinder();
        let post_stop = d.t0 >= self.t_move;
        let (v0, v1) = (d.y0[V], d.y1[V]);

        // x extrema in the post-stop window: v changes sign. With the valve closed the pressures
        // are stationary at the same instant (dp/dt ∝ −v), so this root serves them too.
        if post_stop {
            let is_max = v0 > 0.0 && v1 <= 0.0;
            let is_min = v0 < 0.0 && v1 >= 0.0;
            if is_max || is_min {
                let t = if v1 == 0.0 { d.t1 } else { find_root(d.t0, d.t1, v0, v1, |t| step.dense_component(t, V)) };
                let y = step.dense(t);
                extrema.push(Extremum { t, x: y[X], is_max });
                self.include(&y);
            }
        } else {
            // Pressure extrema before the stop: v = s u v_s inside the step (Eq. 2-3).
            let g0 = cyl.commanded_speed(&piece, d.t0) - v0;
            let g1 = cyl.commanded_speed(&piece, d.t1) - v1;
            if g0 * g1 < 0.0 && (self.could_extend(&d, PL, self.pl) || self.could_extend(&d, PU, self.pu)) {
                let (speed, sign) = (cyl.inputs.speed, cyl.derived.sign);
                let t = find_root(d.t0, d.t1, g0, g1, |t| sign * piece.at(t) * speed - step.dense_component(t, V));
                let y = step.dense(t);
                self.include(&y);
            }
        }
        // |v| extrema: the acceleration of Eq. (1) changes sign inside the step.
        if d.f0[V] * d.f1[V] < 0.0 && self.could_extend(&d, V, (-self.v_abs_max, self.v_abs_max)) {
            let t = find_root(d.t0, d.t1, d.f0[V], d.f1[V], |t| {
                let y = step.dense(t);
                step.cylinder().rhs_with_valve(piece.at(t), &y)[V]
            });
            let y = step.dense(t);
            self.include(&y);
        }
    }

    /// Whether component `i` can leave the running range `(lo, hi)` inside this step. The
    /// cubic Hermite interpolant through the step's ends and slopes estimates the interior
    /// extreme; a margin of 5 % of the in-step change (|h f0| + |h f1|) covers its error, which
    /// is far smaller on any step the error control accepts. Only when the range may grow is
    /// the exact extremum located on the dense output, so most steps need no dense output.
    #[inline]
    fn could_extend(&self, d: &StepData<N_STATE>, i: usize, (lo, hi): (f64, f64)) -> bool {
        let (y0, y1) = (d.y0[i], d.y1[i]);
        let (d0, d1) = (d.h * d.f0[i], d.h * d.f1[i]);
        let (emin, emax) = hermite_range(y0, y1, d0, d1);
        let margin = 0.05 * (d0.abs() + d1.abs());
        emax + margin > hi || emin - margin < lo
    }
    /// Turn the extrema into the MODEL.md metrics.
    pub(crate) fn finish(self, cyl: &Cylinder, ext: &[Extremum], stats: Stats, linear: Linear) -> RunOutput {
        let p = &cyl.inputs;
        let maxima = || ext.iter().filter(|e| e.is_max);
        let minima = || ext.iter().filter(|e| !e.is_max);
        let n_max = maxima().count();

        // f_sim: (maxima − 1) / (last − first maximum); NaN below 3 maxima.
        let f_sim = match (maxima().next(), maxima().last()) {
            (Some(a), Some(b)) if n_max >= 3 => (n_max - 1) as f64 / (b.t - a.t),
            _ => f64::NAN,
        };

        // zeta_sim: a_i = maximum i minus the next minimum; least-squares slope of ln a_i on i.
        let (mut n, mut si, mut sii, mut sl, mut sil) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (k, e) in ext.iter().enumerate() {
            if !e.is_max {
                continue;
            }
            if let Some(next_min) = ext[k + 1..].iter().find(|m| !m.is_max) {
                let a = e.x - next_min.x;
                if a > 0.0 {
                    let (i, l) = (n, a.ln());
                    si += i;
                    sii += i * i;
                    sl += l;
                    sil += i * l;
                    n += 1.0;
                }
            }
        }
        let zeta_sim = if n >= 3.0 {
            let slope = (n * sil - si * sl) / (n * sii - si * si);
            let delta = -slope;
            delta / (4.0 * PI * PI + delta * delta).sqrt()
        } else {
            f64::NAN
        };

        let largest_max = maxima().map(|e| e.x).fold(f64::NEG_INFINITY, f64::max);
        let smallest_min = minima().map(|e| e.x).fold(f64::INFINITY, f64::min);
        let have_both = largest_max.is_finite() && smallest_min.is_finite();
        let x_amplitude = if have_both { 0.5 * (largest_max - smallest_min) } else { 0.0 };
        let x_center = match (maxima().last(), minima().last()) {
            (Some(a), Some(b)) => 0.5 * (a.x + b.x),
            _ => self.x_end,
        };

        // t_settle: band = 5 % of the first post-stop half-swing |x_e1 − x_center|; the first
        // extremum from which every extremum stays in the band.
        let t_settle = match ext.first() {
            Some(first) => {
                let band = 0.05 * (first.x - x_center).abs();
                let outside = |e: &Extremum| (e.x - x_center).abs() > band;
                match ext.iter().rposition(outside) {
                    None => first.t - p.t_move,
                    Some(k) if k + 1 < ext.len() => ext[k + 1].t - p.t_move,
                    Some(_) => f64::NAN,
                }
            }
            None => f64::NAN,
        };

        RunOutput {
            linear,
            x_stop: self.x_stop,
            f_sim,
            zeta_sim,
            x_amplitude,
            x_center,
            position_error: x_center - cyl.derived.x_nominal,
            t_settle,
            v_max: self.v_abs_max,
            p_lower_max: self.pl.1,
            p_lower_min: self.pl.0,
            p_upper_max: self.pu.1,
            p_upper_min: self.pu.0,
            cavitation: self.pl.0.min(self.pu.0) < p.p_cav,
            status: Status::Ok,
            message: String::new(),
            stats,
        }
    }
}

type TransientResult = (Result<Tracker, IntegrateError>, Stats);

fn run_transient<M: Method<N_STATE>>(cyl: &Cylinder, settings: &SolverSettings, ws: &mut Workspace, sampler: Option<Sampler<'_>>) -> TransientResult {
    let opts = settings.options();
    let y0 = cyl.initial_state();
    let (bp, nbp) = cyl.breakpoints();
    ws.extrema.clear();
    let mut tracker = Tracker::new(cyl.inputs.t_move, &y0);
    let extrema = &mut ws.extrema;
    let result = match sampler {
        None => integrate::integrate::<Cylinder, M, _, N_STATE>(cyl, y0, &bp[..nbp], &opts, &mut |step| {
            tracker.observe(step, extrema);
            Ok(())
        }),
        Some(Sampler { dt, sink }) => {
            sink(0.0, &y0);
            let mut k: u64 = 1;
            integrate::integrate::<Cylinder, M, _, N_STATE>(cyl, y0, &bp[..nbp], &opts, &mut |step| {
                tracker.observe(step, extrema);
                loop {
                    let t = k as f64 * dt;
                    if t > step.data.t1 {
                        break;
                    }
                    let y = step.dense(t);
                    sink(t, &y);
                    k += 1;
                }
                Ok(())
            })
        }
    };
    let (end, stats) = result;
    (end.map(|_| tracker), stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn illinois_finds_roots_to_the_tolerance() {
        // cos has its root at π/2; a cubic with a root at 0.3; a steep tanh.
        let r = find_root(0.0, 3.0, 1.0, (3.0f64).cos(), f64::cos);
        assert!((r - std::f64::consts::FRAC_PI_2).abs() < 1e-10, "{r}");
        let f = |t: f64| (t - 0.3) * (1.0 + t * t);
        let r = find_root(0.0, 1.0, f(0.0), f(1.0), f);
        assert!((r - 0.3).abs() < 1e-12, "{r}");
        let g = |t: f64| (50.0 * (t - 0.77)).tanh();
        let r = find_root(0.0, 1.0, g(0.0), g(1.0), g);
        assert!((r - 0.77).abs() < 1e-10, "{r}");
    }

    #[test]
    fn hermite_range_is_exact_on_cubics() {
        // p(θ) = θ³ − 1.5θ² + 0.5θ has stationary points at θ = (3 ± √3)/6 on (0, 1).
        let p = |t: f64| t * t * t - 1.5 * t * t + 0.5 * t;
        let dp = |t: f64| 3.0 * t * t - 3.0 * t + 0.5;
        let (lo, hi) = hermite_range(p(0.0), p(1.0), dp(0.0), dp(1.0));
        let (a, b) = ((3.0 - 3f64.sqrt()) / 6.0, (3.0 + 3f64.sqrt()) / 6.0);
        assert!((hi - p(a)).abs() < 1e-15 && (lo - p(b)).abs() < 1e-15, "{lo} {hi}");
        // A monotone cubic: the range is its end values.
        assert_eq!(hermite_range(0.0, 1.0, 1.0, 1.0), (0.0, 1.0));
    }
}

/// The range of the cubic Hermite interpolant p(θ) on [0, 1] with p(0) = y0, p(1) = y1,
/// p'(0) = d0, p'(1) = d1: its end values and its interior stationary values.
#[inline]
pub fn hermite_range(y0: f64, y1: f64, d0: f64, d1: f64) -> (f64, f64) {
    let dy = y1 - y0;
    // p(θ) = y0 + d0 θ + b θ² + a θ³
    let b = 3.0 * dy - 2.0 * d0 - d1;
    let a = d0 + d1 - 2.0 * dy;
    let p = |t: f64| y0 + t * (d0 + t * (b + t * a));
    let (mut lo, mut hi) = (y0.min(y1), y0.max(y1));
    // p'(θ) = 3a θ² + 2b θ + d0
    let mut consider = |t: f64| {
        if t > 0.0 && t < 1.0 {
            let v = p(t);
            lo = lo.min(v);
            hi = hi.max(v);
        }
    };
    if a.abs() < 1e-14 * (b.abs() + d0.abs()) {
        if b != 0.0 {
            consider(-d0 / (2.0 * b));
        }
    } else {
        let disc = b * b - 3.0 * a * d0;
        if disc >= 0.0 {
            let r = disc.sqrt();
            consider((-b + r) / (3.0 * a));
            consider((-b - r) / (3.0 * a));
        }
    }
    (lo, hi)
}

/// Illinois (modified regula falsi) on [a, b] with f(a) = fa, f(b) = fb of opposite signs.
/// Converges superlinearly; stops when the last correction is below 1e-11 of the step (for a
/// 10 ms step, 1e-13 s: far below what any metric resolves) or f hits 0.
pub fn find_root(mut a: f64, mut b: f64, mut fa: f64, mut fb: f64, mut f: impl FnMut(f64) -> f64) -> f64 {
    let tol = 1e-11 * (b - a).abs().max(f64::MIN_POSITIVE) + 4.0 * f64::EPSILON * a.abs().max(b.abs());
    let mut side = 0i8;
    let mut c = f64::NAN;
    for _ in 0..100 {
        let prev = c;
        c = (a * fb - b * fa) / (fb - fa);
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        let fc = f(c);
        if fc == 0.0 || (c - prev).abs() < tol || (b - a).abs() < tol {
            return c;
        }
        if fc * fb > 0.0 {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    c
}
