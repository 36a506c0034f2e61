//! End stops at x = 0 and x = S (docs/MODEL.md, "Model extensions: End stops"): a contact spring and damper
//! that only push, never pull.
//!
//! ```text
//!     x < 0:  F_s = max(0, −K_s x − D_s v)
//!     x > S:  F_s = min(0, −K_s (x − S) − D_s v)
//!     else    F_s = 0
//! ```
//!
//! The force is not smooth at x = 0 and x = S: the contact instants are state events (the
//! cylinder's switching functions x and x − S, `OdeSystem::switches`), located by the integrator,
//! which lands on them and restarts there as at a breakpoint.

use super::{Coeffs, Real};

/// The end-stop force F_s at position `x` and velocity `v`, N (up positive).
#[inline(always)]
pub fn force<R: Real>(c: &Coeffs<R>, x: R, v: R) -> R {
    let zero = R::splat(0.0);
    let damp = c.stop_damping * v;
    let below = (-(c.stop_stiffness * x) - damp).max(zero);
    let above = (-(c.stop_stiffness * (x - c.stroke)) - damp).min(zero);
    R::select(x.lt(zero), below, R::select(x.gt(c.stroke), above, zero))
}
