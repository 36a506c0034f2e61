//! The event tracker: what one transient's accepted steps show of its extrema.
//!
//! Events tracked on every accepted step, located by root finding on the continuous output
//! ([`crate::ode::events`]), never from step ends alone:
//! - **x extrema** (post-stop window only): sign changes of v.
//! - **pressure extrema** (whole record): dp_L/dt = E/(x+L0)·(s u v_s − v) and
//!   dp_U/dt = E/(S−x+L0)·(v − s u v_s), so both pressures are stationary where v = s u v_s.
//! - **|v| extrema** (whole record): sign changes of the acceleration dv/dt, Eq. (1).

use crate::model::{Cylinder, Inputs, Terms, ValvePiece, N_STATE, PL, PU, V, X};
use crate::ode::events::{find_root, hermite_range};
use crate::ode::taylor::TaylorStep;
use crate::ode::{Method, StepView};

/// With seal friction on, an x extremum is kept only if |v| rose above `CREEP_SPEED · v_Coul`
/// (v_Coul = v_brk/10) since the last kept extremum; slower motion is creep of the stuck piston
/// (the friction is then above 96 % of F_C), not a swing (MODEL.md, "Model extensions").
pub const CREEP_SPEED: f64 = 2.0;

/// The creep filter's speed, `CREEP_SPEED · v_Coul` with v_Coul = v_brk/10, m/s: the one
/// threshold of both the extremum filter and the stuck test of the metrics.
#[inline]
pub fn creep_speed(inputs: &Inputs) -> f64 {
    CREEP_SPEED * 0.1 * inputs.friction_v_breakaway
}

/// An extremum of x in the post-stop window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremum {
    /// When, s.
    pub t: f64,
    /// x there, m.
    pub x: f64,
    /// A maximum (else a minimum).
    pub is_max: bool,
}

/// What [`Tracker::observe`] needs of one accepted step of one transient: the step's ends and
/// slopes, component by component, and its continuous output. A single run's [`StepView`] gives
/// it directly; a lane of a batched run ([`super::batch`]) reads its lane of the batch's SoA
/// state in place (no per-lane copy of the step).
pub(crate) trait LaneStep {
    fn t0(&self) -> f64;
    fn t1(&self) -> f64;
    fn h(&self) -> f64;
    /// Component `i` of the state at t0.
    fn y0(&self, i: usize) -> f64;
    /// Component `i` of the state at t1.
    fn y1(&self, i: usize) -> f64;
    /// Component `i` of f(t0, y0).
    fn f0(&self, i: usize) -> f64;
    /// Component `i` of f(t1, y1).
    fn f1(&self, i: usize) -> f64;
    fn piece(&self) -> ValvePiece;
    fn cylinder(&self) -> &Cylinder;
    fn dense(&mut self, t: f64) -> [f64; N_STATE];
    /// Where g(t, y_c(t)) crosses zero inside the step, y_c the components `comps` of the
    /// continuous output, from `g0` at t0 to `g1` at t1 of opposite signs; g returns its value
    /// and its derivative in θ = (t − t0)/h from those of the components
    /// ([`crate::ode::Method::dense_root`]).
    fn dense_root<const K: usize, G: Fn(f64, &[f64; K], &[f64; K]) -> (f64, f64)>(&mut self, comps: [usize; K], g: G, g0: f64, g1: f64) -> f64;

    /// Where the paper model's acceleration (Eq. 1) changes sign inside the step, from `a0` at
    /// t0 to `a1` at t1. The acceleration is linear in (v, p_L, p_U): Newton on their dense
    /// polynomials ([`piston::acceleration`](crate::model::physics::piston::acceleration), the
    /// same operations). A method whose continuous output is the solution's own series
    /// overrides this with the root of dv/dt of that series.
    #[inline(always)]
    fn acceleration_root(&mut self, a0: f64, a1: f64) -> f64 {
        let c = &self.cylinder().coeffs;
        let (al, au, w, damp, inv_m) = (c.area_lower, c.area_upper, c.weight, c.damping, c.inv_mass);
        self.dense_root(
            [V, PL, PU],
            |_, y, d| ((y[1] * al - y[2] * au - w - damp * y[0]) * inv_m, (d[1] * al - d[2] * au - damp * d[0]) * inv_m),
            a0,
            a1,
        )
    }
}

