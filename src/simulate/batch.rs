//! Several transients integrated together in SIMD lanes.
//!
//! `LANES` cylinders with the same breakpoints become one [`OdeSystem`] of `4·LANES` states in
//! SoA layout (all x, then all v, then all p_L, then all p_U), so the right-hand side is one
//! loop per quantity over the lanes and vectorises (one vector division for all lanes). The
//! lanes share the step size; the error norm is DOP853's per lane and the step is controlled by
//! the largest, so every lane meets its own tolerance (no tolerance halving). Each lane keeps
//! its own [`Tracker`] for the events, on its slice of the continuous output.
//!
//! The right-hand side of each lane is bit-identical to the single-lane one; the lanes differ
//! from single runs only through the shared step sequence.
//!
//! On x86-64 the batched step loop (the integrator, the right-hand side, the dense output and
//! the event tracking) is compiled once per instruction set (generic, AVX2, AVX-512) and chosen
//! at run time ([`SimdPath`]; `HYDROSWEEP_SIMD` forces one). The lane count is the same on all.
//!
//! Grouping ([`simulate_group`]): consecutive cases of the slice with the same
//! (t_ramp, t_move, t_end), `LANES` at a time; the rest run singly, and so do the lanes of a
//! batch that fails. The result depends only on the slice, never on threads.

use super::output::{failed, nan_linear};
use super::tracker::{Extremum, LaneStep, Tracker};
use super::{simulate_with, MethodKind, RunOutput, SolverSettings, Workspace};
use crate::model::linear;
use crate::model::physics::{self, Coeffs, Lanes, Real};
use crate::model::{Cylinder, ValvePiece, MAX_OMEGA_H_TAYLOR, N_STATE, PL, PU, V, X};
use crate::ode::taylor::{integrate_taylor, Series, TaylorStep, TaylorSystem, ORDER};
use crate::ode::{self, Dop853, IntegrateError, Method, OdeSystem, Options, Stats, StepView};

/// Transients per batch.
pub const LANES: usize = 4;
/// States of a batch.
const NB: usize = N_STATE * LANES;

/// `LANES` cylinders as one system, SoA: component `q·LANES + l` is state q of lane l.
struct Batch<'a, const EXT: bool> {
    cyls: [&'a Cylinder; LANES],
    coeffs: Coeffs<Lanes<LANES>>,
}

impl<'a, const EXT: bool> Batch<'a, EXT> {
    fn new(cyls: [&'a Cylinder; LANES]) -> Self {
        Batch { cyls, coeffs: Coeffs::gather(std::array::from_fn(|l| &cyls[l].coeffs)) }
    }
}

impl<const EXT: bool> OdeSystem<NB> for Batch<'_, EXT> {
    type Piece = ValvePiece;
    const LANES: usize = LANES;

    fn piece(&self, t0: f64, t1: f64) -> ValvePiece {
        // The lanes share (t_ramp, t_move), so they share the valve law.
        self.cyls[0].valve_piece(t0, t1)
    }

    /// [`physics::rhs`] on the lanes: the same source as the scalar system, so each lane is
    /// bit-identical to the single run of its case.
    #[inline(always)]
    fn rhs(&self, piece: &ValvePiece, t: f64, y: &[f64; NB]) -> [f64; NB] {
        let q = |k: usize| Lanes::<LANES>(std::array::from_fn(|l| y[k * LANES + l]));
        // `EXT` is `coeffs.extended`, fixed per batch: the paper model's loop has no branch.
        let f = if EXT {
            physics::rhs_extended(&self.coeffs, piece.at(t), piece.held, [q(0), q(1), q(2), q(3)])
        } else {
            physics::rhs_paper(&self.coeffs, piece.at(t), [q(0), q(1), q(2), q(3)])
        };
        std::array::from_fn(|i| f[i / LANES].0[i % LANES])
    }

    #[inline(always)]
    fn check(&self, t: f64, y: &[f64; NB]) -> Result<(), &'static str> {
        if !EXT {
            // The paper model's domain (`Cylinder::check`: both chamber volumes positive), on
            // all lanes at once; only a batch that leaves it goes lane by lane for the message.
            let c = &self.coeffs;
            let ok = (0..LANES).fold(true, |ok, l| {
                let x = y[l];
                ok & (x + c.dead.0[l] > 0.0) & (c.stroke.0[l] - x + c.dead.0[l] > 0.0)
            });
            if ok {
                return Ok(());
            }
        }
        for l in 0..LANES {
            self.cyls[l].check(t, &lane_of(y, l))?;
        }
        Ok(())
    }

    /// The lanes share their terms, so all have end stops or none: switching function
    /// k = j·LANES + l is lane l's function j. A contact in any lane cuts the shared step.
    #[inline]
    fn switches(&self) -> usize {
        self.cyls[0].switches() * LANES
    }

    #[inline]
    fn switch(&self, k: usize, y: &[f64; NB]) -> f64 {
        let l = k % LANES;
        self.cyls[l].switch(k / LANES, &lane_of(y, l))
    }

    fn diagnose(&self, y: &[f64; NB]) -> Option<&'static str> {
        (0..LANES).find_map(|l| self.cyls[l].diagnose(&lane_of(y, l)))
    }

    /// The smallest of the lanes' (the step is shared).
    #[inline]
    fn max_step(&self, piece: &ValvePiece) -> f64 {
        self.cyls.iter().map(|c| c.max_step(piece)).fold(f64::INFINITY, f64::min)
    }
}

