//! The local (one-at-a-time, central-difference) design around a base point.

use serde::Serialize;

use super::{out_of_range, Matrix, RowMeta};
use crate::{FactorValue, SensitivityError, Support};

/// Default relative step h of [`LocalDesign`]: 2·10⁻³.
///
/// Central differences `(y(θ(1+h)) − y(θ(1−h))) / (2hθ)` have truncation error
/// ≈ h²·|θ³ y'''| / 6 and, with output noise of relative size ε, noise error ≈ ε / h (relative
/// to y / θ). Their sum is smallest at h* = (3ε / c)^{1/3} with c = |θ³ y''' / y| of order 1
/// for smooth physics, giving an error of order ε^{2/3}. The simulation's outputs carry the
/// integrator's relative error, rtol = 2·10⁻⁸ per step, i.e. ε ≈ 10⁻⁸ … 10⁻⁷ once
/// accumulated and measured (peak times, zero crossings): h* ≈ 3·10⁻³ … 7·10⁻³. We take
/// h = 2·10⁻³, at the small end because the cube root makes the noise side forgiving, while
/// a nearly-discontinuous metric (a peak changing identity) is less likely to be straddled:
/// the elasticity error is then ≈ 10⁻⁶ (truncation) + 5·10⁻⁶ … 5·10⁻⁵ (noise), far below any
/// physical interest. Steps below 10⁻⁴ would let integrator noise dominate; above 10⁻² the
/// truncation error reaches 10⁻⁵ · c and nonlinear factors start to show.
pub const DEFAULT_LOCAL_STEP: f64 = 2e-3;

/// Which side of the base point a local row lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Side {
    /// The base point.
    Base,
    /// θ_i (1 − h).
    Minus,
    /// θ_i (1 + h).
    Plus,
}

/// One row of a local design, in factor units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LocalRow {
    /// Provenance (`matrix` = local, `sample` = 0).
    pub meta: RowMeta,
    /// Which side of the base point.
    pub side: Side,
    /// Factor values (the base point with at most one factor perturbed).
    pub values: Vec<f64>,
}

/// A local (one-at-a-time, central-difference) design around a base point, in factor units:
/// row 0 is the base point, rows 1 + 2i and 2 + 2i perturb factor i to θ_i(1 − h) and
/// θ_i(1 + h). 1 + 2D rows.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalDesign {
    names: Vec<String>,
    base: Vec<f64>,
    step: f64,
}

impl LocalDesign {
    /// A design for the named numeric factors at `base` with relative step `step`
    /// (use [`DEFAULT_LOCAL_STEP`]); base values must be finite and non-zero (the step is
    /// relative), `0 < step < 0.5`.
    pub fn new(names: Vec<String>, base: Vec<f64>, step: f64) -> Result<Self, SensitivityError> {
        if names.is_empty() {
            return Err(SensitivityError::InvalidDesign { reason: "no factors".into() });
        }
        if names.len() != base.len() {
            return Err(SensitivityError::InvalidDesign {
                reason: format!("{} factor names but {} base values", names.len(), base.len()),
            });
        }
        if !(step > 0.0 && step < 0.5) {
            return Err(SensitivityError::InvalidDesign {
                reason: format!("local step {step} must lie in (0, 0.5)"),
            });
        }
        for (name, &x) in names.iter().zip(&base) {
            if !x.is_finite() || x == 0.0 {
                return Err(SensitivityError::InvalidFactor {
                    factor: name.clone(),
                    reason: format!(
                        "local base value {x} must be finite and non-zero (the step is relative)"
                    ),
                });
            }
        }
        Ok(LocalDesign { names, base, step })
    }

    /// Factor names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The base point.
    pub fn base(&self) -> &[f64] {
        &self.base
    }

    /// The relative step h.
    pub fn step(&self) -> f64 {
        self.step
    }

    /// Number of factors D.
    pub fn dims(&self) -> usize {
        self.base.len()
    }

    /// Number of rows 1 + 2D.
    pub fn len(&self) -> u64 {
        1 + 2 * self.base.len() as u64
    }

    /// Never empty; for API symmetry.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The perturbed value of factor `i` on `side`.
    pub fn value(&self, i: usize, side: Side) -> f64 {
        let x = self.base[i];
        match side {
            Side::Base => x,
            Side::Minus => x * (1.0 - self.step),
            Side::Plus => x * (1.0 + self.step),
        }
    }

    /// Checks that the base point and both perturbations of every factor lie in that
    /// factor's support (`supports[i]` for factor i, e.g. from [`crate::Factor::support`]);
    /// the error names the first factor that leaves it.
    pub fn check_within(&self, supports: &[Support]) -> Result<(), SensitivityError> {
        if supports.len() != self.dims() {
            return Err(SensitivityError::InvalidDesign {
                reason: format!("{} supports for {} local factors", supports.len(), self.dims()),
            });
        }
        for (i, sup) in supports.iter().enumerate() {
            for side in [Side::Base, Side::Minus, Side::Plus] {
                let x = self.value(i, side);
                if !sup.contains(&FactorValue::Number(x)) {
                    return Err(SensitivityError::InvalidFactor {
                        factor: self.names[i].clone(),
                        reason: format!(
                            "local value {x} ({side:?} step of {}) lies outside {sup:?}",
                            self.step
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// Row `id`.
    pub fn row(&self, id: u64) -> Result<LocalRow, SensitivityError> {
        if id >= self.len() {
            return Err(out_of_range(id, self.len()));
        }
        let mut values = self.base.clone();
        let (side, factor) = if id == 0 {
            (Side::Base, None)
        } else {
            let i = ((id - 1) / 2) as usize;
            let side = if id % 2 == 1 { Side::Minus } else { Side::Plus };
            values[i] = self.value(i, side);
            (side, Some(i))
        };
        Ok(LocalRow {
            meta: RowMeta { run_id: id, sample: 0, matrix: Matrix::Local, factor },
            side,
            values,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_rows() {
        let des = LocalDesign::new(vec!["H".into(), "k".into()], vec![5.0, -2.0], 1e-2).unwrap();
        assert_eq!(des.len(), 5);
        assert_eq!(des.row(0).unwrap().values, vec![5.0, -2.0]);
        assert_eq!(des.row(1).unwrap().values, vec![5.0 * 0.99, -2.0]);
        assert_eq!(des.row(4).unwrap().values, vec![5.0, -2.0 * 1.01]);
        assert_eq!(des.row(4).unwrap().side, Side::Plus);
        let e = LocalDesign::new(vec!["H".into()], vec![0.0], 1e-2).unwrap_err();
        assert!(e.to_string().contains('H'));
        let wide = Support::Interval { lo: -10.0, hi: 10.0 };
        des.check_within(&[wide.clone(), wide.clone()]).unwrap();
        let tight = Support::Interval { lo: 0.5, hi: 5.0 };
        let e = des.check_within(&[tight, wide]).unwrap_err();
        assert!(e.to_string().contains("`H`"), "{e}");
    }
}
