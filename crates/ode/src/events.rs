//! Events on the continuous output: the root of a scalar function inside an accepted step, and
//! a cheap bound on the range of a component over a step (so most steps need no dense output).

/// The range of the cubic Hermite interpolant p(θ) on [0, 1] with p(0) = y0, p(1) = y1,
/// p'(0) = d0, p'(1) = d1: its end values and its interior stationary values.
#[inline(always)]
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
#[inline(always)]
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

/// Safeguarded Newton on θ ∈ [0, 1] for a function of the step's normalized time, with
/// `g0`, `g1` its values at the ends (opposite signs) and `eval(θ)` = (g, dg/dθ): from the
/// secant guess ([`secant_start`]), quadratic convergence, and a step that leaves the bracket
/// bisects it instead ([`newton_update`]). Stops when the correction is below 1e-13 or g hits
/// 0; returns θ (for DOP853's continuous output; the Taylor series' roots run the same
/// iteration, `crate::taylor::TaylorStep::dense_root`).
#[inline(always)]
pub fn newton_in_step(g0: f64, g1: f64, mut eval: impl FnMut(f64) -> (f64, f64)) -> f64 {
    let (mut a, mut b) = (0.0_f64, 1.0_f64);
    let positive_at_a = g0 > 0.0;
    let mut s = secant_start(g0, g1);
    for _ in 0..NEWTON_MAX_ITER {
        let (p, dp) = eval(s);
        if newton_update(p, dp, positive_at_a, &mut a, &mut b, &mut s) {
            break;
        }
    }
    s
}

/// Safeguarded Halley iteration on θ ∈ [0, 1] (cubic convergence) for a function of the
/// step's normalized time with `g0`, `g1` its values at the ends (opposite signs) and
/// `eval(θ)` = (g, dg/dθ, d²g/dθ²), for the Taylor series, whose continuous output gives all
/// three from one pass of Horner: from the secant guess ([`secant_start`]); a step that leaves
/// the bracket bisects it instead. Stops when g hits 0, when the correction is below 1e-7
/// (cubic convergence leaves an error of order 1e-20 then) or the bracket below 1e-13.
/// Returns θ. The one root finder of the Taylor method, single runs and batched lanes alike
/// (a lane runs it on its own series: its root does not depend on its mates).
#[inline(always)]
pub fn halley_in_step(g0: f64, g1: f64, mut eval: impl FnMut(f64) -> (f64, f64, f64)) -> f64 {
    let (mut a, mut b) = (0.0_f64, 1.0_f64);
    let positive_at_a = g0 > 0.0;
    let mut s = secant_start(g0, g1);
    for _ in 0..NEWTON_MAX_ITER {
        let (p, dp, ddp) = eval(s);
        if p == 0.0 {
            break;
        }
        if (p > 0.0) == positive_at_a {
            a = s;
        } else {
            b = s;
        }
        // Halley: θ − 2 g g' / (2 g'² − g g'').
        let mut next = s - 2.0 * p * dp / (2.0 * dp * dp - p * ddp);
        if !(next > a && next < b) {
            next = 0.5 * (a + b);
        }
        let done = (next - s).abs() < 1e-7 || (b - a) < 1e-13;
        s = next;
        if done {
            break;
        }
    }
    s
}

/// Iterations of [`newton_in_step`] at most.
pub const NEWTON_MAX_ITER: usize = 60;

/// The start of [`newton_in_step`]: the secant guess, or θ = 1/2 when it is not inside (0, 1).
#[inline(always)]
pub fn secant_start(g0: f64, g1: f64) -> f64 {
    let s = (g0 / (g0 - g1)).clamp(0.0, 1.0);
    if s > 0.0 && s < 1.0 {
        s
    } else {
        0.5
    }
}

/// One iteration of [`newton_in_step`] at θ = `*s` with g = `p`, dg/dθ = `dp`: narrows the
/// bracket [`*a`, `*b`], moves `*s` to the Newton point (bisection if that leaves the bracket)
/// and returns whether the iteration is over (g = 0, `*s` kept; or the correction or the
/// bracket below 1e-13).
#[inline(always)]
pub fn newton_update(p: f64, dp: f64, positive_at_a: bool, a: &mut f64, b: &mut f64, s: &mut f64) -> bool {
    if p == 0.0 {
        return true;
    }
    if (p > 0.0) == positive_at_a {
        *a = *s;
    } else {
        *b = *s;
    }
    let mut next = *s - p / dp;
    if !(next > *a && next < *b) {
        next = 0.5 * (*a + *b);
    }
    let done = (next - *s).abs() < 1e-13 || (*b - *a) < 1e-13;
    *s = next;
    done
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

    /// The events' pre-test (the cubic Hermite range widened by 5 % of |h f0| + |h f1|) must
    /// cover the true range of a swing over a step: checked for a sinusoid over steps of θ rad
    /// at 400 phases, up to the Taylor method's cap (2.5) and beyond. The least excess, as a
    /// fraction of the amplitude, is 2.6 % at 0.75 (DOP853's cap), 7.5 % at 2.5, 4.7 % at 2.8
    /// (the Taylor method's cap), 2.1 % at 3.0.
    #[test]
    fn hermite_pretest_covers_a_swing_up_to_three_radians_per_step() {
        for (theta, least) in [(0.75, 0.02), (1.5, 0.05), (2.5, 0.07), (2.8, 0.04), (3.0, 0.015)] {
            let mut worst = f64::INFINITY;
            for k in 0..400 {
                let phi = k as f64 / 400.0 * 2.0 * std::f64::consts::PI;
                let (y0, y1) = (phi.cos(), (phi + theta).cos());
                let (d0, d1) = (-theta * phi.sin(), -theta * (phi + theta).sin());
                let (lo, hi) = hermite_range(y0, y1, d0, d1);
                let m = 0.05 * (d0.abs() + d1.abs());
                let (true_lo, true_hi) = (0..=1000).map(|j| (phi + theta * j as f64 / 1000.0).cos()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
                worst = worst.min(hi + m - true_hi).min(true_lo - (lo - m));
            }
            assert!(worst > least, "θ = {theta}: the pre-test misses by {worst}");
        }
    }
}