/// The paper model's expansion on all lanes at once ([`physics::taylor::series`] on
/// `Lanes<LANES>`), capped by the fastest lane: [`MAX_OMEGA_H_TAYLOR`] / max ω.
impl TaylorSystem<NB> for Batch<'_, false> {
    #[inline(always)]
    fn series(&self, piece: &ValvePiece, t: f64, y: &[f64; NB], out: &mut Series<NB>) -> f64 {
        let q = |k: usize| Lanes::<LANES>(std::array::from_fn(|l| y[k * LANES + l]));
        // SAFETY: `Lanes<LANES>` is `repr(transparent)` over `[f64; LANES]`, so
        // `[[Lanes<LANES>; N_STATE]; ORDER + 1]` has the size, alignment and layout of
        // `[[f64; NB]; ORDER + 1]`: row k holds all lanes of x, then of v, p_L, p_U (SoA).
        let lanes: &mut [[Lanes<LANES>; N_STATE]; ORDER + 1] = unsafe { &mut *(out as *mut Series<NB>).cast() };
        let w2 = physics::taylor::series(&self.coeffs, piece.at(t), piece.slope, [q(0), q(1), q(2), q(3)], lanes);
        let w2max = w2.0.iter().fold(0.0_f64, |m, &w| if w > m { w } else { m });
        if w2max > 0.0 {
            MAX_OMEGA_H_TAYLOR / w2max.sqrt()
        } else {
            f64::INFINITY
        }
    }
}

#[inline(always)]
fn lane_of(y: &[f64; NB], l: usize) -> [f64; N_STATE] {
    std::array::from_fn(|q| y[q * LANES + l])
}

/// One lane's view of a batched step, for [`Tracker::observe`]: reads the lane's components of
/// the batch's SoA step in place, and its continuous output component by component (the same
/// expression per component as the full dense output, so the same bits).
/// `prep` makes the continuous output ready: a closure defined in the dispatch path, so the
/// preparation (three stages) is compiled once per path with its target features, not inline
/// at every evaluation.
struct LaneView<'v, 'a, 'b, const EXT: bool, M: Method<NB>, P: FnMut(&mut StepView<'a, Batch<'b, EXT>, M, NB>)> {
    view: &'v mut StepView<'a, Batch<'b, EXT>, M, NB>,
    prep: &'v mut P,
    lane: usize,
    cyl: &'v Cylinder,
}

impl<'a, 'b, const EXT: bool, M: Method<NB>, P: FnMut(&mut StepView<'a, Batch<'b, EXT>, M, NB>)> LaneView<'_, 'a, 'b, EXT, M, P> {
    /// Make the continuous output ready unless `t` is an end of the step.
    #[inline(always)]
    fn ready_for(&mut self, t: f64) {
        if t != self.view.data.t0 && t != self.view.data.t1 && !self.view.is_dense_ready() {
            (self.prep)(&mut *self.view);
        }
    }
}

impl<'a, 'b, const EXT: bool, M: Method<NB>, P: FnMut(&mut StepView<'a, Batch<'b, EXT>, M, NB>)> LaneStep for LaneView<'_, 'a, 'b, EXT, M, P> {
    #[inline(always)]
    fn t0(&self) -> f64 {
        self.view.data.t0
    }
    #[inline(always)]
    fn t1(&self) -> f64 {
        self.view.data.t1
    }
    #[inline(always)]
    fn h(&self) -> f64 {
        self.view.data.h
    }
    #[inline(always)]
    fn y0(&self, i: usize) -> f64 {
        self.view.data.y0[i * LANES + self.lane]
    }
    #[inline(always)]
    fn y1(&self, i: usize) -> f64 {
        self.view.data.y1[i * LANES + self.lane]
    }
    #[inline(always)]
    fn f0(&self, i: usize) -> f64 {
        self.view.data.f0[i * LANES + self.lane]
    }
    #[inline(always)]
    fn f1(&self, i: usize) -> f64 {
        self.view.data.f1[i * LANES + self.lane]
    }
    #[inline(always)]
    fn piece(&self) -> ValvePiece {
        *self.view.piece
    }
    #[inline(always)]
    fn cylinder(&self) -> &Cylinder {
        self.cyl
    }
    #[inline(always)]
    fn dense(&mut self, t: f64) -> [f64; N_STATE] {
        self.ready_for(t);
        // (An array literal, not `array::from_fn`, which is not always inlined: out of line it
        // would be compiled without the dispatch path's target features.)
        let (v, l) = (&*self.view, self.lane);
        [
            v.dense_component_prepared(t, l),
            v.dense_component_prepared(t, LANES + l),
            v.dense_component_prepared(t, 2 * LANES + l),
            v.dense_component_prepared(t, 3 * LANES + l),
        ]
    }
    #[inline(always)]
    fn dense_root<const K: usize, G: Fn(f64, &[f64; K], &[f64; K]) -> (f64, f64)>(&mut self, comps: [usize; K], g: G, g0: f64, g1: f64) -> f64 {
        if !self.view.is_dense_ready() {
            (self.prep)(&mut *self.view);
        }
        let lane = self.lane;
        self.view.dense_root_prepared(comps.map(|i| i * LANES + lane), g, g0, g1)
    }
}

