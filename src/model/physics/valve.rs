//! The valve: for `t_move` seconds it feeds the lower chamber and drains the upper one with the
//! flows that move the piston at `speed` (Q1 = s·u·A_L·v_s, Q2 = s·u·A_U·v_s), then it closes.
//! u(t) ∈ [0, 1] is a step (τ = 0) or linear ramps of τ = `t_ramp` at start and at stop.

use super::{Coeffs, Real};

/// The valve command u(t) for ramp time `tau` and closing time `t_move`.
#[inline]
pub fn command(tau: f64, t_move: f64, t: f64) -> f64 {
    if t < 0.0 || t >= t_move {
        0.0
    } else if tau > 0.0 && t < tau {
        t / tau
    } else if tau > 0.0 && t > t_move - tau {
        (t_move - t) / tau
    } else {
        1.0
    }
}

/// The instants where the right-hand side is not smooth: {0, τ, T − τ, T}, sorted, unique,
/// followed by `t_end`. An integrator lands on each and restarts there.
pub fn breakpoints(tau: f64, t_move: f64, t_end: f64) -> ([f64; 5], usize) {
    let mut out = [0.0; 5];
    let mut n = 1;
    for t in [tau, t_move - tau, t_move, t_end] {
        if t > out[n - 1] {
            out[n] = t;
            n += 1;
        }
    }
    (out, n)
}

/// The valve command on one smooth piece between breakpoints: u(t) = u0 + slope·t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValvePiece {
    /// u at t = 0 of the affine law.
    pub u0: f64,
    /// du/dt on the piece, 1/s.
    pub slope: f64,
    /// The piece after the stop (t ≥ T): the valve is closed and, with `hold = "rod_vented"`,
    /// the vent line is open.
    pub held: bool,
}

impl ValvePiece {
    /// The law of the piece between breakpoints `t0` and `t1`, evaluated at the piece's midpoint,
    /// so a step that ends exactly on a breakpoint uses the left limit of u there, never the
    /// value after the jump.
    pub fn between(tau: f64, t_move: f64, t0: f64, t1: f64) -> ValvePiece {
        let tm = 0.5 * (t0 + t1);
        if tm >= t_move || tm < 0.0 {
            ValvePiece { u0: 0.0, slope: 0.0, held: tm >= t_move }
        } else if tau > 0.0 && tm < tau {
            ValvePiece { u0: 0.0, slope: 1.0 / tau, held: false }
        } else if tau > 0.0 && tm > t_move - tau {
            ValvePiece { u0: t_move / tau, slope: -1.0 / tau, held: false }
        } else {
            ValvePiece { u0: 1.0, slope: 0.0, held: false }
        }
    }

    /// u(t).
    #[inline(always)]
    pub fn at(&self, t: f64) -> f64 {
        self.u0 + self.slope * t
    }
}

/// The commanded piston speed s·u·v_s (Q1/A_L = Q2/A_U), m/s.
#[inline(always)]
pub fn commanded_speed<R: Real>(c: &Coeffs<R>, u: f64) -> R {
    c.sign * R::splat(u) * c.speed
}
