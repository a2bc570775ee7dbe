use std::path::PathBuf;

use thiserror::Error;

/// A sweep could not be set up, run or merged.
#[derive(Debug, Error)]
pub enum SweepError {
    /// The spec is not valid.
    #[error(transparent)]
    Spec(#[from] landshark_spec::SpecError),
    /// A table could not be written or read.
    #[error(transparent)]
    Store(#[from] landshark_store::StoreError),
    /// A file or directory operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// A grid point is not a valid robot (a ratio so large or small that a
    /// mass, length or inertia is not a finite positive number).
    #[error("grid point M2/M1 = {mass_ratio}, L2/L1 = {length_ratio}: {source}")]
    Point {
        /// M2/M1 of the point.
        mass_ratio: f64,
        /// L2/L1 of the point.
        length_ratio: f64,
        /// Which parameter is out of range.
        #[source]
        source: landshark_dynamics::ParamError,
    },
    /// A sweep directory's spec file does not parse.
    #[error("{}: {source}", path.display())]
    SpecFile {
        /// The spec file.
        path: PathBuf,
        /// Why it is not a valid spec.
        #[source]
        source: landshark_spec::SpecError,
    },
    /// A sweep directory's spec file cannot be read as a spec (too large,
    /// not text).
    #[error("{}: {reason}; a sweep directory's {} is the spec its outputs come from", path.display(), crate::layout::SPEC_FILE)]
    BadSpecFile {
        /// The spec file.
        path: PathBuf,
        /// Why it cannot be read.
        reason: String,
    },
    /// The directory holds outputs but no spec file to say which spec they
    /// come from (and, for a run, they do not all verify against its spec).
    #[error(
        "{} holds {what} but no {} to say which spec they come from{}",
        dir.display(),
        crate::layout::SPEC_FILE,
        if *checked { ", and they do not all verify against this spec" } else { "" }
    )]
    NoSpecFile {
        /// The directory.
        dir: PathBuf,
        /// What it holds ("results", "shard files", "saved chunks").
        what: &'static str,
        /// True when a run checked them against its spec.
        checked: bool,
    },
    /// A map cannot be compared (a missing column, a malformed stored map).
    #[error("{}: {reason}", path.display())]
    Compare {
        /// The map.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A column of a sweep output holds a value no sweep writes.
    #[error("{path}: column `{column}` holds \"{value}\", which is not a region label; was it written by landshark sweep?")]
    Label {
        /// The file.
        path: PathBuf,
        /// The column.
        column: &'static str,
        /// The value found.
        value: String,
    },
    /// The output directory holds the outputs of another spec (and
    /// [`crate::RunOptions::force`] is off).
    #[error("{} holds the outputs of another sweep spec (see {})", dir.display(), spec_file.display())]
    OtherSpec {
        /// The output directory.
        dir: PathBuf,
        /// Its spec file.
        spec_file: PathBuf,
    },
    /// Chunks of an interrupted run are saved (and neither `resume` nor
    /// `force` is set, so they are kept).
    #[error(
        "{saved} of {total} chunks of this sweep{} are already saved in {} from an interrupted run{}",
        shard.map_or(String::new(), |s| format!(" (shard {s})")),
        chunks_dir.display(),
        match untrusted {
            0 => String::new(),
            n => format!(
                ", and {n} more cannot be trusted (damaged, an older version's or another spec's: \
                 `landshark status` names them; --resume computes them again)"
            ),
        }
    )]
    Interrupted {
        /// Where the chunks are.
        chunks_dir: PathBuf,
        /// Chunks saved that verify.
        saved: usize,
        /// Saved chunks that do not verify.
        untrusted: usize,
        /// Chunks of the run.
        total: usize,
        /// The shard, unless the run is the whole sweep.
        shard: Option<crate::Shard>,
    },
    /// The shards directory is missing or holds no shard files.
    #[error("{} holds no shard files (shard-IIII-of-NNNN.cells.parquet)", dir.display())]
    NoShards {
        /// The shards directory.
        dir: PathBuf,
    },
    /// Some shards of the split are missing.
    #[error(
        "missing shard(s) {} of {}",
        missing.iter().map(ToString::to_string).collect::<Vec<_>>().join(", "),
        dir.display()
    )]
    MissingShards {
        /// The output directory.
        dir: PathBuf,
        /// The shards not found.
        missing: Vec<crate::Shard>,
    },
    /// A split into `count` shards would leave some empty: at most one
    /// shard per cell.
    #[error(
        "{}",
        if *count == 0 {
            format!("0 shards: give at least 1 (and at most {cells}, one shard per cell)")
        } else {
            format!(
                "{count} shards for this sweep would leave some empty: it has only {cells} cells ({points} grid points x {} gaits); give at most {cells} (one shard per cell)",
                cells / points.max(&1)
            )
        }
    )]
    Split {
        /// Shards asked for.
        count: usize,
        /// Grid points of the sweep.
        points: usize,
        /// Cells of the sweep.
        cells: usize,
    },
    /// A shard of one split asked for in a directory that holds finished
    /// shards of another: `merge` joins the shards of one split only.
    #[error(
        "{} holds finished shards of a split into {}; --shard {asked} would add one of a split into {}, which `merge` cannot join with them; run --shard I/{n} (I = 0..{}) instead, or give another --out (or remove {} to start the split again)",
        dir.join("shards").display(),
        found.iter().map(usize::to_string).collect::<Vec<_>>().join(" and "),
        asked.count,
        found.iter().next().copied().unwrap_or(1).saturating_sub(1),
        dir.join("shards").display(),
        n = found.iter().next().copied().unwrap_or(1)
    )]
    OtherSplit {
        /// The output directory.
        dir: PathBuf,
        /// The shard counts of the finished shards there.
        found: std::collections::BTreeSet<usize>,
        /// The shard asked for.
        asked: crate::Shard,
    },
    /// The output directory cannot be made (a file on its path, no
    /// permission): the caller's choice of directory is at fault, not the
    /// run.
    #[error("cannot create the output directory {}: {source}", dir.display())]
    OutDir {
        /// The directory.
        dir: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// The directory holds no sweep (no spec file).
    #[error("{} holds no sweep ({} is missing)", dir.display(), spec_file.display())]
    NoSweep {
        /// The directory.
        dir: PathBuf,
        /// The spec file that is not there.
        spec_file: PathBuf,
    },
    /// Results without a completion marker (an interrupted final assembly,
    /// or files not written by this version) are in the way.
    #[error("{} holds {} without its completion marker {}: an unfinished run", dir.display(), file.display(), marker.display())]
    Unfinished {
        /// The output directory.
        dir: PathBuf,
        /// The unmarked result file.
        file: PathBuf,
        /// The marker that is missing.
        marker: PathBuf,
    },
    /// A saved file (results, shard or chunk) fails verification.
    #[error("{} is corrupt: {reason}", path.display())]
    Corrupt {
        /// The file that fails verification.
        path: PathBuf,
        /// How it fails.
        reason: String,
    },
    /// The directory is in use by another run.
    #[error("{} is in use by another landshark run ({holder})", dir.display())]
    Locked {
        /// The locked directory.
        dir: PathBuf,
        /// What the holder wrote about itself (pid, host, command).
        holder: String,
    },
    /// A sweep output carries no spec in its footer.
    #[error("{}: its footer holds no sweep spec (`landshark.spec`); was it written by a landshark sweep?", path.display())]
    NoSpec {
        /// The file.
        path: PathBuf,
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
        matches!(
            self,
            SweepError::Spec(_)
                | SweepError::OtherSpec { .. }
                | SweepError::Unfinished { .. }
                | SweepError::Interrupted { .. }
                | SweepError::NoShards { .. }
                | SweepError::MissingShards { .. }
                | SweepError::NoSpec { .. }
                | SweepError::Merge(_)
                | SweepError::Split { .. }
                | SweepError::OtherSplit { .. }
                | SweepError::NoSweep { .. }
                | SweepError::NoSpecFile { .. }
                | SweepError::Store(
                    landshark_store::StoreError::Exists { .. }
                        | landshark_store::StoreError::NotRegular { .. }
                )
        )
    }
}
