//! The plan of a study: its spec and its design, and everything the runner asks of them.

use super::design::Design;
use super::grid::GridDesign;
use super::sensitivity::SensitivityDesign;
use super::spec::{OutputSettings, Spec, SpecError};
use crate::model::{Cylinder, OilCatalog, ParamError, Params, Value};
use crate::simulate::SolverSettings;
use std::fmt::Write as _;

/// A validated study: the spec and its lazily decoded design.
#[derive(Debug)]
pub struct Plan {
    spec: Spec,
    design: Box<dyn Design>,
}

impl Plan {
    /// Read a spec file and build its plan.
    pub fn from_file(path: impl AsRef<std::path::Path>, yes: bool) -> Result<Plan, SpecError> {
        Plan::new(Spec::from_file(path)?, yes)
    }

    /// [`Plan::from_file`], with `allow_implausible` (the `--allow-implausible` flag) over the
    /// spec's own setting.
    pub fn from_file_allowing(path: impl AsRef<std::path::Path>, yes: bool, allow_implausible: bool) -> Result<Plan, SpecError> {
        let mut spec = Spec::from_file(path)?;
        spec.allow_implausible |= allow_implausible;
        Plan::new(spec, yes)
    }

    /// Build the plan of `spec` and check every point. `yes` lifts the
    /// [`MAX_RUNS`](super::grid::MAX_RUNS) limit.
    pub fn new(spec: Spec, yes: bool) -> Result<Plan, SpecError> {
        spec.check_plausible()?;
        let design: Box<dyn Design> = match spec.sensitivity {
            Some(_) => Box::new(SensitivityDesign::new(&spec, yes)?),
            None => Box::new(GridDesign::new(&spec, yes)?),
        };
        Ok(Plan { spec, design })
    }

    /// The spec.
    pub fn spec(&self) -> &Spec {
        &self.spec
    }

    /// The design.
    pub fn design(&self) -> &dyn Design {
        &*self.design
    }

    /// The grid design, when the spec is a grid.
    pub fn grid(&self) -> Option<&GridDesign> {
        self.design.as_any().downcast_ref::<GridDesign>()
    }

    /// The sensitivity design, when the spec is a sensitivity study.
    pub fn sensitivity(&self) -> Option<&SensitivityDesign> {
        self.design.as_any().downcast_ref::<SensitivityDesign>()
    }

    /// Points in the design, valid or not (one past the largest run_id).
    pub fn total(&self) -> u64 {
        self.design.total()
    }

    /// Invalid points dropped by `skip_invalid` (0 without it).
    pub fn n_invalid(&self) -> u64 {
        self.design.n_invalid()
    }

    /// Valid runs.
    pub fn len(&self) -> u64 {
        self.total() - self.n_invalid()
    }

    /// Whether the plan has no valid run.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether `run_id` is a run of this plan (in range and not skipped).
    pub fn is_valid(&self, run_id: u64) -> bool {
        self.design.is_valid(run_id)
    }

    /// The valid run_ids, ascending.
    pub fn run_ids(&self) -> impl Iterator<Item = u64> + '_ {
        (0..self.total()).filter(move |&id| self.is_valid(id))
    }

    /// The valid run_id of rank `rank` (0-based among the valid runs, ascending), without
    /// listing the others: O(1) when every point is valid, a bitmap index otherwise. Panics if
    /// `rank >= len()`.
    pub fn nth_run(&self, rank: u64) -> u64 {
        assert!(rank < self.len(), "rank {rank} is outside the plan ({} runs)", self.len());
        if self.n_invalid() == 0 {
            return rank;
        }
        match self.grid() {
            Some(g) => g.select(rank),
            None => self.run_ids().nth(rank as usize).expect("rank below len"),
        }
    }

    /// The valid run_ids of ranks `[first, first + count)` (cut at the end of the plan).
    pub fn runs_from(&self, first: u64, count: u64) -> Vec<u64> {
        let end = first.saturating_add(count).min(self.len());
        if first >= end {
            return Vec::new();
        }
        if self.n_invalid() == 0 {
            return (first..end).collect();
        }
        let start = self.nth_run(first);
        (start..self.total()).filter(|&id| self.is_valid(id)).take((end - first) as usize).collect()
    }

    /// The design's own values of `run_id`. Panics if `run_id >= total()`.
    pub fn point(&self, run_id: u64) -> Vec<(&'static str, Value)> {
        self.design.point(run_id)
    }

    /// The parameters of `run_id`. Panics if `run_id >= total()`.
    pub fn params(&self, run_id: u64) -> Params {
        self.design.params(run_id)
    }

    /// The resolved case of `run_id` (an `Err` only for a point skipped as invalid).
    /// Panics if `run_id >= total()`.
    pub fn case(&self, run_id: u64) -> Result<Cylinder, ParamError> {
        self.params(run_id).resolve(self.oils())
    }

    /// A point's error as a spec error naming the file, line and key.
    pub fn explain(&self, run_id: u64, err: &ParamError) -> SpecError {
        self.design.explain(&self.spec, run_id, err)
    }

    /// The oils the spec can name.
    pub fn oils(&self) -> &OilCatalog {
        &self.spec.oils
    }

    /// The solver settings.
    pub fn solver(&self) -> &SolverSettings {
        &self.spec.solver
    }

    /// The output settings.
    pub fn output(&self) -> &OutputSettings {
        &self.spec.output
    }

    /// A human-readable summary for `hydrosweep plan`.
    pub fn describe(&self) -> String {
        let s = &self.spec;
        let mut out = String::new();
        let _ = writeln!(out, "spec: {} ({})", s.name, s.file.display());
        if let Some(d) = &s.description {
            let _ = writeln!(out, "  {d}");
        }
        let _ = writeln!(out, "sha256: {}", s.sha256);
        self.design.describe(s, &mut out);
        let v = &s.solver;
        let _ = writeln!(
            out,
            "solver: {} rtol = {:e}, atol_x = {:e}, atol_v = {:e}, atol_p = {:e}, max_steps = {}",
            v.method.as_str(),
            v.rtol,
            v.atol_x,
            v.atol_v,
            v.atol_p,
            v.max_steps
        );
        let _ = writeln!(out, "output: timeseries = {}, sample_dt = {} s", s.output.timeseries, s.output.sample_dt);
        out
    }
}
