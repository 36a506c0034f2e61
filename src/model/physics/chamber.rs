//! The two oil columns: volumes and the pressure rates of Eq. (2)-(3).
//!
//! V_L(x) = A_L (x + L0), V_U(x) = A_U (S − x + L0). With Q1 = s·u·A_L·v_s and Q2 = s·u·A_U·v_s,
//! E/V_L·(Q1 − A_L v) = E/(x + L0)·(q − v) and E/V_U·(A_U v − Q2) = E/(S − x + L0)·(v − q) with
//! q = s·u·v_s: the areas cancel.

use super::{Coeffs, Real};

/// The chamber lengths (V_L/A_L, V_U/A_U) = (x + L0, S − x + L0), m.
#[inline(always)]
pub fn lengths<R: Real>(c: &Coeffs<R>, x: R) -> (R, R) {
    (x + c.dead, c.stroke - x + c.dead)
}

/// (dp_L/dt, dp_U/dt) of Eq. (2)-(3) for chamber lengths `ll`, `lu`, commanded speed `q` and
/// piston velocity `v`; one division serves both chambers.
#[inline(always)]
pub fn pressure_rates<R: Real>(c: &Coeffs<R>, ll: R, lu: R, q: R, v: R) -> (R, R) {
    let e_over = c.bulk / (ll * lu);
    (
        e_over * lu * (q - v), // Eq. (2): E/V_L·(Q1 − A_L v)
        e_over * ll * (v - q), // Eq. (3): E/V_U·(A_U v − Q2)
    )
}
