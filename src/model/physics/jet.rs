//! Taylor-mode automatic differentiation: a truncated power series ("jet") implementing
//! [`Real`], so that the one right-hand side [`super::rhs`] yields the Taylor coefficients of
//! the solution with every extension term on ([`series`]), by the usual recurrence: with
//! y(t0 + τ) = Σ_k Y_k τ^k, the jet of y truncated after order k gives f(y(t0 + τ)) to order k,
//! and Y_{k+1} = [τ^k] f / (k + 1).
//!
//! A [`Jet`] holds the coefficients a_0 … a_{n−1} of a(t0 + τ) = Σ a_k τ^k (`n` of them are
//! known; a constant knows all). The operations are the recurrences of Taylor-mode AD
//! (Griewank and Walther, "Evaluating Derivatives", ch. 13):
//!
//! ```text
//!     (a b)_k  = Σ_{j=0..k} a_j b_{k−j}
//!     (a/b)_k  = (a_k − Σ_{j=1..k} b_j q_{k−j}) / b_0
//!     √a:      s_k = (a_k − Σ_{j=1..k−1} s_j s_{k−j}) / (2 s_0)
//!     e^a:     e_k = (1/k) Σ_{j=1..k} j a_j e_{k−j}
//!     tanh a:  t_k = (1/k) Σ_{j=1..k} j a_j u_{k−j},  u = 1 − t²
//!     a^p:     p_k = (1/(k a_0)) Σ_{j=0..k−1} (p (k−j) − j) a_{k−j} p_j
//! ```
//!
//! The value (order 0) of each operation is the `f64` operation itself.
//!
//! The piecewise parts (`max`, `min`, `abs`, `lt`, `gt`, hence `select`): the branch is chosen
//! by comparing the two jets lexicographically over their known coefficients, i.e. by their
//! order on the interval (t0, t0 + ε) just after the expansion point. A jet therefore expands
//! the branch that is active at the start of the step; the integrator must not carry a step
//! across a switch (friction's p = 0 in F_C, the end stops' contact x = 0, x = S and their
//! release −K_s x − D_s v = 0): [`crate::model::Cylinder`]'s Taylor series ends its step just
//! past the first switch of the expansion ([`first_switch`]). The vented hold is a piece of its
//! own (t ≥ T), so it never switches inside a step.
//!
//! Cost: [`series`] evaluates the right-hand side once per order on jets of growing length,
//! about K³/3 multiply-adds per product for order K; the paper model keeps its hand-written
//! series ([`super::taylor`]), which the tests check equal to [`series`] at every order.

use super::{Coeffs, Real};
use crate::ode::taylor::{Series, INV, ORDER};
use std::ops::{Add, Div, Mul, Neg, Sub};

/// The number of coefficients a jet can hold: orders 0 ..= [`ORDER`].
pub const LEN: usize = ORDER + 1;

/// A truncated Taylor series a(t0 + τ) = Σ_{k<n} `c[k]` τ^k (the coefficients from `n` on are
/// unknown, and kept 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet {
    /// The coefficients; `c[k]` for k ≥ n is 0.
    pub c: [f64; LEN],
    /// How many coefficients are known.
    pub n: usize,
}

impl Jet {
    /// A constant: every coefficient known, all but the value 0.
    #[inline]
    pub fn constant(x: f64) -> Jet {
        let mut c = [0.0; LEN];
        c[0] = x;
        Jet { c, n: LEN }
    }
    /// The jet with the `n` known coefficients `coef[..n]`.
    #[inline]
    pub fn from_coefficients(coef: &[f64]) -> Jet {
        let mut c = [0.0; LEN];
        c[..coef.len()].copy_from_slice(coef);
        Jet { c, n: coef.len() }
    }
    /// The affine jet a + b τ (every coefficient known).
    #[inline]
    pub fn affine(a: f64, b: f64) -> Jet {
        let mut j = Jet::constant(a);
        j.c[1] = b;
        j
    }
    /// The value, a_0.
    #[inline]
    pub fn value(&self) -> f64 {
        self.c[0]
    }
    /// Lexicographic comparison over the coefficients both jets know: the sign of a − b on
    /// (t0, t0 + ε). `Equal` if they agree on all of them.
    #[inline]
    fn cmp_lex(&self, o: &Jet) -> std::cmp::Ordering {
        let n = self.n.min(o.n);
        for k in 0..n {
            if self.c[k] != o.c[k] {
                return if self.c[k] < o.c[k] { std::cmp::Ordering::Less } else { std::cmp::Ordering::Greater };
            }
        }
        std::cmp::Ordering::Equal
    }
    #[inline]
    fn with_n(n: usize) -> Jet {
        Jet { c: [0.0; LEN], n }
    }
}

