//! A Taylor-series integrator of fixed order [`ORDER`] for systems whose right-hand side has
//! cheap Taylor coefficients ([`TaylorSystem`]: for a rational right-hand side they follow from
//! the state by the recurrences of automatic differentiation, a few multiply-adds per order).
//!
//! One step from (t, y):
//! 1. the system expands the solution through (t, y): c_k = y^(k)(t)/k!, k = 0..=ORDER;
//! 2. the step size is the smallest of
//!    - the error bound: the last two terms each within the tolerance,
//!      max_i |c_{K,i}| h^K / tol_i ≤ 1 and the same for K − 1 (Jorba and Zou, 2005), with
//!      tol_i = atol_i + rtol·|y_i|, over every component (all lanes of a batch), found without
//!      `powf` near the cap ([`error_step`]);
//!    - the system's own cap (returned by [`TaylorSystem::series`]: for an oscillator θ/ω, a
//!      fixed angle per step);
//!    - `Options::h_max` and the breakpoints (landed on exactly, as in [`super::integrate`]);
//! 3. y(t + h) = Σ c_k h^k (Horner). A state outside the system's domain halves h, a
//!    non-finite one divides it by 10; the expansion is kept, so such a retry costs one
//!    polynomial evaluation. There is no error test to fail: the step size comes from the
//!    expansion before the step, so no step is rejected for accuracy.
//!
//! The continuous output of a step is the polynomial itself, exact to the order of the method
//! anywhere in the step, and root finding on it is Newton on a polynomial
//! ([`TaylorStep::dense_root`]).
//!
//! Why it pays on an oscillator: the truncation error per step of a series of order K at ω·h = θ
//! is about θ^(K+1)/(K+1)! of the amplitude. At K = 22 and θ = 2.8 that is 7e-13 per step, with
//! 2.2 steps per period, where an explicit Runge–Kutta pair needs ~8 steps per period for the
//! same numerical damping. An expansion costs about 2K² multiply-adds for the two divisions of
//! a rational right-hand side, about what DOP853's 12 stages cost.
//!
//! Statistics: `n_rhs` counts right-hand-side evaluations (one at each step end, for the slopes
//! the observer sees, and one at each piece's start) plus one per expansion.

use super::walk::{land, Window};
use super::{events, IntegrateError, OdeSystem, Options, Outcome, StepData, Stats};

/// The order K of the series: terms c_0 … c_K.
pub const ORDER: usize = 22;

/// The terms c_0 … c_K of the expansion of every component: `series[k][i]` = y_i^(k)(t)/k!.
pub type Series<const N: usize> = [[f64; N]; ORDER + 1];

/// 1/k for k = 0..=ORDER + 1 (0 at k = 0), as the recurrences need them.
pub const INV: [f64; ORDER + 2] = {
    let mut t = [0.0; ORDER + 2];
    let mut k = 1;
    while k < ORDER + 2 {
        t[k] = 1.0 / k as f64;
        k += 1;
    }
    t
};

/// A system that can expand its solution in a Taylor series.
pub trait TaylorSystem<const N: usize>: OdeSystem<N> {
    /// The Taylor coefficients of the solution through (t, y) on `piece`: `out[k][i]` =
    /// y_i^(k)(t)/k!, `out[0]` = y. Returns the largest step the system allows from there, s
    /// (for an oscillator a fixed angle over its local angular frequency; `f64::INFINITY` for
    /// none).
    fn series(&self, piece: &Self::Piece, t: f64, y: &[f64; N], out: &mut Series<N>) -> f64;

    /// The tolerance of each component for the error bound at state `y` ([`error_step`]):
    /// atol_i + rtol·|y_i| unless the system knows better (the cylinder ties the pressures'
    /// to the position's through the oil springs).
    #[inline(always)]
    fn tolerance(&self, y: &[f64; N], opts: &Options<N>) -> [f64; N] {
        default_tolerance(y, opts)
    }
}

