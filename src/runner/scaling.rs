//! The scaling benchmark (`hydrosweep bench`): the standard workload ([`crate::bench`]) on one
//! thread and on many, measured side by side.

use crate::bench::{self, Measurement};
use crate::error::Error;
use crate::model::Cylinder;
use crate::simulate::SolverSettings;

/// The workload's cases with overrides, and the extension terms that are on in any of them.
#[derive(Debug, Clone)]
pub struct Workload {
    /// The cases, resolved.
    pub cases: Vec<Cylinder>,
    /// The extension terms on in any case, in first-appearance order (the overrides apply to
    /// all cases alike); empty for the paper model.
    pub terms: Vec<&'static str>,
}

impl Workload {
    /// The standard workload repeated or cut to `runs` transients, with `overrides` (key, value
    /// as text) over every case ([`bench::workload_cases_with`]; a bad override names `--set`).
    pub fn new(runs: Option<usize>, overrides: &[(String, String)]) -> Result<Workload, Error> {
        if runs == Some(0) {
            return Err(Error::flag("--runs", "0 is outside the allowed range [1, inf)"));
        }
        let cases = bench::workload_cases_with(runs, overrides).map_err(|e| Error::flag("--set", e.to_string()))?;
        let mut terms: Vec<&'static str> = Vec::new();
        for c in &cases {
            for n in c.terms().names() {
                if !terms.contains(&n) {
                    terms.push(n);
                }
            }
        }
        Ok(Workload { cases, terms })
    }
}

/// The median measurements on one thread and on `threads`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scaling {
    /// The median of the passes on one thread.
    pub one: Measurement,
    /// The median of the passes on `threads` threads.
    pub many: Measurement,
}

impl Scaling {
    /// Throughput on many threads over that on one.
    pub fn speedup(&self) -> f64 {
        self.many.transients_per_s() / self.one.transients_per_s()
    }
}

/// Warm up (page in, thread pools) on up to 200 cases, then `repeat` (at least 1) passes on one
/// thread and on `threads`, interleaved; the median of each.
pub fn measure_scaling(cases: &[Cylinder], settings: &SolverSettings, threads: usize, repeat: usize) -> Scaling {
    let _ = bench::measure(&cases[..cases.len().min(200)], settings, threads);
    let mut one = Vec::new();
    let mut many = Vec::new();
    for _ in 0..repeat.max(1) {
        one.push(bench::measure(cases, settings, 1));
        many.push(bench::measure(cases, settings, threads));
    }
    let med = |mut v: Vec<Measurement>| {
        v.sort_by(|a, b| a.seconds.total_cmp(&b.seconds));
        v[v.len() / 2]
    };
    Scaling { one: med(one), many: med(many) }
}
