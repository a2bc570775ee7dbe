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
    /// A grid point is not a valid robot (the spec's ratio bounds make this
    /// unreachable for a validated spec).
    #[error("grid point M2/M1 = {mass_ratio}, L2/L1 = {length_ratio}: {source}")]
    Point {
        mass_ratio: f64,
        length_ratio: f64,
        #[source]
        source: landshark_dynamics::ParamError,
    },
    /// A column of a sweep output holds a value no sweep writes.
    #[error("{path}: column `{column}` holds \"{value}\", which is not a region label; was it written by landshark sweep?")]
    Label {
        path: PathBuf,
        column: &'static str,
        value: String,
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
