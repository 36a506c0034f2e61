//! The layout of a dataset directory.
//!
//! - `hydrosweep.json`: the manifest ([`super::manifest`]).
//! - `runs/part-KKKKKKKKK.parquet`: chunk K of the plan: the valid run ids in positions
//!   `[K·chunk, (K+1)·chunk)` of the plan, in run_id order. Part names sort in run_id order.
//! - `timeseries/part-KKKKKKKKK.parquet`: the same chunk's samples (when the spec asks for them).
//! - `.tmp/<host>-<pid>-<random>/`: each process's files being written; each is fsynced and
//!   renamed into place, so `runs/` and `timeseries/` only ever hold complete files.
//! - `.previous/`: while a grid is being extended to a larger plan, the earlier dataset
//!   (manifest, `runs/`, `timeseries/`), removed when the extension is complete
//!   (`crate::runner::extend`).
//!
//! A chunk is done when its `runs` part exists.

use super::error::DatasetError;
use std::path::Path;

/// The part file of chunk K. Nine digits: names sort in chunk order up to 10⁹ parts.
pub fn part_name(chunk: usize) -> String {
    format!("part-{chunk:09}.parquet")
}

/// The chunk index of a part file name, if it is one.
pub fn parse_part_name(name: &str) -> Option<usize> {
    name.strip_prefix("part-")?.strip_suffix(".parquet")?.parse().ok()
}

/// Chunks whose `runs` part exists.
pub fn done_chunks(out: &Path) -> Result<std::collections::BTreeSet<usize>, DatasetError> {
    let dir = out.join("runs");
    let mut done = std::collections::BTreeSet::new();
    if !dir.exists() {
        return Ok(done);
    }
    for e in std::fs::read_dir(&dir).map_err(|e| DatasetError::io(&dir, e))? {
        let e = e.map_err(|e| DatasetError::io(&dir, e))?;
        if let Some(k) = parse_part_name(&e.file_name().to_string_lossy()) {
            done.insert(k);
        }
    }
    Ok(done)
}

/// This process's own temporary directory, `DIR/.tmp/<host>-<pid>-<random>`: unique across
/// the hosts and pods of a cluster (where every process may be pid 1), removed when the run
/// ends. The shared `DIR/.tmp` itself is never removed, so shards never race on it. A process
/// killed with SIGKILL leaves its directory behind; nothing under `runs/` refers to it.
pub fn private_tmp(out: &Path) -> Result<tempfile::TempDir, DatasetError> {
    let shared = out.join(".tmp");
    std::fs::create_dir_all(&shared).map_err(|e| DatasetError::io(&shared, e))?;
    let prefix = format!("{}-{}-", host_name(), std::process::id());
    tempfile::Builder::new().prefix(&prefix).tempdir_in(&shared).map_err(|e| DatasetError::io(&shared, e))
}


/// This host's name, as the private temporary directories carry it.
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "host".into())
        .trim()
        .replace(['/', ' '], "_")
}

/// Temporary directories under `out/.tmp` left by processes of THIS host that no longer run
/// (killed, or interrupted before they could clean up). Directories of other hosts are never
/// listed: their processes may still be writing.
pub fn stale_tmp_dirs(out: &Path) -> Vec<std::path::PathBuf> {
    let host = host_name();
    let Ok(rd) = std::fs::read_dir(out.join(".tmp")) else { return Vec::new() };
    let mut stale = Vec::new();
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let Some(rest) = name.strip_prefix(&format!("{host}-")) else { continue };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<i32>().ok()) else { continue };
        // SAFETY: kill with signal 0 only checks whether the process exists.
        let alive = pid == std::process::id() as i32 || unsafe { libc::kill(pid, 0) } == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH);
        if !alive {
            stale.push(e.path());
        }
    }
    stale.sort();
    stale
}
