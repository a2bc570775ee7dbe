//! The sweep engine: chunks of whole grid points, each simulated in parallel
//! and saved atomically; then the chunks are joined into the outputs.
//!
//! The layout of an output directory, and the markers that say what in it
//! is complete, are in [`crate::layout`]. A run holds the directory's lock
//! (exclusive for a whole sweep or a merge, shared plus the shard's own
//! lock for `--shard I/N`, so that the jobs of an array share a directory).
//!
//! Memory is bounded by a few chunks (at most two of about `chunk_cells`
//! cells, 2048 by default) whatever the size of the grid. A run killed at
//! any instant loses at most the chunks not yet saved (two, each computing
//! or being written by the thread that computed it): saved chunks are on disk with
//! their markers, and `resume` skips those that verify and recomputes those
//! that do not. The final assembly writes `cells.parquet`, `map.parquet`,
//! then the marker, then removes the chunks: an interruption before the
//! marker leaves the chunks to join again, one after leaves complete
//! results and leftover chunks that the next run removes.

use std::fs;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use landshark_store::atomic::{clean_stale_temporaries, write_bytes};
use landshark_store::lock::{this_run, DirLock, LockMode, LOCK_FILE};
use landshark_store::manifest::{write_manifest_with, Entry};
use landshark_store::{concat, concat_regrouped, Durability, TableWriter};

use landshark_dynamics::lanes::LANES;
use landshark_dynamics::Partition;

use crate::cell::{simulate_cells, CellResult};
use crate::classify::{classify_point, MapRow};
use crate::grid::{CellParams, Grid, Shard};
pub use crate::layout::{
    chunk_marker, chunk_path, legacy_chunk_markers, legacy_chunk_path, shard_marker, shard_paths,
    State, CELLS_FILE, CHUNKS_DIR, COMPLETE_FILE, MAP_FILE, SHARDS_DIR, SPEC_FILE,
};
use crate::layout::{
    chunk_state, is_other_spec_reason, results_state, shard_state, CHUNKS_KEY, CHUNK_KEY,
    FAILED_KEY, HASH_KEY, SHARD_KEY, TABLE_KEY,
};
use crate::spec::SweepSpec;
use crate::tables::{cells_table, map_table};
use crate::SweepError;

/// Chunks per row group of the final files: about 32k cells, a usual
/// Parquet row-group size. Larger row groups keep the footer, which the
/// writer holds in memory until the end, small for grids of millions of
/// cells (measured: 21 MB of footer state for 1027 one-chunk row groups).
pub const CHUNKS_PER_ROW_GROUP: usize = 16;

/// Cells per parallel task: enough for the lane integrator's lanes to stay
/// full (it takes a task's cells most work first, a lane taking the next as
/// its own ends; a task holds a few points' gait families), few enough
/// that a chunk still makes tens of tasks for the threads to share.
pub const CELLS_PER_TASK: usize = 16 * LANES;

/// Plot files that belong to a finished sweep (written by the caller).
pub const PLOT_FILES: [&str; 2] = ["map.png", "map.svg"];

/// The instants of the final assembly, reported to [`Progress::stage`] (in
/// this order) so that tests can interrupt a run at each of them.
pub mod stage {
    /// Every chunk of the run is saved; nothing of the join is written.
    pub const CHUNKS_SAVED: &str = "chunks-saved";
    /// The map output is in place, the cells output is not (nor the
    /// marker): a caller may start drawing the map.
    pub const MAP_WRITTEN: &str = "map-written";
    /// The first row group of the joined cells file is written to its
    /// temporary (a half-written temporary exists).
    pub const CELLS_JOINING: &str = "cells-joining";
    /// Both outputs are in place, their marker is not.
    pub const CELLS_WRITTEN: &str = "cells-written";
    /// The marker is written; the chunks are not yet removed.
    pub const MARKER_WRITTEN: &str = "marker-written";
    /// The first chunk is removed, the others are still there.
    pub const CHUNKS_REMOVING: &str = "chunks-removing";
    /// Every stage, in order.
    pub const ALL: [&str; 6] = [
        CHUNKS_SAVED,
        MAP_WRITTEN,
        CELLS_JOINING,
        CELLS_WRITTEN,
        MARKER_WRITTEN,
        CHUNKS_REMOVING,
    ];
}

/// Reports progress in cells; called from worker threads.
pub trait Progress: Sync {
    /// `total` cells are in this run, `done` of them were already saved.
    fn start(&self, _total: u64, _done: u64) {}
    /// `cells` more cells are done.
    fn advance(&self, _cells: u64) {}
    /// The run is over.
    fn finish(&self) {}
    /// The run reached one of the [`stage`]s of its final assembly.
    fn stage(&self, _name: &str) {}
}

/// No progress output.
pub struct NoProgress;
impl Progress for NoProgress {}

/// How to run a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// The output directory.
    pub dir: PathBuf,
    /// The slice of the sweep to compute.
    pub shard: Shard,
    /// Finish an interrupted run, keeping its saved chunks.
    pub resume: bool,
    /// Discard whatever this sweep (shard) already has in `dir`.
    pub force: bool,
}

/// What a run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The cells table written.
    pub cells: PathBuf,
    /// The map table written.
    pub map: PathBuf,
    /// True for a whole sweep (or a merge): `cells`/`map` are the results.
    pub complete: bool,
    /// Chunks computed now and chunks reused from an earlier run.
    pub computed_chunks: usize,
    /// Chunks reused from an earlier run.
    pub reused_chunks: usize,
    /// Cells of the sweep (or shard).
    pub total_cells: usize,
    /// Cells that failed (recorded, not fatal).
    pub failed_cells: usize,
    /// The run found the results already there (and verified them).
    pub already_complete: bool,
    /// Saved chunks that failed verification and were computed again.
    pub recomputed_corrupt: Vec<PathBuf>,
    /// Temporaries of killed runs that this run removed.
    pub cleaned_temporaries: Vec<PathBuf>,
    /// `DIR/sweep.toml` was missing or not this spec (changed, damaged),
    /// yet every saved output there verified against this spec: it was
    /// written again (a whole run only; see `restorable`).
    pub restored_spec_file: Option<PathBuf>,
    /// For a merge: how many shards were joined.
    pub merged_shards: Option<usize>,
    /// Outputs of this run that were there and failed verification, and
    /// that `--resume` replaced with outputs rebuilt from the saved chunks
    /// (which verified): the file that failed.
    pub rebuilt: Option<PathBuf>,
}