/// The function whose root [`lane_roots`] finds, from v's series: v itself (x extrema), dv/dt
/// (|v| extrema), or s·u(t)·v_s − v (the pressures' stationary points before the stop).
#[derive(Clone, Copy)]
enum Root<'c> {
    Value,
    Slope,
    Speed { t0: f64, piece: ValvePiece, c: &'c Coeffs<Lanes<LANES>> },
}

/// v's series on all lanes at τ (per lane): (v, dv/dτ, d²v/dτ², d³v/dτ³) in one pass of Horner.
#[inline(always)]
fn lanes_horner_v(series: &Series<NB>, tau: Lanes<LANES>) -> [Lanes<LANES>; 4] {
    let row = |k: usize| Lanes::<LANES>(std::array::from_fn(|l| series[k][V * LANES + l]));
    let zero = Lanes::splat(0.0);
    let (mut p, mut d1, mut d2, mut d3) = (row(ORDER), zero, zero, zero);
    for k in (0..ORDER).rev() {
        d3 = d3 * tau + d2;
        d2 = d2 * tau + d1;
        d1 = d1 * tau + p;
        p = p * tau + row(k);
    }
    [p, d1, Lanes::splat(2.0) * d2, Lanes::splat(6.0) * d3]
}

/// The roots in τ ∈ [0, h] of `g` on the `active` lanes (g from `g0` to `g1` of opposite signs
/// over the step), all lanes at once. Safeguarded Halley iteration (cubic convergence; g, g'
/// and g'' come from one pass over v's series) from the secant guess: a step that leaves the
/// bracket bisects it instead. A lane stops when its correction is below 1e-6 of the step
/// (the cubic convergence leaves an error of order 1e-18 of the step then) or its bracket is
/// below 1e-13 of it; a lane that stopped keeps its value. Inactive lanes give h/2, unused.
/// A lane starts from its `hint` (τ of the predicted root, [`Recent::predict`]) when that lies
/// inside the step: one iteration then usually suffices.
#[inline(always)]
fn lane_roots(series: &Series<NB>, h: f64, active: [bool; LANES], g0: Lanes<LANES>, g1: Lanes<LANES>, g: Root<'_>, hint: [f64; LANES]) -> Lanes<LANES> {
    let mut s = [0.5 * h; LANES];
    let (mut a, mut b) = ([0.0; LANES], [h; LANES]);
    let mut done = active.map(|x| !x);
    for l in 0..LANES {
        let guess = (g0.0[l] / (g0.0[l] - g1.0[l])).clamp(0.0, 1.0);
        if hint[l] > 0.0 && hint[l] < h {
            s[l] = hint[l];
        } else if guess > 0.0 && guess < 1.0 {
            s[l] = guess * h;
        }
    }
    let (tol_step, tol_bracket) = (1e-4 * h, 1e-13 * h);
    for _ in 0..60 {
        let tau = Lanes(s);
        let [p, d1, d2, d3] = lanes_horner_v(series, tau);
        let (gv, gd, gdd) = match g {
            Root::Value => (p, d1, d2),
            Root::Slope => (d1, d2, d3),
            Root::Speed { t0, piece, c } => {
                let u = Lanes(std::array::from_fn(|l| piece.u0 + piece.slope * (t0 + s[l])));
                (c.sign * u * c.speed - p, c.sign * Lanes::splat(piece.slope) * c.speed - d1, -d2)
            }
        };
        for l in 0..LANES {
            if done[l] {
                continue;
            }
            let (f, df, ddf) = (gv.0[l], gd.0[l], gdd.0[l]);
            if f == 0.0 {
                done[l] = true;
                continue;
            }
            if (f > 0.0) == (g0.0[l] > 0.0) {
                a[l] = s[l];
            } else {
                b[l] = s[l];
            }
            // Halley: τ − 2 f f' / (2 f'² − f f'').
            let mut next = s[l] - 2.0 * f * df / (2.0 * df * df - f * ddf);
            if !(next > a[l] && next < b[l]) {
                next = 0.5 * (a[l] + b[l]);
            }
            done[l] = (next - s[l]).abs() < tol_step || (b[l] - a[l]) < tol_bracket;
            s[l] = next;
        }
        if done.iter().all(|&x| x) {
            break;
        }
    }
    Lanes(s)
}

/// The last two roots of one kind (x extrema, |v| extrema, pre-stop pressure extrema) on each
/// lane: on an oscillation the next one is about the spacing of those two later, which makes
/// a good starting point for [`lane_roots`] (only the starting point: the root is the same
/// wherever the iteration starts, up to its tolerance).
#[derive(Clone, Copy)]
struct Recent {
    t: [[f64; 2]; LANES],
}