impl Add for Jet {
    type Output = Jet;
    #[inline]
    fn add(self, o: Jet) -> Jet {
        let mut r = Jet::with_n(self.n.min(o.n));
        for k in 0..r.n {
            r.c[k] = self.c[k] + o.c[k];
        }
        r
    }
}
impl Sub for Jet {
    type Output = Jet;
    #[inline]
    fn sub(self, o: Jet) -> Jet {
        let mut r = Jet::with_n(self.n.min(o.n));
        for k in 0..r.n {
            r.c[k] = self.c[k] - o.c[k];
        }
        r
    }
}
impl Neg for Jet {
    type Output = Jet;
    #[inline]
    fn neg(self) -> Jet {
        let mut r = Jet::with_n(self.n);
        for k in 0..r.n {
            r.c[k] = -self.c[k];
        }
        r
    }
}
impl Mul for Jet {
    type Output = Jet;
    #[inline]
    fn mul(self, o: Jet) -> Jet {
        let n = self.n.min(o.n);
        let mut r = Jet::with_n(n);
        // A constant factor (the common case: a coefficient of the model) is a scaling.
        if is_constant(&o) {
            for k in 0..n {
                r.c[k] = self.c[k] * o.c[0];
            }
            return r;
        }
        if is_constant(&self) {
            for k in 0..n {
                r.c[k] = self.c[0] * o.c[k];
            }
            return r;
        }
        for k in 0..n {
            let mut s = self.c[0] * o.c[k];
            for j in 1..=k {
                s += self.c[j] * o.c[k - j];
            }
            r.c[k] = s;
        }
        r
    }
}
impl Div for Jet {
    type Output = Jet;
    #[inline]
    fn div(self, o: Jet) -> Jet {
        let n = self.n.min(o.n);
        let mut r = Jet::with_n(n);
        if is_constant(&o) {
            for k in 0..n {
                r.c[k] = self.c[k] / o.c[0];
            }
            return r;
        }
        for k in 0..n {
            let mut s = self.c[k];
            for j in 1..=k {
                s -= o.c[j] * r.c[k - j];
            }
            r.c[k] = s / o.c[0];
        }
        r
    }
}

/// Whether every coefficient of `a` but the value is known to be 0.
#[inline]
fn is_constant(a: &Jet) -> bool {
    a.n == LEN && a.c[1..].iter().all(|x| *x == 0.0)
}

/// a^p for a constant exponent p, the value from `value` (a_0^p).
#[inline]
fn pow_const(a: Jet, p: f64, value: f64) -> Jet {
    let mut r = Jet::with_n(a.n);
    r.c[0] = value;
    for k in 1..a.n {
        let mut s = 0.0;
        for j in 0..k {
            s += (p * (k - j) as f64 - j as f64) * a.c[k - j] * r.c[j];
        }
        r.c[k] = s / (k as f64 * a.c[0]);
    }
    r
}

/// ln a.
#[inline]
fn ln(a: Jet) -> Jet {
    let mut r = Jet::with_n(a.n);
    r.c[0] = a.c[0].ln();
    for k in 1..a.n {
        let mut s = a.c[k];
        for j in 1..k {
            s -= (j as f64 / k as f64) * r.c[j] * a.c[k - j];
        }
        r.c[k] = s / a.c[0];
    }
    r
}