/// Footer metadata of the final `cells`/`map` files.
pub fn final_metadata(spec: &SweepSpec, grid: &Grid, table: &str) -> Vec<(String, String)> {
    let description = if table == "cells" {
        cells_table(spec).footer_description()
    } else {
        map_table(spec).footer_description()
    };
    vec![
        ("landshark.command".into(), "sweep".into()),
        ("landshark.version".into(), env!("CARGO_PKG_VERSION").into()),
        ("landshark.spec".into(), spec.canonical_toml()),
        (HASH_KEY.into(), spec.hash()),
        (
            "landshark.model".into(),
            match &spec.slip {
                Some(s) => format!(
                    "{} with slip ({}, {} settings)",
                    spec.model,
                    s.settings.first().map_or("none", |x| x.law.name()),
                    s.settings.len()
                ),
                None => spec.model.to_string(),
            },
        ),
        (TABLE_KEY.into(), table.into()),
        (
            "landshark.grid".into(),
            format!(
                "{} mass ratios x {} length ratios x {}{} gaits = {} cells in {} chunks",
                grid.mass_ratio.len(),
                grid.length_ratio.len(),
                if grid.slips.is_empty() {
                    String::new()
                } else {
                    format!("{} slip settings x ", grid.slips.len())
                },
                grid.gaits.len(),
                grid.cells(),
                grid.chunks()
            ),
        ),
        ("landshark.description".into(), description),
    ]
}

fn remove_if_exists(path: &Path) -> Result<(), SweepError> {
    match fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(SweepError::io(path, e)),
        Ok(m) if !m.file_type().is_file() => {
            Err(SweepError::Store(landshark_store::StoreError::NotRegular {
                path: path.to_path_buf(),
                kind: crate::layout::not_regular(path).unwrap_or("special file"),
            }))
        }
        Ok(_) => fs::remove_file(path).map_err(|e| SweepError::io(path, e)),
    }
}

/// Removes the data files and marker of chunk `k` (marker first, so that a
/// half-removed chunk is never taken for a saved one).
fn remove_chunk(dir: &Path, k: usize) -> Result<(), SweepError> {
    remove_if_exists(&chunk_marker(dir, k))?;
    for legacy in legacy_chunk_markers(dir, k) {
        remove_if_exists(&legacy)?;
    }
    for table in ["cells", "map"] {
        remove_if_exists(&chunk_path(dir, table, k))?;
        // Left by a version that saved chunks as Parquet.
        remove_if_exists(&legacy_chunk_path(dir, table, k))?;
    }
    Ok(())
}

/// Removes the chunks `range` once the outputs they made are in place: the
/// first alone (the stage [`stage::CHUNKS_REMOVING`] follows it), the rest
/// on the pool. Unlinking a file frees its pages, and that work overlaps on
/// two cores (fig2's 74 chunks: 11 ms on one). Failures are reported for
/// the lowest chunk, as when they were removed one by one.
fn remove_chunks(
    dir: &Path,
    range: std::ops::Range<usize>,
    progress: &dyn Progress,
) -> Result<(), SweepError> {
    let Some(first) = range.clone().next() else {
        return Ok(());
    };
    remove_chunk(dir, first)?;
    progress.stage(stage::CHUNKS_REMOVING);
    let removed: Vec<Result<(), SweepError>> = (first + 1..range.end)
        .into_par_iter()
        .map(|k| remove_chunk(dir, k))
        .collect();
    removed.into_iter().collect()
}

/// A marker's name: `*.sha256`, or `*.xxh128` for a chunk's (`*.b3` for
/// one of an older version's).
fn is_marker(name: &str) -> bool {
    [".sha256", ".xxh128", ".b3"]
        .iter()
        .any(|ext| name.ends_with(ext))
}

/// What [`clear_outputs`] does with `DIR/sweep.toml`.
#[derive(Clone, Copy, PartialEq, Eq)]
enum SpecFile {
    /// Removed: it is another spec's.
    Remove,
    /// Kept: it is this run's (removing it only to write the same bytes
    /// again cost two syncs, 10-15 ms, in every `--force` run).
    Keep,
}

/// Removes every file landshark writes in `dir` (and nothing else), the
/// spec file as `spec` says; the completion marker goes first.
fn clear_outputs(dir: &Path, spec: SpecFile) -> Result<(), SweepError> {
    for name in [COMPLETE_FILE, SPEC_FILE, CELLS_FILE, MAP_FILE]
        .iter()
        .chain(PLOT_FILES.iter())
    {
        if *name == SPEC_FILE && spec == SpecFile::Keep {
            continue;
        }
        remove_if_exists(&dir.join(name))?;
    }
    for sub in [CHUNKS_DIR, SHARDS_DIR] {
        remove_ours_in(&dir.join(sub))?;
    }
    Ok(())
}

/// Removes the files landshark writes in the subdirectory `d` (data files
/// and markers, markers first, whatever their index), then `d` if that
/// leaves it empty. Only for a run that holds DIR alone.
pub(crate) fn remove_ours_in(d: &Path) -> Result<(), SweepError> {
    if !d.is_dir() {
        return Ok(());
    }
    let mut names: Vec<PathBuf> = fs::read_dir(d)
        .map_err(|e| SweepError::io(d, e))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let n = p.file_name().map(|n| n.to_string_lossy().into_owned());
            n.is_some_and(|n| n.ends_with(".parquet") || n.ends_with(".arrow") || is_marker(&n))
        })
        .collect();
    names.sort_by_key(|p| !is_marker(&p.to_string_lossy()));
    for p in names {
        remove_if_exists(&p)?;
    }
    let _ = fs::remove_dir(d);
    Ok(())
}

