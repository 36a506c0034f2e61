//! The layout of a dataset directory.
//!
//! - `hydrosweep.json`: the manifest ([`super::manifest`]).
//! - `runs/part-KKKKKKKKK.parquet`: chunk K of the plan: the valid run ids in positions
//!   `[K·chunk, (K+1)·chunk)` of the plan, in run_id order. Part names sort in run_id order.
//! - `timeseries/part-KKKKKKKKK.parquet`: the same chunk's samples (when the spec asks for them).
//! - `.tmp/<host>-<pid>-<random>/`: each process's files being written; each is fsynced and
//!   renamed into place, so `runs/` and `timeseries/` only ever hold complete files. Its `owner`
//!   file (host, pid) is locked by the process for its life.
//! - `.index/<runs|timeseries>/part-KKKKKKKKK.parquet.json`: each part's checksum record
//!   ([`super::index`]), written before the part is renamed into place.
//! - `.damaged/<runs|timeseries>/`: parts `--resume` found damaged, foreign or stray, moved aside.
//! - `.lock/`: the writers' lock files (`crate::runner::lock`).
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
///
/// The directory holds `owner` (`host=… pid=…`), locked (`flock`) by this process for its life:
/// [`stale_tmp_dirs`] removes a directory only when its owner is provably dead.
pub struct PrivateTmp {
    dir: tempfile::TempDir,
    _owner: std::fs::File,
}

impl PrivateTmp {
    /// The directory.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }
}

/// The owner file of a private temporary directory.
pub const TMP_OWNER: &str = "owner";

/// The directories hydrosweep writes, renames or deletes in, inside a dataset directory.
pub const OWN_DIRS: [&str; 9] = ["runs", "timeseries", ".tmp", ".index", ".damaged", ".lock", ".previous", "sensitivity", "envelope"];

/// Refuse a dataset directory in which any of [`OWN_DIRS`] is a symbolic link (or not a
/// directory): hydrosweep writes and deletes only inside DIR and never follows a link out of
/// it. `DIR` itself may be a link (the user chose it).
pub fn check_own_dirs(out: &Path) -> Result<(), DatasetError> {
    for name in OWN_DIRS {
        real_dir_or_absent(&out.join(name))?;
    }
    Ok(())
}

/// `path` is a real directory or does not exist: a symbolic link (to anything) or a file there
/// is an error naming it.
pub fn real_dir_or_absent(path: &Path) -> Result<(), DatasetError> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(DatasetError::io(path, e)),
        Ok(m) if m.file_type().is_symlink() => {
            let to = std::fs::read_link(path).map(|t| format!(" (to {})", t.display())).unwrap_or_default();
            Err(DatasetError::format(
                path,
                format!("is a symbolic link{to}: hydrosweep writes and deletes only inside the dataset directory and never follows a link out of it; remove the link"),
            ))
        }
        Ok(m) if !m.is_dir() => Err(DatasetError::format(path, "is not a directory, where the dataset keeps one; move it away")),
        Ok(_) => Ok(()),
    }
}

/// Create `path` (and its missing parents) as a real directory: one that exists must be one,
/// not a symbolic link ([`real_dir_or_absent`]).
pub fn create_real_dir(path: &Path) -> Result<(), DatasetError> {
    real_dir_or_absent(path)?;
    std::fs::create_dir_all(path).map_err(|e| DatasetError::io(path, e))?;
    real_dir_or_absent(path)
}

/// Create this process's temporary directory under `out/.tmp` (see [`PrivateTmp`]); a
/// symbolically linked `out/.tmp` is refused.
pub fn private_tmp(out: &Path) -> Result<PrivateTmp, DatasetError> {
    use std::io::Write;
    use std::os::unix::io::AsRawFd;
    let shared = out.join(".tmp");
    create_real_dir(&shared)?;
    let prefix = format!("{}-{}-", host_name(), std::process::id());
    let dir = tempfile::Builder::new().prefix(&prefix).tempdir_in(&shared).map_err(|e| DatasetError::io(&shared, e))?;
    let path = dir.path().join(TMP_OWNER);
    let mut owner = std::fs::OpenOptions::new().read(true).write(true).create_new(true).open(&path).map_err(|e| DatasetError::io(&path, e))?;
    // SAFETY: flock on a file descriptor we own. Best effort: without locks (see
    // `runner::lock`), the host and pid alone decide.
    let _ = unsafe { libc::flock(owner.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    owner
        .write_all(format!("host={} pid={}\n", host_name(), std::process::id()).as_bytes())
        .and_then(|_| owner.sync_data())
        .map_err(|e| DatasetError::io(&path, e))?;
    Ok(PrivateTmp { dir, _owner: owner })
}

/// This host's name, as the private temporary directories and the lock files carry it.
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "host".into())
        .trim()
        .replace(['/', ' '], "_")
}

/// Whether process `pid` of this host may be alive (kill with signal 0; EPERM means alive).
fn pid_alive(pid: i32) -> bool {
    // SAFETY: kill with signal 0 only checks whether the process exists.
    pid == std::process::id() as i32 || pid <= 0 || unsafe { libc::kill(pid, 0) } == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

/// Whether another process holds the lock on `path` (tries to take it, releasing it at once);
/// `None` when it cannot be opened or locked.
fn lock_held(path: &Path) -> Option<bool> {
    use std::os::unix::io::AsRawFd;
    let f = std::fs::OpenOptions::new().read(true).write(true).open(path).ok()?;
    // SAFETY: flock on a file descriptor we own; dropping `f` releases it.
    if unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0 {
        return Some(false);
    }
    (std::io::Error::last_os_error().raw_os_error() == Some(libc::EWOULDBLOCK)).then_some(true)
}

/// Temporary directories under `out/.tmp` whose owner is provably dead: its owner file names
/// THIS host and a pid that does not run here, and nobody holds the owner file's lock. A
/// directory without a readable owner file proves nothing and is never listed, whatever its
/// name; nor is anything of other hosts (their processes may still be writing), nor anything
/// at all when `out/.tmp` is a symbolic link (it leads out of the dataset).
pub fn stale_tmp_dirs(out: &Path) -> Vec<std::path::PathBuf> {
    let host = host_name();
    let shared = out.join(".tmp");
    if real_dir_or_absent(&shared).is_err() {
        return Vec::new();
    }
    let Ok(rd) = std::fs::read_dir(&shared) else { return Vec::new() };
    let mut stale = Vec::new();
    for e in rd.flatten() {
        // The entry itself, not what a link points at: a link is never a directory here.
        if !e.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let owner = e.path().join(TMP_OWNER);
        if !std::fs::symlink_metadata(&owner).is_ok_and(|m| m.file_type().is_file()) {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(&owner) else { continue };
        let field = |k: &str| text.split_whitespace().find_map(|w| w.strip_prefix(&format!("{k}="))).map(str::to_string);
        let (Some(h), Some(pid)) = (field("host"), field("pid").and_then(|p| p.parse::<i32>().ok())) else { continue };
        if h != host || pid_alive(pid) || lock_held(&owner) == Some(true) {
            continue;
        }
        stale.push(e.path());
    }
    stale.sort();
    stale
}