/// The accessors every step view of the one-run path shares (the step's data, piece and system,
/// its continuous output and root finder), written once for the Runge-Kutta and Taylor views.
macro_rules! lane_step_accessors {
    ($view:ident) => {
        #[inline(always)]
        fn t0(&self) -> f64 {
            self.data.t0
        }
        #[inline(always)]
        fn t1(&self) -> f64 {
            self.data.t1
        }
        #[inline(always)]
        fn h(&self) -> f64 {
            self.data.h
        }
        #[inline(always)]
        fn y0(&self, i: usize) -> f64 {
            self.data.y0[i]
        }
        #[inline(always)]
        fn y1(&self, i: usize) -> f64 {
            self.data.y1[i]
        }
        #[inline(always)]
        fn f0(&self, i: usize) -> f64 {
            self.data.f0[i]
        }
        #[inline(always)]
        fn f1(&self, i: usize) -> f64 {
            self.data.f1[i]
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
            $view::dense(self, t)
        }
        #[inline(always)]
        fn dense_root<const K: usize, G: Fn(f64, &[f64; K], &[f64; K]) -> (f64, f64)>(&mut self, comps: [usize; K], g: G, g0: f64, g1: f64) -> f64 {
            $view::dense_root(self, comps, g, g0, g1)
        }
    };
}

impl<M: Method<N_STATE>> LaneStep for StepView<'_, Cylinder, M, N_STATE> {
    lane_step_accessors!(StepView);
}

/// The Taylor view of the opt-in jet path ([`crate::simulate::simulate_taylor_all_terms`]).
impl LaneStep for TaylorStep<'_, Cylinder, N_STATE> {
    lane_step_accessors!(TaylorStep);
    /// The root of dv/dt of v's series: one polynomial, not three.
    #[inline(always)]
    fn acceleration_root(&mut self, a0: f64, a1: f64) -> f64 {
        TaylorStep::slope_root(self, V, a0, a1)
    }
}

/// Running extremes over the whole record, and the post-stop x extrema in the workspace.
pub(crate) struct Tracker {
    pub(super) t_move: f64,
    pub(super) x_stop: f64,
    pub(super) v_abs_max: f64,
    pub(super) pl: (f64, f64),
    pub(super) pu: (f64, f64),
    /// Largest |v| since the last kept x extremum, after the stop (creep filter): at the step
    /// starts, and inside a step where it could reach the filter's speed ([`Tracker::creep_peak`]).
    pub(super) v_swing: f64,
    /// The extension terms of the case (read once here, not on every step).
    pub(super) terms: Terms,
    /// x at the end of the record (set when the integration ends): the rest position of a run
    /// with fewer than two counted extrema (MODEL.md, "Simulated").
    pub(crate) x_end: f64,
    /// v at the end of the record (set with `x_end`).
    pub(crate) v_end: f64,
}

impl Tracker {
    pub(crate) fn new(t_move: f64, y0: &[f64; N_STATE], terms: Terms) -> Self {
        let mut tr = Tracker { t_move, x_stop: f64::NAN, v_abs_max: 0.0, pl: (f64::INFINITY, f64::NEG_INFINITY), pu: (f64::INFINITY, f64::NEG_INFINITY), v_swing: 0.0, terms, x_end: y0[X], v_end: y0[V] };
        tr.include(y0);
        tr
    }

    /// (Plain comparisons, not `f64::min`/`max`, whose NaN handling costs three instructions
    /// each: the states seen here are accepted or interpolated ones, always finite.)
    #[inline(always)]
    pub(super) fn include(&mut self, y: &[f64; N_STATE]) {
        let lo = |a: f64, b: f64| if b < a { b } else { a };
        let hi = |a: f64, b: f64| if b > a { b } else { a };
        self.v_abs_max = hi(self.v_abs_max, y[V].abs());
        self.pl = (lo(self.pl.0, y[PL]), hi(self.pl.1, y[PL]));
        self.pu = (lo(self.pu.0, y[PU]), hi(self.pu.1, y[PU]));
    }