/// What an observer sees of one accepted Taylor step: its ends and slopes, and the series.
pub struct TaylorStep<'a, S: OdeSystem<N>, const N: usize> {
    /// The accepted step: ends, states, slopes f(t0, y0) and f(t1, y1) (both from the
    /// right-hand side on the step's piece).
    pub data: &'a StepData<N>,
    /// The smooth piece the step lies on.
    pub piece: &'a S::Piece,
    /// The expansion at t0 the step was taken with.
    pub series: &'a Series<N>,
    sys: &'a S,
}

impl<'a, S: OdeSystem<N>, const N: usize> TaylorStep<'a, S, N> {
    /// Component `i` of the continuous output at time t ∈ [t0, t1]: the series (the step's
    /// ends are returned as stored).
    #[inline(always)]
    pub fn dense_component(&self, t: f64, i: usize) -> f64 {
        if t == self.data.t0 {
            return self.data.y0[i];
        }
        if t == self.data.t1 {
            return self.data.y1[i];
        }
        horner(self.series, i, t - self.data.t0)
    }

    /// The continuous output at time t ∈ [t0, t1].
    #[inline(always)]
    pub fn dense(&self, t: f64) -> [f64; N] {
        // (A loop, not `array::from_fn`, which is not always inlined: out of line it would be
        // compiled without a dispatch path's target features.)
        if t == self.data.t0 {
            return self.data.y0;
        }
        if t == self.data.t1 {
            return self.data.y1;
        }
        horner_all(self.series, t - self.data.t0)
    }

    /// Where g(t, y_c(t)) crosses zero inside the step, y_c the components `comps` of the
    /// series, g's values at the step's ends `g0` and `g1` of opposite signs. `g(t, y_c, y_c')`
    /// returns g and its derivative in θ = (t − t0)/h given those of the components.
    /// Safeguarded Newton in θ ([`events::newton_in_step`], as DOP853's).
    #[inline(always)]
    pub fn dense_root<const K: usize, G: Fn(f64, &[f64; K], &[f64; K]) -> (f64, f64)>(&self, comps: [usize; K], g: G, g0: f64, g1: f64) -> f64 {
        let st = self.data;
        let h = st.h;
        let (mut a, mut b) = (0.0_f64, 1.0_f64);
        let positive_at_a = g0 > 0.0;
        let mut s = events::secant_start(g0, g1);
        for _ in 0..events::NEWTON_MAX_ITER {
            let tau = s * h;
            let mut val = [0.0; K];
            let mut der = [0.0; K];
            for k in 0..K {
                let (p, dp) = horner_d(self.series, comps[k], tau);
                val[k] = p;
                der[k] = dp * h;
            }
            let (p, dp) = g(st.t0 + tau, &val, &der);
            match events::newton_update(p, dp, positive_at_a, &mut a, &mut b, &mut s) {
                true => break,
                false => continue,
            }
        }
        (st.t0 + s * h).clamp(st.t0, st.t1)
    }

    /// Where component `i` crosses zero inside the step, from `g0` at t0 to `g1` at t1:
    /// safeguarded Halley on its series ([`events::halley_in_step`]; value, first and second
    /// derivative from one pass of Horner).
    #[inline(always)]
    pub fn value_root(&self, i: usize, g0: f64, g1: f64) -> f64 {
        let st = self.data;
        let h = st.h;
        let s = events::halley_in_step(g0, g1, |s| {
            let (p, d, dd) = horner_d2(self.series, i, s * h);
            (p, d * h, dd * h * h)
        });
        (st.t0 + s * h).clamp(st.t0, st.t1)
    }

    /// Where the derivative of component `i` changes sign inside the step, from `d0` at t0 to
    /// `d1` at t1 (f0 and f1 of component `i`): safeguarded Halley on the derivative of its
    /// series ([`events::halley_in_step`], as [`TaylorStep::value_root`]).
    #[inline(always)]
    pub fn slope_root(&self, i: usize, d0: f64, d1: f64) -> f64 {
        let st = self.data;
        let h = st.h;
        let s = events::halley_in_step(d0, d1, |s| {
            let (_, p, dp, ddp) = horner_d3(self.series, i, s * h);
            (p, dp * h, ddp * h * h)
        });
        (st.t0 + s * h).clamp(st.t0, st.t1)
    }

    /// The system being integrated.
    #[inline(always)]
    pub fn system(&self) -> &S {
        self.sys
    }
}

