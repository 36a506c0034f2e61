//! A design: the list of runs of a study, decoded lazily by run id.
//!
//! Today's grid plan ([`super::grid::GridDesign`]) is one implementation; a sampling design
//! (Saltelli/Sobol', Morris, local) is another. The runner and the dataset see only this trait
//! (through [`super::Plan`]), so a new design is one new file.

use super::spec::{Spec, SpecError};
use crate::model::{ParamError, Params, Value};

/// The runs of a study.
pub trait Design: Send + Sync + std::fmt::Debug {
    /// What kind of design this is (`grid`, …), for the dataset's metadata.
    fn kind(&self) -> &'static str;

    /// Points in the design, valid or not: one past the largest run_id.
    fn total(&self) -> u64;

    /// Points dropped as invalid (`skip_invalid`); 0 when none are.
    fn n_invalid(&self) -> u64 {
        0
    }

    /// Whether `run_id` is a run of this design (in range and not dropped).
    fn is_valid(&self, run_id: u64) -> bool;

    /// The parameters of `run_id`: model defaults, `[base]`, then the design's own values.
    /// Panics if `run_id >= total()`.
    fn params(&self, run_id: u64) -> Params;

    /// The design's own values of `run_id` (key, value), in the order the spec gives them.
    fn point(&self, run_id: u64) -> Vec<(&'static str, Value)>;

    /// A point's `ParamError` as a spec error naming the file, the line and the key that caused
    /// it, with the run id and the point's values.
    fn explain(&self, spec: &Spec, run_id: u64, err: &ParamError) -> SpecError;

    /// The design's part of `hydrosweep plan`'s summary.
    fn describe(&self, spec: &Spec, out: &mut String);

    /// Where a sampling design's run comes from (its `sa_*` columns); `None` for a grid.
    fn tag(&self, _run_id: u64) -> Option<RowTag> {
        None
    }

    /// The concrete design, for callers that need its own API (a grid's blocks).
    fn as_any(&self) -> &dyn std::any::Any;
}

/// The provenance of one run of a sampling design: the dataset's `sa_sample`, `sa_matrix` and
/// `sa_factor` columns.
#[derive(Debug, Clone, PartialEq)]
pub struct RowTag {
    /// Sobol': the base point j; Morris: the trajectory; local: 0.
    pub sample: u64,
    /// `A`, `B`, `AB`, `BA`, `morris` or `local`.
    pub matrix: &'static str,
    /// The factor swapped (AB/BA), moved (Morris) or perturbed (local); `None` otherwise.
    pub factor: Option<String>,
}
