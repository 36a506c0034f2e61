//! What the step loops of both integrators share, written once: the walk over the breakpoints
//! (each non-empty window between two, its smooth piece and f at its start), the guards of an
//! attempt (the max-steps guard, step-size underflow with the system's diagnosis), landing
//! exactly on the window's end without leaving a sliver, and the retry of a trial state that
//! is not finite or outside the system's domain. [`super::integrate`] (Runge–Kutta) and
//! [`super::taylor::TaylorRun`] (Taylor series) both step through these, so their breakpoints,
//! guards and failures are one code.

use super::{IntegrateError, OdeSystem, Options, Stats};

/// A non-empty window `t_points[w]..t_points[w + 1]` of the breakpoints: the right-hand side is
/// smooth on it.
#[derive(Debug, Clone, Copy)]
pub(super) struct Window<P> {
    /// The index of the window's start in the breakpoints.
    pub w: usize,
    /// The window's start.
    pub ta: f64,
    /// The window's end (a breakpoint, landed on exactly).
    pub tb: f64,
    /// The smooth piece of the window ([`OdeSystem::piece`]).
    pub piece: P,
    /// The time scale of the underflow test: max(|ta|, |tb|, |t_points[0]|, 1).
    scale_t: f64,
}

impl<P: Copy> Window<P> {
    /// The first non-empty window from `t_points[w]` on, and f at its start with the state
    /// `y` (one RHS evaluation, counted in `n_rhs`); `None` when none is left.
    #[inline(always)]
    pub fn enter<S: OdeSystem<N, Piece = P>, const N: usize>(sys: &S, t_points: &[f64], mut w: usize, y: &[f64; N], n_rhs: &mut u64) -> Option<(Self, [f64; N])> {
        let t_first = t_points.first().copied().unwrap_or(0.0);
        while w + 1 < t_points.len() {
            let (ta, tb) = (t_points[w], t_points[w + 1]);
            if tb > ta {
                let piece = sys.piece(ta, tb);
                let f = sys.rhs(&piece, ta, y);
                *n_rhs += 1;
                let scale_t = tb.abs().max(ta.abs()).max(t_first.abs()).max(1.0);
                return Some((Window { w, ta, tb, piece, scale_t }, f));
            }
            w += 1;
        }
        None
    }

    /// Whether a step `h` is too small for the window's time scale: 0.1 h ≤ scale_t ε.
    #[inline(always)]
    pub fn underflows(&self, h: f64) -> bool {
        0.1 * h <= self.scale_t * f64::EPSILON
    }

    /// The guards before an attempt of step `h` from (`t`, `y`): the max-steps guard (accepted
    /// plus rejected steps), then step-size underflow (the system's diagnosis at `y` if it has
    /// one, [`IntegrateError::StepSizeUnderflow`] otherwise).
    #[inline(always)]
    pub fn guard<S: OdeSystem<N, Piece = P>, const N: usize>(&self, sys: &S, stats: &Stats, opts: &Options<N>, t: f64, y: &[f64; N], h: f64) -> Result<(), IntegrateError> {
        if stats.n_steps + stats.n_rejected >= opts.max_steps {
            return Err(IntegrateError::MaxSteps { t, max_steps: opts.max_steps });
        }
        if self.underflows(h) {
            return Err(match sys.diagnose(y) {
                Some(reason) => IntegrateError::Model { t, reason },
                None => IntegrateError::StepSizeUnderflow { t, h },
            });
        }
        Ok(())
    }

    /// A trial state rejected (not finite: `factor` 0.1; outside the domain: 0.5): counted, and
    /// the step to retry with, `h · factor`, or `fail` when that underflows.
    #[inline(always)]
    pub fn retry(&self, stats: &mut Stats, h: f64, factor: f64, fail: impl FnOnce() -> IntegrateError) -> Result<f64, IntegrateError> {
        stats.n_rejected += 1;
        let h = h * factor;
        if self.underflows(h) {
            return Err(fail());
        }
        Ok(h)
    }
}

/// The step `h` from `t` towards `target` (a breakpoint or a located event): landed exactly on
/// it when the remainder is at most 1.01 h, split into two equal steps when the remainder is between one and
/// two steps (no sliver). Returns (the step to take, whether it lands).
#[inline(always)]
pub(super) fn land(t: f64, h: f64, target: f64) -> (f64, bool) {
    let landing = t + 1.01 * h >= target;
    if landing {
        (target - t, true)
    } else if t + 2.0 * h > target {
        (0.5 * (target - t), false)
    } else {
        (h, false)
    }
}