/// The locks of a run: the directory's (exclusive for a whole run, shared
/// for a shard) and, for a shard, its own.
fn lock(dir: &Path, shard: Option<Shard>) -> Result<Vec<DirLock>, SweepError> {
    let who = this_run();
    let mode = if shard.is_some() {
        LockMode::Shared
    } else {
        LockMode::Exclusive
    };
    let mut locks = vec![DirLock::acquire(dir, LOCK_FILE, mode, &who).map_err(SweepError::lift)?];
    if let Some(s) = shard {
        let d = dir.join(SHARDS_DIR);
        fs::create_dir_all(&d).map_err(|e| SweepError::io(&d, e))?;
        let name = format!(".{}.lock", s.stem());
        locks.push(
            DirLock::acquire(&d, &name, LockMode::Exclusive, &who).map_err(SweepError::lift)?,
        );
    }
    Ok(locks)
}

/// Removes temporaries of killed runs in `dir` and its subdirectories
/// (those still being written by live runs are left alone).
pub(crate) fn clean_temporaries(dir: &Path) -> Result<Vec<PathBuf>, SweepError> {
    let mut removed = Vec::new();
    for d in [
        dir.to_path_buf(),
        dir.join(CHUNKS_DIR),
        dir.join(SHARDS_DIR),
    ] {
        removed.extend(clean_stale_temporaries(&d)?);
    }
    Ok(removed)
}

/// Locks `dir` for a run (`shard` is `None` for a whole run or a merge),
/// cleans stale temporaries, and checks `DIR/sweep.toml` against the spec:
/// another spec's outputs are refused, or cleared with `force`.
pub(crate) fn open_dir(
    dir: &Path,
    spec: Option<&SweepSpec>,
    shard: Option<Shard>,
    (force, resume): (bool, bool),
) -> Result<Opened, SweepError> {
    fs::create_dir_all(dir).map_err(|source| SweepError::OutDir {
        dir: dir.to_path_buf(),
        source,
    })?;
    // Something else where the chunks or the shards go (and a shard run's
    // lock, in DIR/shards) is in the way, and is named (exit 2), not an
    // I/O failure halfway through the run.
    if let Some((p, kind, what)) = crate::layout::subdir_in_the_way(dir) {
        return Err(SweepError::OutDir {
            dir: p,
            source: std::io::Error::other(format!(
                "a {kind} is there, where landshark keeps its {what}; move it away"
            )),
        });
    }
    let locks = lock(dir, shard)?;
    // Files of this run in the way that landshark does not remove (links,
    // directories): refused before anything is changed, not met halfway
    // through removing what stands beside them.
    if let Some(spec) = spec {
        refuse_irregular(dir, spec, shard.unwrap_or(Shard::WHOLE))?;
    }
    let cleaned = clean_temporaries(dir)?;
    let spec_file = dir.join(SPEC_FILE);
    let mut restored = None;
    if let Some(spec) = spec {
        // A spec file that cannot be read (too large, not text, not a
        // file) is, like one of another spec, replaced only by `--force`
        // or by a restore; other errors stop here.
        let theirs = match crate::layout::dir_spec_text(dir) {
            Err(e @ SweepError::BadSpecFile { .. }) => Err(e),
            Err(e) => return Err(e),
            Ok(text) => Ok(text),
        };
        let ours = spec_file_text(spec);
        let differs = !matches!(&theirs, Ok(Some(t)) if *t == ours);
        // Only a whole run restores: it holds DIR alone, while a shard
        // run shares it with the runs of the other shards.
        let found = if differs && !force && shard.is_none() {
            restorable(dir, spec)?
        } else {
            Restorable::No
        };
        if let (Restorable::Chunks { saved, damaged }, false) = (found, resume) {
            // Saved chunks are taken up only by --resume; without it the
            // run refuses them, and leaves the spec file as it was.
            return Err(SweepError::Interrupted {
                saved,
                untrusted: damaged,
                total: Grid::split(spec, 1).chunks(),
                shard: None,
                chunks_dir: dir.join(CHUNKS_DIR),
            });
        }
        if found != Restorable::No {
            // Changed (edited, damaged, removed) after outputs that all
            // verify against this spec were made: put it back, keep them.
            write_spec_file(dir, spec)?;
            restored = Some(spec_file.clone());
        } else {
            let other = match theirs {
                // No spec file: a fresh directory, unless outputs are there
                // that nothing says are this spec's.
                Ok(None) => crate::layout::outputs_in(dir).map(|what| SweepError::NoSpecFile {
                    dir: dir.to_path_buf(),
                    what,
                    // A whole run checked them (`restorable`), but not
                    // shard files; a shard run does not look.
                    checked: shard.is_none() && crate::status::shard_counts(dir).is_empty(),
                }),
                Ok(Some(text))
                    if SweepSpec::parse(&text).is_ok_and(|s| s.hash() == spec.hash()) =>
                {
                    None
                }
                Ok(Some(_)) => Some(SweepError::OtherSpec {
                    dir: dir.to_path_buf(),
                    spec_file: spec_file.clone(),
                }),
                Err(e) => Some(e),
            };
            if let Some(e) = other {
                if !force {
                    return Err(e);
                }
                if shard.is_some() {
                    // Other shards may be running beside this one: clear
                    // only the results and the spec, not their files.
                    for name in [COMPLETE_FILE, SPEC_FILE, CELLS_FILE, MAP_FILE] {
                        remove_if_exists(&dir.join(name))?;
                    }
                } else {
                    clear_outputs(dir, SpecFile::Remove)?;
                }
            }
        }
    }
    if let (Some(spec), Some(_), false) = (spec, shard, force) {
        if results_of_another_spec(dir, spec) {
            return Err(SweepError::OtherSpec {
                dir: dir.to_path_buf(),
                spec_file: dir.join(COMPLETE_FILE),
            });
        }
    }
    if let Some(asked) = shard {
        // Checked under the shard's lock: shards of another split would make
        // the directory unmergeable, and this run's hour of work wasted.
        let found = crate::status::other_splits(dir, asked.count);
        if !found.is_empty() {
            return Err(SweepError::OtherSplit {
                dir: dir.to_path_buf(),
                found,
                asked,
            });
        }
    }
    Ok(Opened {
        locks,
        cleaned,
        restored,
    })
}