impl Real for Jet {
    type Mask = bool;
    #[inline]
    fn splat(x: f64) -> Self {
        Jet::constant(x)
    }
    #[inline]
    fn max(self, o: Self) -> Self {
        if o.c[0].is_nan() || self.cmp_lex(&o) != std::cmp::Ordering::Less {
            self
        } else {
            o
        }
    }
    #[inline]
    fn min(self, o: Self) -> Self {
        if o.c[0].is_nan() || self.cmp_lex(&o) != std::cmp::Ordering::Greater {
            self
        } else {
            o
        }
    }
    #[inline]
    fn abs(self) -> Self {
        if self.cmp_lex(&Jet::constant(0.0)) == std::cmp::Ordering::Less {
            -self
        } else {
            self
        }
    }
    #[inline]
    fn sqrt(self) -> Self {
        let mut r = Jet::with_n(self.n);
        r.c[0] = self.c[0].sqrt();
        for k in 1..self.n {
            let mut s = self.c[k];
            for j in 1..k {
                s -= r.c[j] * r.c[k - j];
            }
            r.c[k] = s / (2.0 * r.c[0]);
        }
        r
    }
    #[inline]
    fn exp(self) -> Self {
        let mut r = Jet::with_n(self.n);
        r.c[0] = self.c[0].exp();
        for k in 1..self.n {
            let mut s = 0.0;
            for j in 1..=k {
                s += j as f64 * self.c[j] * r.c[k - j];
            }
            r.c[k] = s * INV[k];
        }
        r
    }
    #[inline]
    fn tanh(self) -> Self {
        let mut t = Jet::with_n(self.n);
        let mut u = [0.0; LEN];
        t.c[0] = self.c[0].tanh();
        // sech², not 1 − tanh²: where tanh rounds to ±1 the difference would be 0, and every
        // coefficient with it, hiding the steep part ahead from the error bound.
        let ch = self.c[0].cosh();
        u[0] = 1.0 / (ch * ch);
        for k in 1..self.n {
            let mut s = 0.0;
            for j in 1..=k {
                s += j as f64 * self.c[j] * u[k - j];
            }
            t.c[k] = s * INV[k];
            let mut q = 0.0;
            for j in 0..=k {
                q += t.c[j] * t.c[k - j];
            }
            u[k] = -q;
        }
        t
    }
    #[inline]
    fn powf(self, e: f64) -> Self {
        pow_const(self, e, self.c[0].powf(e))
    }
    #[inline]
    fn pow(self, e: Self) -> Self {
        if is_constant(&e) {
            if e.c[0] == 1.0 {
                return self;
            }
            return pow_const(self, e.c[0], <f64 as Real>::pow(self.c[0], e.c[0]));
        }
        let mut r = (e * ln(self)).exp();
        r.c[0] = <f64 as Real>::pow(self.c[0], e.c[0]);
        r
    }
    #[inline]
    fn lt(self, o: Self) -> bool {
        self.cmp_lex(&o) == std::cmp::Ordering::Less
    }
    #[inline]
    fn gt(self, o: Self) -> bool {
        self.cmp_lex(&o) == std::cmp::Ordering::Greater
    }
    #[inline]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
}

/// The Taylor coefficients of the solution through `y` of [`super::rhs`] with every term the
/// coefficients `c` turn on, on a valve piece with command u(t0 + τ) = `u` + `du`·τ and the
/// vent state `held`: `out[k][i]` = y_i^(k)(t0)/k!, `out[0]` = y.
///
/// Order by order: at stage k the state jets hold Y_0 … Y_k, the right-hand side on them gives
/// F_0 … F_k, and Y_{j+1} = F_j/(j + 1) for every j ≤ k (the lower orders are rewritten with
/// the same values, unless a branch was undecided at a lower order: a switch exactly at t0,
/// decided by a later coefficient).
pub fn series(c: &Coeffs<f64>, u: f64, du: f64, held: bool, y: [f64; 4], out: &mut Series<4>) {
    let mut cj: Coeffs<Jet> = c.splat();
    // The valve command enters the right-hand side only through the commanded speed
    // s·u·v_s (`valve::commanded_speed`): with u = 1 and v_s(τ) = v_s (u + du τ) it is the same
    // function of time.
    cj.speed = Jet::affine(c.speed * u, c.speed * du);
    *out = [[0.0; 4]; ORDER + 1];
    out[0] = y;
    let mut col = [[0.0; LEN]; 4];
    for k in 0..ORDER {
        for i in 0..4 {
            for j in 0..=k {
                col[i][j] = out[j][i];
            }
        }
        let yj: [Jet; 4] = std::array::from_fn(|i| Jet::from_coefficients(&col[i][..=k]));
        let f = super::rhs(&cj, 1.0, held, yj);
        for j in 0..=k {
            for i in 0..4 {
                out[j + 1][i] = f[i].c[j] * INV[j + 1];
            }
        }
    }
}