    /// Look at one accepted step: [`Tracker::begin`], then [`Tracker::events`].
    #[inline(always)]
    pub(crate) fn observe<L: LaneStep>(&mut self, step: &mut L, extrema: &mut Vec<Extremum>) {
        let y1: [f64; N_STATE] = [step.y1(0), step.y1(1), step.y1(2), step.y1(3)];
        self.begin(step.t0(), step.t1(), &y1, step.y0(V));
        self.events(step, extrema);
    }

    /// The part of [`Tracker::observe`] every step needs: the step's end into the running
    /// extremes, x(T), the creep filter's |v| (the batched lanes do it for all lanes at once,
    /// the same operations: `super::batch`).
    #[inline(always)]
    pub(crate) fn begin(&mut self, t0: f64, t1: f64, y1: &[f64; N_STATE], v0: f64) {
        self.include(y1);
        if t1 == self.t_move {
            self.x_stop = y1[X];
        }
        if t0 >= self.t_move && self.terms.friction {
            self.v_swing = self.v_swing.max(v0.abs());
        }
    }

    /// The events inside the step, after [`Tracker::begin`]. A step with none of the sign
    /// changes tested here (v after the stop; dp/dt with flows, else v − s u v_s before the
    /// stop; dv/dt) changes nothing, so a caller that tests them first may skip the call.
    #[inline(always)]
    pub(crate) fn events<L: LaneStep>(&mut self, step: &mut L, extrema: &mut Vec<Extremum>) {
        let (t0, t1) = (step.t0(), step.t1());
        let piece: ValvePiece = step.piece();
        let post_stop = t0 >= self.t_move;
        let (v0, v1) = (step.y0(V), step.y1(V));
        let terms = self.terms;
        // The root of dv/dt inside the step, located once for the creep filter, the dip and the
        // |v| extrema below (`Tracker::accel_root`).
        let mut accel_root = None;
        // x extrema in the post-stop window: v changes sign. With the valve closed the pressures
        // are stationary at the same instant (dp/dt ∝ −v), so this root serves them too.
        if post_stop {
            let is_max = v0 > 0.0 && v1 <= 0.0;
            let is_min = v0 < 0.0 && v1 >= 0.0;
            let turns = is_max || is_min;
            // The creep filter's |v| inside the step (with seal friction; MODEL.md, "Model
            // extensions"): where dv/dt changes sign, |v| has an interior maximum that the step
            // ends do not show. Located on the continuous output whenever it could matter (the
            // filter's speed not yet reached, or a turning point in the step resets it) and could
            // reach that speed, so the filter reads the motion, not the step sequence.
            let speed = if terms.friction { creep_speed(&step.cylinder().inputs) } else { 0.0 };
            let inner = if terms.friction { self.creep_peak(step, &piece, turns, speed, &mut accel_root) } else { None };
            let mut after = inner;
            if turns {
                let t = if v1 == 0.0 { t1 } else { step.dense_root([V], |_, y, d| (y[0], d[0]), v0, v1) };
                let y = step.dense(t);
                // (An interior maximum before the turning point belongs to the swing it ends.)
                if let Some((_, va)) = inner.filter(|&(ta, _)| ta <= t) {
                    self.v_swing = self.v_swing.max(va);
                    after = None;
                }
                self.turning_point(t, &y, is_max, speed, extrema);
            } else if terms.friction {
                // With friction, where the swing ends, v can leave and regain its sign inside one
                // step (a dip of 2 ms where the piston comes to rest): two turning points that the
                // step's ends do not show. The first ends the swing; |v| between them peaks at
                // the dip's bottom.
                if let Some((ra, v_dip, rb)) = self.dip(step, &piece, &mut accel_root) {
                    let y = step.dense(ra);
                    self.turning_point(ra, &y, v0 > 0.0, speed, extrema);
                    self.v_swing = self.v_swing.max(v_dip);
                    let y = step.dense(rb);
                    self.turning_point(rb, &y, v0 < 0.0, speed, extrema);
                    after = None;
                }
            }
            if let Some((_, va)) = after {
                self.v_swing = self.v_swing.max(va);
            }
        }
        if terms.flows() {
            // With leakage or a vent the pressures are no longer stationary where v = s u v_s
            // (nor at the x extrema): each pressure's extrema are the sign changes of its own
            // derivative, over the whole record, located on the dense state.
            // (Both ranges as they were at the step's start, as the root of PL may grow PU's.)
            for (i, range) in [(PL, self.pl), (PU, self.pu)] {
                let (g0, g1) = (step.f0(i), step.f1(i));
                if g0 * g1 < 0.0 && self.could_extend(step, i, range) {
                    let t = find_root(t0, t1, g0, g1, |t| {
                        let y = step.dense(t);
                        step.cylinder().rhs_on(&piece, t, &y)[i]
                    });
                    let y = step.dense(t);
                    self.include(&y);
                }
            }
        } else if !post_stop {
            let cyl = step.cylinder();
            // Pressure extrema before the stop: v = s u v_s inside the step (Eq. 2-3).
            let g0 = cyl.commanded_speed(&piece, t0) - v0;
            let g1 = cyl.commanded_speed(&piece, t1) - v1;
            if g0 * g1 < 0.0 && (self.could_extend(step, PL, self.pl) || self.could_extend(step, PU, self.pu)) {
                let (speed, sign) = (cyl.inputs.speed, cyl.derived.sign);
                // g = s u(t) v_s − v, u linear on the piece: dg/dθ = s u' h v_s − dv/dθ.
                let du = sign * piece.slope * step.h() * speed;
                let t = step.dense_root([V], |t, y, d| (sign * piece.at(t) * speed - y[0], du - d[0]), g0, g1);
                let y = step.dense(t);
                self.include(&y);
            }
        }
        // |v| extrema: the acceleration of Eq. (1) changes sign inside the step.
        let (a0, a1) = (step.f0(V), step.f1(V));
        if a0 * a1 < 0.0 && self.could_extend(step, V, (-self.v_abs_max, self.v_abs_max)) {
            let t = if terms.any() {
                Self::accel_root(step, &piece, &mut accel_root)
            } else {
                step.acceleration_root(a0, a1)
            };
            let y = step.dense(t);
            self.include(&y);
        }
    }

