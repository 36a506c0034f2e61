//! The metrics of one run (MODEL.md, "Simulated"): from the x extrema of the post-stop window
//! and the running extremes, the output columns.

use super::output::{RunOutput, Status};
use super::tracker::{creep_speed, Extremum, Tracker};
use crate::model::linear::Linear;
use crate::model::Cylinder;
use crate::ode::Stats;
use std::f64::consts::PI;

/// The noise floor of the x extrema (MODEL.md, choice 12): a half-swing |x_i − x_{i−1}| below
/// this fraction of the first one, |x_1 − x_0|, ends the counted extrema.
pub const NOISE_FLOOR: f64 = 1e-6;

/// An extremum this close to t_end (s, times max(1, t_end)) is not counted (MODEL.md, choice 12).
pub const END_GAP: f64 = 1e-9;

/// The drift floor of the x extrema (MODEL.md, choice 12): a half-swing below this fraction of
/// the one before it ends the counted extrema. A decaying oscillation's consecutive half-swings
/// keep a ratio of e^(−πζ/√(1−ζ²)), above 0.1 for every ζ below 0.59; a swing that has turned
/// into a drift with a ripple (leakage, a vent, friction's creep) has every other half-swing
/// shrinking towards zero, and whether its next turning point exists at all is decided by how
/// nearly v touches zero: by the tolerance, not the physics.
pub const DRIFT_FLOOR: f64 = 0.1;

/// Why the counted extrema end before the record does ([`counted_extrema`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Cut {
    /// A half-swing fell below [`NOISE_FLOOR`] of the first one, at this extremum.
    Noise(usize),
    /// A half-swing fell below [`DRIFT_FLOOR`] of the one before it, at this extremum.
    Drift(usize),
}

/// The extrema the metrics count (MODEL.md, choice 12), a prefix of `ext`, and where and why
/// the list was cut: extrema within [`END_GAP`] of `t_end` are dropped, then the list ends
/// before the first extremum i ≥ 2 whose half-swing is below [`NOISE_FLOOR`] of the first one
/// or below [`DRIFT_FLOOR`] of the half-swing before it.
pub(crate) fn counted_extrema(ext: &[Extremum], t_end: f64) -> (&[Extremum], Option<Cut>) {
    let gap = END_GAP * t_end.abs().max(1.0);
    let n = ext.iter().rposition(|e| e.t < t_end - gap).map_or(0, |k| k + 1);
    let ext = &ext[..n];
    if ext.len() < 2 {
        return (ext, None);
    }
    let floor = NOISE_FLOOR * (ext[1].x - ext[0].x).abs();
    for i in 2..ext.len() {
        let half = (ext[i].x - ext[i - 1].x).abs();
        if !(half >= floor) {
            return (&ext[..i], Some(Cut::Noise(i)));
        }
        if half < DRIFT_FLOOR * (ext[i - 1].x - ext[i - 2].x).abs() {
            return (&ext[..i], Some(Cut::Drift(i)));
        }
    }
    (ext, None)
}

