//! Forward-mode dual numbers v + d·ε (ε² = 0) implementing [`Real`]: the physics and the
//! linearized hold ([`crate::model::linear`]), written once for [`f64`], evaluated on [`Dual`]s
//! give their values and their exact derivatives along one input (the input seeded with d = 1).
//!
//! The value part of every operation is the [`f64`] operation itself (the same function, the same
//! order), so a dual's value is bit-identical to the `f64` evaluation of the same source. The
//! derivative part is the chain rule. The piecewise operations (`max`, `min`, `abs`, `select`)
//! take the derivative of the branch their values select (at a tie, `self`'s); that is the
//! one-sided derivative of the active branch, which is what a local elasticity means there.

use super::real::Real;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A dual number: the value and its derivative along one input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual {
    /// Value.
    pub v: f64,
    /// Derivative.
    pub d: f64,
}

impl Dual {
    /// A constant (derivative 0).
    #[inline]
    pub fn constant(v: f64) -> Dual {
        Dual { v, d: 0.0 }
    }
    /// The input being differentiated along (derivative 1).
    #[inline]
    pub fn variable(v: f64) -> Dual {
        Dual { v, d: 1.0 }
    }
}

impl Add for Dual {
    type Output = Dual;
    #[inline]
    fn add(self, o: Dual) -> Dual {
        Dual { v: self.v + o.v, d: self.d + o.d }
    }
}
impl Sub for Dual {
    type Output = Dual;
    #[inline]
    fn sub(self, o: Dual) -> Dual {
        Dual { v: self.v - o.v, d: self.d - o.d }
    }
}
impl Mul for Dual {
    type Output = Dual;
    #[inline]
    fn mul(self, o: Dual) -> Dual {
        Dual { v: self.v * o.v, d: self.d * o.v + self.v * o.d }
    }
}
impl Div for Dual {
    type Output = Dual;
    #[inline]
    fn div(self, o: Dual) -> Dual {
        let q = self.v / o.v;
        Dual { v: q, d: (self.d - q * o.d) / o.v }
    }
}
impl Neg for Dual {
    type Output = Dual;
    #[inline]
    fn neg(self) -> Dual {
        Dual { v: -self.v, d: -self.d }
    }
}

impl Real for Dual {
    type Mask = bool;
    #[inline]
    fn splat(x: f64) -> Self {
        Dual::constant(x)
    }
    #[inline]
    fn max(self, o: Self) -> Self {
        // f64::max's value (NaN-ignoring), the derivative of the side it picked.
        let v = f64::max(self.v, o.v);
        if self.v >= o.v || o.v.is_nan() {
            Dual { v, d: self.d }
        } else {
            Dual { v, d: o.d }
        }
    }
    #[inline]
    fn min(self, o: Self) -> Self {
        let v = f64::min(self.v, o.v);
        if self.v <= o.v || o.v.is_nan() {
            Dual { v, d: self.d }
        } else {
            Dual { v, d: o.d }
        }
    }
    #[inline]
    fn abs(self) -> Self {
        if self.v < 0.0 {
            -self
        } else {
            Dual { v: self.v.abs(), d: self.d }
        }
    }
    #[inline]
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        Dual { v: s, d: self.d / (2.0 * s) }
    }
    #[inline]
    fn exp(self) -> Self {
        let e = self.v.exp();
        Dual { v: e, d: e * self.d }
    }
    #[inline]
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        Dual { v: t, d: (1.0 - t * t) * self.d }
    }
    #[inline]
    fn powf(self, e: f64) -> Self {
        Dual { v: self.v.powf(e), d: e * self.v.powf(e - 1.0) * self.d }
    }
    #[inline]
    fn pow(self, e: Self) -> Self {
        // The value is `<f64 as Real>::pow` (no powf call for e = 1); d(x^e) = x^e (e' ln x + e x'/x).
        let v = <f64 as Real>::pow(self.v, e.v);
        let mut d = if self.d == 0.0 { 0.0 } else { e.v * <f64 as Real>::pow(self.v, e.v - 1.0) * self.d };
        if e.d != 0.0 {
            d += v * self.v.ln() * e.d;
        }
        Dual { v, d }
    }
    #[inline]
    fn lt(self, o: Self) -> bool {
        self.v < o.v
    }
    #[inline]
    fn gt(self, o: Self) -> bool {
        self.v > o.v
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Each operation's derivative against a central difference of its f64 value.
    #[test]
    fn derivatives_match_central_differences() {
        type F = fn(Dual) -> Dual;
        let fs: [(&str, F); 9] = [
            ("mul_div", |x| (x * x + Dual::constant(3.0)) / (x - Dual::constant(7.0))),
            ("sqrt", |x| x.sqrt()),
            ("exp", |x| (-(x * x)).exp()),
            ("tanh", |x| (x * Dual::constant(0.7)).tanh()),
            ("powf", |x| x.powf(-0.714)),
            ("pow_base", |x| x.pow(Dual::constant(1.0 / 1.4))),
            ("pow_exponent", |x| Dual::constant(0.37).pow(x)),
            ("pow_both", |x| x.pow(x)),
            ("max_min_abs", |x| (x.max(Dual::constant(0.5)) - x.min(Dual::constant(3.0))).abs() * x),
        ];
        for (name, f) in fs {
            for x0 in [0.9, 1.3, 2.2] {
                let got = f(Dual::variable(x0));
                let h = 1e-6;
                let fd = (f(Dual::constant(x0 + h)).v - f(Dual::constant(x0 - h)).v) / (2.0 * h);
                assert_eq!(got.v, f(Dual::constant(x0)).v, "{name}: the value is the f64 value");
                // Central-difference error here is ~1e-10 relative (h² f''' and rounding 1e-16/h).
                assert!((got.d - fd).abs() <= 1e-8 * fd.abs().max(1.0), "{name} at {x0}: {} vs {fd}", got.d);
            }
        }
    }
}
