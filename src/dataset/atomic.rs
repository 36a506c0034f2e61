//! The one atomic writer: every file of a dataset (parts, records, manifest, the `analyze` and
//! `envelope` tables) and every file `case` writes is written to a temporary name, flushed,
//! fsynced and renamed into place, so a reader never sees a partial file, and a failed write
//! leaves the destination untouched.
//!
//! The temporary file is always new: it is created with `O_CREAT | O_EXCL | O_NOFOLLOW`, so a
//! file or symlink already at its name (planted there, or another writer's) is never opened,
//! truncated or followed. Its name is private: a file of the writer's own temporary directory
//! (the runner's `DIR/.tmp/<host>-<pid>-<random>/`), or, for a file written on its own
//! ([`write_atomic`]), a fresh `mkdtemp` directory beside the destination, so two concurrent
//! writers of the same file never share an inode.

use super::error::DatasetError;
use std::fs::File;
use std::io::Write;
use std::path::Path;

/// Write `dest` through the temporary file `tmp` (on the same filesystem): `write` fills the
/// file and hands it back; then flush, fsync, rename, fsync of the directory. On any error the
/// temporary file is removed. A missing parent of `tmp` is created (a finishing shard may have
/// removed a shared temporary directory).
pub fn write_via(tmp: &Path, dest: &Path, write: impl FnOnce(File) -> Result<File, DatasetError>) -> Result<(), DatasetError> {
    // Created new, never through a link: an existing name is an error, not a file to reuse.
    let create = || {
        use std::os::unix::fs::OpenOptionsExt;
        std::fs::OpenOptions::new().read(true).write(true).create_new(true).custom_flags(libc::O_NOFOLLOW).mode(0o644).open(tmp)
    };
    let mut ours = false;
    let result = (|| -> Result<(), DatasetError> {
        let file = match create() {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                if let Some(dir) = tmp.parent() {
                    std::fs::create_dir_all(dir).map_err(|e| DatasetError::io(dir, e))?;
                }
                create()
            }
            other => other,
        }
        .map_err(|e| DatasetError::io(tmp, e))?;
        ours = true;
        let mut file = write(file)?;
        file.flush().map_err(|e| DatasetError::io(tmp, e))?;
        file.sync_all().map_err(|e| DatasetError::io(tmp, e))?;
        drop(file);
        std::fs::rename(tmp, dest).map_err(|e| DatasetError::io(dest, e))?;
        if let Some(dir) = dest.parent().filter(|p| !p.as_os_str().is_empty()) {
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    })();
    // Only a temporary file this call created is removed (never one that was there before).
    if result.is_err() && ours {
        let _ = std::fs::remove_file(tmp);
    }
    result
}

/// Write `dest` atomically on its own: through a file in a fresh private directory
/// (`mkdtemp`, mode 0700) beside `dest`, removed afterwards, with [`write_via`].
pub fn write_atomic(dest: &Path, write: impl FnOnce(File) -> Result<File, DatasetError>) -> Result<(), DatasetError> {
    let dir = dest.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = dest.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| "file".into());
    let private = tempfile::Builder::new().prefix(".hydrosweep-").tempdir_in(dir).map_err(|e| DatasetError::io(dir, e))?;
    let tmp = private.path().join(&name);
    let result = write_via(&tmp, dest, write);
    drop(private);
    result
}

/// Write `bytes` to `dest` through `tmp`.
pub fn write_bytes(tmp: &Path, dest: &Path, bytes: &[u8]) -> Result<(), DatasetError> {
    write_via(tmp, dest, |mut f| {
        f.write_all(bytes).map_err(|e| DatasetError::io(tmp, e))?;
        Ok(f)
    })
}
