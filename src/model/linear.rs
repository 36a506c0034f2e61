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
use super::physics::{Coeffs, Dual, Real};
use super::{Cylinder, Hold, Inputs};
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

/// The numeric inputs the linearized hold depends on, each as a number of type `R` ([`f64`] for
/// the output columns, [`Dual`] for their exact derivatives along one input).
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(missing_docs)]
pub struct HoldInputs<R> {
    pub mass: R,
    pub g: R,
    pub bore: R,
    pub rod: R,
    pub h: R,
    pub speed: R,
    pub t_move: R,
    pub t_ramp: R,
    pub dead_length: R,
    pub stroke: R,
    pub bulk_modulus: R,
    pub density: R,
    pub viscosity_cst: R,
    pub k_delta: R,
    pub k_l: R,
    pub p_back: R,
    pub air_fraction: R,
    pub polytropic_index: R,
    pub p_atm: R,
    pub wall_compliance: R,
    pub leak_internal: R,
    pub leak_external_lower: R,
    pub leak_external_upper: R,
    pub vent_conductance: R,
    pub friction_viscous: R,
}

impl<R: Real> HoldInputs<R> {
    /// The inputs of `p`, each lifted by `lift(key, value)` (the key as in the key table).
    pub fn new(p: &Inputs, lift: impl Fn(&'static str, f64) -> R) -> Self {
        HoldInputs {
            mass: lift("mass", p.mass),
            g: lift("g", p.g),
            bore: lift("bore", p.bore),
            rod: lift("rod", p.rod),
            h: lift("H", p.h),
            speed: lift("speed", p.speed),
            t_move: lift("t_move", p.t_move),
            t_ramp: lift("t_ramp", p.t_ramp),
            dead_length: lift("dead_length", p.dead_length),
            stroke: lift("stroke", p.stroke),
            bulk_modulus: lift("bulk_modulus", p.bulk_modulus),
            density: lift("density", p.density),
            viscosity_cst: lift("viscosity_cst", p.viscosity_cst),
            k_delta: lift("k_delta", p.k_delta),
            k_l: lift("k_l", p.k_l),
            p_back: lift("p_back", p.p_back),
            air_fraction: lift("air_fraction", p.air_fraction),
            polytropic_index: lift("polytropic_index", p.polytropic_index),
            p_atm: lift("p_atm", p.p_atm),
            wall_compliance: lift("wall_compliance", p.wall_compliance),
            leak_internal: lift("leak_internal", p.leak_internal),
            leak_external_lower: lift("leak_external_lower", p.leak_external_lower),
            leak_external_upper: lift("leak_external_upper", p.leak_external_upper),
            vent_conductance: lift("vent_conductance", p.vent_conductance),
            friction_viscous: lift("friction_viscous", p.friction_viscous),
        }
    }
}

/// The linearized hold of one case in the number type `R`: the derived quantities, the matrix A
/// and k_hyd, by the same operations in the same order as [`Cylinder`]'s derivation (so with
/// `R = f64` the bits of the output columns; with `R = Dual` their exact derivatives).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldSystem<R> {
    /// The right-hand side's coefficients ([`Cylinder::coeffs`] for `R = f64`).
    pub coeffs: Coeffs<R>,
    /// x* = x_nom.
    pub x_nominal: R,
    /// The initial static pressures (p_L*, p_U*).
    pub p_static: (R, R),
    /// The operating moduli (E_L, E_U) = (E_eff(p_L*), E_eff(p_U*)); (E, E) without air or wall.
    pub moduli: (R, R),
    /// A, row-major ([`hold_matrix`]).
    pub a: [[R; 3]; 3],
    /// k_hyd ([`hydraulic_stiffness`]).
    pub k_hyd: R,
}

