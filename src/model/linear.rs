//! The linearized 3-state system of the hold after the stop (MODEL.md, "Linearized 3-state
//! system"), and its eigenvalues with faer.
//!
//! With the valve closed (Q1 = Q2 = 0) and the volumes frozen at x* = x_nom, z = (v, p_L, p_U)
//! obeys dz/dt = A z with
//!
//! ```text
//!     A = [ −c/m            A_L/m   −A_U/m ]
//!         [ −E A_L/V_L(x*)  0        0     ]
//!         [  E A_U/V_U(x*)  0        0     ]
//! ```
//!
//! Its eigenvalues are λ₀ = 0 (the pre-load mode: pressures that change with no net force) and
//! λ± = −c/(2m) ± j ω_n √(1 − ζ²), with k_hyd = E (A_L²/V_L + A_U²/V_U) (Eq. 7 for each chamber,
//! the two springs in parallel), ω_n = √(k_hyd/m), ζ = c / (2√(k_hyd m)).

use super::physics::air::effective_modulus;
use super::{Cylinder, Hold};
use faer::{c64, Mat};
use std::f64::consts::PI;

/// The eigen decomposition failed (faer's `EvdError` has no `Display`, so it is wrapped here).
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[error("eigenvalue computation did not converge: {0}")]
pub struct EigenError(pub String);

/// The results of the eigen analysis, as written to the output columns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linear {
    /// Hydraulic stiffness k_hyd at x_nom, N/m (Eq. 7).
    pub k_hyd: f64,
    /// Undamped natural frequency, Hz, from the eigenvalues.
    pub f_n_lin: f64,
    /// Damped natural frequency, Hz, from the eigenvalues (0 for an overdamped pair).
    pub f_d_lin: f64,
    /// Damping ratio, from the eigenvalues.
    pub zeta_lin: f64,
    /// Eigenvalues sorted as MODEL.md says: `eig[2]` has the smallest modulus (the pre-load mode);
    /// `eig[0]` is the other one with the larger imaginary part (for a real pair, the larger real
    /// part), `eig[1]` the remaining one.
    pub eig: [c64; 3],
}

/// The operating moduli (E_L, E_U) = (E_eff(p_L*), E_eff(p_U*)) at the initial static pressures
/// p_L* = (m g + p_b A_U)/A_L, p_U* = p_b (MODEL-EXTENSIONS.md); (E, E) without air or wall.
pub fn operating_moduli(cyl: &Cylinder) -> (f64, f64) {
    let y0 = cyl.initial_state();
    (effective_modulus(&cyl.coeffs, y0[super::PL]), effective_modulus(&cyl.coeffs, y0[super::PU]))
}

/// The 3×3 matrix A at x* = x_nom, row-major. With any extension term on, MODEL-EXTENSIONS.md's
/// matrix (E_L, E_U, leakage, vent, f_v); else the paper's, computed as before.
pub fn hold_matrix(cyl: &Cylinder) -> [[f64; 3]; 3] {
    if cyl.terms().any() {
        return hold_matrix_extended(cyl);
    }
    let (p, d) = (&cyl.inputs, &cyl.derived);
    let x = d.x_nominal;
    let (m, c, e) = (p.mass, d.damping_c, p.bulk_modulus);
    let (al, au) = (d.area_lower, d.area_upper);
    [
        [-c / m, al / m, -au / m],
        [-e * al / cyl.volume_lower(x), 0.0, 0.0],
        [e * au / cyl.volume_upper(x), 0.0, 0.0],
    ]
}

/// MODEL-EXTENSIONS.md's A:
///
/// ```text
///     [ −(c + f_v)/m      A_L/m                   −A_U/m                      ]
///     [ −E_L A_L/V_L      −E_L (C_i + C_eL)/V_L    E_L C_i/V_L                ]
///     [  E_U A_U/V_U       E_U C_i/V_U            −E_U (C_i + C_eU + G_v)/V_U ]
/// ```
///
/// G_v = G with `hold = "rod_vented"`, else 0. Coulomb/Stribeck friction and end stops are not
/// in it (non-smooth).
pub fn hold_matrix_extended(cyl: &Cylinder) -> [[f64; 3]; 3] {
    let (p, d) = (&cyl.inputs, &cyl.derived);
    let x = d.x_nominal;
    let (m, c) = (p.mass, d.damping_c + p.friction_viscous);
    let (al, au) = (d.area_lower, d.area_upper);
    let (el, eu) = operating_moduli(cyl);
    let (vl, vu) = (cyl.volume_lower(x), cyl.volume_upper(x));
    let (ci, cel, ceu) = (p.leak_internal, p.leak_external_lower, p.leak_external_upper);
    let gv = if p.hold == Hold::RodVented { p.vent_conductance } else { 0.0 };
    [
        [-c / m, al / m, -au / m],
        [-el * al / vl, -el * (ci + cel) / vl, el * ci / vl],
        [eu * au / vu, eu * ci / vu, -eu * (ci + ceu + gv) / vu],
    ]
}

/// k_hyd = E (A_L²/V_L(x*) + A_U²/V_U(x*)), N/m; with air or wall compliance
/// k_hyd = E_L A_L²/V_L + E_U A_U²/V_U (MODEL-EXTENSIONS.md).
pub fn hydraulic_stiffness(cyl: &Cylinder) -> f64 {
    let (p, d) = (&cyl.inputs, &cyl.derived);
    let x = d.x_nominal;
    if cyl.terms().compliance() {
        let (el, eu) = operating_moduli(cyl);
        return el * d.area_lower.powi(2) / cyl.volume_lower(x) + eu * d.area_upper.powi(2) / cyl.volume_upper(x);
    }
    p.bulk_modulus * (d.area_lower.powi(2) / cyl.volume_lower(x) + d.area_upper.powi(2) / cyl.volume_upper(x))
}