    /// An x extremum at `t` (state `y`) in the post-stop window: kept unless it is creep. With
    /// seal friction the piston sticks, and the smooth friction law lets it creep at |v| ≲ v_Coul
    /// (towards the hydraulic equilibrium): sign changes of v with no real swing. Such an
    /// extremum (|v| since the last kept extremum never above `speed` = CREEP_SPEED·v_Coul, or of
    /// the same kind as the last kept one because its partner was dropped) is not a turning
    /// point of the motion.
    #[inline(always)]
    fn turning_point(&mut self, t: f64, y: &[f64; N_STATE], is_max: bool, speed: f64, extrema: &mut Vec<Extremum>) {
        let creep = self.terms.friction && extrema.last().is_some_and(|last| last.is_max == is_max || self.v_swing < speed);
        if !creep {
            extrema.push(Extremum { t, x: y[X], is_max });
            self.v_swing = 0.0;
        }
        self.include(y);
    }

    /// A dip of v inside a post-stop step whose ends have the same sign: where dv/dt changes
    /// sign inside the step and the cubic Hermite estimate of v says it could cross zero, the
    /// interior extremum of v located on the continuous output; if v has the other sign there,
    /// its two zeros `(ra, |v| at the extremum, rb)`. (One interior extremum of v per step is
    /// assumed, as for the |v| extrema.)
    #[inline(always)]
    fn dip<L: LaneStep>(&self, step: &mut L, piece: &ValvePiece, accel_root: &mut Option<f64>) -> Option<(f64, f64, f64)> {
        let (t0, t1) = (step.t0(), step.t1());
        let (v0, v1) = (step.y0(V), step.y1(V));
        let (a0, a1) = (step.f0(V), step.f1(V));
        let side = if v0 > 0.0 { (0.0, f64::INFINITY) } else { (f64::NEG_INFINITY, 0.0) };
        if !(v0 * v1 > 0.0 && a0 * a1 < 0.0 && self.could_extend(step, V, side)) {
            return None;
        }
        let ta = Self::accel_root(step, piece, accel_root);
        let va = step.dense(ta)[V];
        if !(va * v0 < 0.0) {
            return None;
        }
        let ra = find_root(t0, ta, v0, va, |t| step.dense(t)[V]);
        let rb = find_root(ta, t1, va, v1, |t| step.dense(t)[V]);
        Some((ra, va.abs(), rb))
    }

