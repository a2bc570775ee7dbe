//! Joining the shards of a sweep computed as separate jobs.
//!
//! Every shard file carries the canonical spec, its hash, and `I/N`.
//! `merge` checks that all `N` shards are there, come from one spec (the one
//! in `DIR/sweep.toml`, when present) and are complete, then joins them row
//! group by row group: the result is byte for byte what an unsharded run
//! writes.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use landshark_store::{read_footer, read_metadata};

use crate::engine::{
    failed_in, shard_paths, write_results, write_spec_file, Outcome, CELLS_FILE,
    CHUNKS_PER_ROW_GROUP, MAP_FILE, SHARDS_DIR, SPEC_FILE,
};
use crate::grid::{Grid, Shard};
use crate::spec::SweepSpec;
use crate::SweepError;

fn parse_stem(name: &str) -> Option<Shard> {
    let rest = name
        .strip_prefix("shard-")?
        .strip_suffix(".cells.parquet")?;
    let (i, n) = rest.split_once("-of-")?;
    Some(Shard {
        index: i.parse().ok()?,
        count: n.parse().ok()?,
    })
}

/// Merges `DIR/shards/*` into `DIR/cells.parquet` and `DIR/map.parquet`.
pub fn merge(dir: &Path) -> Result<Outcome, SweepError> {
    let shards_dir = dir.join(SHARDS_DIR);
    let entries = fs::read_dir(&shards_dir).map_err(|_| SweepError::NoShards {
        dir: shards_dir.clone(),
    })?;
    let mut found: BTreeMap<usize, (Shard, PathBuf)> = BTreeMap::new();
    let mut counts = std::collections::BTreeSet::new();
    for e in entries.flatten() {
        if let Some(shard) = parse_stem(&e.file_name().to_string_lossy()) {
            counts.insert(shard.count);
            found.insert(shard.index, (shard, e.path()));
        }
    }
    if found.is_empty() {
        return Err(SweepError::NoShards { dir: shards_dir });
    }
    if counts.len() > 1 {
        return Err(SweepError::Merge(format!(
            "{} holds shards of different splits (N = {:?}); keep the shards of one run only",
            shards_dir.display(),
            counts
        )));
    }
    let count = *counts.iter().next().expect("non-empty");
    // The spec: from the first shard, checked against all others and DIR/sweep.toml.
    let first = &found.values().next().expect("non-empty").1;
    let meta = read_metadata(first)?;
    let spec_text = meta
        .get("landshark.spec")
        .ok_or_else(|| SweepError::NoSpec {
            path: first.clone(),
        })?;
    let spec = SweepSpec::parse(spec_text)?;
    let hash = spec.hash();
    let spec_file = dir.join(SPEC_FILE);
    if let Ok(text) = fs::read_to_string(&spec_file) {
        if SweepSpec::parse(&text).map(|s| s.hash()).ok().as_deref() != Some(hash.as_str()) {
            return Err(SweepError::Merge(format!(
                "the shards in {} came from another spec than {}",
                shards_dir.display(),
                spec_file.display()
            )));
        }
    }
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
    let grid = Grid::new(&spec);
    let mut cell_files = Vec::new();
    let mut map_files = Vec::new();
    let mut failed = 0usize;
    for i in 0..count {
        let shard = Shard { index: i, count };
        let (cells, map) = shard_paths(dir, shard);
        for f in [&cells, &map] {
            let md = read_metadata(f).map_err(|_| {
                SweepError::Merge(format!(
                    "shard {shard}: {} is missing or unreadable; run that shard again",
                    f.display()
                ))
            })?;
            if md.get("landshark.spec_sha256") != Some(&hash) {
                return Err(SweepError::Merge(format!(
                    "shard {shard} ({}) came from another spec than shard {}; run it again with the same spec",
                    f.display(),
                    found.values().next().expect("non-empty").0
                )));
            }
        }
        let expected: usize = shard
            .chunks(grid.chunks())
            .map(|k| grid.chunk_cells(k).len())
            .sum();
        let rows = read_footer(&cells)?.1;
        if rows != expected {
            return Err(SweepError::Merge(format!(
                "shard {shard} has {rows} cells, {expected} expected; run it again"
            )));
        }
        failed += failed_in(&cells)?;
        cell_files.push(cells);
        map_files.push(map);
    }
    let (cells_out, map_out) = (dir.join(CELLS_FILE), dir.join(MAP_FILE));
    write_results(
        &spec,
        &grid,
        (&cell_files, &map_files),
        (&cells_out, &map_out),
        &[],
        CHUNKS_PER_ROW_GROUP,
    )?;
    if !spec_file.exists() {
        write_spec_file(dir, &spec)?;
    }
    Ok(Outcome {
        cells: cells_out,
        map: map_out,
        complete: true,
        computed_chunks: 0,
        reused_chunks: grid.chunks(),
        total_cells: grid.cells(),
        failed_cells: failed,
        already_complete: false,
    })
}
