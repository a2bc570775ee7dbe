use std::path::PathBuf;

use thiserror::Error;

/// A sweep could not be set up, run or merged.
#[derive(Debug, Error)]
pub enum SweepError {
    #[error(transparent)]
    Spec(#[from] landshark_spec::SpecError),
    #[error(transparent)]
    Store(#[from] landshark_store::StoreError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The output directory is in a state that the options do not allow.
    #[error("{0}")]
    State(String),
    /// Shards cannot be merged.
    #[error("{0}")]
    Merge(String),
}

impl SweepError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SweepError::Io {
            path: path.into(),
            source,
        }
    }

    /// True when the user can fix it by changing input or options.
    pub fn is_input_error(&self) -> bool {
        matches!(
            self,
            SweepError::Spec(_)
                | SweepError::State(_)
                | SweepError::Merge(_)
                | SweepError::Store(landshark_store::StoreError::Exists { .. })
        )
    }
}
