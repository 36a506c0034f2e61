//! Local derivatives and elasticities by central differences.

use serde::Serialize;

use crate::sample::{LocalDesign, Side};
use crate::SensitivityError;

/// Local derivatives of one output at the base point of a [`LocalDesign`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LocalSensitivity {
    /// The output's name.
    pub output: String,
    /// The output at the base point.
    pub y0: f64,
    /// ∂y/∂θ_i by central differences, (y₊ − y₋)/(θ₊ − θ₋); NaN where a perturbed run failed.
    pub derivative: Vec<f64>,
    /// Elasticity ∂ln y/∂ln θ_i = (θ_i / y0) ∂y/∂θ_i; NaN where a perturbed run failed or
    /// y0 = 0. The (θ/y) dy/dθ form stays defined for negative outputs and factors.
    pub elasticity: Vec<f64>,
    /// Factors whose −step or +step run failed.
    pub n_failed: usize,
}

/// Central-difference derivatives and elasticities of one output from the 1 + 2D rows of
/// `design` (`y` in `run_id` order). Second-order accurate: the error is O(h²) plus noise
/// / h (see [`crate::DEFAULT_LOCAL_STEP`]).
pub fn local_elasticities(
    output: &str,
    design: &LocalDesign,
    y: &[f64],
) -> Result<LocalSensitivity, SensitivityError> {
    if y.len() as u64 != design.len() {
        return Err(SensitivityError::LengthMismatch {
            output: output.to_string(),
            got: y.len(),
            expected: format!("{} (1 + 2D rows)", design.len()),
        });
    }
    let y0 = y[0];
    if !y0.is_finite() {
        return Err(SensitivityError::NoValidSamples { output: output.to_string(), n: 1 });
    }
    let mut n_failed = 0;
    let mut derivative = Vec::with_capacity(design.dims());
    let mut elasticity = Vec::with_capacity(design.dims());
    for i in 0..design.dims() {
        let (ym, yp) = (y[1 + 2 * i], y[2 + 2 * i]);
        if !(ym.is_finite() && yp.is_finite()) {
            n_failed += 1;
            derivative.push(f64::NAN);
            elasticity.push(f64::NAN);
            continue;
        }
        // Divide by the step actually taken (θ(1±h) rounded), not by 2hθ.
        let dtheta = design.value(i, Side::Plus) - design.value(i, Side::Minus);
        let g = (yp - ym) / dtheta;
        derivative.push(g);
        elasticity.push(if y0 == 0.0 { f64::NAN } else { g * design.base()[i] / y0 });
    }
    Ok(LocalSensitivity { output: output.to_string(), y0, derivative, elasticity, n_failed })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_on_power_law() {
        // y = 3 θ0^2 θ1^-0.5: elasticities 2 and -0.5, to O(h²).
        let des = LocalDesign::new(vec!["a".into(), "b".into()], vec![2.0, 5.0], 2e-3).unwrap();
        let y: Vec<f64> = (0..des.len())
            .map(|id| {
                let v = des.row(id).unwrap().values;
                3.0 * v[0].powi(2) * v[1].powf(-0.5)
            })
            .collect();
        let r = local_elasticities("y", &des, &y).unwrap();
        assert!((r.elasticity[0] - 2.0).abs() < 1e-9, "{:?}", r.elasticity);
        assert!((r.elasticity[1] + 0.5).abs() < 1e-5, "{:?}", r.elasticity);
        let mut y2 = y.clone();
        y2[3] = f64::NAN;
        let r = local_elasticities("y", &des, &y2).unwrap();
        assert_eq!(r.n_failed, 1);
        assert!(r.elasticity[1].is_nan() && r.elasticity[0].is_finite());
        y2[0] = f64::NAN;
        assert!(local_elasticities("p_max", &des, &y2).unwrap_err().to_string().contains("p_max"));
    }
}
