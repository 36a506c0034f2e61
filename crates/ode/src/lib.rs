//! Our own adaptive embedded explicit Runge–Kutta integrator on fixed-size state.
//!
//! - State is `[f64; N]`: no heap allocation anywhere in a step.
//! - Methods implement [`Method`]: [`Dopri5`] (Dormand–Prince 5(4), Hairer's `DOPRI5` with its
//!   4th-order dense output) and [`Dop853`] (Dormand–Prince 8(5,3), Hairer's `DOP853` with its
//!   7th-order dense output).
//! - Step-size control is Hairer's PI controller; the first step comes from Hairer's `HINIT`.
//! - Error norm: the RMS of `err_i / (atol_i + rtol·max(|y_i|, |y_new_i|))`, a tolerance per state.
//!   For a system of several independent lanes ([`OdeSystem::LANES`] > 1, SoA) DOP853 takes its
//!   norm per lane and controls the step by the largest; DOPRI5 ignores lanes (RMS over all).
//! - The integration interval is cut at breakpoints where the right-hand side is not smooth. The
//!   integrator lands exactly on each, re-evaluates f there and restarts (PI memory reset, first
//!   step from `HINIT` capped by the last proposed step). No step ever crosses a breakpoint.
//! - The step size is capped by `Options::h_max` and by the system's own [`OdeSystem::max_step`]
//!   (for an oscillator, a fixed fraction of its period).
//! - Every accepted step is shown to an observer, which can evaluate the continuous output
//!   anywhere in the step ([`StepView::dense`]).
//! - Statistics: accepted steps, rejected steps, RHS evaluations.
//! - [`taylor`]: a Taylor-series integrator of order 22 for systems that can expand their
//!   solution ([`taylor::TaylorSystem`]), with the same breakpoints, domain checks and failures.
//!
//! The design keeps everything a step does in straight-line array arithmetic over `N` lanes, with
//! the control logic outside: a later batched variant can run several transients through SIMD
//! lanes by swapping the element type without touching the tableaux.
//!
//! This is the workspace crate `hydrosweep-ode` (`crates/ode`): it imports nothing of the engine,
//! so it builds and tests without arrow; the engine re-exports it as `hydrosweep::ode`.

#![warn(missing_docs)]

mod dop853;
mod dopri5;

pub use dop853::Dop853;
pub use dopri5::Dopri5;

pub mod control;
pub mod error;
pub mod events;
pub mod taylor;
mod walk;

pub use error::{IntegrateError, SolverOptionError};
use control::initial_step;
use walk::{land, Window};

/// An ODE system dy/dt = f(t, y) on `N` states, smooth between breakpoints.
pub trait OdeSystem<const N: usize> {
    /// Whatever the right-hand side needs to know about the smooth piece it is evaluated on
    /// (for the cylinder: the valve command's linear law). `()` for a smooth system.
    type Piece: Copy;

    /// Independent systems integrated together in SIMD lanes, in SoA layout: component `i`
    /// belongs to lane `i % LANES`. A method's error norm is taken per lane and the step
    /// controlled by the largest (so each lane sees its own tolerance). 1 for one system.
    const LANES: usize = 1;

    /// The piece between consecutive breakpoints `t0 < t1`.
    fn piece(&self, t0: f64, t1: f64) -> Self::Piece;

    /// f(t, y) on `piece`.
    fn rhs(&self, piece: &Self::Piece, t: f64, y: &[f64; N]) -> [f64; N];

