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

/// (dp_L/dt, dp_U/dt) with the extension terms (docs/MODEL.md, "Model extensions: State equations"):
///
/// ```text
///     dp_L/dt = E_eff(p_L)/V_L · (Q1 − A_L v − Q_i − Q_eL) = E_eff(p_L)/(x + L0)     · (q − v − (Q_i + Q_eL)/A_L)
///     dp_U/dt = E_eff(p_U)/V_U · (A_U v − Q2 + Q_i − Q_eU − Q_v) = E_eff(p_U)/(S − x + L0) · (v − q + (Q_i − Q_eU − Q_v)/A_U)
/// ```
///
/// `held`: the valve is closed after the stop (the vent of `hold = "rod_vented"` is open).
#[inline(always)]
pub fn pressure_rates_extended<R: Real>(c: &Coeffs<R>, held: bool, ll: R, lu: R, q: R, v: R, pl: R, pu: R) -> (R, R) {
    let (el, eu) = if c.terms.compliance() {
        (super::air::effective_modulus(c, pl), super::air::effective_modulus(c, pu))
    } else {
        (c.bulk, c.bulk)
    };
    let (mut net_l, mut net_u) = (q - v, v - q);
    if c.terms.flows() {
        let (out_lower, into_upper) = super::leakage::flows(c, held, pl, pu);
        net_l = net_l - out_lower / c.area_lower;
        net_u = net_u + into_upper / c.area_upper;
    }
    (el / ll * net_l, eu / lu * net_u)
}