/// True when `dir`'s results are another spec's: their marker records
/// another spec file than `spec`'s (they were made from another spec, or
/// under a spec file since changed), or, whatever the marker (gone,
/// garbage), a results file's footer names another spec. A shard run,
/// slurm or merge would replace them at the merge; only a whole run
/// verifies them itself.
pub fn results_of_another_spec(dir: &Path, spec: &SweepSpec) -> bool {
    let ours = spec_file_digest(spec);
    let by_marker =
        landshark_store::manifest::read_manifest(&dir.join(COMPLETE_FILE)).is_ok_and(|m| {
            m.is_some_and(|entries| {
                entries
                    .iter()
                    .find(|e| e.name == SPEC_FILE)
                    .is_some_and(|e| e.digest != ours)
            })
        });
    let by_footer = [CELLS_FILE, MAP_FILE].iter().any(|f| {
        landshark_store::read_footer(&dir.join(f))
            .is_ok_and(|(kv, _)| kv.get(HASH_KEY).is_some_and(|h| *h != spec.hash()))
    });
    by_marker || by_footer
}

/// What [`open_dir`] found and holds.
pub(crate) struct Opened {
    /// The locks, held until dropped.
    pub locks: Vec<DirLock>,
    /// Temporaries of killed runs, removed.
    pub cleaned: Vec<PathBuf>,
    /// The spec file, written again ([`Outcome::restored_spec_file`]).
    pub restored: Option<PathBuf>,
}

/// True when `dir` holds saved outputs and every one verifies against
/// `spec`, whatever `DIR/sweep.toml` says now (the caller holds `dir`
/// alone): the results, when their marker is there (they verify as
/// `results_state` verifies them, with this spec's file in place of the
/// one on disk), and any shard files beside them by their footers; else,
/// when no shard file is there, the saved chunks: at least one verifies,
/// and none is intact and of another spec (a damaged one is recomputed by
/// `--resume`, as it would be anyway). Everything is verified here, before
/// the spec file is written again.
fn restorable(dir: &Path, spec: &SweepSpec) -> Result<Restorable, SweepError> {
    let carries_spec = |p: &Path| {
        landshark_store::read_footer(p)
            .is_ok_and(|(kv, _)| kv.get(HASH_KEY).is_some_and(|h| *h == spec.hash()))
    };
    let has_shards = !crate::status::shard_counts(dir).is_empty();
    let with_our_file = crate::layout::results_state_with_spec_file(
        dir,
        spec,
        &Grid::new(spec),
        &spec_file_digest(spec),
    )?;
    match with_our_file {
        State::Corrupt { .. } => return Ok(Restorable::No),
        State::Complete { .. } => {
            // Shard files beside the results must be this spec's too
            // (their footers say): "every output" is every output.
            let shards = fs::read_dir(dir.join(SHARDS_DIR))
                .into_iter()
                .flatten()
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "parquet"));
            for p in shards {
                if !carries_spec(&p) {
                    return Ok(Restorable::No);
                }
            }
            return Ok(Restorable::Results);
        }
        State::Missing if has_shards => return Ok(Restorable::No),
        State::Missing => {}
    }
    let grid = Grid::split(spec, 1);
    let (mut saved, mut damaged) = (0, 0);
    for k in grid.shard_chunks(0) {
        match chunk_state(dir, spec, &grid, k)? {
            State::Complete { .. } => saved += 1,
            State::Missing => {}
            // Intact, and of another spec: not this spec's directory.
            State::Corrupt { reason, .. } if is_other_spec_reason(&reason) => {
                return Ok(Restorable::No)
            }
            // Damaged (or an older version's): of no spec anyone can tell,
            // and recomputed by --resume like any damaged chunk.
            State::Corrupt { .. } => damaged += 1,
        }
    }
    Ok(if saved > 0 {
        Restorable::Chunks { saved, damaged }
    } else {
        Restorable::No
    })
}

/// The files a run of `shard` may remove or replace (its chunks, in every
/// format of every version, its outputs and their marker, and for a whole
/// run the plots): the first that is there and not a regular file, as an
/// error that names it.
fn refuse_irregular(dir: &Path, spec: &SweepSpec, shard: Shard) -> Result<(), SweepError> {
    let grid = Grid::split(spec, shard.count);
    if shard.index >= grid.shards() {
        return Ok(());
    }
    let mut paths: Vec<PathBuf> = if shard.is_whole() {
        [COMPLETE_FILE, CELLS_FILE, MAP_FILE]
            .iter()
            .chain(PLOT_FILES.iter())
            .map(|f| dir.join(f))
            .collect()
    } else {
        let (c, m) = shard_paths(dir, shard);
        vec![shard_marker(dir, shard), c, m]
    };
    for k in grid.shard_chunks(shard.index) {
        paths.push(chunk_marker(dir, k));
        paths.extend(legacy_chunk_markers(dir, k));
        for table in ["cells", "map"] {
            paths.push(chunk_path(dir, table, k));
            paths.push(legacy_chunk_path(dir, table, k));
        }
    }
    match paths
        .into_iter()
        .find_map(|p| crate::layout::not_regular(&p).map(|kind| (p, kind)))
    {
        Some((path, kind)) => Err(SweepError::Store(landshark_store::StoreError::NotRegular {
            path,
            kind,
        })),
        None => Ok(()),
    }
}