/// Sort eigenvalues as MODEL.md says (faer's order is unspecified).
pub fn sort_eigenvalues(mut ev: [c64; 3]) -> [c64; 3] {
    // Smallest modulus last.
    let i0 = (0..3).min_by(|&a, &b| ev[a].norm().total_cmp(&ev[b].norm())).unwrap_or(2);
    ev.swap(i0, 2);
    let (a, b) = (ev[0], ev[1]);
    let a_first = if a.im != b.im { a.im > b.im } else { a.re >= b.re };
    if !a_first {
        ev.swap(0, 1);
    }
    ev
}

/// Sort eigenvalues by MODEL-EXTENSIONS.md's rule: with a complex-conjugate pair, eig1 is its
/// member with positive imaginary part, eig2 the other, eig3 the real one (which may be the
/// largest in modulus, e.g. with venting). All real: eig3 has the smallest modulus, eig1 the
/// larger real part of the other two. For the paper model this is the order of
/// [`sort_eigenvalues`].
pub fn sort_eigenvalues_extended(mut ev: [c64; 3]) -> [c64; 3] {
    // A real matrix: a complex pair has nonzero, opposite imaginary parts (faer returns exact
    // conjugates); the third eigenvalue then has the imaginary part closest to zero.
    if ev.iter().filter(|e| e.im != 0.0).count() >= 2 {
        let i3 = (0..3).min_by(|&a, &b| ev[a].im.abs().total_cmp(&ev[b].im.abs())).unwrap_or(2);
        ev.swap(i3, 2);
        if ev[0].im < ev[1].im {
            ev.swap(0, 1);
        }
        ev
    } else {
        let i3 = (0..3).min_by(|&a, &b| ev[a].norm().total_cmp(&ev[b].norm())).unwrap_or(2);
        ev.swap(i3, 2);
        if ev[0].re < ev[1].re {
            ev.swap(0, 1);
        }
        ev
    }
}

/// Eigenvalues of A with faer, sorted, and the frequencies and damping ratio derived from them.
/// With any extension term on (MODEL-EXTENSIONS.md, "Linear columns"): sorted by
/// [`sort_eigenvalues_extended`], ω_n = √(λ1 λ2), ζ = −(λ1 + λ2)/(2 ω_n), f_d = f_n √(max(0, 1 − ζ²)).
/// Without, MODEL.md's rule and formulas, unchanged.
pub fn analyse(cyl: &Cylinder) -> Result<Linear, EigenError> {
    let mut a = hold_matrix(cyl);
    if cyl.terms().any() {
        // The extended path balances A first: with D = diag(1, d, d), d = √(|A10|/|A01|),
        // D⁻¹ A D has the same eigenvalues and off-diagonal entries of the order of ω_n instead
        // of 1e-5 and 1e7 (velocity against pressure). Without it faer loses digits of the pair
        // when a large vent or leakage entry dominates ‖A‖ (f_d_lin off by 0.3 % at G = 1e-4).
        // The paper path is left as it was (bit-identical).
        let d = (a[1][0] / a[0][1]).abs().sqrt();
        if d.is_finite() && d > 0.0 {
            for j in 1..3 {
                a[0][j] *= d;
                a[j][0] /= d;
            }
        }
    }
    let mat = Mat::<f64>::from_fn(3, 3, |i, j| a[i][j]);
    let ev = mat.eigenvalues().map_err(|e| EigenError(format!("{e:?}")))?;
    if ev.len() != 3 {
        return Err(EigenError(format!("expected 3 eigenvalues, got {}", ev.len())));
    }
    if cyl.terms().any() {
        let eig = sort_eigenvalues_extended([ev[0], ev[1], ev[2]]);
        let (l1, l2) = (eig[0], eig[1]);
        let omega_n = (l1 * l2).re.max(0.0).sqrt();
        let zeta = -(l1 + l2).re / (2.0 * omega_n);
        let f_n = omega_n / (2.0 * PI);
        return Ok(Linear {
            k_hyd: hydraulic_stiffness(cyl),
            f_n_lin: f_n,
            f_d_lin: f_n * (1.0 - zeta * zeta).max(0.0).sqrt(),
            zeta_lin: zeta,
            eig,
        });
    }
    let eig = sort_eigenvalues([ev[0], ev[1], ev[2]]);
    let (l1, l2) = (eig[0], eig[1]);
    // For a conjugate pair λ1 λ2 = |λ|² = ω_n² and −(λ1 + λ2) = 2 ζ ω_n; for a real
    // (overdamped) pair the same two relations define ω_n and ζ.
    let omega_n = (l1 * l2).re.max(0.0).sqrt();
    let zeta = -(l1 + l2).re / (2.0 * omega_n);
    Ok(Linear {
        k_hyd: hydraulic_stiffness(cyl),
        f_n_lin: omega_n / (2.0 * PI),
        f_d_lin: l1.im.abs() / (2.0 * PI),
        zeta_lin: zeta,
        eig,
    })
}

/// The closed form of MODEL.md: (ω_n, ζ, λ+) with λ+ = −c/(2m) + j ω_n √(1 − ζ²). For tests and
/// for readers; the output columns come from [`analyse`].
pub fn closed_form(cyl: &Cylinder) -> (f64, f64, c64) {
    let k = hydraulic_stiffness(cyl);
    let (m, c) = (cyl.inputs.mass, cyl.derived.damping_c);
    let omega_n = (k / m).sqrt();
    let zeta = c / (2.0 * (k * m).sqrt());
    (omega_n, zeta, c64::new(-c / (2.0 * m), omega_n * (1.0 - zeta * zeta).max(0.0).sqrt()))
}
