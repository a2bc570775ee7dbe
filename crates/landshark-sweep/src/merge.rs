//! Joining the shards of a sweep computed as separate jobs.
//!
//! Every shard file carries the canonical spec, its hash, `I/N` and its
//! chunk range, and every shard has a marker with the digests of its two
//! files (see [`crate::layout`]). `merge` checks that all `N` shards are
//! there, come from one spec (the one in `DIR/sweep.toml`, when present),
//! verify against their markers, and say in their footers what their names
//! say; then joins them, regrouping their rows into the spec's layout: the
//! result is byte for byte what an unsharded run writes, whatever the
//! split, with the same completion marker.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

use landshark_store::{read_metadata, Durability};

use crate::engine::{
    open_dir, write_marker, write_results, write_spec_file, Assembly, NoProgress, Outcome,
    Progress, CELLS_FILE, CHUNKS_DIR, COMPLETE_FILE, MAP_FILE, SHARDS_DIR, SPEC_FILE,
};
use crate::grid::{Grid, Shard};
use crate::layout::{parse_shard_name, shard_marker, shard_paths, shard_state, State, FAILED_KEY};
use crate::tables::spec_in;
use crate::SweepError;

/// Merges `DIR/shards/*` into `DIR/cells.parquet` and `DIR/map.parquet`.
pub fn merge(dir: &Path) -> Result<Outcome, SweepError> {
    merge_with(dir, &NoProgress)
}

/// [`merge`], reporting the stages of the assembly to `progress`.
pub fn merge_with(dir: &Path, progress: &dyn Progress) -> Result<Outcome, SweepError> {
    if !dir.is_dir() {
        let what = if dir.exists() {
            "is not a directory"
        } else {
            "does not exist"
        };
        return Err(SweepError::Merge(format!(
            "{} {what}; give the --out DIR that the shards were written to",
            dir.display()
        )));
    }
    let shards_dir = dir.join(SHARDS_DIR);
    if !shards_dir.is_dir() {
        if dir.join(crate::layout::COMPLETE_FILE).exists() {
            // A run without shards made these results itself.
            return Err(SweepError::Merge(format!(
                "{} holds the results of a sweep run without shards ({} is there) and no shards: there is nothing to merge; `landshark status {}` verifies them",
                dir.display(),
                crate::layout::COMPLETE_FILE,
                dir.display()
            )));
        }
        return Err(SweepError::NoShards { dir: shards_dir });
    }
    // Exclusive: no shard may still be writing.
    let crate::engine::Opened {
        locks: _locks,
        cleaned,
        ..
    } = open_dir(dir, None, None, (false, false))?;
    let mut found: BTreeMap<usize, PathBuf> = BTreeMap::new();
    let mut counts = BTreeSet::new();
    let entries = fs::read_dir(&shards_dir).map_err(|e| SweepError::io(&shards_dir, e))?;
    for e in entries.flatten() {
        if let Some(shard) = parse_shard_name(&e.file_name().to_string_lossy()) {
            counts.insert(shard.count);
            if e.file_name().to_string_lossy().ends_with(".cells.parquet") {
                found.insert(shard.index, e.path());
            }
        }
    }
    if counts.is_empty() {
        return Err(SweepError::NoShards { dir: shards_dir });
    }
    if counts.len() > 1 {
        return Err(SweepError::Merge(format!(
            "{} holds shards of different splits (N = {:?}); keep the shards of one split only",
            shards_dir.display(),
            counts
        )));
    }
    let count = counts.iter().next().copied().unwrap_or(1);
    let missing: Vec<Shard> = (0..count)
        .filter(|i| !found.contains_key(i))
        .map(|index| Shard { index, count })
        .collect();
    if !missing.is_empty() {
        return Err(SweepError::MissingShards {
            dir: dir.to_path_buf(),
            missing,
        });
    }
    // The spec: DIR/sweep.toml when present, else the first shard's.
    let spec_file = dir.join(SPEC_FILE);
    let spec = match crate::layout::dir_spec(dir)? {
        Some(spec) => spec,
        None => {
            let first = found.values().next().cloned().unwrap_or_default();
            let meta = read_metadata(&first).map_err(SweepError::lift)?;
            spec_in(&first, &meta)?
        }
    };
    let grid = Grid::new(&spec);
    let mut cell_files = Vec::new();
    let mut map_files = Vec::new();
    let mut failed = 0usize;
    for index in 0..count {
        let shard = Shard { index, count };
        match shard_state(dir, &spec, shard)? {
            State::Complete { failed_cells } => failed += failed_cells,
            State::Missing => {
                return Err(SweepError::Merge(format!(
                    "shard {shard} is unfinished: {} is missing; run that shard again",
                    shard_marker(dir, shard).display()
                )))
            }
            State::Corrupt { path, reason } => {
                let reason = if crate::layout::is_other_spec_reason(&reason) {
                    format!(
                        "{reason}: shard {shard} came from another spec than {}",
                        if spec_file.exists() {
                            spec_file.display().to_string()
                        } else {
                            "shard 0".into()
                        }
                    )
                } else {
                    reason
                };
                return Err(SweepError::Corrupt { path, reason });
            }
        }
        let (cells, map) = shard_paths(dir, shard);
        cell_files.push(cells);
        map_files.push(map);
    }
    let (cells_out, map_out) = (dir.join(CELLS_FILE), dir.join(MAP_FILE));
    let marker = dir.join(COMPLETE_FILE);
    // Results of another spec than the shards' are not replaced by a merge.
    if crate::engine::results_of_another_spec(dir, &spec) {
        return Err(SweepError::Merge(format!(
            "{} holds results of another spec than the shards' ({} records another {SPEC_FILE}, or their \
             footers name another spec); merging would replace them: merge in another directory (copy {} \
             there), or remove {} and the results first",
            dir.display(),
            marker.display(),
            dir.join(SHARDS_DIR).display(),
            marker.display()
        )));
    }
    // The old marker goes before the files it vouches for are replaced.
    match fs::remove_file(&marker) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(SweepError::io(&marker, e))
        }
        _ => {}
    }
    write_spec_file(dir, &spec)?;
    let digests = write_results(
        &spec,
        &grid,
        (&cell_files, &map_files),
        (&cells_out, &map_out),
        &[(FAILED_KEY.to_string(), failed.to_string())],
        Assembly::Results,
        progress,
    )?;
    write_marker(&marker, &digests, Some(&spec), Durability::Synced)?;
    progress.stage(crate::engine::stage::MARKER_WRITTEN);
    // Shard runs leave chunks/ behind (they may not remove it while other
    // shards run), empty or, for a shard stopped after its marker, with
    // its chunks: nothing the complete results need, and no shard runs
    // now. Best effort, as after a whole run.
    let _ = crate::engine::remove_ours_in(&dir.join(CHUNKS_DIR));
    Ok(Outcome {
        cells: cells_out,
        map: map_out,
        complete: true,
        computed_chunks: 0,
        reused_chunks: grid.chunks(),
        total_cells: grid.cells(),
        failed_cells: failed,
        already_complete: false,
        recomputed_corrupt: Vec::new(),
        cleaned_temporaries: cleaned,
        restored_spec_file: None,
        merged_shards: Some(count),
        rebuilt: None,
    })
}