/// True when `--resume` rebuilds the outputs of `shard` in `dir` (the
/// results, for [`Shard::WHOLE`]) from saved chunks rather than refusing
/// them: they fail verification for damage alone (not by a spec file their
/// marker does not record, nor by footers of another spec), they and their
/// marker are regular files (or gone), and a saved chunk of `shard`
/// verifies against `spec`. The run, `status` and the advice of a refusal
/// all ask this, so that what they advise is what a run does.
pub fn rebuildable(dir: &Path, spec: &SweepSpec, shard: Shard) -> bool {
    let grid = Grid::split(spec, shard.count);
    if shard.index >= grid.shards() {
        return false;
    }
    let state = if shard.is_whole() {
        results_state(dir, spec, &grid)
    } else {
        shard_state(dir, spec, shard)
    };
    state.is_ok_and(|state| rebuildable_from(dir, spec, shard, &grid, &state))
}

/// [`rebuildable`], given the state of the outputs (as the run has it
/// already: verifying them again would hash them twice) and the split.
fn rebuildable_from(
    dir: &Path,
    spec: &SweepSpec,
    shard: Shard,
    grid: &Grid,
    state: &State,
) -> bool {
    let ((cells, map), marker) = if shard.is_whole() {
        (
            (dir.join(CELLS_FILE), dir.join(MAP_FILE)),
            dir.join(COMPLETE_FILE),
        )
    } else {
        (shard_paths(dir, shard), shard_marker(dir, shard))
    };
    let damaged_only = matches!(
        state,
        State::Corrupt { path, reason }
            if !is_other_spec_reason(reason) && *path != dir.join(SPEC_FILE)
    );
    // A file whose footer still reads says whose it is.
    let ours = |p: &Path| match landshark_store::read_footer(p) {
        Ok((kv, _)) => kv.get(HASH_KEY).is_some_and(|h| *h == spec.hash()),
        Err(_) => true,
    };
    damaged_only
        && [&cells, &map, &marker]
            .iter()
            .all(|p| crate::layout::not_regular(p).is_none())
        && [&cells, &map].iter().all(|p| !p.exists() || ours(p))
        && grid
            .shard_chunks(shard.index)
            .any(|k| chunk_state(dir, spec, grid, k).is_ok_and(|s| s.is_complete()))
}

/// [`rebuildable`] with the spec in `DIR/sweep.toml` (false when it
/// cannot be read): for advice given without the run's spec at hand.
pub fn rebuildable_in(dir: &Path, shard: Shard) -> bool {
    matches!(crate::layout::dir_spec(dir), Ok(Some(spec)) if rebuildable(dir, &spec, shard))
}

/// What [`restorable`] found: outputs that all verify against the spec,
/// and which.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Restorable {
    /// None, or some that do not verify.
    No,
    /// The results (and any shard files beside them).
    Results,
    /// This many saved chunks that verify (and `damaged` that do not, of
    /// no spec anyone can tell), and nothing else.
    Chunks { saved: usize, damaged: usize },
}

/// The spec file's text: the canonical spec under a header.
fn spec_file_text(spec: &SweepSpec) -> String {
    format!(
        "# The spec these outputs were made from (canonical form, sha256 {}).\n{}",
        spec.hash(),
        spec.canonical_toml()
    )
}

/// SHA-256 of [`spec_file_text`]: what a results marker records for the
/// spec file.
fn spec_file_digest(spec: &SweepSpec) -> String {
    landshark_store::atomic::sha256_hex(spec_file_text(spec).as_bytes())
}

/// Writes `DIR/sweep.toml` (the canonical spec the outputs come from);
/// returns its SHA-256.
pub fn write_spec_file(dir: &Path, spec: &SweepSpec) -> Result<String, SweepError> {
    let path = dir.join(SPEC_FILE);
    let text = spec_file_text(spec);
    // Unchanged: leave it (shards of one array would all rewrite it).
    if crate::layout::dir_spec_text(dir).is_ok_and(|t| t.as_deref() == Some(text.as_str())) {
        return Ok(landshark_store::atomic::sha256_hex(text.as_bytes()));
    }
    Ok(write_bytes(&path, text.as_bytes(), true)?)
}

