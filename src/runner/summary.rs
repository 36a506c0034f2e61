//! What a run did ([`Summary`]), and its text for the terminal.

use crate::dataset::index;
use std::path::PathBuf;

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Runs in this shard's chunks of the plan.
    pub runs_planned: u64,
    /// Runs simulated by this invocation.
    pub runs_done: u64,
    /// Runs of this shard already present (their parts existed), not simulated again.
    pub runs_skipped: u64,
    /// Runs of an extended dataset carried over from the earlier plan by this invocation
    /// (written under their new run_ids, not simulated).
    pub runs_kept: u64,
    /// Runs of this invocation that failed.
    pub failures: u64,
    /// Part files written by this invocation.
    pub chunks_written: usize,
    /// Wall time, s.
    pub seconds: f64,
    /// The dataset directory.
    pub out: PathBuf,
    /// Whether the plan was split into shards.
    pub sharded: bool,
    /// Parts found damaged, foreign, of the wrong size or outside the plan, moved to
    /// `DIR/.damaged/` (and recomputed when in this shard's plan): one line each, naming it and why.
    pub moved_aside: Vec<String>,
    /// Whether the dataset has time series (`DIR/timeseries/`).
    pub timeseries: bool,
    /// A stop (Ctrl-C, SIGTERM) was asked for when every part of this shard was already
    /// written: the run is complete all the same (exit 0), and says so.
    pub stop_after_complete: bool,
    /// The accuracy audit written at the end (`None`: off, or not run because of a stop).
    pub audit: Option<super::audit::AuditSummary>,
}

impl Summary {
    /// Runs simulated per second of wall time.
    pub fn throughput(&self) -> f64 {
        self.runs_done as f64 / self.seconds.max(1e-9)
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let plural = |n: u64, one: &str, many: &str| if n == 1 { one.to_string() } else { many.to_string() };
        let scope = if self.sharded { "in this shard's plan" } else { "in the plan" };
        let kept = if self.runs_kept > 0 { format!(", {} kept from the earlier plan", self.runs_kept) } else { String::new() };
        writeln!(
            f,
            "runs: {} done ({} already present{kept}, {} {scope}), failures: {}",
            self.runs_done,
            self.runs_skipped,
            self.runs_planned,
            self.failures
        )?;
        writeln!(f, "wall time: {:.2} s, throughput: {:.0} runs/s", self.seconds, self.throughput())?;
        write!(
            f,
            "dataset: {}{} ({} part {} written{})",
            self.out.join("runs").display(),
            if self.timeseries { format!(" and {}", self.out.join("timeseries").display()) } else { String::new() },
            self.chunks_written,
            plural(self.chunks_written as u64, "file", "files"),
            if self.timeseries { " in each" } else { "" }
        )?;
        if let Some(a) = &self.audit {
            write!(f, "\n{a}")?;
        }
        if self.stop_after_complete {
            write!(f, "\na stop was asked for, but every part of this {} was already written: it is complete", if self.sharded { "shard" } else { "dataset" })?;
        }
        if !self.moved_aside.is_empty() {
            write!(f, "\nmoved aside to {} (not trusted; recomputed when planned here): {}", self.out.join(index::DAMAGED).display(), self.moved_aside.len())?;
            for m in &self.moved_aside {
                write!(f, "\n  {m}")?;
            }
        }
        Ok(())
    }
}