/// The half-width of the velocity band |v| < b where seal friction is steep: b = 6 v_Coul
/// (1 − tanh 6 = 1.2e-5) and, with a Stribeck peak, at least 5 v_St (e^(−25) = 1.4e-11).
/// Outside the band the friction force's Taylor coefficients are exponentially small (e^(−2|v|/v_Coul)),
/// so a series from there cannot see the steep part ahead (tanh's poles at v = ±i π v_Coul/2,
/// about as far in time as v = 0): a step that would carry v into the band ends at its edge,
/// and inside it the coefficients, no longer small, set the step by the error bound.
pub fn friction_band(c: &Coeffs<f64>) -> f64 {
    let b = 6.0 / c.inv_v_coulomb;
    if c.stribeck_gain != 0.0 {
        b.max(5.0 / c.inv_v_stribeck)
    } else {
        b
    }
}

/// The switching functions of the right-hand side's piecewise parts, as polynomials in τ from
/// the expansion `s` (coefficients of x, v, p_L, p_U), for each term that is on: g = p_L, p_U
/// (friction's max(p, 0), with f_p > 0), g = v ∓ b (the edges of the friction band
/// [`friction_band`]), g = x, x − S (the end stops' contact), and, in
/// contact at the lower or upper stop, g = −K_s x − D_s v or −K_s (x − S) − D_s v (release).
/// Returns the first τ in (0, `h`] where one of them changes sign from its sign just after
/// τ = 0, or `None`. Sampled at 16 points of the interval, then bisected to 1e-15 of h; a
/// grazing crossing (in and out between two samples) is found at the extremum of g between
/// them (where g' changes sign). Not seen: two extrema of g between two samples.
pub fn first_switch(c: &Coeffs<f64>, s: &Series<4>, h: f64) -> Option<f64> {
    // Each switching function with its derivative in τ, from the series.
    let poly = |i: usize, tau: f64| -> (f64, f64) { crate::ode::taylor::horner_d(s, i, tau) };
    let (ks, ds, stroke) = (c.stop_stiffness, c.stop_damping, c.stroke);
    type G<'a> = Box<dyn Fn(f64) -> (f64, f64) + 'a>;
    let mut gs: Vec<G<'_>> = Vec::new();
    if c.terms.friction && c.friction_pressure > 0.0 {
        gs.push(Box::new(move |t| poly(2, t)));
        gs.push(Box::new(move |t| poly(3, t)));
    }
    if c.terms.friction && (c.friction_coulomb > 0.0 || c.friction_pressure > 0.0) {
        // The velocity band of the friction's steep part (see `friction_band`): entering it
        // (or leaving it) is a switch.
        let band = friction_band(c);
        gs.push(Box::new(move |t| {
            let (v, a) = poly(1, t);
            (v - band, a)
        }));
        gs.push(Box::new(move |t| {
            let (v, a) = poly(1, t);
            (v + band, a)
        }));
    }
    if c.terms.stops {
        gs.push(Box::new(move |t| poly(0, t)));
        gs.push(Box::new(move |t| {
            let (x, v) = poly(0, t);
            (x - stroke, v)
        }));
        let release = move |t: f64, off: f64| {
            let ((x, v), (_, a)) = (poly(0, t), poly(1, t));
            (-(ks * (x - off)) - ds * v, -(ks * v) - ds * a)
        };
        gs.push(Box::new(move |t| release(t, 0.0)));
        gs.push(Box::new(move |t| release(t, stroke)));
    }
    if gs.is_empty() || !(h > 0.0) {
        return None;
    }
    const SAMPLES: usize = 16;
    let mut first: Option<f64> = None;
    for g in &gs {
        // The sign just after τ = 0: of g(0), or where g(0) = 0 of g'(0) (then of g a little later).
        let (g0, d0) = g(0.0);
        let s0 = if g0 != 0.0 {
            g0.signum()
        } else if d0 != 0.0 {
            d0.signum()
        } else {
            g(h * 1e-9).0.signum()
        };
        let other = |x: f64| x.signum() != s0 && x != 0.0;
        let (mut lo, mut dlo) = (0.0, d0);
        for m in 1..=SAMPLES {
            if first.is_some_and(|f| lo >= f) {
                break;
            }
            let t = h * m as f64 / SAMPLES as f64;
            let (gt, dt) = g(t);
            // A crossing between the samples: a sign change, or (a grazing contact: in and out
            // between two samples) an extremum of g of the other sign, found where g' = 0.
            let mut hi = if other(gt) { Some(t) } else { None };
            if hi.is_none() && dlo.signum() != dt.signum() && dlo != 0.0 {
                let (mut a, mut b) = (lo, t);
                while b - a > 1e-15 * h {
                    let mid = 0.5 * (a + b);
                    if g(mid).1.signum() == dlo.signum() {
                        a = mid;
                    } else {
                        b = mid;
                    }
                }
                if other(g(b).0) {
                    hi = Some(b);
                }
            }
            if let Some(t_hi) = hi {
                let (mut a, mut b) = (lo, t_hi);
                while b - a > 1e-15 * h {
                    let mid = 0.5 * (a + b);
                    if other(g(mid).0) {
                        b = mid;
                    } else {
                        a = mid;
                    }
                }
                first = Some(first.map_or(b, |f: f64| f.min(b)));
                break;
            }
            (lo, dlo) = (t, dt);
        }
    }
    first
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The elementary recurrences against series known in closed form.
    #[test]
    fn closed_form_series() {
        // a = 1 + τ: 1/a = Σ (−τ)^k, √a's binomial coefficients, e^a = e Σ τ^k/k!,
        // ln a = Σ (−1)^{k+1} τ^k / k, a^(−0.7) binomial.
        let a = Jet::affine(1.0, 1.0);
        let inv = Jet::constant(1.0) / a;
        let sq = a.sqrt();
        let ex = a.exp();
        let lg = ln(a);
        let pw = a.powf(-0.7);
        let pw2 = a.pow(Jet::constant(1.0 / 1.4));
        let (mut binom_half, mut binom_p, mut binom_q, mut fact) = (1.0, 1.0, 1.0, 1.0);
        for k in 0..LEN {
            let kf = k as f64;
            assert!((inv.c[k] - (-1f64).powi(k as i32)).abs() < 1e-14, "1/a {k}");
            assert!((sq.c[k] - binom_half).abs() < 1e-14 * binom_half.abs().max(1e-300), "sqrt {k}: {} vs {binom_half}", sq.c[k]);
            assert!((ex.c[k] - std::f64::consts::E / fact).abs() < 1e-14 * std::f64::consts::E / fact, "exp {k}");
            if k > 0 {
                assert!((lg.c[k] - (-1f64).powi(k as i32 + 1) / kf).abs() < 1e-14, "ln {k}");
            }
            assert!((pw.c[k] - binom_p).abs() < 1e-13 * binom_p.abs(), "powf {k}: {} vs {binom_p}", pw.c[k]);
            assert!((pw2.c[k] - binom_q).abs() < 1e-13 * binom_q.abs(), "pow {k}: {} vs {binom_q}", pw2.c[k]);
            binom_half *= (0.5 - kf) / (kf + 1.0);
            binom_p *= (-0.7 - kf) / (kf + 1.0);
            binom_q *= (1.0 / 1.4 - kf) / (kf + 1.0);
            fact *= kf + 1.0;
        }
        // tanh(τ) = τ − τ³/3 + 2τ⁵/15 − 17τ⁷/315 + …
        let t = Jet::affine(0.0, 1.0).tanh();
        for (k, want) in [(0, 0.0), (1, 1.0), (2, 0.0), (3, -1.0 / 3.0), (5, 2.0 / 15.0), (7, -17.0 / 315.0), (9, 62.0 / 2835.0)] {
            assert!((t.c[k] - want).abs() < 1e-15, "tanh {k}: {} vs {want}", t.c[k]);
        }
        // The branches are the order just after τ = 0: τ > 0 there although its value is 0.
        let tau = Jet::affine(0.0, 1.0);
        assert!(tau.gt(Jet::constant(0.0)) && (-tau).lt(Jet::constant(0.0)));
        assert_eq!((-tau).max(Jet::constant(0.0)), Jet::constant(0.0));
        assert_eq!((-tau).abs(), tau);
    }
}