/// Runs a sweep (or one shard of it) into `opts.dir`.
pub fn run(
    spec: &SweepSpec,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<Outcome, SweepError> {
    // A shard's chunks are cut from its own points.
    let grid = Grid::split(spec, opts.shard.count);
    crate::plan::check_split(&grid, opts.shard.count)?;
    let dir = &opts.dir;
    let whole = opts.shard.is_whole();
    let shard = (!whole).then_some(opts.shard);
    let (cells_out, map_out) = if whole {
        (dir.join(CELLS_FILE), dir.join(MAP_FILE))
    } else {
        shard_paths(dir, opts.shard)
    };
    let marker = if whole {
        dir.join(COMPLETE_FILE)
    } else {
        shard_marker(dir, opts.shard)
    };
    let Opened {
        locks: _locks,
        cleaned,
        restored,
    } = open_dir(dir, Some(spec), shard, (opts.force, opts.resume))?;
    let range = grid.shard_chunks(opts.shard.index);
    let cells_in = |k: usize| grid.chunk_cells(k).len();
    let total: usize = range.clone().map(cells_in).sum();
    let mut outcome = Outcome {
        cells: cells_out.clone(),
        map: map_out.clone(),
        complete: whole,
        computed_chunks: 0,
        reused_chunks: 0,
        total_cells: total,
        failed_cells: 0,
        already_complete: false,
        recomputed_corrupt: Vec::new(),
        cleaned_temporaries: cleaned,
        restored_spec_file: restored,
        merged_shards: None,
        rebuilt: None,
    };
    // The outputs of this run, if they are already there. `--force`
    // discards them whatever their state, so it only asks whether their
    // marker exists: verifying them first hashed every byte of results
    // about to be removed (fig2: 20 ms of a 2.1 s run).
    if opts.force {
        if marker
            .try_exists()
            .map_err(|e| SweepError::io(&marker, e))?
        {
            if whole {
                // The marker first, then the rest; the spec file, if any,
                // is this spec's (`open_dir` removed another's).
                clear_outputs(dir, SpecFile::Keep)?;
            } else {
                remove_if_exists(&marker)?;
            }
        }
    } else {
        let state = if whole {
            results_state(dir, spec, &grid)?
        } else {
            shard_state(dir, spec, opts.shard)?
        };
        let rebuild = opts.resume && rebuildable_from(dir, spec, opts.shard, &grid, &state);
        match state {
            State::Complete { failed_cells } => {
                // Finished, possibly interrupted while removing its chunks.
                for k in range.clone() {
                    remove_chunk(dir, k)?;
                }
                if whole {
                    let _ = fs::remove_dir(dir.join(CHUNKS_DIR));
                }
                outcome.already_complete = true;
                outcome.reused_chunks = range.len();
                outcome.failed_cells = failed_cells;
                return Ok(outcome);
            }
            // Damaged (not another spec's) beside saved chunks that verify:
            // derived data, which --resume rebuilds from them
            // ([`rebuildable`], which status and the advice ask too). The marker
            // goes first, so nothing damaged is ever marked complete; the
            // outputs are rewritten below.
            State::Corrupt { path, .. } if rebuild => {
                remove_if_exists(&marker)?;
                outcome.rebuilt = Some(path);
            }
            State::Corrupt { path, reason } => return Err(SweepError::Corrupt { path, reason }),
            State::Missing => {}
        }
    }
    fs::create_dir_all(dir.join(CHUNKS_DIR))
        .map_err(|e| SweepError::io(dir.join(CHUNKS_DIR), e))?;
    // Saved chunks of an interrupted run.
    let mut done = Vec::new();
    let mut corrupt = Vec::new();
    let mut foreign = 0;
    for (k, state) in range
        .clone()
        .zip(chunk_states(dir, spec, &grid, range.clone()))
    {
        match state? {
            State::Complete { .. } => done.push(k),
            State::Corrupt { path, reason } => {
                foreign += usize::from(is_other_spec_reason(&reason));
                corrupt.push((k, path));
            }
            State::Missing => {}
        }
    }
    // Intact chunks of another spec are another spec's work, as its
    // results would be: --resume does not throw them away as damaged ones;
    // only --force does (a whole run of their spec restores the spec file
    // and takes them up: `open_dir`).
    if opts.resume && !opts.force && foreign > 0 {
        return Err(SweepError::OtherSpec {
            dir: dir.clone(),
            spec_file: dir.join(SPEC_FILE),
        });
    }
    let unfinished = [&cells_out, &map_out]
        .into_iter()
        .find(|p| p.exists())
        .cloned();
    if !opts.resume && !opts.force {
        if !done.is_empty() || !corrupt.is_empty() {
            return Err(SweepError::Interrupted {
                saved: done.len(),
                untrusted: corrupt.len(),
                total: range.len(),
                shard,
                chunks_dir: dir.join(CHUNKS_DIR),
            });
        }
        if let Some(file) = unfinished {
            return Err(SweepError::Unfinished {
                dir: dir.clone(),
                file,
                marker,
            });
        }
    }
    if opts.force && !opts.resume {
        done.extend(corrupt.drain(..).map(|(k, _)| k));
        for &k in &done {
            remove_chunk(dir, k)?;
        }
        done.clear();
    }
    for (k, path) in corrupt {
        remove_chunk(dir, k)?;
        outcome.recomputed_corrupt.push(path);
    }
    // Unfinished outputs of an interrupted assembly are rewritten below;
    // remove them now so that nothing unverified stays under a final name.
    remove_if_exists(&cells_out)?;
    remove_if_exists(&map_out)?;
    write_spec_file(dir, spec)?;
    let reused: usize = done.iter().map(|&k| cells_in(k)).sum();
    progress.start(total as u64, reused as u64);
    // Each chunk is saved by the pool thread that computed it: `--threads
    // N` keeps N threads busy and no more (a writer thread of its own
    // took a second core on one thread, and a third thread's turns on two:
    // docs/BENCHMARKS.md, nineteenth pass).
    let todo: Vec<usize> = range.clone().filter(|k| !done.contains(k)).collect();
    // The footers every chunk shares (the spec's text, its hash and the
    // column descriptions), formatted once per run rather than twice per
    // chunk (0.19 M instructions a chunk).
    let footers = ChunkFooters {
        cells: final_metadata(spec, &grid, "cells"),
        map: final_metadata(spec, &grid, "map"),
    };
    let save = |chunk: ComputedChunk| save_chunk(spec, &footers, &grid, dir, chunk);
    let computed = compute_chunks(spec, &grid, &todo, progress, &save)?;
    progress.finish();
    progress.stage(stage::CHUNKS_SAVED);
    // Verify every chunk (also those just written) right before reading it.
    let mut failed = 0usize;
    for (k, state) in range
        .clone()
        .zip(chunk_states(dir, spec, &grid, range.clone()))
    {
        match state? {
            State::Complete { failed_cells } => failed += failed_cells,
            State::Corrupt { path, reason } => return Err(SweepError::Corrupt { path, reason }),
            State::Missing => {
                return Err(SweepError::Corrupt {
                    path: chunk_marker(dir, k),
                    reason: "missing: removed while this run was writing".into(),
                })
            }
        }
    }
    let cell_files: Vec<PathBuf> = range.clone().map(|k| chunk_path(dir, "cells", k)).collect();
    let map_files: Vec<PathBuf> = range.clone().map(|k| chunk_path(dir, "map", k)).collect();
    let mut extra = vec![(FAILED_KEY.to_string(), failed.to_string())];
    let assembly = if whole {
        Assembly::Results
    } else {
        extra.push((SHARD_KEY.to_string(), opts.shard.to_string()));
        extra.push((
            CHUNKS_KEY.to_string(),
            format!("{}..{}", range.start, range.end),
        ));
        // Shard files keep one row group per chunk; `merge` regroups.
        fs::create_dir_all(dir.join(SHARDS_DIR))
            .map_err(|e| SweepError::io(dir.join(SHARDS_DIR), e))?;
        Assembly::Shard
    };
    let digests = write_results(
        spec,
        &grid,
        (&cell_files, &map_files),
        (&cells_out, &map_out),
        &extra,
        assembly,
        progress,
    )?;
    write_marker(&marker, &digests, whole.then_some(spec), Durability::Synced)?;
    progress.stage(stage::MARKER_WRITTEN);
    remove_chunks(dir, range.clone(), progress)?;
    if whole {
        // Also what no chunk of this run names: markers and files of
        // chunks past this split's end (an older run's, or put there by
        // hand), which would keep the directory. Best effort: the results
        // are complete, and a stray that is not a regular file stays.
        let _ = remove_ours_in(&dir.join(CHUNKS_DIR));
    }
    outcome.computed_chunks = computed;
    outcome.reused_chunks = range.len() - computed;
    outcome.failed_cells = failed;
    Ok(outcome)
}

/// The state of each chunk of `range`, in order, verified on the pool
/// (reading and hashing every chunk is a serial step of the run
/// otherwise); the caller meets the lowest chunk's error first, as when
/// they were verified one by one.
fn chunk_states(
    dir: &Path,
    spec: &SweepSpec,
    grid: &Grid,
    range: std::ops::Range<usize>,
) -> Vec<Result<State, SweepError>> {
    range
        .into_par_iter()
        .map(|k| chunk_state(dir, spec, grid, k))
        .collect()
}

/// Writes the marker of a set of outputs: their digests, and for the
/// results also the spec file's; as durable as the outputs it vouches for.
pub(crate) fn write_marker(
    marker: &Path,
    digests: &[(PathBuf, String)],
    spec: Option<&SweepSpec>,
    durability: Durability,
) -> Result<(), SweepError> {
    let name = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let mut entries: Vec<Entry> = digests
        .iter()
        .map(|(p, d)| Entry {
            name: name(p),
            digest: d.clone(),
        })
        .collect();
    if let Some(spec) = spec {
        entries.insert(
            0,
            Entry {
                name: SPEC_FILE.into(),
                digest: spec_file_digest(spec),
            },
        );
    }
    write_manifest_with(marker, &entries, durability)?;
    Ok(())
}

/// What [`write_results`] assembles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Assembly {
    /// The results: rows regrouped into the spec's layout (one batch per
    /// chunk of the unsharded grid, [`CHUNKS_PER_ROW_GROUP`] to a row
    /// group), whatever split they were computed in.
    Results,
    /// A shard's files: its chunks' row groups as they are.
    Shard,
}