/// [`HoldSystem`] of `cyl` with its inputs `q` (the case's direction, hold and which extension
/// terms are on are `cyl`'s: they are not differentiable).
pub fn hold_system<R: Real>(cyl: &Cylinder, q: &HoldInputs<R>) -> HoldSystem<R> {
    let k = |x: f64| R::splat(x);
    let (c0, terms) = (&cyl.coeffs, cyl.terms());
    let sign = cyl.derived.sign;
    // As in `Cylinder::derive`.
    let al = k(PI) * q.bore * q.bore / k(4.0);
    let au = k(PI) * (q.bore * q.bore - q.rod * q.rod) / k(4.0);
    let viscosity = q.viscosity_cst * k(1e-6);
    let damping = k(PI) * q.density * viscosity * q.k_delta * q.k_l * q.bore;
    let x = q.h + k(sign) * q.speed * (q.t_move - q.t_ramp);
    let weight = q.mass * q.g;
    let coeffs = Coeffs {
        sign: k(sign),
        speed: q.speed,
        dead: q.dead_length,
        stroke: q.stroke,
        bulk: q.bulk_modulus,
        area_lower: al,
        area_upper: au,
        weight,
        damping,
        inv_mass: k(1.0) / q.mass,
        terms,
        extended: c0.extended,
        stribeck: c0.stribeck,
        air_fraction: q.air_fraction,
        inv_polytropic: k(1.0) / q.polytropic_index,
        p_atm: q.p_atm,
        wall_compliance: q.wall_compliance,
        leak_internal: q.leak_internal,
        leak_external_lower: q.leak_external_lower,
        leak_external_upper: q.leak_external_upper,
        vent_conductance: q.vent_conductance,
        p_tank: k(c0.p_tank),
        friction_coulomb: k(c0.friction_coulomb),
        friction_pressure: k(c0.friction_pressure),
        stribeck_gain: k(c0.stribeck_gain),
        inv_v_stribeck: k(c0.inv_v_stribeck),
        inv_v_coulomb: k(c0.inv_v_coulomb),
        friction_viscous: q.friction_viscous,
        stop_stiffness: k(c0.stop_stiffness),
        stop_damping: k(c0.stop_damping),
    };
    // As in `Cylinder::volume_lower`, `volume_upper`, `initial_state`.
    let vl = al * (x + q.dead_length);
    let vu = au * (q.stroke - x + q.dead_length);
    let p_static = ((q.mass * q.g + q.p_back * au) / al, q.p_back);
    let (m, e, zero) = (q.mass, q.bulk_modulus, k(0.0));
    if !terms.any() {
        // The paper's A and k_hyd (MODEL.md).
        let c = damping;
        return HoldSystem {
            coeffs,
            x_nominal: x,
            p_static,
            moduli: (e, e),
            a: [[-c / m, al / m, -au / m], [-e * al / vl, zero, zero], [e * au / vu, zero, zero]],
            k_hyd: e * (al * al / vl + au * au / vu),
        };
    }
    let moduli = if terms.compliance() {
        (effective_modulus(&coeffs, p_static.0), effective_modulus(&coeffs, p_static.1))
    } else {
        (e, e)
    };
    let (el, eu) = moduli;
    let c = damping + q.friction_viscous;
    let (ci, cel, ceu) = (q.leak_internal, q.leak_external_lower, q.leak_external_upper);
    let gv = if cyl.inputs.hold == Hold::RodVented { q.vent_conductance } else { zero };
    let a = [
        [-c / m, al / m, -au / m],
        [-el * al / vl, -el * (ci + cel) / vl, el * ci / vl],
        [eu * au / vu, eu * ci / vu, -eu * (ci + ceu + gv) / vu],
    ];
    let k_hyd = if terms.compliance() { el * (al * al) / vl + eu * (au * au) / vu } else { e * (al * al / vl + au * au / vu) };
    HoldSystem { coeffs, x_nominal: x, p_static, moduli, a, k_hyd }
}

/// [`hold_system`] of `cyl` in [`f64`].
pub fn hold_system_f64(cyl: &Cylinder) -> HoldSystem<f64> {
    hold_system(cyl, &HoldInputs::new(&cyl.inputs, |_, v| v))
}

/// The operating moduli (E_L, E_U) = (E_eff(p_L*), E_eff(p_U*)) at the initial static pressures
/// p_L* = (m g + p_b A_U)/A_L, p_U* = p_b (MODEL.md, "Linearization with extension terms");
/// (E, E) without air or wall.
pub fn operating_moduli(cyl: &Cylinder) -> (f64, f64) {
    hold_system_f64(cyl).moduli
}

/// The 3×3 matrix A at x* = x_nom, row-major ([`hold_system`]). With any extension term on, the
/// matrix of MODEL.md's "Linearization with extension terms":
///
/// ```text
///     [ −(c + f_v)/m      A_L/m                   −A_U/m                      ]
///     [ −E_L A_L/V_L      −E_L (C_i + C_eL)/V_L    E_L C_i/V_L                ]
///     [  E_U A_U/V_U       E_U C_i/V_U            −E_U (C_i + C_eU + G_v)/V_U ]
/// ```
///
/// G_v = G with `hold = "rod_vented"`, else 0. Coulomb/Stribeck friction and end stops are not
/// in it (non-smooth). Else the paper's.
pub fn hold_matrix(cyl: &Cylinder) -> [[f64; 3]; 3] {
    hold_system_f64(cyl).a
}

/// k_hyd = E (A_L²/V_L(x*) + A_U²/V_U(x*)), N/m; with air or wall compliance
/// k_hyd = E_L A_L²/V_L + E_U A_U²/V_U ([`hold_system`]).
pub fn hydraulic_stiffness(cyl: &Cylinder) -> f64 {
    hold_system_f64(cyl).k_hyd
}

