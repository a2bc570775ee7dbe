use std::path::{Path, PathBuf};

use thiserror::Error;

/// A storage operation failed. The messages say what happened to which
/// file; what to do about it (which option to pass) is the caller's to say.
#[derive(Debug, Error)]
pub enum StoreError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Writing failed (a full disk, a lost mount); nothing was replaced.
    #[error("cannot write {path}: {message} (nothing was replaced)")]
    Write { path: PathBuf, message: String },
    /// The destination exists and replacing it was not asked for.
    #[error("{path} already exists (it was left untouched)")]
    Exists { path: PathBuf },
    /// The destination is not a regular file; it is never replaced.
    #[error("{path} is a {kind}, not a regular file; landshark replaces only regular files (it was left untouched)")]
    NotRegular { path: PathBuf, kind: &'static str },
    /// The directory of a destination does not exist.
    #[error("{path}: the output directory does not exist")]
    NoDirectory { path: PathBuf },
    #[error("{path}: not a readable Parquet file ({message})")]
    Parquet { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Schema { path: PathBuf, message: String },
    /// A saved file is not what was written (its digest differs, it is
    /// missing from its set, or it belongs to another set).
    #[error("{path} is corrupt: {reason}")]
    Corrupt { path: PathBuf, reason: String },
    /// Another process holds the lock of a directory.
    #[error("{path} is in use by another landshark run ({holder})")]
    Locked { path: PathBuf, holder: String },
}

impl StoreError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        StoreError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn write(path: &Path, e: impl std::fmt::Display) -> Self {
        StoreError::Write {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }

    pub(crate) fn parquet(path: &Path, e: impl std::fmt::Display) -> Self {
        StoreError::Parquet {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }

    pub(crate) fn schema(path: &Path, message: impl Into<String>) -> Self {
        StoreError::Schema {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}