    /// Called on every trial state: a state outside the model's domain (for example a chamber
    /// volume at or below zero) rejects the step, and if the step size then underflows the
    /// integration ends with [`IntegrateError::Model`] carrying this reason. Accepted states
    /// therefore always pass.
    #[inline]
    fn check(&self, _t: f64, _y: &[f64; N]) -> Result<(), &'static str> {
        Ok(())
    }

    /// State events: the number of switching functions g_k(y) whose zeros are non-smooth points
    /// of the right-hand side inside a piece (for the cylinder with end stops: x = 0 and x = S).
    /// 0, the default, means none, and the integrator then does no event work at all.
    #[inline]
    fn switches(&self) -> usize {
        0
    }

    /// Switching function `k` < [`OdeSystem::switches`] at state `y`.
    #[inline]
    fn switch(&self, _k: usize, _y: &[f64; N]) -> f64 {
        0.0
    }

    /// When the step size underflows at state `y`, the model's reading of why (for the
    /// cylinder: a chamber volume collapsing, which drives its pressure to infinity).
    #[inline]
    fn diagnose(&self, _y: &[f64; N]) -> Option<&'static str> {
        None
    }

    /// The largest step size the system allows on `piece`, s, on top of [`Options::h_max`] (the
    /// smaller wins). For a system that oscillates at a known angular frequency ω: ν/ω, so that
    /// every period takes at least 2π/ν steps whatever the tolerances see, and the step stays
    /// steady through the phases of the swing (for the cylinder:
    /// `hydrosweep::model::MAX_OMEGA_H_HOLD`). `f64::INFINITY`, the default, for none.
    #[inline]
    fn max_step(&self, _piece: &Self::Piece) -> f64 {
        f64::INFINITY
    }
}

/// Tolerances and limits of one integration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options<const N: usize> {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance, one per state.
    pub atol: [f64; N],
    /// The max-steps guard: accepted plus rejected steps.
    pub max_steps: u64,
    /// Largest step size (s); `f64::INFINITY` for none.
    pub h_max: f64,
}

impl<const N: usize> Options<N> {
    /// Check that the settings are usable.
    pub fn validate(&self) -> Result<(), SolverOptionError> {
        let bad = |key: &str, value: f64, allowed: &str| SolverOptionError {
            key: key.to_string(),
            value,
            allowed: allowed.to_string(),
        };
        if !(self.rtol.is_finite() && self.rtol > 1e-15 && self.rtol < 1.0) {
            return Err(bad("rtol", self.rtol, "(1e-15, 1)"));
        }
        for (i, &a) in self.atol.iter().enumerate() {
            if !(a.is_finite() && a > 0.0) {
                return Err(bad(&format!("atol[{i}]"), a, "(0, inf)"));
            }
        }
        if self.max_steps == 0 {
            return Err(bad("max_steps", 0.0, "[1, inf)"));
        }
        if !(self.h_max > 0.0) {
            return Err(bad("h_max", self.h_max, "(0, inf]"));
        }
        Ok(())
    }
}

/// Solver statistics of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub n_steps: u64,
    /// Rejected steps.
    pub n_rejected: u64,
    /// Right-hand-side evaluations (including those for the first step and the dense output).
    pub n_rhs: u64,
}

/// The result of one attempted step.
#[derive(Debug, Clone, Copy)]
pub struct Attempt<const N: usize> {
    /// The propagated solution at t + h.
    pub y_new: [f64; N],
    /// The scaled error norm (≤ 1 means accept).
    pub err: f64,
}

/// One embedded Runge–Kutta pair. It keeps its stages between [`Method::attempt`] and
/// [`Method::accept`] / [`Method::dense`], so everything stays on the stack.
pub trait Method<const N: usize>: Default {
    /// Name, as used in reports.
    const NAME: &'static str;
    /// Order of the propagated solution (used for the first step).
    const ORDER: i32;
    /// The exponent 1/(q+1) of the step controller, q the order of the error estimate.
    const ERR_EXPONENT: f64;
    /// PI controller's β (Hairer: 0.04 for DOPRI5, 0 for DOP853).
    const BETA: f64;
    /// The weight of β in the exponent of the current error: err^(ERR_EXPONENT − BETA_WEIGHT·β)
    /// (Hairer: 0.75 for DOPRI5, 0.2 for DOP853).
    const BETA_WEIGHT: f64;
    /// Smallest step-size factor: the next step is at least FAC_MIN·h.
    const FAC_MIN: f64;
    /// Largest step-size factor: the next step is at most FAC_MAX·h.
    const FAC_MAX: f64;

