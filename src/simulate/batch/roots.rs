//! The events of the lanes' steps: the roots of each lane's functions on its own series
//! ([`lane_roots`], all lanes together), the lanes' states inside their steps ([`lane_states`],
//! [`lane_horner`]) and the paper model's event rules on every lane that stepped
//! ([`lane_events`]).

use super::lanes::Slot;
use crate::model::physics::{Coeffs, Lanes, Real};
use crate::model::{ValvePiece, N_STATE, PL, PU, V, X};
use crate::ode::taylor::ORDER;
use crate::ode::{events, StepData};
use crate::simulate::tracker::{could_extend, Extremum};

/// The last two roots of each kind ([`Root::Value`], [`Root::Speed`], [`Root::Slope`]) of a
/// lane's run: the starting points of the next ([`RootHistory::predict`]).
#[derive(Clone, Copy)]
pub(super) struct RootHistory([[f64; 2]; 3]);

impl RootHistory {
    /// No roots yet.
    pub(super) const NONE: RootHistory = RootHistory([[f64::NAN; 2]; 3]);

    /// τ in the step [t0, t0 + h] of the predicted next root of `kind`: on an oscillation the
    /// last root plus the whole number of the last spacing nearest the step's midpoint (NaN
    /// for none). Only the starting point of the iteration: the run's own history.
    #[inline(always)]
    fn predict(&self, kind: Root, t0: f64, h: f64) -> f64 {
        let [prev, last] = self.0[kind as usize - 1];
        let gap = last - prev;
        if !(gap > 0.0) {
            return f64::NAN;
        }
        let n = ((t0 + 0.5 * h - last) / gap).round().max(1.0);
        last + n * gap - t0
    }

    /// A root of `kind` at `t`.
    #[inline(always)]
    fn remember(&mut self, kind: Root, t: f64) {
        let r = &mut self.0[kind as usize - 1];
        *r = [r[1], t];
    }
}

/// The expansions of `L` lanes: `s[k][q].0[l]` = coefficient k of state q in lane l.
pub(super) type LaneSeries<const L: usize> = [[Lanes<L>; N_STATE]; ORDER + 1];

/// Which root a lane looks for in a step (MODEL.md, "Simulated"): none, v = 0 (an x extremum),
/// v = s u v_s (the pressures' extrema before the stop), dv/dt = 0 (a |v| extremum).
#[derive(Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
enum Root {
    None = 0,
    Value,
    Speed,
    Slope,
}

/// The roots of each lane's function `kind[l]` (from `g0[l]` at its step's start to `g1[l]` at
/// its end, opposite signs) inside its own step [`t0[l]`, `t0[l] + h[l]`], from its own series:
/// safeguarded Halley in θ = τ/h (cubic convergence; g, g' and g'' from one pass of Horner over
/// v's series) from the predicted root `hint[l]` (τ) when that lies inside the step, else from
/// the secant guess; a step that leaves the bracket bisects it instead. A lane stops when g
/// hits 0, its correction is below 1e-4 (the cubic convergence leaves an error of order 1e-12
/// of the step then: ~1e-14 s on the bench workload, and at a stationary point the value's
/// error is of second order in it) or its bracket below 1e-13, and keeps its value while the
/// others go on, so its root is a function of its own series and history alone (a single run
/// is one lane). Returns the instants, clamped to the steps.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn lane_roots<const L: usize>(series: &LaneSeries<L>, c: &Coeffs<Lanes<L>>, pieces: &[ValvePiece; L], t0: [f64; L], h: [f64; L], kind: [Root; L], g0: [f64; L], g1: [f64; L], hint: [f64; L]) -> [f64; L] {
    let mut s = [0.5; L];
    let (mut a, mut b) = ([0.0; L], [1.0; L]);
    let mut done = [true; L];
    for l in 0..L {
        if kind[l] != Root::None {
            done[l] = false;
            s[l] = if hint[l] > 0.0 && hint[l] < h[l] { hint[l] / h[l] } else { events::secant_start(g0[l], g1[l]) };
        }
    }
    for _ in 0..events::NEWTON_MAX_ITER {
        let mut tau = [0.0; L];
        for l in 0..L {
            tau[l] = s[l] * h[l];
        }
        let tau = Lanes(tau);
        let zero = Lanes::<L>::splat(0.0);
        let (mut p, mut d1, mut d2, mut d3) = (series[ORDER][V], zero, zero, zero);
        for k in (0..ORDER).rev() {
            d3 = d3 * tau + d2;
            d2 = d2 * tau + d1;
            d1 = d1 * tau + p;
            p = p * tau + series[k][V];
        }
        let (d2, d3) = (Lanes::splat(2.0) * d2, Lanes::splat(6.0) * d3);
        for l in 0..L {
            if done[l] {
                continue;
            }
            let hl = h[l];
            let (g, dg, ddg) = match kind[l] {
                Root::Value => (p.0[l], d1.0[l] * hl, d2.0[l] * hl * hl),
                Root::Slope => (d1.0[l], d2.0[l] * hl, d3.0[l] * hl * hl),
                _ => {
                    // g = s u(t) v_s − v, u linear on the piece.
                    let (sign, speed) = (c.sign.0[l], c.speed.0[l]);
                    let u = pieces[l].at(t0[l] + tau.0[l]);
                    (sign * u * speed - p.0[l], (sign * pieces[l].slope * speed - d1.0[l]) * hl, -d2.0[l] * hl * hl)
                }
            };
            if g == 0.0 {
                done[l] = true;
                continue;
            }
            if (g > 0.0) == (g0[l] > 0.0) {
                a[l] = s[l];
            } else {
                b[l] = s[l];
            }
            // Halley: θ − 2 g g' / (2 g'² − g g'').
            let mut next = s[l] - 2.0 * g * dg / (2.0 * dg * dg - g * ddg);
            if !(next > a[l] && next < b[l]) {
                next = 0.5 * (a[l] + b[l]);
            }
            done[l] = (next - s[l]).abs() < 1e-4 || (b[l] - a[l]) < 1e-13;
            s[l] = next;
        }
        if done.iter().all(|&x| x) {
            break;
        }
    }
    let mut t = [0.0; L];
    for l in 0..L {
        t[l] = (t0[l] + s[l] * h[l]).clamp(t0[l], t0[l] + h[l]);
    }
    t
}