impl Recent {
    fn new() -> Self {
        Recent { t: [[f64::NAN; 2]; LANES] }
    }
    /// τ in the step [t0, t0 + h] of the predicted root on each lane: the last root plus a
    /// whole number of the last spacing, the one nearest the step's midpoint (NaN for none).
    #[inline(always)]
    fn predict(&self, t0: f64, h: f64) -> [f64; LANES] {
        std::array::from_fn(|l| {
            let [prev, last] = self.t[l];
            let gap = last - prev;
            if !(gap > 0.0) {
                return f64::NAN;
            }
            let n = ((t0 + 0.5 * h - last) / gap).round().max(1.0);
            last + n * gap - t0
        })
    }
    /// Record the roots `t` of the `active` lanes.
    #[inline(always)]
    fn push(&mut self, active: [bool; LANES], t: [f64; LANES]) {
        for l in 0..LANES {
            if active[l] {
                self.t[l] = [self.t[l][1], t[l]];
            }
        }
    }
}

/// The instants t0 + τ (clamped to the step) and the state there on all lanes, from the
/// series; a lane at an end of the step (or `at_end`) gets that end's stored state, as
/// [`TaylorStep::dense`] does.
#[inline(always)]
fn lane_state(d: &ode::StepData<NB>, series: &Series<NB>, tau: Lanes<LANES>, at_end: [bool; LANES]) -> ([f64; LANES], [Lanes<LANES>; N_STATE]) {
    let t: [f64; LANES] = std::array::from_fn(|l| if at_end[l] { d.t1 } else { (d.t0 + tau.0[l]).clamp(d.t0, d.t1) });
    let tau = Lanes(std::array::from_fn(|l| t[l] - d.t0));
    let row = |k: usize, q: usize| Lanes::<LANES>(std::array::from_fn(|l| series[k][q * LANES + l]));
    let mut y = [row(ORDER, X), row(ORDER, V), row(ORDER, PL), row(ORDER, PU)];
    for k in (0..ORDER).rev() {
        for (q, yq) in y.iter_mut().enumerate() {
            *yq = *yq * tau + row(k, q);
        }
    }
    for l in 0..LANES {
        if t[l] == d.t0 || t[l] == d.t1 {
            let end = if t[l] == d.t0 { &d.y0 } else { &d.y1 };
            for (q, yq) in y.iter_mut().enumerate() {
                yq.0[l] = end[q * LANES + l];
            }
        }
    }
    (t, y)
}

/// [`Tracker::could_extend`] for lane `l` of a batched step (the same operations).
#[inline(always)]
fn could_extend(d: &ode::StepData<NB>, i: usize, l: usize, (lo, hi): (f64, f64)) -> bool {
    let k = i * LANES + l;
    let (d0, d1) = (d.h * d.f0[k], d.h * d.f1[k]);
    let (emin, emax) = ode::events::hermite_range(d.y0[k], d.y1[k], d0, d1);
    let margin = 0.05 * (d0.abs() + d1.abs());
    emax + margin > hi || emin - margin < lo
}

type BatchResult = (Result<[Tracker; LANES], IntegrateError>, Stats);

/// The running extremes of the lanes' trackers side by side, for [`Tracker::begin`] on all
/// lanes at once; a lane's [`Tracker::events`] gets its values stored before and loaded after.
struct Running {
    v_abs_max: Lanes<LANES>,
    pl_lo: Lanes<LANES>,
    pl_hi: Lanes<LANES>,
    pu_lo: Lanes<LANES>,
    pu_hi: Lanes<LANES>,
    v_swing: Lanes<LANES>,
}

impl Running {
    #[inline(always)]
    fn load(tr: &[Tracker; LANES]) -> Self {
        let g = |f: fn(&Tracker) -> f64| Lanes(std::array::from_fn(|l| f(&tr[l])));
        Running {
            v_abs_max: g(|t| t.v_abs_max),
            pl_lo: g(|t| t.pl.0),
            pl_hi: g(|t| t.pl.1),
            pu_lo: g(|t| t.pu.0),
            pu_hi: g(|t| t.pu.1),
            v_swing: g(|t| t.v_swing),
        }
    }
    #[inline(always)]
    fn load_lane(&mut self, t: &Tracker, l: usize) {
        self.v_abs_max.0[l] = t.v_abs_max;
        (self.pl_lo.0[l], self.pl_hi.0[l]) = t.pl;
        (self.pu_lo.0[l], self.pu_hi.0[l]) = t.pu;
        self.v_swing.0[l] = t.v_swing;
    }
    #[inline(always)]
    fn store(&self, t: &mut Tracker, l: usize) {
        t.v_abs_max = self.v_abs_max.0[l];
        t.pl = (self.pl_lo.0[l], self.pl_hi.0[l]);
        t.pu = (self.pu_lo.0[l], self.pu_hi.0[l]);
        t.v_swing = self.v_swing.0[l];
    }
    /// `Tracker::include` of a state on the lanes of `mask` only.
    #[inline(always)]
    fn include_masked(&mut self, mask: [bool; LANES], v: Lanes<LANES>, pl: Lanes<LANES>, pu: Lanes<LANES>) {
        let lo = |a: Lanes<LANES>, b: Lanes<LANES>| Lanes::select(std::array::from_fn(|l| mask[l] && b.0[l] < a.0[l]), b, a);
        let hi = |a: Lanes<LANES>, b: Lanes<LANES>| Lanes::select(std::array::from_fn(|l| mask[l] && b.0[l] > a.0[l]), b, a);
        self.v_abs_max = hi(self.v_abs_max, v.abs());
        self.pl_lo = lo(self.pl_lo, pl);
        self.pl_hi = hi(self.pl_hi, pl);
        self.pu_lo = lo(self.pu_lo, pu);
        self.pu_hi = hi(self.pu_hi, pu);
    }
    /// `Tracker::include` of the step's end, lane by lane the same comparisons.
    #[inline(always)]
    fn include(&mut self, v: Lanes<LANES>, pl: Lanes<LANES>, pu: Lanes<LANES>) {
        let lo = |a: Lanes<LANES>, b: Lanes<LANES>| Lanes::select(b.lt(a), b, a);
        let hi = |a: Lanes<LANES>, b: Lanes<LANES>| Lanes::select(b.gt(a), b, a);
        self.v_abs_max = hi(self.v_abs_max, v.abs());
        self.pl_lo = lo(self.pl_lo, pl);
        self.pl_hi = hi(self.pl_hi, pl);
        self.pu_lo = lo(self.pu_lo, pu);
        self.pu_hi = hi(self.pu_hi, pu);
    }
}