    /// Try a step of size `h` from (t, y), with `f0 = f(t, y)`. Adds its RHS evaluations to `n_rhs`.
    fn attempt<S: OdeSystem<N>>(
        &mut self,
        sys: &S,
        piece: &S::Piece,
        t: f64,
        y: &[f64; N],
        f0: &[f64; N],
        h: f64,
        opts: &Options<N>,
        n_rhs: &mut u64,
    ) -> Attempt<N>;

    /// The last attempt was accepted: return f(t + h, y_new) (free for FSAL methods).
    fn accept<S: OdeSystem<N>>(&mut self, sys: &S, piece: &S::Piece, t_new: f64, y_new: &[f64; N], n_rhs: &mut u64) -> [f64; N];

    /// Make the continuous output of the accepted step ready (may cost RHS evaluations).
    fn prepare_dense<S: OdeSystem<N>>(&mut self, sys: &S, piece: &S::Piece, step: &StepData<N>, n_rhs: &mut u64);

    /// The continuous output at θ ∈ [0, 1] of the accepted step; `prepare_dense` came first.
    fn dense(&self, step: &StepData<N>, theta: f64) -> [f64; N];

    /// One component of the continuous output (what root finding on one state needs).
    #[inline]
    fn dense_component(&self, step: &StepData<N>, theta: f64, i: usize) -> f64 {
        self.dense(step, theta)[i]
    }

    /// The time in the accepted step where g(t, y_c(t)) crosses zero, y_c the components
    /// `comps` of the continuous output, g's values at the step's ends being `g0` and `g1` of
    /// opposite signs; `prepare_dense` came first. `g(t, y_c, y_c')` returns g and its
    /// derivative in θ = (t − t0)/h given those of the components (a method that has them may
    /// use Newton). The default is Illinois ([`events::find_root`]) on the values alone.
    #[inline]
    fn dense_root<const K: usize, G: Fn(f64, &[f64; K], &[f64; K]) -> (f64, f64)>(
        &self,
        st: &StepData<N>,
        comps: [usize; K],
        g: G,
        g0: f64,
        g1: f64,
    ) -> f64 {
        events::find_root(st.t0, st.t1, g0, g1, |t| {
            let y: [f64; K] = std::array::from_fn(|k| {
                let i = comps[k];
                if t == st.t0 {
                    st.y0[i]
                } else if t == st.t1 {
                    st.y1[i]
                } else {
                    self.dense_component(st, (t - st.t0) / st.h, i)
                }
            });
            g(t, &y, &[0.0; K]).0
        })
    }

    /// err^(ERR_EXPONENT − BETA_WEIGHT·β), the controller's power of the current error.
    /// A method may override it with something cheaper than `powf` (it runs every step).
    #[inline(always)]
    fn error_power(err: f64) -> f64 {
        err.powf(Self::ERR_EXPONENT - Self::BETA_WEIGHT * Self::BETA)
    }
}

/// The data of one accepted step.
#[derive(Debug, Clone, Copy)]
pub struct StepData<const N: usize> {
    /// Start of the step.
    pub t0: f64,
    /// End of the step (exactly the breakpoint when the step lands on one).
    pub t1: f64,
    /// The step size taken, t1 − t0 (up to rounding when the step lands on a breakpoint).
    pub h: f64,
    /// The state at t0.
    pub y0: [f64; N],
    /// The state at t1.
    pub y1: [f64; N],
    /// f(t0, y0).
    pub f0: [f64; N],
    /// f(t1, y1).
    pub f1: [f64; N],
}