    /// The interior maximum of |v| in a post-stop step, `(t, |v|)`, for the creep filter (whose
    /// speed is `speed`): where
    /// dv/dt changes sign inside the step (found on the continuous output, as the |v| extrema
    /// below), when it could matter (|v| since the last kept extremum below the filter's speed,
    /// or `turns`: a sign change of v in the step may reset it) and the cubic Hermite estimate
    /// of v says |v| could reach that speed inside the step. It only feeds the filter: the
    /// running extremes are left to the |v| extrema test, as without friction.
    #[inline(always)]
    fn creep_peak<L: LaneStep>(&self, step: &mut L, piece: &ValvePiece, turns: bool, speed: f64, accel_root: &mut Option<f64>) -> Option<(f64, f64)> {
        let (a0, a1) = (step.f0(V), step.f1(V));
        if !(a0 * a1 < 0.0 && (turns || self.v_swing < speed) && self.could_extend(step, V, (-speed, speed))) {
            return None;
        }
        let t = Self::accel_root(step, piece, accel_root);
        Some((t, step.dense(t)[V].abs()))
    }

    /// The sign change of dv/dt (Eq. 1) inside a step whose end slopes differ in sign, located
    /// on the continuous output with the full right-hand side, once per step: `memo` holds it
    /// for the step's other readers.
    #[inline(always)]
    fn accel_root<L: LaneStep>(step: &mut L, piece: &ValvePiece, memo: &mut Option<f64>) -> f64 {
        if let Some(t) = *memo {
            return t;
        }
        let (a0, a1) = (step.f0(V), step.f1(V));
        let t = find_root(step.t0(), step.t1(), a0, a1, |t| {
            let y = step.dense(t);
            step.cylinder().rhs_on(piece, t, &y)[V]
        });
        *memo = Some(t);
        t
    }

    /// Whether component `i` can leave the running range `(lo, hi)` inside this step. The
    /// cubic Hermite interpolant through the step's ends and slopes estimates the interior
    /// extreme; a margin of 5 % of the in-step change (|h f0| + |h f1|) covers its error, which
    /// is far smaller on any step the error control accepts. Only when the range may grow is
    /// the exact extremum located on the dense output, so most steps need no dense output.
    #[inline(always)]
    fn could_extend<L: LaneStep>(&self, d: &L, i: usize, range: (f64, f64)) -> bool {
        could_extend(d.y0(i), d.y1(i), d.h() * d.f0(i), d.h() * d.f1(i), range)
    }
}

/// [`Tracker::could_extend`] from a component's values `y0`, `y1` at the step's ends and its
/// changes `d0` = h f0, `d1` = h f1 (the batched Taylor lanes test the same way).
#[inline(always)]
pub(super) fn could_extend(y0: f64, y1: f64, d0: f64, d1: f64, (lo, hi): (f64, f64)) -> bool {
    let (emin, emax) = hermite_range(y0, y1, d0, d1);
    let margin = 0.05 * (d0.abs() + d1.abs());
    emax + margin > hi || emin - margin < lo
}
