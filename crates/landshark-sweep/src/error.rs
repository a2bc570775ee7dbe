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
    /// The output directory holds the outputs of another spec (and
    /// [`crate::RunOptions::force`] is off).
    #[error("{} holds the outputs of another sweep spec (see {})", dir.display(), spec_file.display())]
    OtherSpec { dir: PathBuf, spec_file: PathBuf },
    /// The output directory already holds this sweep's results (and neither
    /// `force` nor `resume` is set).
    #[error("{} already holds the results of this sweep", dir.display())]
    AlreadyComplete { dir: PathBuf },
    /// Chunks of an interrupted run are saved (and neither `resume` nor
    /// `force` is set, so they are kept).
    #[error(
        "{saved} of {total} chunks of this sweep{} are already saved in {} from an interrupted run",
        shard.map_or(String::new(), |s| format!(" (shard {s})")),
        chunks_dir.display()
    )]
    Interrupted {
        chunks_dir: PathBuf,
        saved: usize,
        total: usize,
        /// The shard, unless the run is the whole sweep.
        shard: Option<crate::Shard>,
    },
    /// The shards directory is missing or holds no shard files.
    #[error("{} holds no shard files (shard-IIII-of-NNNN.cells.parquet)", dir.display())]
    NoShards { dir: PathBuf },
    /// Some shards of the split are missing.
    #[error(
        "missing shard(s) {} of {}",
        missing.iter().map(ToString::to_string).collect::<Vec<_>>().join(", "),
        dir.display()
    )]
    MissingShards {
        dir: PathBuf,
        missing: Vec<crate::Shard>,
    },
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
                | SweepError::OtherSpec { .. }
                | SweepError::AlreadyComplete { .. }
                | SweepError::Interrupted { .. }
                | SweepError::NoShards { .. }
                | SweepError::MissingShards { .. }
                | SweepError::Label { .. }
                | SweepError::Merge(_)
                | SweepError::Store(landshark_store::StoreError::Exists { .. })
        )
    }
}