/// Joins chunk (or shard) files into `cells` and `map` outputs with the
/// final footer metadata (of `grid`) plus `extra`; returns each output
/// with its SHA-256.
pub(crate) fn write_results(
    spec: &SweepSpec,
    grid: &Grid,
    (cell_files, map_files): (&[PathBuf], &[PathBuf]),
    (cells_out, map_out): (&Path, &Path),
    extra: &[(String, String)],
    assembly: Assembly,
    progress: &dyn Progress,
) -> Result<Vec<(PathBuf, String)>, SweepError> {
    let mut digests = Vec::new();
    let ppc = Grid::new(spec).points_per_chunk;
    // The map first: it is small, and once it is in place a caller can
    // draw it while the cells are joined ([`stage::MAP_WRITTEN`]).
    for (files, out, fields, table, batch_rows) in [
        (map_files, map_out, map_table(spec).fields(), "map", ppc),
        (
            cell_files,
            cells_out,
            cells_table(spec).fields(),
            "cells",
            ppc * grid.gaits.len(),
        ),
    ] {
        let mut md = final_metadata(spec, grid, table);
        md.extend(
            extra
                .iter()
                .filter(|(k, _)| table == "cells" || k != FAILED_KEY)
                .cloned(),
        );
        let mut first = table == "cells";
        let mut after_group = || {
            if std::mem::take(&mut first) {
                progress.stage(stage::CELLS_JOINING);
            }
        };
        let w = match assembly {
            Assembly::Results => concat_regrouped(
                files,
                out,
                &fields,
                &md,
                true,
                (batch_rows, CHUNKS_PER_ROW_GROUP),
                &mut after_group,
            )?,
            Assembly::Shard => concat(files, out, &fields, &md, true, 1, &mut after_group)?,
        };
        digests.push((out.to_path_buf(), w.sha256));
        progress.stage(if table == "cells" {
            stage::CELLS_WRITTEN
        } else {
            stage::MAP_WRITTEN
        });
    }
    // The marker lists the cells first, as it always has.
    digests.reverse();
    Ok(digests)
}

/// The results of one chunk, on their way to disk.
struct ComputedChunk {
    k: usize,
    cells: Vec<CellResult>,
    rows: Vec<MapRow>,
}

/// Chunks computed at once. While the last tasks of one chunk finish, the
/// next chunk's fill the idle threads, so no core waits at a chunk's end.
const CHUNKS_IN_FLIGHT: usize = 2;

/// Computes the chunks `todo` on the pool, `CHUNKS_IN_FLIGHT` at a time,
/// and hands each to `save` as it finishes, on the thread that finished it
/// (in any order: a chunk's files depend only on the chunk). Returns how
/// many were saved; stops early when a chunk fails to compute or to save,
/// and then reports the failure of the lowest-numbered chunk, so that the
/// error does not depend on timing.
fn compute_chunks(
    spec: &SweepSpec,
    grid: &Grid,
    todo: &[usize],
    progress: &dyn Progress,
    save: &(dyn Fn(ComputedChunk) -> Result<(), SweepError> + Sync),
) -> Result<usize, SweepError> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let saved = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let failure = std::sync::Mutex::new(None::<(usize, SweepError)>);
    // A few loops, each taking the next chunk until none is left. They
    // are tasks of the pool, and so is every wait: no thread blocks while
    // work is queued, even when the caller is itself one of the pool's
    // threads (`ThreadPool::install`).
    rayon::scope(|s| {
        for _ in 0..CHUNKS_IN_FLIGHT {
            let (next, saved, stop, failure) = (&next, &saved, &stop, &failure);
            s.spawn(move |_| {
                while !stop.load(Ordering::Relaxed) {
                    let Some(&k) = todo.get(next.fetch_add(1, Ordering::Relaxed)) else {
                        break;
                    };
                    match compute_chunk(spec, grid, k, progress).and_then(save) {
                        Ok(()) => {
                            saved.fetch_add(1, Ordering::Relaxed);
                        }
                        Err(e) => {
                            stop.store(true, Ordering::Relaxed);
                            let mut f = failure
                                .lock()
                                .unwrap_or_else(std::sync::PoisonError::into_inner);
                            if f.as_ref().is_none_or(|(j, _)| k < *j) {
                                *f = Some((k, e));
                            }
                        }
                    }
                }
            });
        }
    });
    match failure
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
    {
        Some((_, e)) => Err(e),
        None => Ok(saved.into_inner()),
    }
}

