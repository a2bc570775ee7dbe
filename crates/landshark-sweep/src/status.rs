//! What an output directory holds: which shards of a sweep are complete,
//! in progress or missing, how many cells failed and why, and whether the
//! final files are there and belong to the spec.
//!
//! The files are judged by [`read_shard`] and [`read_final`], through the
//! verification of [`crate::layout`] (markers with SHA-256 digests,
//! footers checked against names and spec).

use std::path::Path;

use landshark_store::{for_each_row_group, ColumnKind, Field, Values};

use crate::grid::{Grid, Shard};
use crate::layout::{
    chunk_state, is_other_spec_reason, parse_shard_name, results_state, shard_paths, shard_state,
    State, CELLS_FILE, COMPLETE_FILE, MAP_FILE, SHARDS_DIR, SPEC_FILE,
};
use crate::spec::SweepSpec;
use crate::SweepError;

/// How many failure reasons a status shows.
pub const FIRST_FAILURES: usize = 5;

/// The state of one shard (or of the whole sweep, for an unsharded run).
#[derive(Debug, Clone, PartialEq)]
pub enum ShardState {
    /// Its files are there and belong to the spec.
    Complete {
        /// Cells of the shard that failed.
        failed_cells: usize,
    },
    /// Some of its chunks are saved: running, or interrupted.
    InProgress {
        /// Chunks saved (and verified).
        saved_chunks: usize,
        /// Chunks of the shard.
        chunks: usize,
        /// Saved chunks that fail verification (`--resume` computes them
        /// again), when there are any.
        damaged: Option<DamagedChunks>,
    },
    /// Nothing of it is saved.
    Missing,
    /// Files are there but cannot be trusted (the reason says why).
    Invalid(Distrust),
}

/// Saved chunks of a shard that fail verification.
#[derive(Debug, Clone, PartialEq)]
pub struct DamagedChunks {
    /// How many.
    pub count: usize,
    /// The first one's file and what is wrong with it.
    pub first: String,
    /// How many of them are intact but of another spec than DIR's
    /// sweep.toml (which may then have changed under them), whichever
    /// comes first.
    pub of_another_spec: usize,
}

/// Why files cannot be trusted.
#[derive(Debug, Clone, PartialEq)]
pub struct Distrust {
    /// The file and what is wrong with it, for a reader.
    pub reason: String,
    /// The file is intact but was made from another spec than DIR's
    /// sweep.toml ([`crate::layout::is_other_spec_reason`]): that file may have
    /// changed since.
    pub of_another_spec: bool,
}

impl Distrust {
    /// The distrust of a [`State::Corrupt`] set of files.
    fn of(path: &Path, reason: &str) -> Self {
        Self {
            reason: format!("{}: {reason}", path.display()),
            of_another_spec: is_other_spec_reason(reason),
        }
    }

    /// Files that could not be read to be judged.
    fn unreadable(e: &SweepError) -> Self {
        Self {
            reason: e.to_string(),
            of_another_spec: false,
        }
    }
}

/// The final `cells.parquet` / `map.parquet`.
#[derive(Debug, Clone, PartialEq)]
pub enum FinalState {
    /// Not written (yet).
    Absent,
    /// Present and from this spec, with the expected rows.
    Matches {
        /// Cells of the sweep that failed.
        failed_cells: usize,
    },
    /// Present without their completion marker: an assembly that was
    /// interrupted (`--resume` finishes it).
    Unfinished(String),
    /// Present but not the results of this spec, or damaged (the reason
    /// says why; `--force` computes them again, and `--resume` rebuilds
    /// damaged ones from saved chunks, when there are any).
    Mismatch(Distrust),
    /// `DIR/sweep.toml` is not the spec file the results' marker records:
    /// it changed after they were made (the reason says how). Running the
    /// spec they were made from writes it again and keeps them
    /// ([`crate::Outcome::restored_spec_file`]); computing them from the
    /// changed file would replace them.
    SpecChanged(String),
}

/// A failed cell and the reason it gave.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// The cell number.
    pub cell: u64,
    /// Its `status`: why it failed.
    pub reason: String,
}

/// What [`dir_status`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct DirStatus {
    /// The spec in `DIR/sweep.toml`.
    pub spec: SweepSpec,
    /// Shards the sweep is split into (1: unsharded).
    pub count: usize,
    /// Every shard of the split and its state.
    pub shards: Vec<(Shard, ShardState)>,
    /// The final files.
    pub finals: FinalState,
    /// Failed cells among the complete shards (or the final files).
    pub failed_cells: usize,
    /// The first [`FIRST_FAILURES`] of them, in cell order.
    pub first_failures: Vec<Failure>,
    /// Runs working in the directory now, as their locks show.
    pub running: Vec<Running>,
}

/// A run that holds a lock of the directory now.
#[derive(Debug, Clone, PartialEq)]
pub struct Running {
    /// The shard it computes; `None` for a whole run or a merge.
    pub shard: Option<Shard>,
    /// What it wrote about itself (pid, host, command), or its pid.
    pub who: String,
}

