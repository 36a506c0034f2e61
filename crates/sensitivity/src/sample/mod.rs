//! Sensitivity designs: lazy, random-access row generators.
//!
//! A design never stores its rows: [`SobolDesign::row`], [`MorrisDesign::row`] and
//! [`LocalDesign::row`] compute row `run_id` on demand in O(D · log N) (Sobol'), O(D)
//! (Morris) or O(D) (local) time, so a 10⁶-run design costs a few kilobytes. Rows know where
//! they come from ([`RowMeta`]: base sample or trajectory, [`Matrix`], factor), which the
//! dataset stores as `sa_sample`, `sa_matrix`, `sa_factor` and the estimators rely on.
//!
//! Row layouts are SALib's, so a dataset's rows (ordered by `run_id`) can be fed to
//! `SALib.analyze.sobol.analyze` / `SALib.analyze.morris.analyze` as they are.
//!
//! One file per method, as SALib's `sample/`: [`saltelli`] (Sobol' indices), [`morris`]
//! (elementary effects), [`local`] (central differences); the row provenance they share
//! ([`Matrix`], [`RowMeta`], [`Row`]) is here. The estimators are in [`super::analyze`].

use serde::Serialize;

use super::SensitivityError;

pub mod local;
pub mod morris;
pub mod saltelli;

pub use local::{LocalDesign, LocalRow, Side, DEFAULT_LOCAL_STEP};
pub use morris::{MorrisDesign, Trajectory};
pub use saltelli::{replicate_seed, SaltelliLayout, SobolDesign};

/// Which part of a design a row belongs to (the dataset's `sa_matrix` column).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Matrix {
    /// Saltelli matrix A (first D columns of the 2D-dimensional Sobol' point).
    A,
    /// Saltelli matrix B (last D columns).
    B,
    /// A with column `factor` taken from B.
    AB,
    /// B with column `factor` taken from A (second order only).
    BA,
    /// A point of a Morris trajectory.
    Morris,
    /// A point of a local (finite-difference) design.
    Local,
}

impl Matrix {
    /// The label stored in the dataset: `A`, `B`, `AB`, `BA`, `morris`, `local`.
    pub fn as_str(self) -> &'static str {
        match self {
            Matrix::A => "A",
            Matrix::B => "B",
            Matrix::AB => "AB",
            Matrix::BA => "BA",
            Matrix::Morris => "morris",
            Matrix::Local => "local",
        }
    }
}

impl std::fmt::Display for Matrix {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Provenance of one row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct RowMeta {
    /// The row's index in the design (the dataset's `run_id`).
    pub run_id: u64,
    /// Sobol': base point `j`; Morris: trajectory; local: 0.
    pub sample: u64,
    /// The matrix (or design kind) of the row.
    pub matrix: Matrix,
    /// The factor that differs from the row's reference: the AB/BA column (the group, in a grouped
    /// Sobol' design), the factor a
    /// Morris step moved, the factor a local row perturbs; `None` for A, B, the first point
    /// of a trajectory and the local base point.
    pub factor: Option<usize>,
}

/// One row of a unit-cube design: provenance plus coordinates in [0, 1]^D.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Provenance.
    pub meta: RowMeta,
    /// Unit-cube coordinates, one per factor (map through [`crate::Factor::ppf`]).
    pub unit: Vec<f64>,
}

fn out_of_range(id: u64, len: u64) -> SensitivityError {
    SensitivityError::RowOutOfRange { id, len }
}
