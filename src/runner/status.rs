//! `status`: what a dataset directory holds against the plan in its manifest.

use crate::dataset::layout::{done_chunks, part_name};
use crate::dataset::reader::count_part;
use crate::dataset::{read_manifest, DatasetError, MANIFEST};
use crate::error::Error;
use std::path::Path;

/// One shard's counts in [`status`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ShardStatus {
    /// Runs in this shard's chunks of the plan.
    pub planned: u64,
    /// Rows in this shard's part files present.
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
    /// The shard count of the manifest.
    pub shard_count: usize,
}

/// Compare a dataset directory with the plan in its manifest.
pub fn status(out: &Path) -> Result<DatasetStatus, Error> {
    let m = read_manifest(out)?.ok_or_else(|| {
        DatasetError::format(out, format!("no {MANIFEST}: not a hydrosweep dataset (is this the --out of `hydrosweep run`?)"))
    })?;
    let mut spec = crate::study::Spec::parse(&m.spec_toml, &m.spec_file)?;
    // The dataset exists: its values were accepted when it was written (perhaps with
    // --allow-implausible), so they are not judged again here.
    spec.allow_implausible = true;
    let plan = crate::study::Plan::new(spec, true)?;
    let n = plan.len() as usize;
    let bad = |message: String| DatasetError::format(out.join(MANIFEST), message);
    if m.chunk_runs == 0 || m.runs != n as u64 {
        return Err(Error::from(bad(format!(
            "inconsistent manifest: {} runs in {}-run parts, but its spec plans {n} runs",
            m.runs, m.chunk_runs
        ))));
    }
    let done = done_chunks(out)?;
    let n_chunks = n.div_ceil(m.chunk_runs);
    // Never one entry per shard of the manifest: a (hand-edited or hostile) count far above the
    // number of parts would allocate without bound. Shards past the last part own nothing.
    let mut shards = vec![ShardStatus::default(); m.shards.clamp(1, n_chunks.max(1))];
    for k in 0..n_chunks {
        let size = (((k + 1) * m.chunk_runs).min(n) - k * m.chunk_runs) as u64;
        let sh = &mut shards[k % m.shards.max(1)];
        sh.planned += size;
        if done.contains(&k) {
            let path = out.join("runs").join(part_name(k));
            let (rows, failed) = count_part(&path)?;
            if rows != size {
                return Err(DatasetError::format(path, format!("holds {rows} rows; its chunk has {size} runs")).into());
            }
            sh.done += rows;
            sh.failed += failed;
        }
    }
    Ok(DatasetStatus { spec_name: m.spec_name, spec_sha256: m.spec_sha256, shards, shard_count: m.shards.max(1) })
}
