use std::path::{Path, PathBuf};

use thiserror::Error;

/// A storage operation failed. The messages say what happened to which
/// file; what to do about it (which option to pass) is the caller's to say.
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
    /// Writing failed (a full disk, a lost mount); nothing was replaced.
    #[error("cannot write {path}: {message} (nothing was replaced)")]
    Write {
        /// The destination.
        path: PathBuf,
        /// What the system or the Parquet writer said.
        message: String,
    },
    /// The destination exists and overwriting was not asked for.
    #[error("{path} already exists (it was left untouched)")]
    Exists {
        /// The file left untouched.
        path: PathBuf,
    },
    /// The destination is not a regular file; it is never replaced.
    #[error("{path} is a {kind}, not a regular file; landshark replaces only regular files (it was left untouched)")]
    NotRegular {
        /// The destination.
        path: PathBuf,
        /// What it is (symbolic link, FIFO, character device, ...).
        kind: &'static str,
    },
    /// The directory of a destination does not exist.
    #[error("{path}: the output directory does not exist")]
    NoDirectory {
        /// The missing directory.
        path: PathBuf,
    },
    /// The file is not a scratch table (Arrow IPC) that can be read.
    #[error("{path}: not a readable Arrow IPC file ({message})")]
    Ipc {
        /// The file.
        path: PathBuf,
        /// What the Arrow IPC reader said.
        message: String,
    },
    /// The file is not Parquet that can be read.
    #[error("{path}: not a readable Parquet file ({message})")]
    Parquet {
        /// The file.
        path: PathBuf,
        /// What the Parquet reader said.
        message: String,
    },
    /// The file's columns are not those expected.
    #[error("{path}: {message}")]
    Schema {
        /// The file.
        path: PathBuf,
        /// Which column and what is wrong with it.
        message: String,
    },
    /// A saved file is not what was written (its digest differs, it is
    /// missing from its set, or it belongs to another set).
    #[error("{path} is corrupt: {reason}")]
    Corrupt {
        /// The file that fails verification.
        path: PathBuf,
        /// How it fails.
        reason: String,
    },
    /// Another process holds the lock of a directory.
    #[error("{path} is in use by another landshark run ({holder})")]
    Locked {
        /// The locked directory.
        path: PathBuf,
        /// What the holder wrote about itself (pid, host, command).
        holder: String,
    },
}

/// A writer's error as its reader needs it: Parquet and Arrow wrap the
/// I/O error of a full disk as "External: ..." and "Io error: ...", which
/// name their own error types, not the problem.
fn without_library_prefixes(mut message: &str) -> &str {
    while let Some(rest) = ["External: ", "Io error: "]
        .iter()
        .find_map(|p| message.strip_prefix(p))
    {
        message = rest;
    }
    message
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
            message: without_library_prefixes(&e.to_string()).to_string(),
        }
    }

    pub(crate) fn parquet(path: &Path, e: impl std::fmt::Display) -> Self {
        StoreError::Parquet {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }

    pub(crate) fn ipc(path: &Path, e: impl std::fmt::Display) -> Self {
        StoreError::Ipc {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_disk_is_named_without_the_writers_error_types() {
        let full = || std::io::Error::other("No space left on device (os error 28)");
        let parquet = parquet::errors::ParquetError::External(Box::new(full()));
        let arrow = arrow_schema::ArrowError::IoError(full().to_string(), full());
        for e in [
            StoreError::write(Path::new("a.parquet"), parquet),
            StoreError::write(Path::new("a.arrow"), arrow),
        ] {
            let text = e.to_string();
            assert!(
                text.contains(": No space left on device (os error 28) (nothing was replaced)"),
                "{text}"
            );
            assert!(
                !text.contains("External") && !text.contains("Io error"),
                "{text}"
            );
        }
    }
}