/// The state of each lane at `t[l]` in its step `d[l]` (the ends as stored, inside the series
/// at τ = t − t0), all lanes' Horner side by side.
#[inline(always)]
fn lane_states<const L: usize>(series: &LaneSeries<L>, d: &[StepData<N_STATE>; L], t: [f64; L]) -> [[f64; N_STATE]; L] {
    let mut tau = [0.0; L];
    for l in 0..L {
        tau[l] = t[l] - d[l].t0;
    }
    let tau = Lanes(tau);
    let mut y = series[ORDER];
    for k in (0..ORDER).rev() {
        for q in 0..N_STATE {
            y[q] = y[q] * tau + series[k][q];
        }
    }
    // The lanes' states as vectors first: without this barrier the compiler may evaluate the
    // Horner lane by lane over the four components instead (gathering every coefficient), the
    // same bits at several times the cost.
    let y = std::hint::black_box(y);
    let mut out = [[0.0; N_STATE]; L];
    for l in 0..L {
        out[l] = if t[l] == d[l].t0 {
            d[l].y0
        } else if t[l] == d[l].t1 {
            d[l].y1
        } else {
            [y[0].0[l], y[1].0[l], y[2].0[l], y[3].0[l]]
        };
    }
    out
}

/// Lane `l`'s series at τ (the same operations as the lanes' Horner side by side).
#[inline(always)]
pub(super) fn lane_horner<const L: usize>(series: &LaneSeries<L>, l: usize, tau: f64) -> [f64; N_STATE] {
    let mut y = [series[ORDER][0].0[l], series[ORDER][1].0[l], series[ORDER][2].0[l], series[ORDER][3].0[l]];
    for k in (0..ORDER).rev() {
        for q in 0..N_STATE {
            y[q] = y[q] * tau + series[k][q].0[l];
        }
    }
    y
}

