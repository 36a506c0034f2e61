//! The piston, rod and load: the force balance of Eq. (1).

use super::{Coeffs, Real};

/// dv/dt of Eq. (1): m dv/dt = p_L A_L − p_U A_U − m g − c v.
#[inline(always)]
pub fn acceleration<R: Real>(c: &Coeffs<R>, v: R, pl: R, pu: R) -> R {
    (pl * c.area_lower - pu * c.area_upper - c.weight - c.damping * v) * c.inv_mass
}

/// dv/dt with the extension terms (docs/MODEL.md, "Model extensions: State equations"):
/// m dv/dt = p_L A_L − p_U A_U − m g − c v − F_f + F_s, each of F_f, F_s only if its term is on.
#[inline(always)]
pub fn acceleration_extended<R: Real>(c: &Coeffs<R>, x: R, v: R, pl: R, pu: R) -> R {
    let mut f = pl * c.area_lower - pu * c.area_upper - c.weight - c.damping * v;
    if c.terms.friction {
        f = f - super::friction::force(c, v, pl, pu);
    }
    if c.terms.stops {
        f = f + super::stops::force(c, x, v);
    }
    f * c.inv_mass
}
