//! Seal friction (docs/MODEL.md, "Model extensions: Seal friction"): Simscape's smooth translational
//! friction, with a Coulomb level that grows with the gauge pressures.
//!
//! ```text
//!     F_C   = F_C0 + f_p (max(p_L, 0) + max(p_U, 0))
//!     F_brk = r_b F_C,   v_St = √2 v_brk,   v_Coul = v_brk / 10
//!     F_f   = √(2e) (F_brk − F_C) exp(−(v/v_St)²) (v/v_St) + F_C tanh(v/v_Coul) + f_v v
//! ```
//!
//! The code evaluates F_f = F_C [√(2e)(r_b − 1) exp(−w²) w + tanh(v/v_Coul)] + f_v v, w = v/v_St.
//! With r_b = 1 (the default) the Stribeck part is the product +0·exp(−w²)·w, a zero with the
//! sign of v, and adding it to tanh(v/v_Coul) (non-zero, or a zero of that same sign) changes
//! no bit: it is skipped ([`Coeffs::stribeck`]), and with it the exp. The tanh is
//! [`Real::tanh`], for `f64` the project's own (within 2 ulp of libm's, faster: docs/MODEL.md).

use super::{Coeffs, Real};

/// The Coulomb level F_C at gauge pressures `pl`, `pu`, N.
#[inline(always)]
pub fn coulomb_level<R: Real>(c: &Coeffs<R>, pl: R, pu: R) -> R {
    let zero = R::splat(0.0);
    c.friction_coulomb + c.friction_pressure * (pl.max(zero) + pu.max(zero))
}

/// The friction force F_f opposing the velocity `v`, N.
#[inline(always)]
pub fn force<R: Real>(c: &Coeffs<R>, v: R, pl: R, pu: R) -> R {
    let fc = coulomb_level(c, pl, pu);
    let coulomb = (v * c.inv_v_coulomb).tanh();
    let shape = if c.stribeck {
        let w = v * c.inv_v_stribeck;
        c.stribeck_gain * (-(w * w)).exp() * w + coulomb
    } else {
        coulomb
    };
    fc * shape + c.friction_viscous * v
}
