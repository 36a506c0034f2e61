//! The number type the physics is written for: one transient ([`f64`]) or several transients in
//! SIMD lanes ([`Lanes`]). The physics functions of [`super`] are generic over [`Real`], so the
//! scalar system and the batched lanes run the same source, operation for operation: a lane of a
//! batch computes exactly the same bits as the scalar run of its case.
//!
//! Only IEEE operations that are exactly rounded per element appear here (no fused
//! multiply-add, no reassociation), which is what makes the lanes bit-identical to the scalar path.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A real number, or `L` of them side by side.
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// A per-lane truth value.
    type Mask: Copy;
    /// The same value in every lane.
    fn splat(x: f64) -> Self;
    /// Lane-wise maximum.
    fn max(self, o: Self) -> Self;
    /// Lane-wise minimum.
    fn min(self, o: Self) -> Self;
    /// Lane-wise absolute value.
    fn abs(self) -> Self;
    /// Lane-wise square root.
    fn sqrt(self) -> Self;
    /// Lane-wise e^x.
    fn exp(self) -> Self;
    /// Lane-wise tanh (for `f64` and [`Lanes`] this module's own, within 2 ulp of libm's).
    fn tanh(self) -> Self;
    /// Lane-wise x^e for one exponent.
    fn powf(self, e: f64) -> Self;
    /// Lane-wise x^e, one exponent per lane (no `powf` call where e = 1).
    fn pow(self, e: Self) -> Self;
    /// Lane-wise `self < o`.
    fn lt(self, o: Self) -> Self::Mask;
    /// Lane-wise `self > o`.
    fn gt(self, o: Self) -> Self::Mask;
    /// Lane-wise `if m { a } else { b }`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        f64::min(self, o)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        f64::exp(self)
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        tanh(self)
    }
    #[inline(always)]
    fn powf(self, e: f64) -> Self {
        f64::powf(self, e)
    }
    #[inline(always)]
    fn pow(self, e: Self) -> Self {
        pow1(self, e)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
}

/// x^e, without the `powf` call for e = 1 (the default polytropic index of the air term:
/// x^1 = x exactly in IEEE arithmetic, NaN and infinities included, so the same bits).
#[inline(always)]
fn pow1(x: f64, e: f64) -> f64 {
    if e == 1.0 {
        x
    } else {
        powf_call(x, e)
    }
}

/// tanh(x), inline and without `expm1`: within 2 ulp of libm's tanh (`tests::tanh_within_2_ulp`),
/// at about half its latency, which lies on the critical path of seal friction's right-hand
/// side (v → tanh(v/v_Coul) → dv/dt → the next stage). Cephes' `tanh` (S. L. Moshier):
///
/// ```text
///     |x| < 0.625:   x + x·s·P(s)/Q(s),  s = x², P of degree 2, Q of degree 3 (monic)
///     |x| < 22:      1 − 2/(e^(2|x|) + 1)
///     |x| ≥ 22:      1
/// ```
///
/// with the sign of x (tanh(±0) = ±0, tanh(NaN) = NaN).
#[inline(always)]
fn tanh(x: f64) -> f64 {
    let a = x.abs();
    if a < 0.625 {
        if a == 0.0 {
            return x; // −0 + (−0)·(+0·P/Q) would be +0
        }
        let s = x * x;
        let p = (TANH_P[0] * s + TANH_P[1]) * s + TANH_P[2];
        let q = ((s + TANH_Q[0]) * s + TANH_Q[1]) * s + TANH_Q[2];
        return x + x * (s * p / q);
    }
    let z = if a < 22.0 {
        1.0 - 2.0 / ((a + a).exp() + 1.0)
    } else if a.is_nan() {
        return x;
    } else {
        1.0
    };
    if x.is_sign_negative() {
        -z
    } else {
        z
    }
}

