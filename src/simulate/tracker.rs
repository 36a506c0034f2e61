//! The event tracker: what one transient's accepted steps show of its extrema.
//!
//! Events tracked on every accepted step, located by root finding on the continuous output
//! ([`crate::ode::events`]), never from step ends alone:
//! - **x extrema** (post-stop window only): sign changes of v.
//! - **pressure extrema** (whole record): dp_L/dt = E/(x+L0)·(s u v_s − v) and
//!   dp_U/dt = E/(S−x+L0)·(v − s u v_s), so both pressures are stationary where v = s u v_s.
//! - **|v| extrema** (whole record): sign changes of the acceleration dv/dt, Eq. (1).

use crate::model::{Cylinder, ValvePiece, N_STATE, PL, PU, V, X};
use crate::ode::events::{find_root, hermite_range};
use crate::ode::{Method, StepData, StepView};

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

/// What [`Tracker::observe`] needs of one accepted step of one transient: the step's data and
/// its continuous output. A single run's [`StepView`] gives it directly; a lane of a batched run
/// ([`super::batch`]) gives its lane's slice.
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
    pub(super) t_move: f64,
    pub(super) x_stop: f64,
    pub(super) v_abs_max: f64,
    pub(super) pl: (f64, f64),
    pub(super) pu: (f64, f64),
}

impl Tracker {
    pub(crate) fn new(t_move: f64, y0: &[f64; N_STATE]) -> Self {
        let mut tr = Tracker { t_move, x_stop: f64::NAN, v_abs_max: 0.0, pl: (f64::INFINITY, f64::NEG_INFINITY), pu: (f64::INFINITY, f64::NEG_INFINITY) };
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
}
