//! The dataset's accuracy audit (docs/MODEL.md, "The accuracy audit"): after the runs, a sample
//! of them is integrated again at reference settings ([`crate::simulate::audit`]) and every
//! default output's error is written in units of its bound to `DIR/audit.parquet` (a shard:
//! `DIR/audit-shard-I-of-N.parquet`, its own runs), with a checksum record in `DIR/.index/`.
//!
//! The sample is a function of the plan alone: ranks spread evenly over the plan (so over its
//! blocks and, in grid order, over every axis), the same on every shard, each shard auditing
//! those in its own chunks. The file and its checksum record are the dataset layer's
//! (`dataset::audit`). A run is re-run at the dataset's own settings for the comparison
//! (a run's outputs do not depend on its batch, so this is the row the dataset holds).

use super::{Job, RunOptions};
use crate::dataset::audit::{file_name, write};
use crate::error::Error;
use crate::simulate::audit::{self as check, Audit};
use crate::simulate::Workspace;
use rayon::prelude::*;
use std::path::PathBuf;

/// The default audit size of a plan of `runs` runs: one run in 1,000, at least 8 (all of a
/// plan smaller than that). An audited run costs about 20-60 runs at the default settings
/// (the reference and its check at rtol 1e-12 and 1e-13), so this is 2-6 % of the sweep.
pub fn default_count(runs: u64) -> u64 {
    runs.div_ceil(1000).max(8).min(runs)
}

/// The plan ranks of an audit of `n` runs out of `runs`: the middle of each of n equal slices.
pub fn ranks(runs: u64, n: u64) -> Vec<u64> {
    let n = n.min(runs);
    (0..n).map(|j| ((2 * j + 1) as u128 * runs as u128 / (2 * n) as u128) as u64).collect()
}

/// What an audit found.
#[derive(Debug, Clone, PartialEq)]
pub struct AuditSummary {
    /// Runs audited.
    pub runs: usize,
    /// The largest ratio of error to bound (infinite when a reference did not converge).
    pub worst: f64,
    /// The worst ratio per output, in [`check::OUTPUTS`] order.
    pub per_output: Vec<(&'static str, f64)>,
    /// One line per run and output over its bound (or per run whose reference did not converge).
    pub misses: Vec<String>,
    /// The file written.
    pub path: PathBuf,
    /// Wall time of the audit, s.
    pub seconds: f64,
}

impl AuditSummary {
    /// Every ratio at most 1.
    pub fn passed(&self) -> bool {
        self.worst <= 1.0
    }
}

impl std::fmt::Display for AuditSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let per: Vec<String> = self.per_output.iter().map(|(o, w)| format!("{o} {w:.2e}")).collect();
        write!(
            f,
            "accuracy audit: {} runs re-run at reference settings in {:.2} s, worst ratio to bound {:.3e} ({}); {}",
            self.runs,
            self.seconds,
            self.worst,
            per.join(", "),
            self.path.display()
        )?;
        if !self.misses.is_empty() {
            write!(f, "\naccuracy audit: {} miss(es) of a MODEL.md bound:", self.misses.len())?;
            for m in self.misses.iter().take(20) {
                write!(f, "\n  {m}")?;
            }
            if self.misses.len() > 20 {
                write!(f, "\n  … and {} more (every row is in {})", self.misses.len() - 20, self.path.display())?;
            }
        }
        Ok(())
    }
}

/// Audit this shard's share of the plan's sample and write it. `None` when the audit is off
/// (`[solver] audit = 0`) or the plan is a test function.
pub(super) fn run(job: &Job<'_>, opts: &RunOptions, chunk: usize, pool: &rayon::ThreadPool) -> Result<Option<AuditSummary>, Error> {
    let n = job.audit.unwrap_or_else(|| default_count(job.runs));
    if n == 0 || job.function.is_some() {
        return Ok(None);
    }
    let mine: Vec<u64> = ranks(job.runs, n)
        .into_iter()
        .filter(|&r| opts.shard.owns((r / chunk as u64) as usize))
        .filter_map(|r| (job.ids)(r, 1).first().copied())
        .collect();
    let start = std::time::Instant::now();
    // A run that failed is a row with status = failed, which says so itself: not audited.
    let audits: Vec<(u64, Option<Audit>)> = pool.install(|| {
        mine.par_iter()
            .map_init(Workspace::default, |ws, &id| {
                let a = (job.case)(id).ok().and_then(|cyl| {
                    let run = crate::simulate::simulate_with(&cyl, &job.settings, ws, None);
                    (run.status == crate::simulate::Status::Ok).then(|| check::audit_of(&cyl, run, ws))
                });
                (id, a)
            })
            .collect()
    });
    let path = opts.out.join(file_name(opts.shard.index, opts.shard.count));
    write(&path, &audits).map_err(Error::Dataset)?;
    let mut per_output: Vec<(&'static str, f64)> = check::OUTPUTS.iter().map(|&(o, _)| (o, 0.0)).collect();
    let mut misses = Vec::new();
    let mut worst = 0.0f64;
    for (id, a) in &audits {
        let Some(a) = a else { continue };
        if !a.converged {
            worst = f64::INFINITY;
            misses.push(format!("run {id}: the reference did not converge ({} at rtol {:e} and {:e} disagree, or failed): not vouched for", a.reference_method, a.reference_rtol, a.check_rtol));
        }
        for (k, c) in a.checks.iter().enumerate() {
            per_output[k].1 = per_output[k].1.max(c.ratio);
            worst = worst.max(c.ratio);
            if c.ratio > 1.0 {
                misses.push(format!("run {id}: {} = {} against the reference's {}: {:.3}x its bound {:e}", c.output, c.value, c.reference, c.ratio, c.bound));
            }
        }
    }
    let runs = audits.iter().filter(|(_, a)| a.is_some()).count();
    Ok(Some(AuditSummary { runs, worst, per_output, misses, path, seconds: start.elapsed().as_secs_f64() }))
}

