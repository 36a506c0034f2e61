//! `status`: what a dataset directory holds against the plan in its manifest, and whether each
//! part can be trusted.

use crate::dataset::index::{self, Expect};
use crate::dataset::layout::part_name;
use crate::dataset::reader::count_part;
use crate::dataset::{DatasetError, MANIFEST};
use crate::error::Error;
use std::path::{Path, PathBuf};

/// One shard's counts in [`status`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ShardStatus {
    /// Runs in this shard's chunks of the plan.
    pub planned: u64,
    /// Rows in this shard's part files present and sound.
    pub done: u64,
    /// Of those, rows whose status is `failed`.
    pub failed: u64,
}

/// What a dataset directory holds against its plan.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetStatus {
    /// The spec's `name`, from the manifest.
    pub spec_name: String,
    /// sha256 of the spec text, from the manifest.
    pub spec_sha256: String,
    /// Counts per shard, indexed by shard (one entry for an unsharded dataset); only the shards
    /// that own a part of the plan (the first `min(shard_count, parts)`): the others own nothing.
    pub shards: Vec<ShardStatus>,
    /// Damaged parts (`runs/part-…: why`): not counted as done. Without `verify`, a part is
    /// compared with its record by size, rows, run_ids and plan; with it, by sha256 too.
    pub damaged: Vec<String>,
    /// The shard count of the manifest.
    pub shard_count: usize,
}

/// What `hydrosweep status` reports about a dataset directory: [`status_verified`] and the
/// state of the directory around it.
#[derive(Debug, Clone, PartialEq)]
pub struct StatusReport {
    /// The counts per shard and the damaged parts.
    pub status: DatasetStatus,
    /// Whether an extension to a larger plan is under way (the earlier runs wait in
    /// `DIR/.previous` until every part of the new plan is written).
    pub extension_in_progress: bool,
    /// Temporary directories of dead processes on this host (`run --resume` removes them).
    pub stale_tmp: Vec<PathBuf>,
    /// The accuracy audit's runs and worst ratio to bound (`None`: no audit file).
    pub audit: Option<(usize, f64)>,
}

impl StatusReport {
    /// Runs planned, done (in sound parts) and failed (of those), over every shard.
    pub fn totals(&self) -> (u64, u64, u64) {
        self.status.shards.iter().fold((0, 0, 0), |a, sh| (a.0 + sh.planned, a.1 + sh.done, a.2 + sh.failed))
    }

    /// Planned runs not done.
    pub fn missing(&self) -> u64 {
        let (planned, done, _) = self.totals();
        planned - done
    }

    /// `Ok` for a complete, sound dataset; else the error `status` exits with: a damaged part
    /// (exit 1, naming each), or runs missing (exit 3).
    pub fn check(&self, dir: &Path) -> Result<(), Error> {
        let damaged = &self.status.damaged;
        if !damaged.is_empty() {
            Err(DatasetError::format(dir, format!("{} damaged part(s): {}", damaged.len(), damaged.join("; "))).into())
        } else if self.missing() > 0 {
            Err(Error::Incomplete { missing: self.missing() })
        } else if let Some((runs, worst)) = self.audit.filter(|a| !(a.1 <= 1.0)) {
            Err(Error::AuditMissed { runs, worst, path: dir.to_path_buf() })
        } else {
            Ok(())
        }
    }
}

/// `dir` must be a directory (the `--out` of a run): a flag error naming `DIR` otherwise.
pub fn require_dir(dir: &Path) -> Result<(), Error> {
    if !dir.is_dir() {
        return Err(Error::flag("DIR", format!("{} is not a directory (give the --out of `hydrosweep run`)", dir.display())));
    }
    Ok(())
}

/// What `hydrosweep status DIR [--verify]` reports: `dir` must be a non-empty directory, then
/// [`status_verified`], whether an extension is under way, and the stale temporary directories.
pub fn status_report(dir: &Path, verify: bool) -> Result<StatusReport, Error> {
    require_dir(dir)?;
    if std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?.next().is_none() {
        return Err(Error::flag("DIR", format!("{} is empty: it holds no dataset (give the --out of `hydrosweep run`)", dir.display())));
    }
    let status = status_verified(dir, verify)?;
    let audit = crate::dataset::audit::read_worst(dir)?;
    Ok(StatusReport { status, extension_in_progress: super::extend::in_progress(dir), stale_tmp: crate::dataset::layout::stale_tmp_dirs(dir), audit })
}

