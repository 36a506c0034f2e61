//! The piston, rod and load: the force balance of Eq. (1).

use super::{Coeffs, Real};

/// dv/dt of Eq. (1): m dv/dt = p_L A_L − p_U A_U − m g − c v.
#[inline(always)]
pub fn acceleration<R: Real>(c: &Coeffs<R>, v: R, pl: R, pu: R) -> R {
    (pl * c.area_lower - pu * c.area_upper - c.weight - c.damping * v) * c.inv_mass
}
