use std::path::{Path, PathBuf};

use thiserror::Error;

/// A storage operation failed.
#[derive(Debug, Error)]
pub enum StoreError {
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    #[error("{path} already exists; pass --force to overwrite it (it was left untouched)")]
    /// The destination exists and overwriting was not asked for.
    Exists {
        /// The file left untouched.
        path: PathBuf,
    },
    #[error("{path}: not a readable Parquet file ({message})")]
    /// The file is not Parquet that can be read.
    Parquet {
        /// The file.
        path: PathBuf,
        /// What the Parquet reader or writer said.
        message: String,
    },
    #[error("{path}: {message}")]
    /// The file's columns are not those expected.
    Schema {
        /// The file.
        path: PathBuf,
        /// Which column and what is wrong with it.
        message: String,
    },
}

impl StoreError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        StoreError::Io {
            path: path.to_path_buf(),
            source,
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