/// Compare a dataset directory with the plan in its manifest (see [`status_verified`]).
pub fn status(out: &Path) -> Result<DatasetStatus, Error> {
    status_verified(out, false)
}

/// Compare a dataset directory with the plan in its manifest: every part present is checked
/// against its checksum record (size, rows, run_id range, plan; and with `verify` the sha256 of
/// its bytes), a runs part without its time-series part (in a dataset with time series) and
/// every file in `runs/` or `timeseries/` outside the plan are damage too.
pub fn status_verified(out: &Path, verify: bool) -> Result<DatasetStatus, Error> {
    // The manifest's seal, its spec parsed and its plan rebuilt and compared (`crate::stored`).
    let (m, plan) = crate::stored::open(out)?;
    let n = plan.len() as usize;
    let bad = |message: String| DatasetError::format(out.join(MANIFEST), message);
    if m.chunk_runs == 0 || m.runs != n as u64 {
        return Err(Error::from(bad(format!(
            "inconsistent manifest: {} runs in {}-run parts, but its spec plans {n} runs",
            m.runs, m.chunk_runs
        ))));
    }
    let n_chunks = n.div_ceil(m.chunk_runs);
    let mut damaged = Vec::new();
    let tables: &[&str] = if m.timeseries { &index::TABLES } else { &index::TABLES[..1] };
    for &table in tables {
        for p in index::strays(out, table, n_chunks)? {
            damaged.push(format!("{}: not a part of this plan (a stray file)", p.display()));
        }
    }
    // Never one entry per shard of the manifest: a (hand-edited or hostile) count far above the
    // number of parts would allocate without bound. Shards past the last part own nothing.
    let mut shards = vec![ShardStatus::default(); m.shards.clamp(1, n_chunks.max(1))];
    // The plan's run_ids, chunk by chunk (streamed: the first and last id of each chunk).
    let mut ids = plan.run_ids();
    for k in 0..n_chunks {
        let size = (((k + 1) * m.chunk_runs).min(n) - k * m.chunk_runs) as u64;
        let first = ids.next();
        let last = if size > 1 { ids.nth(size as usize - 2) } else { first };
        let sh = &mut shards[k % m.shards.max(1)];
        sh.planned += size;
        let name = part_name(k);
        let path = out.join("runs").join(&name);
        if !path.exists() {
            continue;
        }
        let expect = Expect {
            plan_sha256: &m.plan_sha256,
            extend_sha256: &m.extend_sha256,
            spec_sha256: &m.spec_sha256,
            rows: Some(size),
            ids: first.zip(last),
        };
        let mut why = index::check_part(out, "runs", k, &expect, verify).err().map(|w| format!("{}: {w}", path.display()));
        let counts = if why.is_none() {
            match count_part(&path) {
                Ok((rows, _)) if rows != size => {
                    why = Some(format!("{}: holds {rows} rows; its chunk has {size} runs", path.display()));
                    None
                }
                Ok(c) => Some(c),
                Err(e) => {
                    why = Some(format!("{}: unreadable: {e}", path.display()));
                    None
                }
            }
        } else {
            None
        };
        if why.is_none() && m.timeseries {
            let ts = out.join("timeseries").join(&name);
            why = if !ts.exists() {
                Some(format!("{}: missing while its runs part is there", ts.display()))
            } else {
                index::check_part(out, "timeseries", k, &Expect { rows: None, ..expect }, verify).err().map(|w| format!("{}: {w}", ts.display()))
            };
        }
        match (why, counts) {
            (Some(w), _) => damaged.push(w),
            (None, Some((rows, failed))) => {
                sh.done += rows;
                sh.failed += failed;
            }
            (None, None) => unreachable!("counted when sound"),
        }
    }
    Ok(DatasetStatus { spec_name: m.spec_name, spec_sha256: m.spec_sha256, shards, damaged, shard_count: m.shards.max(1) })
}