/// The body of a batched run, expanded into each dispatch path ([`run_batch_avx2`],
/// [`run_batch_generic`]) so that the observer closure, defined inside the function with the
/// target features, inherits them (a closure defined in a shared `#[inline(always)]` helper
/// would be compiled once, without them).
macro_rules! run_batch_body {
    ($ext_terms:expr, $cyls:expr, $settings:expr, $ext:expr) => {{
        let (cyls, settings, ext): ([&Cylinder; LANES], &SolverSettings, &mut [Vec<Extremum>; LANES]) = ($cyls, $settings, $ext);
        let sys = Batch::<{ $ext_terms }>::new(cyls);
        let single = settings.options();
        let opts = Options::<NB> {
            rtol: single.rtol,
            atol: std::array::from_fn(|i| single.atol[i / LANES]),
            max_steps: single.max_steps,
            h_max: single.h_max,
        };
        let y0s: [[f64; N_STATE]; LANES] = std::array::from_fn(|l| cyls[l].initial_state());
        let y0: [f64; NB] = std::array::from_fn(|i| y0s[i % LANES][i / LANES]);
        let (bp, nbp) = cyls[0].breakpoints();
        let mut trackers: [Tracker; LANES] = std::array::from_fn(|l| Tracker::new(cyls[l].inputs.t_move, &y0s[l], cyls[l].terms()));
        for e in ext.iter_mut() {
            e.clear();
        }
        let mut run = Running::load(&trackers);
        let (t_move, terms) = (cyls[0].inputs.t_move, cyls[0].terms());
        let (end, stats) = ode::integrate_inline::<Batch<'_, { $ext_terms }>, Dop853<NB>, _, NB>(&sys, y0, &bp[..nbp], &opts, &mut |step| {
            let mut prep = |v: &mut StepView<'_, Batch<'_, { $ext_terms }>, Dop853<NB>, NB>| v.prepare();
            let d = step.data;
            let q = |a: &[f64; NB], k: usize| Lanes::<LANES>(std::array::from_fn(|l| a[k * LANES + l]));
            let (v0, v1) = (q(&d.y0, V), q(&d.y1, V));
            // `Tracker::begin` on all lanes at once (same operations, lane by lane).
            run.include(v1, q(&d.y1, PL), q(&d.y1, PU));
            if d.t1 == t_move {
                for l in 0..LANES {
                    trackers[l].x_stop = d.y1[X * LANES + l];
                }
            }
            let post_stop = d.t0 >= t_move;
            if post_stop && terms.friction {
                run.v_swing = run.v_swing.max(v0.abs());
            }
            // The sign tests of `Tracker::events`, all lanes at once: a lane with none has
            // nothing to do there (most steps of most lanes).
            let flips = |g0: Lanes<LANES>, g1: Lanes<LANES>| (g0 * g1).lt(Lanes::splat(0.0));
            let mut busy = flips(q(&d.f0, V), q(&d.f1, V));
            let or = |a: &mut [bool; LANES], b: [bool; LANES]| (0..LANES).for_each(|l| a[l] |= b[l]);
            if post_stop {
                // An x extremum: v changes sign.
                or(&mut busy, std::array::from_fn(|l| (v0.0[l] > 0.0 && v1.0[l] <= 0.0) || (v0.0[l] < 0.0 && v1.0[l] >= 0.0)));
            }
            if terms.flows() {
                or(&mut busy, flips(q(&d.f0, PL), q(&d.f1, PL)));
                or(&mut busy, flips(q(&d.f0, PU), q(&d.f1, PU)));
            } else if !post_stop {
                let (piece, c) = (*step.piece, &sys.coeffs);
                let g0 = physics::valve::commanded_speed(c, piece.at(d.t0)) - v0;
                let g1 = physics::valve::commanded_speed(c, piece.at(d.t1)) - v1;
                or(&mut busy, flips(g0, g1));
            }
            for l in 0..LANES {
                if busy[l] {
                    run.store(&mut trackers[l], l);
                    let mut lv = LaneView { view: &mut *step, prep: &mut prep, lane: l, cyl: cyls[l] };
                    trackers[l].events(&mut lv, &mut ext[l]);
                    run.load_lane(&trackers[l], l);
                }
            }
            Ok(())
        });
        for (l, tr) in trackers.iter_mut().enumerate() {
            run.store(tr, l);
        }
        (end.map(|_| trackers), stats)
    }};
}

