//! Exact derivatives of the linear columns (`k_hyd`, `f_n_lin`, `f_d_lin`, `zeta_lin`) with
//! respect to any numeric input, by forward-mode dual numbers ([`Dual`], which implements the
//! model's number type `Real`) through the model's own linearization,
//! [`crate::model::linear::hold_system`]: the derived quantities, the operating moduli of air
//! and wall compliance, leakage, the vent and f_v, the hold matrix A and k_hyd are the same
//! source as the output columns, evaluated on duals; the eigenvalues' derivatives come from the
//! characteristic polynomial of A ([`crate::model::linear::analyse_dual`]). So every extension
//! term of MODEL.md that enters the linear columns enters their derivatives.
//!
//! The local analysis reports the exact derivative as an elasticity (θ/y)·dy/dθ, comparable
//! with the central-difference elasticity. Coulomb/Stribeck friction and end stops do not enter
//! the linear columns (MODEL.md), so their keys have derivative 0.

pub use crate::model::physics::Dual;
use crate::model::{Cylinder, KeyValue};

/// The linear outputs with a closed form.
pub const EXACT_OUTPUTS: [&str; 4] = ["k_hyd", "f_n_lin", "f_d_lin", "zeta_lin"];

/// (k_hyd, f_n_lin, f_d_lin, zeta_lin) of `cyl` and their derivatives with respect to the
/// numeric input `factor` (a key of the key table; a key the hold does not depend on, or a
/// non-numeric one, gives derivatives 0). NaN values if the eigenvalues cannot be computed.
pub fn linear_duals(cyl: &Cylinder, factor: &str) -> [Dual; 4] {
    crate::model::linear::analyse_dual(cyl, factor).unwrap_or([Dual { v: f64::NAN, d: f64::NAN }; 4])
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
