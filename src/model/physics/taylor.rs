//! The Taylor coefficients of the paper model's solution (Eq. 1-3), for the Taylor-series
//! integrator ([`crate::ode::taylor`]). Generic over [`Real`], like [`super::rhs`], so one source
//! serves a single run and the batched lanes.
//!
//! With y(t0 + τ) = Σ_k (X_k, V_k, PL_k, PU_k) τ^k, the valve command u(t0 + τ) = u + u'τ on a
//! smooth piece, and the commanded speed q = s·u·v_s:
//!
//! ```text
//!     dx/dt   = v                           X_{k+1}  = V_k / (k+1)
//!     m dv/dt = p_L A_L − p_U A_U − m g − c v
//!                                           V_{k+1}  = (A_L PL_k − A_U PU_k − c V_k − m g [k = 0]) / (m (k+1))
//!     w = q − v                             w_0 = s u v_s − V_0,  w_1 = s u' v_s − V_1,  w_k = −V_k
//!     dp_L/dt = E w / a,  a = x + L0        α = w/a:  α_k = (w_k − Σ_{j=1..k} X_j α_{k−j}) / a_0
//!                                           PL_{k+1} = E α_k / (k+1)                                     (Eq. 2)
//!     dp_U/dt = −E w / b, b = S − x + L0    β = w/b:  β_k = (w_k + Σ_{j=1..k} X_j β_{k−j}) / b_0
//!                                           PU_{k+1} = −E β_k / (k+1)                                    (Eq. 3)
//! ```
//!
//! (a_j = X_j and b_j = −X_j for j ≥ 1.) The two quotients are the only divisions, one each
//! per expansion; the rest is 2k multiply-adds per order k, about 2K² in all.

use super::{chamber, Coeffs, Real};
use crate::ode::taylor::{INV, ORDER};

/// The expansion of the paper model's solution through `y` with the valve command `u` and its
/// slope `du` (1/s) on the piece: `out[k]` = the k-th coefficients of (x, v, p_L, p_U), `out[0]`
/// = y. Returns ω² = E (A_L/(x + L0) + A_U/(S − x + L0)) / m, the square of the local
/// angular frequency of the oil springs (k_hyd/m of Eq. 7 at x), for the step cap.
///
/// The orders are written out one by one (`order` for K = 0, 1, …, [`ORDER`] − 1), so that
/// each convolution has a constant length: straight-line code with no loop control and no
/// bounds checks.
#[inline(always)]
pub fn series<R: Real>(c: &Coeffs<R>, u: f64, du: f64, y: [R; 4], out: &mut [[R; 4]; ORDER + 1]) -> R {
    series_at(c, R::splat(u), R::splat(du), y, out)
}

/// [`series`] with the valve command and its slope given per lane (lanes at their own times:
/// `crate::simulate::batch`); the same operations, so each lane has the bits of [`series`].
#[inline(always)]
pub fn series_at<R: Real>(c: &Coeffs<R>, u: R, du: R, y: [R; 4], out: &mut [[R; 4]; ORDER + 1]) -> R {
    let zero = R::splat(0.0);
    let x = y[0];
    out[0] = y;
    let (a0, b0) = chamber::lengths(c, x);
    let e = Expansion {
        inv_a: R::splat(1.0) / a0,
        inv_b: R::splat(1.0) / b0,
        q0: c.sign * u * c.speed,
        dq: c.sign * du * c.speed,
    };
    let mut alpha = [zero; ORDER];
    let mut beta = [zero; ORDER];
    macro_rules! orders {
        ($($k:literal)*) => {
            const { assert!([$($k),*].len() == ORDER) };
            $( order::<R, $k>(c, &e, out, &mut alpha, &mut beta); )*
        };
    }
    orders!(0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21);
    c.bulk * c.inv_mass * (c.area_lower * e.inv_a + c.area_upper * e.inv_b)
}

/// What every order of one expansion shares.
struct Expansion<R> {
    inv_a: R,
    inv_b: R,
    q0: R,
    dq: R,
}