/// What an observer sees of one accepted step: its ends and the continuous output between them.
pub struct StepView<'a, S: OdeSystem<N>, M: Method<N>, const N: usize> {
    /// The accepted step.
    pub data: &'a StepData<N>,
    /// The smooth piece (between breakpoints) the step lies on.
    pub piece: &'a S::Piece,
    sys: &'a S,
    method: &'a mut M,
    dense_ready: bool,
    n_rhs: &'a mut u64,
}

impl<'a, S: OdeSystem<N>, M: Method<N>, const N: usize> StepView<'a, S, M, N> {
    /// The continuous output at time t ∈ [t0, t1].
    #[inline]
    pub fn dense(&mut self, t: f64) -> [f64; N] {
        if t == self.data.t0 {
            return self.data.y0;
        }
        if t == self.data.t1 {
            return self.data.y1;
        }
        if !self.dense_ready {
            self.method.prepare_dense(self.sys, self.piece, self.data, self.n_rhs);
            self.dense_ready = true;
        }
        self.method.dense(self.data, (t - self.data.t0) / self.data.h)
    }

    /// Component `i` of the continuous output at time t ∈ [t0, t1].
    #[inline]
    pub fn dense_component(&mut self, t: f64, i: usize) -> f64 {
        if t == self.data.t0 {
            return self.data.y0[i];
        }
        if t == self.data.t1 {
            return self.data.y1[i];
        }
        if !self.dense_ready {
            self.method.prepare_dense(self.sys, self.piece, self.data, self.n_rhs);
            self.dense_ready = true;
        }
        self.method.dense_component(self.data, (t - self.data.t0) / self.data.h, i)
    }

    /// Whether the continuous output of the step is ready ([`StepView::prepare`] has run).
    #[inline(always)]
    pub fn is_dense_ready(&self) -> bool {
        self.dense_ready
    }

    /// Make the continuous output ready (what the first interior [`StepView::dense`] does), once
    /// per step. For a caller that wants the preparation in a function of its own (compiled
    /// with its target features) and the evaluations inline ([`StepView::dense_component_prepared`]).
    #[inline(always)]
    pub fn prepare(&mut self) {
        if !self.dense_ready {
            self.method.prepare_dense(self.sys, self.piece, self.data, self.n_rhs);
            self.dense_ready = true;
        }
    }

    /// [`StepView::dense_component`] when `t` is an end of the step or [`StepView::prepare`]
    /// has run: the same value, without the preparation's code.
    #[inline(always)]
    pub fn dense_component_prepared(&self, t: f64, i: usize) -> f64 {
        if t == self.data.t0 {
            return self.data.y0[i];
        }
        if t == self.data.t1 {
            return self.data.y1[i];
        }
        debug_assert!(self.dense_ready, "dense_component_prepared before prepare");
        self.method.dense_component(self.data, (t - self.data.t0) / self.data.h, i)
    }

    /// Where g(t, y_c(t)) crosses zero inside the step ([`Method::dense_root`]).
    #[inline]
    pub fn dense_root<const K: usize, G: Fn(f64, &[f64; K], &[f64; K]) -> (f64, f64)>(&mut self, comps: [usize; K], g: G, g0: f64, g1: f64) -> f64 {
        self.prepare();
        self.method.dense_root(self.data, comps, g, g0, g1)
    }

    /// [`StepView::dense_root`] once [`StepView::prepare`] has run.
    #[inline(always)]
    pub fn dense_root_prepared<const K: usize, G: Fn(f64, &[f64; K], &[f64; K]) -> (f64, f64)>(&self, comps: [usize; K], g: G, g0: f64, g1: f64) -> f64 {
        debug_assert!(self.dense_ready, "dense_root_prepared before prepare");
        self.method.dense_root(self.data, comps, g, g0, g1)
    }

    /// The system being integrated.
    pub fn system(&self) -> &S {
        self.sys
    }
}

/// What an integration gives: the final state or the error that ended it, and the statistics
/// (whether or not the integration reached the end).
pub type Outcome<const N: usize> = (Result<[f64; N], IntegrateError>, Stats);