/// Σ_k `series[k][i]` τ^k.
#[inline(always)]
pub fn horner<const N: usize>(series: &Series<N>, i: usize, tau: f64) -> f64 {
    let mut p = series[ORDER][i];
    for k in (0..ORDER).rev() {
        p = p * tau + series[k][i];
    }
    p
}

/// Σ_k `series[k]` τ^k for every component at once (row by row, so the components' Horner
/// recurrences run side by side in SIMD registers).
#[inline(always)]
pub fn horner_all<const N: usize>(series: &Series<N>, tau: f64) -> [f64; N] {
    let mut p = series[ORDER];
    for k in (0..ORDER).rev() {
        for i in 0..N {
            p[i] = p[i] * tau + series[k][i];
        }
    }
    p
}

/// (Σ_k `series[k][i]` τ^k, its derivative in τ).
#[inline(always)]
pub fn horner_d<const N: usize>(series: &Series<N>, i: usize, tau: f64) -> (f64, f64) {
    let mut p = series[ORDER][i];
    let mut d = 0.0;
    for k in (0..ORDER).rev() {
        d = d * tau + p;
        p = p * tau + series[k][i];
    }
    (p, d)
}

/// (Σ_k `series[k][i]` τ^k, its first and its second derivative in τ).
#[inline(always)]
pub fn horner_d2<const N: usize>(series: &Series<N>, i: usize, tau: f64) -> (f64, f64, f64) {
    let mut p = series[ORDER][i];
    let (mut d, mut d2) = (0.0, 0.0);
    for k in (0..ORDER).rev() {
        d2 = d2 * tau + d;
        d = d * tau + p;
        p = p * tau + series[k][i];
    }
    (p, d, 2.0 * d2)
}

/// (Σ_k `series[k][i]` τ^k and its first three derivatives in τ), one pass.
#[inline(always)]
pub fn horner_d3<const N: usize>(series: &Series<N>, i: usize, tau: f64) -> (f64, f64, f64, f64) {
    let mut p = series[ORDER][i];
    let (mut d, mut d2, mut d3) = (0.0, 0.0, 0.0);
    for k in (0..ORDER).rev() {
        d3 = d3 * tau + d2;
        d2 = d2 * tau + d;
        d = d * tau + p;
        p = p * tau + series[k][i];
    }
    (p, d, 2.0 * d2, 6.0 * d3)
}

/// The step size of the error bound, at most `cap`: an h ≤ cap with
/// max_i |c_{k,i}| h^k / tol_i ≤ 1 for k = K − 1 and K (NaN when the series is not finite).
///
/// - When the cap passes the bound (|c_{k,i}| cap^k ≤ tol_i for both terms and every i, tested
///   without a division), the cap is the step.
/// - Otherwise z = max over both terms of max_i |c_{k,i}| cap^k / tol_i > 1, and a term of
///   order k needs h ≤ cap·z^(−1/k). Up to z = 1e3 the step is cap·z^(−1/16), four square
///   roots, which is at most that for both k (K − 1 = 21 and K = 22, both ≥ 16) and at most 10 %
///   below it (z^(1/21 − 1/16) ≥ 0.90 for z ≤ 1e3): IEEE square roots give the same bits on
///   every machine, where `powf` may not.
/// - Beyond (far from the cap: an uncapped system, or tight tolerances), the exact
///   min_k (max_i |c_{k,i}|/tol_i)^(−1/k) by `powf`.
#[inline(always)]
pub fn error_step<const N: usize>(series: &Series<N>, y: &[f64; N], opts: &Options<N>, cap: f64) -> f64 {
    error_step_rows(&series[ORDER - 1], &series[ORDER], &default_tolerance(y, opts), cap)
}

/// The tolerance of each component at state `y`: atol_i + rtol·|y_i|.
#[inline(always)]
pub fn default_tolerance<const N: usize>(y: &[f64; N], opts: &Options<N>) -> [f64; N] {
    std::array::from_fn(|i| opts.atol[i] + opts.rtol * y[i].abs())
}

