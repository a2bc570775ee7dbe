use std::path::PathBuf;

use thiserror::Error;

use crate::grid::Shard;

/// A sweep could not be set up, run or merged. Messages say what is in the
/// way; the options that get past it are named by the caller (the CLI).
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
    /// The directory holds the outputs of another spec.
    #[error("{dir} holds the outputs of another sweep spec (see {spec_file})")]
    OtherSpec { dir: PathBuf, spec_file: PathBuf },
    /// Chunks saved by an interrupted run are in the way of a fresh start.
    #[error("{saved} of {total} chunks of this sweep{} are already saved in {chunks_dir} by an interrupted run", shard_words(*.shard))]
    Interrupted {
        saved: usize,
        total: usize,
        shard: Option<Shard>,
        chunks_dir: PathBuf,
    },
    /// Results without a completion marker (an interrupted final assembly,
    /// or files not written by this version) are in the way.
    #[error("{dir} holds {file} without its completion marker {marker}: an unfinished run")]
    Unfinished {
        dir: PathBuf,
        file: PathBuf,
        marker: PathBuf,
    },
    /// A saved file (results, shard or chunk) fails verification.
    #[error("{path} is corrupt: {reason}")]
    Corrupt { path: PathBuf, reason: String },
    /// The directory is in use by another run.
    #[error("{dir} is in use by another landshark run ({holder})")]
    Locked { dir: PathBuf, holder: String },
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
    /// The shards directory is missing or holds no shard files.
    #[error("{} holds no shard files (shard-IIII-of-NNNN.cells.parquet)", dir.display())]
    NoShards { dir: PathBuf },
    /// Some shards of the split are missing.
    #[error(
        "missing shard(s) {} of {}",
        missing.iter().map(ToString::to_string).collect::<Vec<_>>().join(", "),
        dir.display()
    )]
    MissingShards { dir: PathBuf, missing: Vec<Shard> },
    /// Shards cannot be merged.
    #[error("{0}")]
    Merge(String),
}

fn shard_words(shard: Option<Shard>) -> String {
    shard.map_or(String::new(), |s| format!(" (shard {s})"))
}

impl SweepError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SweepError::Io {
            path: path.into(),
            source,
        }
    }

    /// A store error, with its corruption and lock cases lifted to ours.
    pub(crate) fn lift(e: landshark_store::StoreError) -> Self {
        use landshark_store::StoreError as S;
        match e {
            S::Corrupt { path, reason } => SweepError::Corrupt { path, reason },
            S::Locked { path, holder } => SweepError::Locked { dir: path, holder },
            e => SweepError::Store(e),
        }
    }

    /// True when the user can fix it by changing input or options.
    pub fn is_input_error(&self) -> bool {
        use landshark_store::StoreError as S;
        matches!(
            self,
            SweepError::Spec(_)
                | SweepError::OtherSpec { .. }
                | SweepError::Interrupted { .. }
                | SweepError::Unfinished { .. }
                | SweepError::Merge(_)
                | SweepError::NoShards { .. }
                | SweepError::MissingShards { .. }
                | SweepError::Store(S::Exists { .. } | S::NotRegular { .. })
        )
    }
}
