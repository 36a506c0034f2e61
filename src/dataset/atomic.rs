//! The one atomic writer: every file of a dataset (parts, manifest) and every file `case`
//! writes is written to a temporary name, flushed, fsynced and renamed into place, so a reader
//! never sees a partial file, and a failed write leaves the destination untouched.

use super::error::DatasetError;
use std::fs::File;
use std::io::Write;
use std::path::Path;

/// Write `dest` through the temporary file `tmp` (on the same filesystem): `write` fills the
/// file and hands it back; then flush, fsync, rename, fsync of the directory. On any error the
/// temporary file is removed. A missing parent of `tmp` is created (a finishing shard may have
/// removed a shared temporary directory).
pub fn write_via(tmp: &Path, dest: &Path, write: impl FnOnce(File) -> Result<File, DatasetError>) -> Result<(), DatasetError> {
    let result = (|| -> Result<(), DatasetError> {
        let file = match File::create(tmp) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                if let Some(dir) = tmp.parent() {
                    std::fs::create_dir_all(dir).map_err(|e| DatasetError::io(dir, e))?;
                }
                File::create(tmp)
            }
            other => other,
        }
        .map_err(|e| DatasetError::io(tmp, e))?;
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
    if result.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    result
}

/// Write `bytes` to `dest` through `tmp`.
pub fn write_bytes(tmp: &Path, dest: &Path, bytes: &[u8]) -> Result<(), DatasetError> {
    write_via(tmp, dest, |mut f| {
        f.write_all(bytes).map_err(|e| DatasetError::io(tmp, e))?;
        Ok(f)
    })
}