// (Cephes' coefficients with the digits it publishes; each literal rounds to the f64 glibc uses.)
/// The numerator P of Cephes' tanh, highest degree first.
#[allow(clippy::excessive_precision)]
const TANH_P: [f64; 3] = [-9.64399179425052238628e-1, -9.92877231001918586564e1, -1.61468768441708447952e3];
/// The denominator Q of Cephes' tanh below its leading 1, highest degree first.
#[allow(clippy::excessive_precision)]
const TANH_Q: [f64; 3] = [1.12811678491632931402e2, 2.23548839060100448583e3, 4.84406305325125486048e3];

/// `powf` behind a call LLVM cannot see through: inline, it would be speculated (called
/// whatever e is, then selected), which is what [`pow1`] is there to avoid.
#[inline(never)]
fn powf_call(x: f64, e: f64) -> f64 {
    x.powf(e)
}

/// `L` values of one quantity, one per transient of a batch. Element-wise operations on a fixed
/// array, which the compiler turns into SIMD instructions (AVX2 for `L = 4`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(transparent)]
pub struct Lanes<const L: usize>(pub [f64; L]);

impl<const L: usize> Lanes<L> {
    /// Apply `f` lane by lane.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Lanes(std::array::from_fn(|i| f(self.0[i])))
    }
    /// Combine two values lane by lane.
    #[inline(always)]
    pub fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Lanes(std::array::from_fn(|i| f(self.0[i], o.0[i])))
    }
    /// Gather one quantity of `L` items.
    #[inline(always)]
    pub fn gather<T>(items: &[T; L], f: impl Fn(&T) -> f64) -> Self {
        Lanes(std::array::from_fn(|i| f(&items[i])))
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const L: usize> $tr for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                Lanes(std::array::from_fn(|i| self.0[i] $op o.0[i]))
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<const L: usize> Neg for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Lanes(std::array::from_fn(|i| -self.0[i]))
    }
}

impl<const L: usize> Real for Lanes<L> {
    type Mask = [bool; L];
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Lanes([x; L])
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.zip(o, f64::max)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.zip(o, f64::min)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        self.map(f64::exp)
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        self.map(tanh)
    }
    #[inline(always)]
    fn powf(self, e: f64) -> Self {
        self.map(|x| x.powf(e))
    }
    #[inline(always)]
    fn pow(self, e: Self) -> Self {
        self.zip(e, pow1)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> [bool; L] {
        std::array::from_fn(|i| self.0[i] < o.0[i])
    }
    #[inline(always)]
    fn gt(self, o: Self) -> [bool; L] {
        std::array::from_fn(|i| self.0[i] > o.0[i])
    }
    #[inline(always)]
    fn select(m: [bool; L], a: Self, b: Self) -> Self {
        Lanes(std::array::from_fn(|i| if m[i] { a.0[i] } else { b.0[i] }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`tanh`] is within 2 ulp of libm's tanh: at the ends of its ranges, and at a million
    /// arguments spread over the exponents of [1e-20, 40] of either sign; ±0, ±∞ and NaN exact.
    #[test]
    fn tanh_within_2_ulp() {
        let up = |x: f64| f64::from_bits(x.to_bits() + 1);
        let down = |x: f64| f64::from_bits(x.to_bits() - 1);
        let mut xs = vec![f64::MIN_POSITIVE, 5e-324, f64::MAX, 0.5, 1e-3, 3.0];
        for e in [0.625, 1.0, 22.0] {
            xs.extend([down(e), e, up(e)]);
        }
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..1_000_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            xs.push(10f64.powf(-20.0 + u * 21.7));
        }
        for &x in &xs {
            for x in [x, -x] {
                let ulps = (tanh(x).to_bits() as i64 - x.tanh().to_bits() as i64).abs();
                assert!(ulps <= 2, "tanh({x:e}) = {:e}, libm {:e}: {ulps} ulp", tanh(x), x.tanh());
            }
        }
        for x in [0.0, -0.0, f64::INFINITY, -f64::INFINITY] {
            assert_eq!(tanh(x).to_bits(), x.tanh().to_bits(), "tanh({x})");
        }
        assert!(tanh(f64::NAN).is_nan());
    }
}