impl Tracker {
    /// Turn the extrema into the MODEL.md metrics.
    pub(crate) fn finish(self, cyl: &Cylinder, ext: &[Extremum], stats: Stats, linear: Linear) -> RunOutput {
        let p = &cyl.inputs;
        let all_ext = ext;
        let (ext, floor_at) = counted_extrema(ext, p.t_end);
        let maxima = || ext.iter().filter(|e| e.is_max);
        let minima = || ext.iter().filter(|e| !e.is_max);
        let n_max = maxima().count();

        // With seal friction, where the piston stuck (MODEL.md, "What the simulated columns mean
        // with extension terms"): the last kept extremum, when no swing left it (|v| never
        // again above the creep filter's speed up to t_end). Its x is the rest position, but
        // its time is where a creep about v = 0 changed sign, neither a swing's turning point
        // nor well-conditioned; f_sim leaves out such a maximum.
        // (Nothing cut: a cut by the end gap or the noise floor leaves ext shorter than all_ext.)
        let stuck = self.terms.friction && ext.len() == all_ext.len() && self.v_swing < creep_speed(p);
        let stuck_max = stuck && ext.last().is_some_and(|e| e.is_max);
        // f_sim: (maxima − 1) / (last − first maximum); NaN below 3 maxima.
        let swing_maxima = || maxima().take(n_max - usize::from(stuck_max));
        let n_swing = n_max - usize::from(stuck_max);
        let f_sim = match (swing_maxima().next(), swing_maxima().last()) {
            (Some(a), Some(b)) if n_swing >= 3 => (n_swing - 1) as f64 / (b.t - a.t),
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
        // Fewer than a maximum and a minimum after the stop (MODEL.md, choice 3; issue 29): the
        // swing that happened still has a size. A piston at rest at t_end (|v| below the creep
        // filter's speed: seal friction stopped it dead after one overshoot, or it never
        // reversed) has x_center = x(t_end), its rest position, and x_amplitude = the overshoot
        // past it, |x_1 − x(t_end)| (0 without one). One still moving at t_end has no rest
        // position in the record: both stay NaN, except x_amplitude 0 when nothing overshot.
        let at_rest = self.v_end.abs() < creep_speed(p);
        let x_amplitude = if have_both {
            0.5 * (largest_max - smallest_min)
        } else if ext.is_empty() {
            0.0
        } else if at_rest {
            ext.iter().map(|e| (e.x - self.x_end).abs()).fold(0.0, f64::max)
        } else {
            f64::NAN
        };
        let x_center = match (maxima().next_back(), minima().next_back()) {
            (Some(a), Some(b)) => 0.5 * (a.x + b.x),
            _ if at_rest => self.x_end,
            _ => f64::NAN,
        };
        let message = if stuck_max && have_both {
            format!(
                "the piston stuck at its last maximum of x (t = {:.6} s): f_sim leaves it out (maxima before it: {n_swing}{})",
                ext.last().map_or(f64::NAN, |e| e.t),
                if f_sim.is_nan() { ", so f_sim is NaN: it needs 3" } else { "" }
            )
        } else if let (true, Some(Cut::Noise(k))) = (have_both, floor_at) {
            format!(
                "the swing fell below the noise floor ({NOISE_FLOOR:e} of the first half-swing) after {k} extrema of x: later sign changes of v are rounding, not counted{}",
                if f_sim.is_nan() || zeta_sim.is_nan() { "; f_sim or zeta_sim is NaN (too few extrema above it)" } else { "" }
            )
        } else if let (true, Some(Cut::Drift(k))) = (have_both, floor_at) {
            format!(
                "the swing turned into a drift after {k} extrema of x (a half-swing below {DRIFT_FLOOR} of the one before it): later turning points are a ripple on the drift, not counted{}",
                if f_sim.is_nan() || zeta_sim.is_nan() { "; f_sim or zeta_sim is NaN (too few extrema before it)" } else { "" }
            )
        } else if have_both {
            // A NaN says why (MODEL.md, "Simulated"): too few turning points, e.g. a swing that
            // friction stopped within two cycles.
            let mut why = Vec::new();
            if f_sim.is_nan() {
                why.push(format!("f_sim is NaN: it needs 3 maxima of x after the stop, the run has {n_swing}"));
            }
            if zeta_sim.is_nan() {
                why.push(format!("zeta_sim is NaN: it needs 3 pairs of a maximum and the next lower minimum, the run has {}", n as usize));
            }
            why.join("; ")
        } else {
            let what = if at_rest {
                format!(
                    "x_center is the rest position x(t_end), x_amplitude the overshoot past it ({}), the frequencies are NaN{}",
                    if ext.is_empty() { "0: none" } else { "|x_1 - x(t_end)|" },
                    if ext.is_empty() { "" } else { ", and t_settle (when the piston came into the band after its one overshoot is not an extremum)" }
                )
            } else {
                format!(
                    "the piston is still moving at t_end (v = {:.3e} m/s), so the record holds no rest position: x_center, position_error{} and the frequencies are NaN",
                    self.v_end,
                    if ext.is_empty() { " and t_settle are NaN, x_amplitude 0 (no overshoot)," } else { ", x_amplitude" }
                )
            };
            format!("no oscillation after the stop ({} maxima, {} minima of x): {what}", n_max, minima().count())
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
            // No overshoot: at rest from the stop on (when it is at rest at t_end).
            None if at_rest => 0.0,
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
            message,
            stats,
        }
    }
}

