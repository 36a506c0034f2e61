//! Leakage and the vented rod chamber (docs/MODEL.md, "Model extensions: Leakage and the vented rod chamber").
//!
//! ```text
//!     Q_i  = C_i (p_L − p_U)      lower → upper, across the piston
//!     Q_eL = C_eL p_L              lower → tank (gauge 0)
//!     Q_eU = C_eU p_U              upper → tank
//!     Q_v  = G (p_U − p_t)         upper → tank, for t ≥ T when hold = "rod_vented"
//! ```

use super::{Coeffs, Real};

/// (out of the lower chamber, into the upper chamber), m³/s: (Q_i + Q_eL, Q_i − Q_eU − Q_v).
/// `held` is true after the stop (t ≥ T), when the vent line of `hold = "rod_vented"` is open.
#[inline(always)]
pub fn flows<R: Real>(c: &Coeffs<R>, held: bool, pl: R, pu: R) -> (R, R) {
    let (mut out_lower, mut into_upper) = (R::splat(0.0), R::splat(0.0));
    if c.terms.leak {
        let qi = c.leak_internal * (pl - pu);
        out_lower = qi + c.leak_external_lower * pl;
        into_upper = qi - c.leak_external_upper * pu;
    }
    if c.terms.vent && held {
        into_upper = into_upper - c.vent_conductance * (pu - c.p_tank);
    }
    (out_lower, into_upper)
}