/// [`run_batch_body`] for the Taylor-series method on the paper model (no extension terms:
/// no flows, no friction, no end stops), expanded into each dispatch path the same way.
macro_rules! run_batch_taylor_body {
    ($cyls:expr, $settings:expr, $ext:expr) => {{
        let (cyls, settings, ext): ([&Cylinder; LANES], &SolverSettings, &mut [Vec<Extremum>; LANES]) = ($cyls, $settings, $ext);
        let sys = Batch::<false>::new(cyls);
        let single = settings.options();
        let opts = Options::<NB> {
            rtol: single.rtol,
            atol: std::array::from_fn(|i| single.atol[i / LANES]),
            max_steps: single.max_steps,
            h_max: single.h_max,
        };
        let y0s: [[f64; N_STATE]; LANES] = std::array::from_fn(|l| cyls[l].initial_state());
        let y0: [f64; NB] = std::array::from_fn(|i| y0s[i % LANES][i / LANES]);
        let (bp, nbp) = cyls[0].breakpoints();
        let mut trackers: [Tracker; LANES] = std::array::from_fn(|l| Tracker::new(cyls[l].inputs.t_move, &y0s[l], cyls[l].terms()));
        for e in ext.iter_mut() {
            e.clear();
        }
        let mut run = Running::load(&trackers);
        let t_move = cyls[0].inputs.t_move;
        let (mut recent_x, mut recent_p, mut recent_v) = (Recent::new(), Recent::new(), Recent::new());
        let (end, stats) = integrate_taylor::<Batch<'_, false>, _, NB>(&sys, y0, &bp[..nbp], &opts, &mut |step: &mut TaylorStep<'_, Batch<'_, false>, NB>| {
            let (d, series) = (step.data, step.series);
            let q = |a: &[f64; NB], k: usize| Lanes::<LANES>(std::array::from_fn(|l| a[k * LANES + l]));
            let (v0, v1) = (q(&d.y0, V), q(&d.y1, V));
            run.include(v1, q(&d.y1, PL), q(&d.y1, PU));
            if d.t1 == t_move {
                for l in 0..LANES {
                    trackers[l].x_stop = d.y1[X * LANES + l];
                }
            }
            // `Tracker::events` of the paper model on all lanes at once: the same events and
            // tests in the same order, each root found on all lanes that have one together.
            if d.t0 >= t_move {
                // x extrema: v changes sign (the pressures are stationary there too).
                let is_max: [bool; LANES] = std::array::from_fn(|l| v0.0[l] > 0.0 && v1.0[l] <= 0.0);
                let active: [bool; LANES] = std::array::from_fn(|l| is_max[l] || (v0.0[l] < 0.0 && v1.0[l] >= 0.0));
                if active.iter().any(|&a| a) {
                    let at_end: [bool; LANES] = std::array::from_fn(|l| v1.0[l] == 0.0);
                    let tau = lane_roots(series, d.h, std::array::from_fn(|l| active[l] && !at_end[l]), v0, v1, Root::Value, recent_x.predict(d.t0, d.h));
                    let (t, y) = lane_state(d, series, tau, at_end);
                    recent_x.push(active, t);
                    for l in 0..LANES {
                        if active[l] {
                            ext[l].push(Extremum { t: t[l], x: y[X].0[l], is_max: is_max[l] });
                        }
                    }
                    run.include_masked(active, y[V], y[PL], y[PU]);
                }
            } else {
                // Pressure extrema before the stop: v = s u v_s inside the step (Eq. 2-3).
                let (piece, c) = (*step.piece, &sys.coeffs);
                let g0 = physics::valve::commanded_speed(c, piece.at(d.t0)) - v0;
                let g1 = physics::valve::commanded_speed(c, piece.at(d.t1)) - v1;
                let active: [bool; LANES] = std::array::from_fn(|l| {
                    g0.0[l] * g1.0[l] < 0.0
                        && (could_extend(d, PL, l, (run.pl_lo.0[l], run.pl_hi.0[l])) || could_extend(d, PU, l, (run.pu_lo.0[l], run.pu_hi.0[l])))
                });
                if active.iter().any(|&a| a) {
                    let tau = lane_roots(series, d.h, active, g0, g1, Root::Speed { t0: d.t0, piece, c }, recent_p.predict(d.t0, d.h));
                    let (t, y) = lane_state(d, series, tau, [false; LANES]);
                    recent_p.push(active, t);
                    run.include_masked(active, y[V], y[PL], y[PU]);
                }
            }
            // |v| extrema: the acceleration changes sign inside the step.
            let (a0, a1) = (q(&d.f0, V), q(&d.f1, V));
            let active: [bool; LANES] = std::array::from_fn(|l| a0.0[l] * a1.0[l] < 0.0 && could_extend(d, V, l, (-run.v_abs_max.0[l], run.v_abs_max.0[l])));
            if active.iter().any(|&a| a) {
                let tau = lane_roots(series, d.h, active, a0, a1, Root::Slope, recent_v.predict(d.t0, d.h));
                let (t, y) = lane_state(d, series, tau, [false; LANES]);
                recent_v.push(active, t);
                run.include_masked(active, y[V], y[PL], y[PU]);
            }
            Ok(())
        });
        for (l, tr) in trackers.iter_mut().enumerate() {
            run.store(tr, l);
        }
        (end.map(|_| trackers), stats)
    }};
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_batch_taylor_avx2(cyls: [&Cylinder; LANES], settings: &SolverSettings, ext: &mut [Vec<Extremum>; LANES]) -> BatchResult {
    run_batch_taylor_body!(cyls, settings, ext)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
unsafe fn run_batch_taylor_avx512(cyls: [&Cylinder; LANES], settings: &SolverSettings, ext: &mut [Vec<Extremum>; LANES]) -> BatchResult {
    run_batch_taylor_body!(cyls, settings, ext)
}

#[inline(never)]
fn run_batch_taylor_generic(cyls: [&Cylinder; LANES], settings: &SolverSettings, ext: &mut [Vec<Extremum>; LANES]) -> BatchResult {
    run_batch_taylor_body!(cyls, settings, ext)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_batch_avx2<const EXT: bool>(cyls: [&Cylinder; LANES], settings: &SolverSettings, ext: &mut [Vec<Extremum>; LANES]) -> BatchResult {
    run_batch_body!(EXT, cyls, settings, ext)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
unsafe fn run_batch_avx512<const EXT: bool>(cyls: [&Cylinder; LANES], settings: &SolverSettings, ext: &mut [Vec<Extremum>; LANES]) -> BatchResult {
    run_batch_body!(EXT, cyls, settings, ext)
}

#[inline(never)]
fn run_batch_generic<const EXT: bool>(cyls: [&Cylinder; LANES], settings: &SolverSettings, ext: &mut [Vec<Extremum>; LANES]) -> BatchResult {
    run_batch_body!(EXT, cyls, settings, ext)
}

/// The instruction-set paths of the batched step loop, chosen at run time ([`SimdPath::current`]).
///
/// The lane count ([`LANES`]) is the same on every path and every machine: the lanes share their
/// steps, so the lane count decides the step sequence, and a fixed one gives the same dataset on
/// every machine. A wider instruction set only computes the same lanes faster. Every path runs
/// the same source with IEEE operations rounded per element (Rust never contracts a multiply
/// and an add into an FMA), so all paths give the same bits (tests/lanes_paths.rs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimdPath {
    /// Plain x86-64 (SSE2) or whatever the target's baseline is.
    Generic,
    /// AVX2 (x86-64).
    Avx2,
    /// AVX-512F (x86-64).
    Avx512,
}

impl SimdPath {
    /// Every path, from the narrowest.
    pub const ALL: [SimdPath; 3] = [SimdPath::Generic, SimdPath::Avx2, SimdPath::Avx512];

    /// The name `HYDROSWEEP_SIMD` takes.
    pub fn name(self) -> &'static str {
        match self {
            SimdPath::Generic => "generic",
            SimdPath::Avx2 => "avx2",
            SimdPath::Avx512 => "avx512",
        }
    }

    /// The path named `s` (as [`SimdPath::name`] gives it).
    pub fn parse(s: &str) -> Option<SimdPath> {
        SimdPath::ALL.into_iter().find(|p| p.name() == s.trim().to_ascii_lowercase())
    }

    /// Whether this CPU can run the path.
    pub fn supported(self) -> bool {
        match self {
            SimdPath::Generic => true,
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The widest path this CPU runs.
    pub fn best() -> SimdPath {
        SimdPath::ALL.into_iter().rev().find(|p| p.supported()).unwrap_or(SimdPath::Generic)
    }

    /// What the environment asks for: `HYDROSWEEP_SIMD=generic|avx2|avx512`, or the older
    /// `HYDROSWEEP_NO_AVX2` (any value: generic). `Err` names a value that is not a path.
    pub fn requested() -> Result<Option<SimdPath>, String> {
        if let Some(v) = std::env::var_os("HYDROSWEEP_SIMD") {
            let v = v.to_string_lossy();
            return SimdPath::parse(&v).map(Some).ok_or_else(|| format!("HYDROSWEEP_SIMD={v} is not one of generic, avx2, avx512"));
        }
        Ok(std::env::var_os("HYDROSWEEP_NO_AVX2").map(|_| SimdPath::Generic))
    }

    /// The path the batched runs take: [`force_simd`] if set, else the environment's request
    /// ([`SimdPath::requested`]) if this CPU runs it, else [`SimdPath::best`]. A request this
    /// CPU cannot run, or that is not a path, falls back to the best path with one warning on
    /// stderr (the outputs are the same on every path).
    pub fn current() -> SimdPath {
        match FORCED.load(Ordering::Relaxed) {
            1 => return SimdPath::Generic,
            2 => return SimdPath::Avx2,
            3 => return SimdPath::Avx512,
            _ => {}
        }
        *FROM_ENV.get_or_init(|| {
            let best = SimdPath::best();
            match SimdPath::requested() {
                Ok(None) => best,
                Ok(Some(p)) if p.supported() => p,
                Ok(Some(p)) => {
                    eprintln!("hydrosweep: HYDROSWEEP_SIMD={}: this CPU cannot run it; using {}", p.name(), best.name());
                    best
                }
                Err(msg) => {
                    eprintln!("hydrosweep: {msg}; using {}", best.name());
                    best
                }
            }
        })
    }
}

use std::sync::atomic::{AtomicU8, Ordering};
static FORCED: AtomicU8 = AtomicU8::new(0);
static FROM_ENV: std::sync::OnceLock<SimdPath> = std::sync::OnceLock::new();

/// Force the path of every batched run in this process (`None`: back to the environment's or
/// the best). `Err` if this CPU cannot run it. For tests and comparisons; not thread-local.
pub fn force_simd(path: Option<SimdPath>) -> Result<(), String> {
    let code = match path {
        None => 0,
        Some(p) if !p.supported() => return Err(format!("this CPU cannot run the {} path", p.name())),
        Some(SimdPath::Generic) => 1,
        Some(SimdPath::Avx2) => 2,
        Some(SimdPath::Avx512) => 3,
    };
    FORCED.store(code, Ordering::Relaxed);
    Ok(())
}

fn run_batch(cyls: [&Cylinder; LANES], settings: &SolverSettings, ext: &mut [Vec<Extremum>; LANES]) -> BatchResult {
    // The lanes share their terms (`same_schedule`), so lane 0 says whether the batch runs the
    // paper model or the extended one.
    let extended = cyls[0].coeffs.extended;
    if settings.method == MethodKind::Taylor && !extended {
        return match SimdPath::current() {
            // SAFETY: `current` only returns a path the CPU supports.
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => unsafe { run_batch_taylor_avx2(cyls, settings, ext) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => unsafe { run_batch_taylor_avx512(cyls, settings, ext) },
            _ => run_batch_taylor_generic(cyls, settings, ext),
        };
    }
    match SimdPath::current() {
        // SAFETY: `current` only returns a path the CPU supports.
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx2 => unsafe {
            if extended {
                run_batch_avx2::<true>(cyls, settings, ext)
            } else {
                run_batch_avx2::<false>(cyls, settings, ext)
            }
        },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx512 => unsafe {
            if extended {
                run_batch_avx512::<true>(cyls, settings, ext)
            } else {
                run_batch_avx512::<false>(cyls, settings, ext)
            }
        },
        _ => {
            if extended {
                run_batch_generic::<true>(cyls, settings, ext)
            } else {
                run_batch_generic::<false>(cyls, settings, ext)
            }
        }
    }
}

/// Reusable buffers of a worker that runs batches.
#[derive(Debug, Default)]
pub struct LaneWorkspace {
    /// Buffers of the single-lane path.
    pub single: Workspace,
    /// The x extrema of each lane.
    pub extrema: [Vec<Extremum>; LANES],
}

/// Whether two cases can share a batch: the same breakpoints and valve law, and the same
/// extension terms on (the right-hand side branches on them once per batch, not per lane:
/// `Coeffs::gather` takes them from lane 0).
fn same_schedule(a: &Cylinder, b: &Cylinder) -> bool {
    let (p, q) = (&a.inputs, &b.inputs);
    p.t_ramp == q.t_ramp && p.t_move == q.t_move && p.t_end == q.t_end && a.terms() == b.terms()
}

/// Simulate `cyls` in order, batching runs of `LANES` consecutive cases with the same schedule
/// (DOP853 and the Taylor series; DOPRI5 runs singly). With the Taylor method a batch of the
/// paper model takes the series, a batch with extension terms DOP853. A batch with any failure is rerun lane by lane.
/// Deterministic in the slice: the same cases in the same order give the same outputs.
pub fn simulate_group(cyls: &[&Cylinder], settings: &SolverSettings, ws: &mut LaneWorkspace) -> Vec<RunOutput> {
    let mut out = Vec::with_capacity(cyls.len());
    let mut i = 0;
    while i < cyls.len() {
        let batchable = matches!(settings.method, MethodKind::Dop853 | MethodKind::Taylor)
            && i + LANES <= cyls.len()
            && cyls[i + 1..i + LANES].iter().all(|c| same_schedule(cyls[i], c));
        if !batchable {
            out.push(simulate_with(cyls[i], settings, &mut ws.single, None));
            i += 1;
            continue;
        }
        let group: [&Cylinder; LANES] = std::array::from_fn(|l| cyls[i + l]);
        match run_batch(group, settings, &mut ws.extrema) {
            (Ok(trackers), stats) => {
                for (l, tracker) in trackers.into_iter().enumerate() {
                    let cyl = group[l];
                    out.push(match linear::analyse(cyl) {
                        Ok(lin) => tracker.finish(cyl, &ws.extrema[l], stats, lin),
                        Err(e) => failed(e.to_string(), stats, nan_linear(cyl)),
                    });
                }
            }
            (Err(_), _) => {
                for cyl in group {
                    out.push(simulate_with(cyl, settings, &mut ws.single, None));
                }
            }
        }
        i += LANES;
    }
    out
}