/// The linear columns (k_hyd, f_n_lin, f_d_lin, zeta_lin) of `cyl` as [`Dual`]s: their values
/// and their exact derivatives with respect to the numeric input `key` (a key of the key
/// table; one the hold does not depend on gives derivative 0).
///
/// A along `key` is [`hold_system`] on duals. Of its eigenvalues, sorted by [`analyse`]'s rule,
/// λ3 is real; with the characteristic polynomial p(λ) = λ³ − tr λ² + m₂ λ − det (m₂ the sum
/// of the principal 2×2 minors), dλ3 = (tr' λ3² − m₂' λ3 + det') / p'(λ3), and the pair's sum
/// and product are s = tr − λ3 and P = λ1 λ2 = m₂ − λ3 s. Then ω_n = √P, ζ = −s/(2 ω_n),
/// f_n = ω_n/2π and f_d = f_n √(1 − ζ²) (0 for an overdamped pair), as in [`analyse`], each
/// with its derivative by the chain rule.
pub fn analyse_dual(cyl: &Cylinder, key: &str) -> Result<[Dual; 4], EigenError> {
    let q = HoldInputs::new(&cyl.inputs, |k, v| if k == key { Dual::variable(v) } else { Dual::constant(v) });
    let sys = hold_system(cyl, &q);
    let a = sys.a;
    let values = a.map(|r| r.map(|x| x.v));
    let eig = eigenvalues(cyl, values)?;
    let tr = a[0][0] + a[1][1] + a[2][2];
    let m2 = (a[0][0] * a[1][1] - a[0][1] * a[1][0]) + (a[0][0] * a[2][2] - a[0][2] * a[2][0]) + (a[1][1] * a[2][2] - a[1][2] * a[2][1]);
    let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    let l3 = eig[2].re;
    let dp = 3.0 * l3 * l3 - 2.0 * tr.v * l3 + m2.v;
    let l3 = Dual { v: l3, d: (tr.d * l3 * l3 - m2.d * l3 + det.d) / dp };
    let s = tr - l3;
    let prod = m2 - l3 * s;
    let omega = prod.max(Dual::constant(0.0)).sqrt();
    let zeta = -s / (Dual::constant(2.0) * omega);
    let f_n = omega / Dual::constant(2.0 * PI);
    let f_d = if zeta.v < 1.0 { f_n * (Dual::constant(1.0) - zeta * zeta).sqrt() } else { Dual::constant(0.0) };
    Ok([sys.k_hyd, f_n, f_d, zeta])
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

/// Sort eigenvalues by docs/MODEL.md's (Model extensions) rule: with a complex-conjugate pair, eig1 is its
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
/// With any extension term on (docs/MODEL.md, "Model extensions: Linearization with extension terms"): sorted by
/// [`sort_eigenvalues_extended`], ω_n = √(λ1 λ2), ζ = −(λ1 + λ2)/(2 ω_n), f_d = f_n √(max(0, 1 − ζ²)).
/// Without, MODEL.md's rule and formulas, unchanged.
pub fn analyse(cyl: &Cylinder) -> Result<Linear, EigenError> {
    let sys = hold_system_f64(cyl);
    let ev = eigenvalues(cyl, sys.a)?;
    if cyl.terms().any() {
        let eig = ev;
        let (l1, l2) = (eig[0], eig[1]);
        let omega_n = (l1 * l2).re.max(0.0).sqrt();
        let zeta = -(l1 + l2).re / (2.0 * omega_n);
        let f_n = omega_n / (2.0 * PI);
        return Ok(Linear {
            k_hyd: sys.k_hyd,
            f_n_lin: f_n,
            f_d_lin: f_n * (1.0 - zeta * zeta).max(0.0).sqrt(),
            zeta_lin: zeta,
            eig,
        });
    }
    let eig = ev;
    let (l1, l2) = (eig[0], eig[1]);
    // For a conjugate pair λ1 λ2 = |λ|² = ω_n² and −(λ1 + λ2) = 2 ζ ω_n; for a real
    // (overdamped) pair the same two relations define ω_n and ζ.
    let omega_n = (l1 * l2).re.max(0.0).sqrt();
    let zeta = -(l1 + l2).re / (2.0 * omega_n);
    Ok(Linear {
        k_hyd: sys.k_hyd,
        f_n_lin: omega_n / (2.0 * PI),
        f_d_lin: l1.im.abs() / (2.0 * PI),
        zeta_lin: zeta,
        eig,
    })
}

/// The eigenvalues of A (the hold matrix of `cyl`) with faer, sorted by MODEL.md's rule
/// ([`sort_eigenvalues`], with any extension term on [`sort_eigenvalues_extended`]).
fn eigenvalues(cyl: &Cylinder, mut a: [[f64; 3]; 3]) -> Result<[c64; 3], EigenError> {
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
    Ok(if cyl.terms().any() { sort_eigenvalues_extended([ev[0], ev[1], ev[2]]) } else { sort_eigenvalues([ev[0], ev[1], ev[2]]) })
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
