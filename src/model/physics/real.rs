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
    /// Lane-wise tanh.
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

/// tanh(x) by the algorithm of glibc's `tanh` (fdlibm's `s_tanh.c`), inline around libm's
/// `expm1`: the same operations in the same order, so the same bits as [`f64::tanh`] on glibc
/// (`tests::tanh_is_libm_tanh`), without the call into libm's wrapper, and without any call
/// where tanh is ±1 (|x| ≥ 22; seal friction's tanh(v/v_Coul) away from v = 0).
///
/// ```text
///     |x| < 2^-55:      x               (fdlibm: x·(1 + x), with 1 + x = 1 exactly)
///     |x| < 1:          t = expm1(−2|x|),  −t/(t + 2)
///     |x| < 22:         t = expm1(2|x|),   1 − 2/(t + 2)
///     |x| ≥ 22:         1                (fdlibm: 1 − 10^-300)
/// ```
///
/// with the sign of x; NaN and ±∞ go to libm.
#[inline(always)]
fn tanh(x: f64) -> f64 {
    let a = x.abs();
    let z = if a < 1.0 {
        if a < TANH_TINY {
            return x;
        }
        let t = (a * -2.0).exp_m1();
        -t / (t + 2.0)
    } else if a < 22.0 {
        let t = (a + a).exp_m1();
        1.0 - 2.0 / (t + 2.0)
    } else if a.is_finite() {
        1.0
    } else {
        return x.tanh();
    };
    if x.is_sign_negative() {
        -z
    } else {
        z
    }
}

/// 2^-55: below it fdlibm's tanh returns x.
const TANH_TINY: f64 = 1.0 / (1u64 << 55) as f64;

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

    /// [`tanh`] gives the bits of libm's tanh (on glibc, whose algorithm it follows): at the
    /// ends of its ranges, and at a million arguments spread over the exponents of [1e-20, 40]
    /// of either sign.
    #[cfg(target_env = "gnu")]
    #[test]
    fn tanh_is_libm_tanh() {
        let up = |x: f64| f64::from_bits(x.to_bits() + 1);
        let down = |x: f64| f64::from_bits(x.to_bits() - 1);
        let mut xs = vec![0.0, f64::MIN_POSITIVE, 5e-324, f64::MAX, f64::INFINITY, 0.5, 1e-3, 3.0];
        for e in [TANH_TINY, 1.0, 22.0] {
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
                assert_eq!(tanh(x).to_bits(), x.tanh().to_bits(), "tanh({x:e})");
            }
        }
        assert!(tanh(f64::NAN).is_nan());
    }
}