/// Integrate `sys` from `t_points[0]` to the last entry of `t_points`, starting at `y0`.
/// `t_points` is the sorted list of breakpoints, the end point included; the integrator lands
/// exactly on each. `observe` sees every accepted step and may stop the run with a reason.
/// The statistics are returned whether or not the integration reached the end. The walk over
/// the breakpoints, the guards, the landing and the retries are those of `ode/walk.rs`, as for
/// the Taylor series ([`taylor::TaylorRun`]); the step-size control (Hairer's PI controller, HINIT at
/// every breakpoint) and the state events are this loop's own.
pub fn integrate<S, M, O, const N: usize>(sys: &S, y0: [f64; N], t_points: &[f64], opts: &Options<N>, observe: &mut O) -> Outcome<N>
where
    S: OdeSystem<N>,
    M: Method<N>,
    O: FnMut(&mut StepView<'_, S, M, N>) -> Result<(), &'static str>,
{
    let mut method = M::default();
    let mut stats = Stats::default();
    let mut y = y0;
    let mut h_prev = f64::INFINITY;
    // Restart at every breakpoint: f there (from `enter`), a fresh first step, PI memory cleared.
    let mut window = Window::enter(sys, t_points, 0, &y, &mut stats.n_rhs);
    while let Some((win, f_start)) = window {
        let (ta, tb, piece) = (win.ta, win.tb, win.piece);
        let mut t = ta;
        let mut f = f_start;
        let h_max = opts.h_max.min(sys.max_step(&piece)).min(tb - ta);
        let mut h = initial_step::<S, N>(sys, &piece, t, &y, &f, opts, M::ORDER, h_max, &mut stats.n_rhs).min(h_prev);
        let mut err_old = 1e-4_f64;
        let mut last_rejected = false;
        // State events (only for a system with switching functions): `event_at` is a located
        // zero of a switching function, landed on like a breakpoint (then a restart on the same
        // piece); `after_event` is (k, sign of g_k past its zero) for the step that starts there.
        let mut event_at: Option<f64> = None;
        let mut after_event: Option<(usize, f64)> = None;
        loop {
            if let Err(e) = win.guard(sys, &stats, opts, t, &y, h) {
                return (Err(e), stats);
            }
            let h_unclipped = h;
            let target = event_at.unwrap_or(tb);
            let landing;
            (h, landing) = land(t, h, target);
            let a = method.attempt(sys, &piece, t, &y, &f, h, opts, &mut stats.n_rhs);
            let err = a.err;
            // A trial state outside the model's domain is a rejection; if the step size then
            // underflows, the domain is the reason. A non-finite trial state: shrink hard and
            // retry; underflow reports it.
            let rejected = match sys.check(t + h, &a.y_new) {
                Err(reason) => Some(win.retry(&mut stats, h, 0.5, || IntegrateError::Model { t, reason })),
                Ok(()) if !err.is_finite() => Some(win.retry(&mut stats, h, 0.1, || IntegrateError::NonFinite { t })),
                Ok(()) => None,
            };
            if let Some(retry) = rejected {
                last_rejected = true;
                match retry {
                    Ok(h_next) => h = h_next,
                    Err(e) => return (Err(e), stats),
                }
                continue;
            }
            let fac11 = M::error_power(err);
            if err <= 1.0 {
                let t_new = if landing { target } else { t + h };
                let f_new = method.accept(sys, &piece, t_new, &a.y_new, &mut stats.n_rhs);
                if sys.switches() > 0 && event_at.is_none() {
                    // A switching function that changes sign inside the step: cut the step at
                    // its first zero (located on the continuous output) and land there.
                    let data = StepData { t0: t, t1: t_new, h, y0: y, y1: a.y_new, f0: f, f1: f_new };
                    if let Some(t_ev) = first_switch(sys, &mut method, &piece, &data, after_event, &mut stats.n_rhs) {
                        stats.n_rejected += 1;
                        event_at = Some(t_ev.0);
                        after_event = Some((t_ev.1, t_ev.2));
                        h = t_ev.0 - t;
                        continue;
                    }
                }
                let memory = if M::BETA == 0.0 { 1.0 } else { err_old.powf(M::BETA) };
                let fac = (fac11 / memory / 0.9).clamp(1.0 / M::FAC_MAX, 1.0 / M::FAC_MIN);
                let mut h_new = h / fac;
                err_old = err.max(1e-4);
                stats.n_steps += 1;
                let data = StepData { t0: t, t1: t_new, h, y0: y, y1: a.y_new, f0: f, f1: f_new };
                {
                    let mut view = StepView {
                        data: &data,
                        piece: &piece,
                        sys,
                        method: &mut method,
                        dense_ready: false,
                        n_rhs: &mut stats.n_rhs,
                    };
                    if let Err(reason) = observe(&mut view) {
                        return (Err(IntegrateError::Model { t: t_new, reason }), stats);
                    }
                }
                if last_rejected {
                    h_new = h_new.min(h);
                }
                last_rejected = false;
                y = a.y_new;
                f = f_new;
                t = t_new;
                if event_at.is_some() && landing {
                    // Landed on a state event: restart there as at a breakpoint, on the same
                    // piece (f is f_new already; a fresh first step, PI memory cleared).
                    event_at = None;
                    err_old = 1e-4;
                    last_rejected = false;
                    h = initial_step::<S, N>(sys, &piece, t, &y, &f, opts, M::ORDER, h_max.min(tb - t), &mut stats.n_rhs).min(h_new.max(h_unclipped));
                    continue;
                }
                if event_at.is_none() {
                    after_event = None;
                }
                // A step shortened to land carries the unshortened proposal to the next piece.
                h_prev = if landing { h_new.max(h_unclipped) } else { h_new };
                if landing {
                    break;
                }
                h = h_new.min(h_max);
            } else {
                stats.n_rejected += 1;
                last_rejected = true;
                h /= (fac11 / 0.9).min(1.0 / M::FAC_MIN);
            }
        }
        window = Window::enter(sys, t_points, win.w + 1, &y, &mut stats.n_rhs);
    }
    (Ok(y), stats)
}

/// The first zero of a switching function inside the accepted trial step `st`: (time, k, sign of
/// g_k after it). `after_event` overrides the sign of g_k at the step start when the step starts
/// on a zero of g_k just landed on (its numerical value there is ±rounding). Zeros within 1e-6 of
/// the step from either end are not cut at: the kink is then at a step end already.
#[cold]
fn first_switch<S: OdeSystem<N>, M: Method<N>, const N: usize>(
    sys: &S,
    method: &mut M,
    piece: &S::Piece,
    st: &StepData<N>,
    after_event: Option<(usize, f64)>,
    n_rhs: &mut u64,
) -> Option<(f64, usize, f64)> {
    let mut best: Option<(f64, usize, f64)> = None;
    let mut dense_ready = false;
    for k in 0..sys.switches() {
        let g0 = sys.switch(k, &st.y0);
        let g1 = sys.switch(k, &st.y1);
        let side0 = match after_event {
            Some((j, sign)) if j == k => sign,
            _ => g0,
        };
        // A strict sign change, bracketed by the actual values too.
        if !(side0 * g1 < 0.0 && g0 * g1 < 0.0) {
            continue;
        }
        if !dense_ready {
            method.prepare_dense(sys, piece, st, n_rhs);
            dense_ready = true;
        }
        let t_ev = events::find_root(st.t0, st.t1, g0, g1, |t| sys.switch(k, &method.dense(st, (t - st.t0) / st.h)));
        let margin = 1e-6 * (st.t1 - st.t0);
        if t_ev - st.t0 > margin && st.t1 - t_ev > margin && best.map_or(true, |b| t_ev < b.0) {
            best = Some((t_ev, k, g1.signum()));
        }
    }
    best
}
