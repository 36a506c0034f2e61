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

use super::Cylinder;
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

/// The 3×3 matrix A at x* = x_nom, row-major.
pub fn hold_matrix(cyl: &Cylinder) -> [[f64; 3]; 3] {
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

/// k_hyd = E (A_L²/V_L(x*) + A_U²/V_U(x*)), N/m.
pub fn hydraulic_stiffness(cyl: &Cylinder) -> f64 {
    let (p, d) = (&cyl.inputs, &cyl.derived);
    let x = d.x_nominal;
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

/// Eigenvalues of A with faer, sorted, and the frequencies and damping ratio derived from them.
pub fn analyse(cyl: &Cylinder) -> Result<Linear, EigenError> {
    let a = hold_matrix(cyl);
    let mat = Mat::<f64>::from_fn(3, 3, |i, j| a[i][j]);
    let ev = mat.eigenvalues().map_err(|e| EigenError(format!("{e:?}")))?;
    if ev.len() != 3 {
        return Err(EigenError(format!("expected 3 eigenvalues, got {}", ev.len())));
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