/// Order K → K + 1 of the recurrences (the table in the module docs).
#[inline(always)]
fn order<R: Real, const K: usize>(c: &Coeffs<R>, e: &Expansion<R>, out: &mut [[R; 4]; ORDER + 1], alpha: &mut [R; ORDER], beta: &mut [R; ORDER]) {
    let zero = R::splat(0.0);
    let inv_k1 = R::splat(INV[K + 1]);
    let w = match K {
        0 => e.q0 - out[0][1],
        1 => e.dq - out[1][1],
        _ => -out[K][1],
    };
    // Σ_{j=1..K} X_j α_{K−j} and Σ X_j β_{K−j}. The terms with the newest coefficients come
    // last (j = K needs X_K, one order old; j = 1 needs α_{K−1}, β_{K−1}, just computed), the
    // older ones before in two interleaved partial sums each, so that only the last two
    // multiply-adds of each sum wait for the previous order.
    let (mut sa0, mut sa1, mut sb0, mut sb1) = (zero, zero, zero, zero);
    let mut j = 2;
    while j + 1 < K {
        let (x0, x1) = (out[j][0], out[j + 1][0]);
        sa0 = sa0 + x0 * alpha[K - j];
        sb0 = sb0 + x0 * beta[K - j];
        sa1 = sa1 + x1 * alpha[K - j - 1];
        sb1 = sb1 + x1 * beta[K - j - 1];
        j += 2;
    }
    if j < K {
        let x0 = out[j][0];
        sa0 = sa0 + x0 * alpha[K - j];
        sb0 = sb0 + x0 * beta[K - j];
    }
    let (mut sa, mut sb) = (sa0 + sa1, sb0 + sb1);
    if K >= 2 {
        let xk = out[K][0];
        sa = sa + xk * alpha[0];
        sb = sb + xk * beta[0];
    }
    if K >= 1 {
        let x1 = out[1][0];
        sa = sa + x1 * alpha[K - 1];
        sb = sb + x1 * beta[K - 1];
    }
    let (ak, bk) = ((w - sa) * e.inv_a, (w + sb) * e.inv_b);
    alpha[K] = ak;
    beta[K] = bk;
    let [_, vk, plk, puk] = out[K];
    let mut force = plk * c.area_lower - puk * c.area_upper - c.damping * vk;
    if K == 0 {
        force = force - c.weight;
    }
    out[K + 1] = [
        vk * inv_k1,                 // dx/dt = v
        force * c.inv_mass * inv_k1, // Eq. (1)
        c.bulk * ak * inv_k1,        // Eq. (2)
        -(c.bulk * bk) * inv_k1,     // Eq. (3)
    ];
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Cylinder, Direction, OilCatalog, Params, ValvePiece};

    fn cylinder(h: f64, dir: Direction) -> Cylinder {
        Params::new(h, dir).resolve(&OilCatalog::default()).unwrap()
    }

    /// The first coefficient is the right-hand side, and the second is its time derivative
    /// (by a central difference of f along the solution), on both sides of the stop.
    #[test]
    fn coefficients_are_the_derivatives() {
        for (h, dir) in [(0.3, Direction::Hoist), (5.0, Direction::Lower), (9.5, Direction::Lower)] {
            let cyl = cylinder(h, dir);
            for piece in [ValvePiece { u0: 1.0, slope: 0.0, held: false }, ValvePiece { u0: 0.3, slope: 0.5, held: false }, ValvePiece { u0: 0.0, slope: 0.0, held: true }] {
                let t = 0.4;
                let y = [h + 0.01, 0.02, cyl.initial_state()[2] * 1.01, 1.2e6];
                let mut s = [[0.0; 4]; ORDER + 1];
                series(&cyl.coeffs, piece.at(t), piece.slope, y, &mut s);
                let f = cyl.rhs_on(&piece, t, &y);
                for i in 0..4 {
                    assert!((s[1][i] - f[i]).abs() <= 1e-12 * f[i].abs().max(1e-30), "c1[{i}] {} vs f {}", s[1][i], f[i]);
                }
                // y'' = J f + ∂f/∂t, by central differences along y ± ε f.
                let eps = 1e-6;
                let yp: [f64; 4] = std::array::from_fn(|i| y[i] + eps * f[i]);
                let ym: [f64; 4] = std::array::from_fn(|i| y[i] - eps * f[i]);
                let (fp, fm) = (cyl.rhs_on(&piece, t + eps, &yp), cyl.rhs_on(&piece, t - eps, &ym));
                for i in 0..4 {
                    let d2 = (fp[i] - fm[i]) / (2.0 * eps);
                    assert!((2.0 * s[2][i] - d2).abs() <= 1e-5 * d2.abs().max(1e-9 * f[i].abs().max(1.0)), "c2[{i}] {} vs {}", 2.0 * s[2][i], d2);
                }
            }
        }
    }
}