/// The runs holding `dir`'s locks: a whole run or a merge holds the
/// directory's own lock alone, each shard run a shared hold of it and its
/// shard's lock ([`crate::engine`]). Found without taking any lock
/// ([`landshark_store::lock::held`]), so looking never refuses a run.
pub fn running(dir: &Path) -> Vec<Running> {
    use landshark_store::lock::{held, LockMode, LOCK_FILE};
    match held(dir, LOCK_FILE) {
        None => Vec::new(),
        Some(h) if h.mode == LockMode::Exclusive => vec![Running {
            shard: None,
            who: h.who(),
        }],
        Some(_) => {
            let shards = dir.join(SHARDS_DIR);
            let mut runs: Vec<Running> = std::fs::read_dir(&shards)
                .into_iter()
                .flatten()
                .flatten()
                .filter_map(|e| {
                    let name = e.file_name().to_string_lossy().into_owned();
                    let shard = parse_shard_lock_name(&name)?;
                    let h = held(&shards, &name)?;
                    Some(Running {
                        shard: Some(shard),
                        who: h.who(),
                    })
                })
                .collect();
            runs.sort_by_key(|r| r.shard.map(|s| (s.count, s.index)));
            runs
        }
    }
}

/// The shard of a shard run's lock file, `.shard-IIII-of-NNNN.lock`.
fn parse_shard_lock_name(name: &str) -> Option<Shard> {
    let stem = name.strip_prefix('.')?.strip_suffix(".lock")?;
    parse_shard_name(&format!("{stem}.sha256"))
}

impl DirStatus {
    /// The sweep is done: the final files are there and match the spec.
    pub fn complete(&self) -> bool {
        matches!(self.finals, FinalState::Matches { .. })
    }

    /// Shards that are neither complete nor in progress (none when the
    /// results are complete: the shards are no longer needed).
    pub fn missing(&self) -> Vec<usize> {
        if self.complete() {
            return Vec::new();
        }
        self.shards
            .iter()
            .filter(|(_, s)| matches!(s, ShardState::Missing | ShardState::Invalid(_)))
            .map(|(sh, _)| sh.index)
            .collect()
    }

    /// Shards not complete (missing, invalid or in progress; none when the
    /// results are complete).
    pub fn incomplete(&self) -> Vec<usize> {
        if self.complete() {
            return Vec::new();
        }
        self.shards
            .iter()
            .filter(|(_, s)| !matches!(s, ShardState::Complete { .. }))
            .map(|(sh, _)| sh.index)
            .collect()
    }
}

/// The shard counts other than `count` of the shard files in `dir/shards`:
/// a split into `count` cannot be merged with them.
pub fn other_splits(dir: &Path, count: usize) -> std::collections::BTreeSet<usize> {
    let mut counts = shard_counts(dir);
    counts.remove(&count);
    counts
}

/// The shard counts of the shard files in `dir/shards`.
pub fn shard_counts(dir: &Path) -> std::collections::BTreeSet<usize> {
    let mut counts = std::collections::BTreeSet::new();
    if let Ok(entries) = std::fs::read_dir(dir.join(SHARDS_DIR)) {
        for e in entries.flatten() {
            if let Some(s) = parse_shard_name(&e.file_name().to_string_lossy()) {
                counts.insert(s.count);
            }
        }
    }
    counts
}

/// Reads the state of `dir`: the spec from `dir/sweep.toml`, split into
/// `count` shards (`None`: as the shard files there say, or unsharded).
pub fn dir_status(dir: &Path, count: Option<usize>) -> Result<DirStatus, SweepError> {
    let spec =
        crate::layout::dir_spec(dir)?.ok_or_else(|| match crate::layout::outputs_in(dir) {
            Some(what) => SweepError::NoSpecFile {
                dir: dir.to_path_buf(),
                what,
                checked: false,
            },
            None => SweepError::NoSweep {
                dir: dir.to_path_buf(),
                spec_file: dir.join(SPEC_FILE),
            },
        })?;
    let running = running(dir);
    let count = match count {
        Some(n) => n,
        None => {
            let counts = shard_counts(dir);
            match counts.len() {
                // No shard is finished yet: the runs working now say the
                // split (a job array's first minutes).
                0 => running
                    .iter()
                    .find_map(|r| r.shard.map(|s| s.count))
                    .unwrap_or(1),
                1 => *counts.iter().next().unwrap_or(&1),
                _ => {
                    return Err(SweepError::Merge(format!(
                        "{} holds shards of different splits (N = {counts:?}); keep the shards of one split only",
                        dir.join(SHARDS_DIR).display()
                    )))
                }
            }
        }
    };
    let grid = Grid::split(&spec, count);
    let finals = read_final(dir, &spec, &grid);
    let mut shards = Vec::with_capacity(count);
    for index in 0..count {
        let shard = Shard { index, count };
        let state = if count == 1 {
            match &finals {
                FinalState::Matches { failed_cells } => ShardState::Complete {
                    failed_cells: *failed_cells,
                },
                _ => chunk_progress(dir, &spec, &grid, shard),
            }
        } else {
            read_shard(dir, &spec, &grid, shard)
        };
        shards.push((shard, state));
    }
    // Failures: from the final cells when they are there, else from the
    // complete shards, in cell order.
    let mut failed_cells = 0;
    let mut first_failures = Vec::new();
    if let FinalState::Matches { failed_cells: f } = finals {
        failed_cells = f;
        if f > 0 {
            first_failures = failures(&dir.join(CELLS_FILE), FIRST_FAILURES)?;
        }
    } else if count > 1 {
        for (shard, state) in &shards {
            if let ShardState::Complete { failed_cells: f } = state {
                failed_cells += f;
                if *f > 0 && first_failures.len() < FIRST_FAILURES {
                    let more = failures(
                        &shard_paths(dir, *shard).0,
                        FIRST_FAILURES - first_failures.len(),
                    )?;
                    first_failures.extend(more);
                }
            }
        }
    }
    Ok(DirStatus {
        spec,
        count,
        shards,
        finals,
        failed_cells,
        first_failures,
        running,
    })
}

