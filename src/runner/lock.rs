//! One writer per dataset: OS file locks (`flock(2)`) in `DIR/.lock/`.
//!
//! - `DIR/.lock/dataset`: every writer (`run`, `--force`, `--resume`, an extension) holds it for
//!   its whole life: exclusively without `--shard`, shared with `--shard I/N`, so the shards of
//!   one plan may write side by side while anything else is refused.
//! - `DIR/.lock/shard-I-of-N`: a shard also holds its own shard's lock exclusively, so a
//!   duplicate shard is refused.
//! - `DIR/.lock/manifest`: held (blocking, briefly) while a writer checks and writes the
//!   manifest, so shards starting at once into one directory see each other's manifest.
//!
//! Every lock is taken without waiting: a second writer exits 2 at once naming the holder, whose
//! host, pid and start time are written into the lock file it holds exclusively. The locks are
//! released by the kernel when the process ends, however it ends (a SIGKILL included), so a stale
//! lock never blocks a resume. The lock files themselves stay (removing a lock file races with
//! another process opening it).
//!
//! On NFS, Linux emulates `flock` with POSIX byte-range locks through the server's lock manager
//! (NFS v4, or v3 with `lockd`/NLM), which works across hosts; on NFS v3 mounted with `nolock`
//! or without a lock manager a lock may "succeed" without excluding anybody, which hydrosweep
//! cannot detect. A filesystem that refuses locks (ENOLCK, EOPNOTSUPP) is an error: nothing is
//! written.

use crate::error::Error;
use crate::runner::Shard;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::os::unix::io::AsRawFd;
use std::path::{Path, PathBuf};

/// The directory of the lock files in a dataset directory.
pub const LOCK_DIR: &str = ".lock";

/// The locks a writer holds; released when dropped (or when the process ends).
#[derive(Debug)]
pub struct WriterLock {
    dir: PathBuf,
    shard: Option<Shard>,
    _dataset: File,
    _shard: Option<File>,
}

/// The manifest lock, held while the manifest is checked and written.
#[derive(Debug)]
pub struct ManifestGuard {
    _file: File,
}

fn open_lock(path: &Path) -> Result<File, Error> {
    OpenOptions::new().read(true).write(true).create(true).truncate(false).open(path).map_err(|e| Error::io(path, e))
}

/// flock without waiting: Ok(true) when taken, Ok(false) when another process holds it.
fn try_flock(f: &File, path: &Path, op: libc::c_int) -> Result<bool, Error> {
    loop {
        // SAFETY: flock on a file descriptor we own.
        if unsafe { libc::flock(f.as_raw_fd(), op | libc::LOCK_NB) } == 0 {
            return Ok(true);
        }
        let e = std::io::Error::last_os_error();
        match e.raw_os_error() {
            Some(libc::EWOULDBLOCK) => return Ok(false),
            Some(libc::EINTR) => continue,
            Some(libc::ENOLCK) | Some(libc::EOPNOTSUPP) | Some(libc::ENOSYS) => {
                return Err(crate::dataset::DatasetError::format(
                    path,
                    format!(
                        "the filesystem refuses file locks ({e}): hydrosweep cannot guarantee one writer per dataset here; \
                         write the dataset to a filesystem with locks (a local disk, NFS v4 or v3 with lockd) and copy it"
                    ),
                )
                .into())
            }
            _ => return Err(Error::io(path, e)),
        }
    }
}

/// Seconds since the epoch as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc(secs: u64) -> String {
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + (m <= 2) as i64;
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

/// The text a holder writes into its lock file: `host=… pid=… since=… what=…`.
fn holder_text(what: &str) -> String {
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    format!("host={} pid={} since={} what={what}\n", crate::dataset::layout::host_name(), std::process::id(), utc(now))
}

fn write_holder(f: &mut File, what: &str) {
    // Best effort: the lock is what excludes; the text only names the holder.
    let _ = f.set_len(0);
    let _ = f.rewind();
    let _ = f.write_all(holder_text(what).as_bytes());
    let _ = f.sync_data();
}

