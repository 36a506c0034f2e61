//! Exact derivatives of the linear columns (`k_hyd`, `f_n_lin`, `f_d_lin`, `zeta_lin`) with
//! respect to any numeric input, by forward-mode dual numbers through the closed form of
//! [`crate::model::linear`]:
//!
//! ```text
//! A_L = π D²/4,  A_U = π (D² − d²)/4,  x* = H + s v_s (T − τ),
//! V_L = A_L (x* + L0),  V_U = A_U (S − x* + L0),  k_hyd = E (A_L²/V_L + A_U²/V_U),
//! c = π ρ ν k_δ k_l D,  ω_n = √(k/m),  ζ = c / (2√(k m)),  f_n = ω_n/2π,  f_d = f_n √(1 − ζ²).
//! ```
//!
//! The columns themselves come from the eigenvalues (`linear::analyse`), which agree with the
//! closed form to rounding; the local analysis reports the exact derivative as an elasticity
//! (θ/y)·dy/dθ, comparable with the central-difference elasticity.

use crate::model::{Cylinder, KeyValue};
use std::f64::consts::PI;
use std::ops::{Add, Div, Mul, Sub};

/// The linear outputs with a closed form.
pub const EXACT_OUTPUTS: [&str; 4] = ["k_hyd", "f_n_lin", "f_d_lin", "zeta_lin"];

/// A dual number v + d ε (ε² = 0): the value and its derivative along one input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual {
    /// Value.
    pub v: f64,
    /// Derivative.
    pub d: f64,
}

impl Dual {
    fn c(v: f64) -> Dual {
        Dual { v, d: 0.0 }
    }
    fn sqrt(self) -> Dual {
        let s = self.v.sqrt();
        Dual { v: s, d: self.d / (2.0 * s) }
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual { v: self.v + o.v, d: self.d + o.d }
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual { v: self.v - o.v, d: self.d - o.d }
    }
}
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual { v: self.v * o.v, d: self.d * o.v + self.v * o.d }
    }
}
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        Dual { v: self.v / o.v, d: (self.d * o.v - self.v * o.d) / (o.v * o.v) }
    }
}

/// (k_hyd, f_n_lin, f_d_lin, zeta_lin) of `cyl` and their derivatives with respect to the
/// numeric input `factor` (a key of the key table; a key the hold does not depend on, or a
/// non-numeric one, gives derivatives 0).
pub fn linear_duals(cyl: &Cylinder, factor: &str) -> [Dual; 4] {
    let p = &cyl.inputs;
    let get = |key: &str| -> Dual {
        let v = match p.get(key) {
            Some(KeyValue::Num(x)) => x,
            _ => f64::NAN,
        };
        Dual { v, d: if key == factor { 1.0 } else { 0.0 } }
    };
    let s = Dual::c(cyl.derived.sign);
    let (bore, rod) = (get("bore"), get("rod"));
    let q = Dual::c(PI / 4.0);
    let al = q * bore * bore;
    let au = q * (bore * bore - rod * rod);
    let x = get("H") + s * get("speed") * (get("t_move") - get("t_ramp"));
    let l0 = get("dead_length");
    let vl = al * (x + l0);
    let vu = au * (get("stroke") - x + l0);
    let k = get("bulk_modulus") * (al * al / vl + au * au / vu);
    let c = Dual::c(PI) * get("density") * get("viscosity_cst") * Dual::c(1e-6) * get("k_delta") * get("k_l") * bore;
    let m = get("mass");
    let omega = (k / m).sqrt();
    let zeta = c / (Dual::c(2.0) * (k * m).sqrt());
    let f_n = omega / Dual::c(2.0 * PI);
    let f_d = if zeta.v < 1.0 { f_n * (Dual::c(1.0) - zeta * zeta).sqrt() } else { Dual::c(0.0) };
    [k, f_n, f_d, zeta]
}

/// The exact elasticity (θ/y)·dy/dθ of linear output `output` (one of [`EXACT_OUTPUTS`])
/// with respect to input `factor` at `cyl`; `None` for another output.
pub fn exact_elasticity(cyl: &Cylinder, output: &str, factor: &str) -> Option<f64> {
    let i = EXACT_OUTPUTS.iter().position(|o| *o == output)?;
    let y = linear_duals(cyl, factor)[i];
    let theta = match cyl.inputs.get(factor) {
        Some(KeyValue::Num(x)) => x,
        _ => return Some(f64::NAN),
    };
    Some(if y.v == 0.0 { f64::NAN } else { theta * y.d / y.v })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Direction, OilCatalog, Params};

    #[test]
    fn closed_form_values_match_the_linear_analysis() {
        let cyl = Params::new(5.0, Direction::Hoist).resolve(&OilCatalog::default()).unwrap();
        let lin = crate::model::linear::analyse(&cyl).unwrap();
        let d = linear_duals(&cyl, "bore");
        for (got, want) in d.iter().zip([lin.k_hyd, lin.f_n_lin, lin.f_d_lin, lin.zeta_lin]) {
            assert!((got.v / want - 1.0).abs() < 1e-9, "{got:?} vs {want}");
        }
        // k ∝ E: elasticity exactly 1; ω_n ∝ m^-1/2; ζ ∝ k_delta.
        assert!((exact_elasticity(&cyl, "k_hyd", "bulk_modulus").unwrap() - 1.0).abs() < 1e-14);
        assert!((exact_elasticity(&cyl, "f_n_lin", "mass").unwrap() + 0.5).abs() < 1e-14);
        assert!((exact_elasticity(&cyl, "zeta_lin", "k_delta").unwrap() - 1.0).abs() < 1e-14);
        assert_eq!(exact_elasticity(&cyl, "k_hyd", "g").unwrap(), 0.0);
        assert!(exact_elasticity(&cyl, "x_stop", "bore").is_none());
    }
}