/// [`error_step`] from the series' last two rows: `c_km1` = c_{K−1}, `c_k` = c_K, with the
/// tolerances `tol`.
#[inline(always)]
pub fn error_step_rows<const N: usize>(c_km1: &[f64; N], c_k: &[f64; N], tol: &[f64; N], cap: f64) -> f64 {
    if cap.is_finite() {
        let p = powi_k1(cap); // cap^(K−1), then cap^K
        let pk = p * cap;
        let mut fits = true;
        for i in 0..N {
            fits &= c_km1[i].abs() * p <= tol[i] && c_k[i].abs() * pk <= tol[i];
        }
        if fits {
            return cap;
        }
    }
    let (mut m1, mut m2) = (0.0_f64, 0.0_f64);
    for i in 0..N {
        let inv = 1.0 / tol[i];
        let a = c_km1[i].abs() * inv;
        let b = c_k[i].abs() * inv;
        // (NaN-propagating maxima: a non-finite series must not look harmless.)
        m1 = if a > m1 || a.is_nan() { a } else { m1 };
        m2 = if b > m2 || b.is_nan() { b } else { m2 };
    }
    if m1.is_nan() || m2.is_nan() {
        return f64::NAN;
    }
    if cap.is_finite() {
        let p = powi_k1(cap);
        let z = (m1 * p).max(m2 * p * cap);
        if z > 1.0 && z <= 1e3 {
            return cap / z.sqrt().sqrt().sqrt().sqrt();
        }
    }
    let h1 = m1.powf(-1.0 / (ORDER - 1) as f64);
    let h2 = m2.powf(-1.0 / ORDER as f64);
    h1.min(h2).min(cap)
}

/// x^(K−1) by squaring (for K − 1 = 21: x^16 · x^4 · x, 6 multiplications).
#[inline(always)]
fn powi_k1(x: f64) -> f64 {
    let (mut e, mut base, mut acc) = (ORDER - 1, x, 1.0);
    while e > 0 {
        if e & 1 == 1 {
            acc *= base;
        }
        base *= base;
        e >>= 1;
    }
    acc
}

/// One Taylor-series integration in progress: its time, state, slope, smooth piece and
/// statistics. [`integrate_taylor`] drives one to the end; the batched lanes
/// (`crate::simulate::batch`) drive one per lane, each with its own step size, time and events,
/// the expansions of all lanes computed together. Both call the same [`TaylorRun::step`], so a
/// run's steps, and so its outputs, are those of its own inputs and options alone.
#[derive(Debug, Clone, Copy)]
pub struct TaylorRun<P, const N: usize> {
    /// The time reached.
    pub t: f64,
    /// The state at `t`.
    pub y: [f64; N],
    /// f(t, y) on the current piece.
    f: [f64; N],
    /// The current window of the breakpoints, and its piece.
    win: Window<P>,
    /// The largest step on the window: `Options::h_max` and the window's length.
    h_cap: f64,
    /// The statistics so far.
    pub stats: Stats,
}

impl<P: Copy, const N: usize> TaylorRun<P, N> {
    /// A run from `y0` at the first breakpoint, on the first non-empty window; `None` when the
    /// breakpoints span no time (the result is then `y0`, with no work).
    #[inline(always)]
    pub fn new<S: TaylorSystem<N, Piece = P>>(sys: &S, y0: [f64; N], t_points: &[f64], opts: &Options<N>) -> Option<Self> {
        let mut stats = Stats::default();
        let (win, f) = Window::enter(sys, t_points, 0, &y0, &mut stats.n_rhs)?;
        Some(TaylorRun { t: win.ta, y: y0, f, win, h_cap: opts.h_max.min(win.tb - win.ta), stats })
    }

    /// The smooth piece of the current window.
    #[inline(always)]
    pub fn piece(&self) -> P {
        self.win.piece
    }