/// The events of one accepted step on every lane that took one (`on[l]`): the paper model's
/// rules of [`Tracker::events`] (MODEL.md, "Simulated"), the same tests in the same order, each
/// root found on the lane's own series ([`lane_roots`], all lanes that have one together).
#[inline(always)]
pub(super) fn lane_events<const L: usize>(slots: &mut [Option<Slot<'_>>; L], ext: &mut [Vec<Extremum>], series: &LaneSeries<L>, c: &Coeffs<Lanes<L>>, on: [bool; L], d: &[StepData<N_STATE>; L]) {
    let mut pieces = [ValvePiece { u0: 0.0, slope: 0.0, held: false }; L];
    let (mut t0, mut h) = ([0.0; L], [0.0; L]);
    let (mut kind, mut g0, mut g1) = ([Root::None; L], [0.0; L], [0.0; L]);
    let mut is_max = [false; L];
    let mut at_end = [false; L];
    let mut any = false;
    for l in 0..L {
        if !on[l] {
            continue;
        }
        let slot = slots[l].as_mut().expect("a lane that stepped holds a run");
        let (dl, tr) = (&d[l], &mut slot.tracker);
        (pieces[l], t0[l], h[l]) = (slot.run.piece(), dl.t0, dl.h);
        tr.begin(dl.t0, dl.t1, &dl.y1, dl.y0[V]);
        let (v0, v1) = (dl.y0[V], dl.y1[V]);
        if dl.t0 >= tr.t_move {
            // An x extremum: v changes sign (the pressures are stationary there too).
            is_max[l] = v0 > 0.0 && v1 <= 0.0;
            if is_max[l] || (v0 < 0.0 && v1 >= 0.0) {
                if v1 == 0.0 {
                    at_end[l] = true;
                } else {
                    (kind[l], g0[l], g1[l]) = (Root::Value, v0, v1);
                    any = true;
                }
            }
        } else {
            // Pressure extrema before the stop: v = s u v_s inside the step (Eq. 2-3).
            let (a0, a1) = (slot.cyl.commanded_speed(&pieces[l], dl.t0) - v0, slot.cyl.commanded_speed(&pieces[l], dl.t1) - v1);
            if a0 * a1 < 0.0
                && (could_extend(dl.y0[PL], dl.y1[PL], dl.h * dl.f0[PL], dl.h * dl.f1[PL], tr.pl) || could_extend(dl.y0[PU], dl.y1[PU], dl.h * dl.f0[PU], dl.h * dl.f1[PU], tr.pu))
            {
                (kind[l], g0[l], g1[l]) = (Root::Speed, a0, a1);
                any = true;
            }
        }
    }
    if any || at_end.iter().any(|&x| x) {
        let mut hint = [f64::NAN; L];
        for l in 0..L {
            if kind[l] != Root::None {
                hint[l] = slots[l].as_ref().expect("a lane that stepped holds a run").recent.predict(kind[l], t0[l], h[l]);
            }
        }
        let mut t = lane_roots(series, c, &pieces, t0, h, kind, g0, g1, hint);
        for l in 0..L {
            if at_end[l] {
                t[l] = d[l].t1;
            }
        }
        let y = lane_states(series, d, t);
        for l in 0..L {
            if kind[l] == Root::None && !at_end[l] {
                continue;
            }
            let slot = slots[l].as_mut().expect("a lane that stepped holds a run");
            if kind[l] != Root::Speed {
                ext[l].push(Extremum { t: t[l], x: y[l][X], is_max: is_max[l] });
                slot.recent.remember(Root::Value, t[l]);
            } else {
                slot.recent.remember(Root::Speed, t[l]);
            }
            slot.tracker.include(&y[l]);
        }
    }
    // |v| extrema: the acceleration of Eq. (1) changes sign inside the step.
    let mut any = false;
    for l in 0..L {
        kind[l] = Root::None;
        if !on[l] {
            continue;
        }
        let (dl, tr) = (&d[l], &slots[l].as_ref().expect("a lane that stepped holds a run").tracker);
        let (a0, a1) = (dl.f0[V], dl.f1[V]);
        if a0 * a1 < 0.0 && could_extend(dl.y0[V], dl.y1[V], dl.h * a0, dl.h * a1, (-tr.v_abs_max, tr.v_abs_max)) {
            (kind[l], g0[l], g1[l]) = (Root::Slope, a0, a1);
            any = true;
        }
    }
    if any {
        let mut hint = [f64::NAN; L];
        for l in 0..L {
            if kind[l] != Root::None {
                hint[l] = slots[l].as_ref().expect("a lane that stepped holds a run").recent.predict(Root::Slope, t0[l], h[l]);
            }
        }
        let t = lane_roots(series, c, &pieces, t0, h, kind, g0, g1, hint);
        let y = lane_states(series, d, t);
        for l in 0..L {
            if kind[l] != Root::None {
                let slot = slots[l].as_mut().expect("a lane that stepped holds a run");
                slot.recent.remember(Root::Slope, t[l]);
                slot.tracker.include(&y[l]);
            }
        }
    }
}