/// `host h, pid p, since t (what)` from a lock file's text. A holder writes its name just after
/// it takes the lock: a refused writer that meets no name yet (or an earlier holder's) waits up
/// to 2 s for it, so the refusal names the holder whenever the holder is alive to write it.
fn describe(path: &Path) -> String {
    for _ in 0..200 {
        if let Some(d) = describe_once(path) {
            return d;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    format!("a process that has not yet written its name into {}", path.display())
}

/// The holder named by the lock file now, if its text names a live one.
fn describe_once(path: &Path) -> Option<String> {
    let mut text = String::new();
    let _ = File::open(path).and_then(|mut f| f.read_to_string(&mut text));
    let field = |k: &str| text.split_whitespace().find_map(|w| w.strip_prefix(&format!("{k}="))).map(str::to_string);
    // The text of a holder of this host whose pid is gone is an earlier holder's: the present
    // holder has not written its name yet.
    // SAFETY: kill with signal 0 only checks whether the process exists.
    let gone = |h: &str, p: &str| {
        h == crate::dataset::layout::host_name()
            && p.parse::<i32>().is_ok_and(|p| p > 0 && unsafe { libc::kill(p, 0) } != 0 && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH))
    };
    match (field("host"), field("pid"), field("since")) {
        (Some(h), Some(p), Some(_)) if gone(&h, &p) => None,
        (Some(h), Some(p), Some(s)) => Some(format!("host {h}, pid {p}, since {s} ({})", field("what").unwrap_or_default().replace('_', " "))),
        _ => None,
    }
}

/// The shard lock files of `dir` held by another process, with their holders.
fn held_shard_locks(dir: &Path, mine: Option<Shard>) -> Vec<String> {
    let own = mine.map(shard_file);
    let mut held = Vec::new();
    let Ok(rd) = std::fs::read_dir(dir) else { return held };
    let mut names: Vec<String> = rd.flatten().map(|e| e.file_name().to_string_lossy().to_string()).filter(|n| n.starts_with("shard-")).collect();
    names.sort();
    for name in names {
        if Some(&name) == own.as_ref() {
            continue;
        }
        let path = dir.join(&name);
        let Ok(f) = OpenOptions::new().read(true).write(true).open(&path) else { continue };
        match try_flock(&f, &path, libc::LOCK_EX) {
            Ok(true) => {} // free (dropping `f` releases it)
            Ok(false) => held.push(describe(&path)),
            Err(_) => {}
        }
    }
    held
}

fn shard_file(s: Shard) -> String {
    format!("shard-{}-of-{}", s.index, s.count)
}

/// Take the writer's locks on `out` (created if missing): the dataset lock (exclusive without
/// `--shard`, shared with it) and a shard's own lock. Another writer holding them is a flag
/// error (exit 2) naming it.
pub fn acquire(out: &Path, shard: Shard) -> Result<WriterLock, Error> {
    if out.exists() && !out.is_dir() {
        return Err(Error::flag("--out", format!("{} exists and is not a directory", out.display())));
    }
    let dir = out.join(LOCK_DIR);
    crate::dataset::layout::create_real_dir(&dir)?;
    let path = dir.join("dataset");
    let mut dataset = open_lock(&path)?;
    let sharded = shard.count > 1;
    let busy = |holders: Vec<String>| {
        Error::flag(
            "--out",
            format!(
                "{} is being written by another hydrosweep ({}); one writer per dataset (the shards of one split may write side by side): \
                 wait for it to finish, or stop it",
                out.display(),
                holders.join("; ")
            ),
        )
    };
    if !try_flock(&dataset, &path, if sharded { libc::LOCK_SH } else { libc::LOCK_EX })? {
        // Held exclusively by an unsharded writer, or shared by shards (then their shard locks
        // name them).
        let mut holders = held_shard_locks(&dir, None);
        if holders.is_empty() {
            holders.push(describe(&path));
        }
        return Err(busy(holders));
    }
    if !sharded {
        write_holder(&mut dataset, "run");
        return Ok(WriterLock { dir, shard: None, _dataset: dataset, _shard: None });
    }
    let spath = dir.join(shard_file(shard));
    let mut own = open_lock(&spath)?;
    if !try_flock(&own, &spath, libc::LOCK_EX)? {
        return Err(Error::flag(
            "--shard",
            format!(
                "shard {}/{} of {} is already being written by another hydrosweep ({}); a shard runs once at a time",
                shard.index,
                shard.count,
                out.display(),
                describe(&spath)
            ),
        ));
    }
    write_holder(&mut own, &format!("shard_{}/{}", shard.index, shard.count));
    Ok(WriterLock { dir, shard: Some(shard), _dataset: dataset, _shard: Some(own) })
}

impl WriterLock {
    /// The other writers of this dataset that run now (other shards' holders), for a shard that
    /// must not change what they rely on.
    pub fn others(&self) -> Vec<String> {
        match self.shard {
            None => Vec::new(), // exclusive: nobody else
            Some(s) => held_shard_locks(&self.dir, Some(s)),
        }
    }

    /// Hold the manifest lock (waiting for another writer's brief check-and-write).
    pub fn manifest(&self) -> Result<ManifestGuard, Error> {
        let path = self.dir.join("manifest");
        let f = open_lock(&path)?;
        loop {
            // SAFETY: flock on a file descriptor we own.
            if unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX) } == 0 {
                return Ok(ManifestGuard { _file: f });
            }
            let e = std::io::Error::last_os_error();
            if e.raw_os_error() != Some(libc::EINTR) {
                return Err(Error::io(&path, e));
            }
        }
    }
}

/// Whether `path` is locked by a live process: tries to take it (and releases it at once).
/// `None` when it cannot be opened.
pub fn is_held(path: &Path) -> Option<bool> {
    // Opened for writing: NFS emulates flock with fcntl locks, whose exclusive kind needs it.
    let f = OpenOptions::new().read(true).write(true).open(path).ok()?;
    try_flock(&f, path, libc::LOCK_EX).ok().map(|taken| !taken)
}

#[cfg(test)]
mod tests {
    #[test]
    fn utc_dates() {
        assert_eq!(super::utc(0), "1970-01-01T00:00:00Z");
        // 2000-02-29 12:34:56 UTC (a leap day of a century leap year).
        assert_eq!(super::utc(951_827_696), "2000-02-29T12:34:56Z");
        assert_eq!(super::utc(1_798_761_599), "2026-12-31T23:59:59Z");
    }
}