    /// One accepted step from (`t`, `y`) with `series`, the expansion there
    /// ([`TaylorSystem::series`] on `piece`, which returned `h_sys`): the step size of
    /// [`error_step`] (at most `h_sys`, `Options::h_max` and the window), retries of a state
    /// outside the domain or not finite, the slope at the end, `observe`, and the next window
    /// at a breakpoint. `Some` when the run is over: the final state or the error.
    /// ([`TaylorRun::plan`], [`TaylorRun::attempt`], [`TaylorRun::judge`],
    /// [`TaylorRun::accept`], [`TaylorRun::commit`] in turn, as the batched lanes call them.)
    #[inline(always)]
    pub fn step<S, O>(&mut self, sys: &S, t_points: &[f64], opts: &Options<N>, series: &Series<N>, h_sys: f64, observe: &mut O) -> Option<Result<[f64; N], IntegrateError>>
    where
        S: TaylorSystem<N, Piece = P>,
        O: FnMut(&mut TaylorStep<'_, S, N>) -> Result<(), &'static str>,
    {
        let mut h = match self.plan(sys, &series[ORDER - 1], &series[ORDER], opts, h_sys) {
            Ok(h) => h,
            Err(e) => return Some(Err(e)),
        };
        let (h, t_new, y_new) = loop {
            let (hl, landing) = match self.attempt(sys, opts, h) {
                Ok(x) => x,
                Err(e) => return Some(Err(e)),
            };
            let y_new = horner_all(series, hl);
            match self.judge(sys, hl, landing, &y_new) {
                Judged::Accept(t_new) => break (hl, t_new, y_new),
                Judged::Retry(h_next) => h = h_next,
                Judged::Fail(e) => return Some(Err(e)),
            }
        };
        let data = self.accept(sys, h, t_new, y_new);
        let mut view = TaylorStep { data: &data, piece: &self.win.piece, series, sys };
        if let Err(reason) = observe(&mut view) {
            return Some(Err(IntegrateError::Model { t: t_new, reason }));
        }
        self.commit(sys, t_points, opts, &data)
    }

    /// The step size from the expansion's last two rows `c_km1`, `c_k` ([`error_step_rows`],
    /// at most `h_sys`, `Options::h_max` and the window), counting the expansion's evaluation.
    #[inline(always)]
    pub fn plan<S: TaylorSystem<N, Piece = P>>(&mut self, sys: &S, c_km1: &[f64; N], c_k: &[f64; N], opts: &Options<N>, h_sys: f64) -> Result<f64, IntegrateError> {
        self.stats.n_rhs += 1;
        let h = error_step_rows(c_km1, c_k, &sys.tolerance(&self.y, opts), h_sys.min(self.h_cap));
        if h.is_nan() {
            return Err(IntegrateError::NonFinite { t: self.t });
        }
        Ok(h)
    }

    /// The guards of an attempt with step `h` (max steps, step-size underflow), and the step
    /// landed on the breakpoint or split before it: (the step to take, whether it lands).
    #[inline(always)]
    pub fn attempt<S: TaylorSystem<N, Piece = P>>(&self, sys: &S, opts: &Options<N>, h: f64) -> Result<(f64, bool), IntegrateError> {
        self.win.guard(sys, &self.stats, opts, self.t, &self.y, h)?;
        Ok(land(self.t, h, self.win.tb))
    }

    /// The state `y_new` = the series at `h` (from [`TaylorRun::attempt`]): accepted (at its
    /// time), or a retry with a smaller step (a tenth when not finite, half when outside the
    /// system's domain), or the end of the run when that step underflows.
    #[inline(always)]
    pub fn judge<S: TaylorSystem<N, Piece = P>>(&mut self, sys: &S, h: f64, landing: bool, y_new: &[f64; N]) -> Judged {
        let t = self.t;
        if !y_new.iter().all(|v| v.is_finite()) {
            return Judged::retry(self.win.retry(&mut self.stats, h, 0.1, || IntegrateError::NonFinite { t }));
        }
        let t_new = if landing { self.win.tb } else { t + h };
        if let Err(reason) = sys.check(t_new, y_new) {
            return Judged::retry(self.win.retry(&mut self.stats, h, 0.5, || IntegrateError::Model { t, reason }));
        }
        Judged::Accept(t_new)
    }

    /// The accepted step from (`t`, `y`) to (`t_new`, `y_new`) with step `h`: the slope at its
    /// end, counted.
    #[inline(always)]
    pub fn accept<S: TaylorSystem<N, Piece = P>>(&mut self, sys: &S, h: f64, t_new: f64, y_new: [f64; N]) -> StepData<N> {
        let f_new = sys.rhs(&self.win.piece, t_new, &y_new);
        self.stats.n_rhs += 1;
        self.stats.n_steps += 1;
        StepData { t0: self.t, t1: t_new, h, y0: self.y, y1: y_new, f0: self.f, f1: f_new }
    }

    /// Move to the end of the step `data` (observed), and into the next window at a
    /// breakpoint. `Some` when the run is over (its final state).
    #[inline(always)]
    pub fn commit<S: TaylorSystem<N, Piece = P>>(&mut self, sys: &S, t_points: &[f64], opts: &Options<N>, data: &StepData<N>) -> Option<Result<[f64; N], IntegrateError>> {
        self.y = data.y1;
        self.f = data.f1;
        self.t = data.t1;
        if data.t1 == self.win.tb {
            let Some((win, f)) = Window::enter(sys, t_points, self.win.w + 1, &self.y, &mut self.stats.n_rhs) else {
                return Some(Ok(data.y1));
            };
            (self.t, self.f, self.win, self.h_cap) = (win.ta, f, win, opts.h_max.min(win.tb - win.ta));
        }
        None
    }
}

/// What [`TaylorRun::judge`] makes of an attempted state.
#[derive(Debug, Clone)]
pub enum Judged {
    /// Accepted, at this time.
    Accept(f64),
    /// Retry with this step.
    Retry(f64),
    /// The run ends with this error.
    Fail(IntegrateError),
}

impl Judged {
    /// A retry with the step of [`Window::retry`], or the end of the run when it underflows.
    #[inline(always)]
    fn retry(r: Result<f64, IntegrateError>) -> Judged {
        match r {
            Ok(h) => Judged::Retry(h),
            Err(e) => Judged::Fail(e),
        }
    }
}

/// Integrate `sys` over the breakpoints `t_points` (as [`super::integrate`]) with the Taylor
/// series of order [`ORDER`]; `observe` sees every accepted step. The statistics are returned
/// whether or not the integration reached the end. ([`TaylorRun`] step by step.)
#[inline(always)]
pub fn integrate_taylor<S, O, const N: usize>(sys: &S, y0: [f64; N], t_points: &[f64], opts: &Options<N>, observe: &mut O) -> Outcome<N>
where
    S: TaylorSystem<N>,
    O: FnMut(&mut TaylorStep<'_, S, N>) -> Result<(), &'static str>,
{
    let Some(mut run) = TaylorRun::new(sys, y0, t_points, opts) else {
        return (Ok(y0), Stats::default());
    };
    let mut series: Series<N> = [[0.0; N]; ORDER + 1];
    loop {
        let h_sys = sys.series(&run.win.piece, run.t, &run.y, &mut series);
        if let Some(end) = run.step(sys, t_points, opts, &series, h_sys, observe) {
            return (end, run.stats);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The harmonic oscillator x'' = −ω² x as a Taylor system: c_{k+1} = (v_k, −ω² x_k)/(k+1).
    struct Osc {
        w: f64,
        theta: f64,
    }

    impl OdeSystem<2> for Osc {
        type Piece = ();
        fn piece(&self, _t0: f64, _t1: f64) {}
        fn rhs(&self, _p: &(), _t: f64, y: &[f64; 2]) -> [f64; 2] {
            [y[1], -self.w * self.w * y[0]]
        }
    }

    impl TaylorSystem<2> for Osc {
        fn series(&self, _p: &(), _t: f64, y: &[f64; 2], out: &mut Series<2>) -> f64 {
            out[0] = *y;
            for k in 0..ORDER {
                out[k + 1] = [out[k][1] * INV[k + 1], -self.w * self.w * out[k][0] * INV[k + 1]];
            }
            self.theta / self.w
        }
    }

    fn opts() -> Options<2> {
        Options { rtol: 1e-8, atol: [1e-10; 2], max_steps: 1_000_000, h_max: f64::INFINITY }
    }

    /// Over 100 periods at 2.5 rad per step, the amplitude and the phase are kept to 1e-9 and
    /// the energy to 5e-9 (the truncation error θ^23/23! ≈ 5e-14 per step): a numerical
    /// damping of ~1e-12 per period, far below anything an oscillation's measured ζ could see.
    #[test]
    fn oscillator_keeps_amplitude_and_phase() {
        let w = 7.0;
        let sys = Osc { w, theta: 2.5 };
        let t_end = 100.0 * 2.0 * std::f64::consts::PI / w;
        let mut steps = 0;
        let (end, stats) = integrate_taylor(&sys, [1.0, 0.0], &[0.0, t_end], &opts(), &mut |_s: &mut TaylorStep<'_, Osc, 2>| {
            steps += 1;
            Ok(())
        });
        let y = end.unwrap();
        let exact = [(w * t_end).cos(), -w * (w * t_end).sin()];
        assert!((y[0] - exact[0]).abs() < 1e-9, "{y:?} vs {exact:?}");
        assert!((y[1] - exact[1]).abs() < 1e-9 * w);
        let energy = y[0] * y[0] + y[1] * y[1] / (w * w);
        assert!((energy - 1.0).abs() < 5e-9, "energy {energy}");
        // The cap sets the steps: 2π/2.5 per period.
        let expected = (100.0 * 2.0 * std::f64::consts::PI / 2.5_f64).ceil() as u64;
        assert!(stats.n_steps >= expected && stats.n_steps <= expected + 2, "{} steps, expected {expected}", stats.n_steps);
        assert_eq!(stats.n_rejected, 0);
        assert_eq!(steps as u64, stats.n_steps);
    }

    /// Without a cap the error bound sets the step, and the global error follows the tolerance.
    #[test]
    fn error_bound_controls_the_step() {
        let w = 3.0;
        let t_end = 20.0;
        let mut errs = vec![];
        for rtol in [1e-6, 1e-10] {
            let o = Options { rtol, atol: [rtol * 1e-2; 2], ..opts() };
            let sys = Osc { w, theta: f64::INFINITY };
            let (end, stats) = integrate_taylor(&sys, [1.0, 0.0], &[0.0, t_end], &o, &mut |_s: &mut TaylorStep<'_, Osc, 2>| Ok(()));
            let y = end.unwrap();
            errs.push(((y[0] - (w * t_end).cos()).abs(), stats.n_steps));
        }
        // Tighter tolerance: more steps and a smaller error, and each within ~its tolerance
        // times the steps.
        assert!(errs[1].1 > errs[0].1, "{errs:?}");
        assert!(errs[0].0 < 1e-6 * errs[0].1 as f64, "{errs:?}");
        assert!(errs[1].0 < 1e-10 * errs[1].1 as f64 + 1e-13, "{errs:?}");
    }

    /// The continuous output and its roots: the zeros of x = cos(ω t) inside steps are found to
    /// the accumulated phase error (2e-12 per radian), and the dense state matches the closed
    /// form everywhere in a step.
    #[test]
    fn dense_output_and_roots() {
        let w = 5.0;
        let sys = Osc { w, theta: 2.5 };
        let mut roots = vec![];
        let mut worst: f64 = 0.0;
        let (end, _) = integrate_taylor(&sys, [1.0, 0.0], &[0.0, 10.0], &opts(), &mut |s: &mut TaylorStep<'_, Osc, 2>| {
            for j in 1..10 {
                let t = s.data.t0 + j as f64 * 0.1 * s.data.h;
                worst = worst.max((s.dense(t)[0] - (w * t).cos()).abs());
            }
            let (g0, g1) = (s.data.y0[0], s.data.y1[0]);
            if g0 * g1 < 0.0 {
                roots.push(s.dense_root([0], |_, y, d| (y[0], d[0]), g0, g1));
            }
            Ok(())
        });
        end.unwrap();
        assert!(worst < 1e-10, "dense error {worst}");
        assert_eq!(roots.len(), (10.0 * w / std::f64::consts::PI + 0.5).floor() as usize);
        for (k, r) in roots.iter().enumerate() {
            let exact = (k as f64 + 0.5) * std::f64::consts::PI / w;
            assert!((r - exact).abs() < 2e-12 * (1.0 + w * exact), "root {k}: {r} vs {exact}");
        }
    }
}