/// Judges the final files of `dir` against the spec: verified against
/// their completion marker by [`crate::layout::results_state`].
pub fn read_final(dir: &Path, spec: &SweepSpec, grid: &Grid) -> FinalState {
    let (cells, map) = (dir.join(CELLS_FILE), dir.join(MAP_FILE));
    match results_state(dir, spec, grid) {
        Ok(State::Complete { failed_cells }) => FinalState::Matches { failed_cells },
        Ok(State::Missing) if !cells.exists() && !map.exists() => FinalState::Absent,
        Ok(State::Missing) => FinalState::Unfinished(format!(
            "{} or {} is there without its completion marker {} (an unfinished assembly)",
            cells.display(),
            map.display(),
            dir.join(COMPLETE_FILE).display()
        )),
        Ok(State::Corrupt { path, reason }) if path == dir.join(SPEC_FILE) => {
            FinalState::SpecChanged(format!("{}: {reason}", path.display()))
        }
        Ok(State::Corrupt { path, reason }) => FinalState::Mismatch(Distrust::of(&path, &reason)),
        Err(e) => FinalState::Mismatch(Distrust::unreadable(&e)),
    }
}

/// Judges the files of one shard: verified against its marker by
/// [`crate::layout::shard_state`].
pub fn read_shard(dir: &Path, spec: &SweepSpec, grid: &Grid, shard: Shard) -> ShardState {
    match shard_state(dir, spec, shard) {
        Ok(State::Complete { failed_cells }) => ShardState::Complete { failed_cells },
        Ok(State::Missing) => chunk_progress(dir, spec, grid, shard),
        Ok(State::Corrupt { path, reason }) => ShardState::Invalid(Distrust::of(&path, &reason)),
        Err(e) => ShardState::Invalid(Distrust::unreadable(&e)),
    }
}

/// A shard without its files: how many of its chunks are saved (and verify).
fn chunk_progress(dir: &Path, spec: &SweepSpec, grid: &Grid, shard: Shard) -> ShardState {
    let range = grid.shard_chunks(shard.index);
    let chunks = range.len();
    let mut saved_chunks = 0;
    let mut damaged: Option<DamagedChunks> = None;
    for k in range {
        let distrust = match chunk_state(dir, spec, grid, k) {
            Ok(State::Complete { .. }) => {
                saved_chunks += 1;
                continue;
            }
            Ok(State::Missing) => continue,
            Ok(State::Corrupt { path, reason }) => Distrust::of(&path, &reason),
            Err(e) => Distrust::unreadable(&e),
        };
        let d = damaged.get_or_insert(DamagedChunks {
            count: 0,
            first: distrust.reason,
            of_another_spec: 0,
        });
        d.count += 1;
        d.of_another_spec += usize::from(distrust.of_another_spec);
    }
    if saved_chunks == 0 && damaged.is_none() {
        ShardState::Missing
    } else {
        ShardState::InProgress {
            saved_chunks,
            chunks,
            damaged,
        }
    }
}

/// The first `n` failed cells of a cells file, with their reasons.
fn failures(cells: &Path, n: usize) -> Result<Vec<Failure>, SweepError> {
    let fields = [
        Field::new("cell", ColumnKind::I64),
        Field::new("status", ColumnKind::Str),
    ];
    let mut out = Vec::new();
    for_each_row_group(cells, &fields, |t| {
        if out.len() >= n {
            return Ok(());
        }
        if let (Some(Values::I64(c)), Some(Values::Str(s))) = (t.column("cell"), t.column("status"))
        {
            for (cell, reason) in c.iter().zip(s) {
                if reason != "ok" && out.len() < n {
                    out.push(Failure {
                        cell: *cell as u64,
                        reason: reason.clone(),
                    });
                }
            }
        }
        Ok(())
    })?;
    Ok(out)
}
