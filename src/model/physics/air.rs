//! Air in the oil and wall compliance: the effective bulk modulus of a chamber
//! (docs/MODEL.md, "Model extensions: Air and wall compliance").
//!
//! With p_abs = p + p_a and r = (p_a/p_abs)^(1/n), Simscape's entrained-air formula
//!
//! ```text
//!     E_air(p) = E · [1 + α (p_a/p_abs)^(1/n)] / [1 + α E p_a^(1/n) / (n p_abs^((n+1)/n))]
//!              = E · (1 + α r) / (1 + α E r / (n p_abs))          (one power instead of two)
//!     1/E_eff  = 1/E_air + C_w,   i.e.  E_eff = E_air / (1 + C_w E_air)
//! ```
//!
//! E_air → E as p → ∞ and E_air ≈ n·p_abs as p_abs → 0.

use super::{Coeffs, Real};

/// E_air(p) of a chamber at gauge pressure `p`, Pa (only meaningful with α > 0 and p_abs > 0).
#[inline(always)]
pub fn air_modulus<R: Real>(c: &Coeffs<R>, p: R) -> R {
    let one = R::splat(1.0);
    let p_abs = p + c.p_atm;
    let ar = c.air_fraction * (c.p_atm / p_abs).pow(c.inv_polytropic);
    c.bulk * (one + ar) / (one + c.bulk * ar * c.inv_polytropic / p_abs)
}

/// E_eff(p): [`air_modulus`] if the air term is on, else E; then the wall compliance if on.
#[inline(always)]
pub fn effective_modulus<R: Real>(c: &Coeffs<R>, p: R) -> R {
    let e = if c.terms.air { air_modulus(c, p) } else { c.bulk };
    if c.terms.wall {
        e / (R::splat(1.0) + c.wall_compliance * e)
    } else {
        e
    }
}