/// Simulates chunk `k`: each grid point it touches (its gaits one after
/// the other, then its map row) is one task for the pool. A chunk of a
/// split into cells owns only some cells of a point: it keeps those, and
/// writes the map row only of a point whose last cell it owns, simulating
/// that point's earlier cells again to classify it.
fn compute_chunk(
    spec: &SweepSpec,
    grid: &Grid,
    k: usize,
    progress: &dyn Progress,
) -> Result<ComputedChunk, SweepError> {
    let g = grid.gaits.len();
    let owned = grid.chunk_cells(k);
    let rows_of = grid.chunk_points(k);
    let points: Vec<usize> = grid.chunk_touched_points(k).collect();
    // The analysis of each point, once for its cells and its row.
    let parts: Vec<Partition> = points
        .par_iter()
        .map(|&p| grid.partition(p))
        .collect::<Result<_, SweepError>>()?;
    // The cells each point needs: those of the chunk, and all of a point
    // whose row the chunk writes (a chunk of a split into cells owns only
    // some cells of a point, and simulates the point's earlier cells again
    // to classify it).
    let spans: Vec<std::ops::Range<usize>> = points
        .iter()
        .map(|&p| {
            let first = if rows_of.contains(&p) {
                p * g
            } else {
                owned.start.max(p * g)
            };
            first..((p + 1) * g).min(owned.end)
        })
        .collect();
    let jobs: Vec<(usize, usize)> = spans
        .iter()
        .enumerate()
        .flat_map(|(i, span)| span.clone().map(move |c| (i, c)))
        .collect();
    // Batches of cells across points, a few lanes each (results in order,
    // each cell's result independent of its batch). Collected per batch and
    // then moved once into a vector of the exact size: a flat parallel
    // collect of ~2000 cell results appends a chain of vectors, and those
    // fresh megabyte buffers cost a page fault per page (docs/BENCHMARKS.md,
    // ninth pass).
    let batches: Vec<Vec<CellResult>> = jobs
        .par_chunks(CELLS_PER_TASK)
        .map(|batch| {
            let cells: Vec<(&Partition, CellParams)> = batch
                .iter()
                .map(|&(i, c)| (&parts[i], grid.cell(c)))
                .collect();
            let results = simulate_cells(spec, &cells);
            let mine = batch.iter().filter(|(_, c)| owned.contains(c)).count();
            progress.advance(mine as u64);
            results
        })
        .collect();
    let mut all = Vec::with_capacity(jobs.len());
    for b in batches {
        all.extend(b);
    }
    let mut offset = 0;
    let per_point_cells: Vec<&[CellResult]> = spans
        .iter()
        .map(|span| {
            let cells = &all[offset..offset + span.len()];
            offset += span.len();
            cells
        })
        .collect();
    let rows: Vec<MapRow> = points
        .par_iter()
        .zip(parts.par_iter())
        .zip(per_point_cells.par_iter())
        .filter(|((p, _), _)| rows_of.contains(*p))
        .map(|((&p, part), cells)| classify_point(grid, p, part, cells))
        .collect();
    // The chunk's own cells, moved: the others were simulated again only to
    // classify the points whose rows it writes.
    let cells: Vec<CellResult> = all
        .into_iter()
        .filter(|r| owned.contains(&r.params.index))
        .collect();
    Ok(ComputedChunk { k, cells, rows })
}

/// The footer metadata of the final files ([`final_metadata`]), which
/// every chunk's files carry too.
struct ChunkFooters {
    cells: Vec<(String, String)>,
    map: Vec<(String, String)>,
}

/// Saves a computed chunk: its two files, then its marker.
fn save_chunk(
    spec: &SweepSpec,
    footers: &ChunkFooters,
    grid: &Grid,
    dir: &Path,
    chunk: ComputedChunk,
) -> Result<(), SweepError> {
    let ComputedChunk { k, cells, rows } = chunk;
    let failed = cells.iter().filter(|c| c.outcome.is_err()).count();
    let mut md = footers.cells.clone();
    md.push((CHUNK_KEY.into(), crate::layout::chunk_key(grid, k)));
    md.push((FAILED_KEY.into(), failed.to_string()));
    // Scratch tables (Arrow IPC, not synced): every chunk is verified
    // against its marker before it is read (`chunk_state`), so a chunk that
    // a crash of the machine loses is recomputed; it is decoded once, into
    // the results, so encoding it as Parquet would be wasted work, and
    // syncing it would only make the writer wait.
    let cells_path = chunk_path(dir, "cells", k);
    let mut w = TableWriter::create_scratch(&cells_path, &cells_table(spec).fields(), &md, true)?;
    w.write_rows(cells_table(spec), &cells)?;
    let cells_digest = w.finish()?;
    let mut md = footers.map.clone();
    md.push((CHUNK_KEY.into(), crate::layout::chunk_key(grid, k)));
    let map_path = chunk_path(dir, "map", k);
    let mut w = TableWriter::create_scratch(&map_path, &map_table(spec).fields(), &md, true)?;
    w.write_rows(map_table(spec), &rows)?;
    let map_digest = w.finish()?;
    write_marker(
        &chunk_marker(dir, k),
        &[(cells_path, cells_digest), (map_path, map_digest)],
        None,
        Durability::Scratch,
    )
}
