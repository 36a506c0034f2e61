//! The dataset layer's own error: a file that could not be written or read.

use std::path::PathBuf;
use thiserror::Error;

/// A dataset file that could not be written or read.
#[derive(Debug, Error)]
pub enum DatasetError {
    /// An operating-system error on `path` (a full disk, a missing directory, permissions).
    #[error("{path}: {err}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What the system said (not a `source`: the message already holds it, once).
        err: std::io::Error,
    },

    /// A file that is not what it should be (not Parquet, no `status` column, a bad manifest).
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl DatasetError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DatasetError::Io { path: path.into(), err: source }
    }
    /// A format error on `path`.
    pub fn format(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        DatasetError::Format { path: path.into(), message: message.into() }
    }
}
