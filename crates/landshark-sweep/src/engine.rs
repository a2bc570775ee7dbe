//! The sweep engine: chunks of whole grid points, each simulated in parallel
//! and saved atomically; then the chunks are joined into the outputs.
//!
//! Layout of an output directory `DIR`:
//!
//! * `DIR/sweep.toml`: the canonical spec (what the outputs were made from);
//! * `DIR/chunks/cells-NNNNNN.parquet`, `map-NNNNNN.parquet`: finished
//!   chunks of a running or interrupted sweep;
//! * `DIR/cells.parquet`, `DIR/map.parquet`: the results, one row group per
//!   [`CHUNKS_PER_ROW_GROUP`] chunks;
//! * `DIR/shards/shard-IIII-of-NNNN.{cells,map}.parquet`: the slice of a
//!   `--shard I/N` run, joined by [`crate::merge`].
//!
//! Memory is bounded by one chunk (about `chunk_cells` cells, 2048 by
//! default) whatever the size of the grid. A killed run loses at most the
//! chunk in flight: finished chunks are on disk, and `--resume` skips them.

use std::fs;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use landshark_store::atomic::{clean_temporaries, write_bytes};
use landshark_store::{concat, read_metadata, TableWriter};

use crate::cell::{simulate_cell, CellResult};
use crate::classify::{classify_point, MapRow};
use crate::grid::{Grid, Shard};
use crate::spec::SweepSpec;
use crate::tables::{CELLS, MAP};
use crate::SweepError;

/// The canonical spec in an output directory.
pub const SPEC_FILE: &str = "sweep.toml";
/// The cells table of a finished sweep.
pub const CELLS_FILE: &str = "cells.parquet";
/// The map table of a finished sweep.
pub const MAP_FILE: &str = "map.parquet";
/// Finished chunks of a running or interrupted sweep.
pub const CHUNKS_DIR: &str = "chunks";
/// The outputs of `--shard` runs, for [`crate::merge`].
pub const SHARDS_DIR: &str = "shards";
/// Chunks per row group of the final files: about 32k cells, a usual
/// Parquet row-group size. Larger row groups keep the footer, which the
/// writer holds in memory until the end, small for grids of millions of
/// cells (measured: 21 MB of footer state for 1027 one-chunk row groups).
pub const CHUNKS_PER_ROW_GROUP: usize = 16;

/// Plot files that belong to a finished sweep (written by the caller).
pub const PLOT_FILES: [&str; 2] = ["map.png", "map.svg"];

const HASH_KEY: &str = "landshark.spec_sha256";
/// Footer key of chunk and shard files: how many of their cells failed.
const FAILED_KEY: &str = "landshark.failed_cells";

/// Reports progress in cells; called from worker threads.
pub trait Progress: Sync {
    /// `total` cells are in this run, `done` of them were already saved.
    fn start(&self, _total: u64, _done: u64) {}
    /// `cells` more cells are done.
    fn advance(&self, _cells: u64) {}
    /// The run is over.
    fn finish(&self) {}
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
    /// The run found the results already there (with `--resume`).
    pub already_complete: bool,
}

/// Footer metadata of the final `cells`/`map` files.
pub fn final_metadata(spec: &SweepSpec, grid: &Grid, table: &str) -> Vec<(String, String)> {
    let description = if table == "cells" {
        CELLS.footer_description()
    } else {
        MAP.footer_description()
    };
    vec![
        ("landshark.command".into(), "sweep".into()),
        ("landshark.version".into(), env!("CARGO_PKG_VERSION").into()),
        ("landshark.spec".into(), spec.canonical_toml()),
        (HASH_KEY.into(), spec.hash()),
        ("landshark.model".into(), spec.model.to_string()),
        ("landshark.table".into(), table.into()),
        (
            "landshark.grid".into(),
            format!(
                "{} mass ratios x {} length ratios x {} gaits = {} cells in {} chunks",
                grid.mass_ratio.len(),
                grid.length_ratio.len(),
                grid.gaits.len(),
                grid.cells(),
                grid.chunks()
            ),
        ),
        ("landshark.description".into(), description),
    ]
}

fn chunk_path(dir: &Path, table: &str, k: usize) -> PathBuf {
    dir.join(CHUNKS_DIR).join(format!("{table}-{k:06}.parquet"))
}

/// Paths of a shard's outputs.
pub fn shard_paths(dir: &Path, shard: Shard) -> (PathBuf, PathBuf) {
    let d = dir.join(SHARDS_DIR);
    (
        d.join(format!("{}.cells.parquet", shard.stem())),
        d.join(format!("{}.map.parquet", shard.stem())),
    )
}

fn has_hash(path: &Path, hash: &str) -> bool {
    read_metadata(path).is_ok_and(|m| m.get(HASH_KEY).map(String::as_str) == Some(hash))
}

fn remove_if_exists(path: &Path) -> Result<(), SweepError> {
    match fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(SweepError::io(path, e)),
        _ => Ok(()),
    }
}

/// Removes every file landshark writes in `dir` (and nothing else).
fn clear_outputs(dir: &Path) -> Result<(), SweepError> {
    for name in [SPEC_FILE, CELLS_FILE, MAP_FILE]
        .iter()
        .chain(PLOT_FILES.iter())
    {
        remove_if_exists(&dir.join(name))?;
    }
    for sub in [CHUNKS_DIR, SHARDS_DIR] {
        let d = dir.join(sub);
        if d.is_dir() {
            for e in fs::read_dir(&d)
                .map_err(|e| SweepError::io(&d, e))?
                .flatten()
            {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.ends_with(".parquet")
                    || name.starts_with(landshark_store::atomic::TEMP_PREFIX)
                {
                    remove_if_exists(&e.path())?;
                }
            }
            let _ = fs::remove_dir(&d);
        }
    }
    Ok(())
}

/// Checks what `dir` holds against the spec and options; returns true when
/// the whole sweep is already complete there.
fn prepare_dir(spec: &SweepSpec, opts: &RunOptions) -> Result<bool, SweepError> {
    let dir = &opts.dir;
    fs::create_dir_all(dir).map_err(|e| SweepError::io(dir, e))?;
    let hash = spec.hash();
    let spec_file = dir.join(SPEC_FILE);
    if spec_file.exists() {
        let text = fs::read_to_string(&spec_file).map_err(|e| SweepError::io(&spec_file, e))?;
        let same = SweepSpec::parse(&text).is_ok_and(|s| s.hash() == hash);
        if !same {
            if !opts.force {
                return Err(SweepError::OtherSpec {
                    dir: dir.clone(),
                    spec_file,
                });
            }
            clear_outputs(dir)?;
        }
    }
    if opts.shard.is_whole() {
        let (cells, map) = (dir.join(CELLS_FILE), dir.join(MAP_FILE));
        if cells.exists() || map.exists() {
            let complete = has_hash(&cells, &hash) && has_hash(&map, &hash);
            if opts.force {
                clear_outputs(dir)?;
            } else if opts.resume && complete {
                return Ok(true);
            } else {
                return Err(SweepError::AlreadyComplete { dir: dir.clone() });
            }
        }
    }
    write_spec_file(dir, spec)?;
    Ok(false)
}

/// Writes `DIR/sweep.toml`: the canonical spec the outputs come from.
pub fn write_spec_file(dir: &Path, spec: &SweepSpec) -> Result<(), SweepError> {
    let header = format!(
        "# The spec these outputs were made from (canonical form, sha256 {}).\n{}",
        spec.hash(),
        spec.canonical_toml()
    );
    write_bytes(&dir.join(SPEC_FILE), header.as_bytes(), true)?;
    Ok(())
}

/// Runs a sweep (or one shard of it) into `opts.dir`.
pub fn run(
    spec: &SweepSpec,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<Outcome, SweepError> {
    let grid = Grid::new(spec);
    let dir = &opts.dir;
    let (cells_out, map_out) = if opts.shard.is_whole() {
        (dir.join(CELLS_FILE), dir.join(MAP_FILE))
    } else {
        shard_paths(dir, opts.shard)
    };
    let already = prepare_dir(spec, opts)?;
    if already {
        return Ok(Outcome {
            cells: cells_out,
            map: map_out,
            complete: true,
            computed_chunks: 0,
            reused_chunks: grid.chunks(),
            total_cells: grid.cells(),
            failed_cells: 0,
            already_complete: true,
        });
    }
    let hash = spec.hash();
    let chunks_dir = dir.join(CHUNKS_DIR);
    fs::create_dir_all(&chunks_dir).map_err(|e| SweepError::io(&chunks_dir, e))?;
    // Leftovers of a killed run. Shards may share the directory with other
    // shards still writing, so only a whole run may clean it.
    if opts.shard.is_whole() {
        clean_temporaries(&chunks_dir).map_err(|e| SweepError::io(&chunks_dir, e))?;
    }
    let range = opts.shard.chunks(grid.chunks());
    let is_done = |k: usize| {
        has_hash(&chunk_path(dir, "map", k), &hash) && has_hash(&chunk_path(dir, "cells", k), &hash)
    };
    let mut done: Vec<usize> = range.clone().filter(|&k| is_done(k)).collect();
    if !done.is_empty() && !opts.resume {
        if !opts.force {
            return Err(SweepError::Interrupted {
                chunks_dir,
                saved: done.len(),
                total: range.len(),
                shard: (!opts.shard.is_whole()).then_some(opts.shard),
            });
        }
        for &k in &done {
            remove_if_exists(&chunk_path(dir, "map", k))?;
            remove_if_exists(&chunk_path(dir, "cells", k))?;
        }
        done.clear();
    }
    if !opts.shard.is_whole() {
        remove_if_exists(&cells_out)?;
        remove_if_exists(&map_out)?;
    }
    let cells_in = |k: usize| grid.chunk_cells(k).len() as u64;
    let total: u64 = range.clone().map(cells_in).sum();
    let reused: u64 = done.iter().map(|&k| cells_in(k)).sum();
    progress.start(total, reused);
    let mut failed = 0usize;
    let mut computed = 0usize;
    // Chunks are computed in order on the rayon pool while a writer thread
    // saves the previous one, so that writing does not leave cores idle.
    // The channel holds one chunk: at most three are in memory at once.
    let todo: Vec<usize> = range.clone().filter(|k| !done.contains(k)).collect();
    std::thread::scope(|scope| -> Result<(), SweepError> {
        let (tx, rx) = std::sync::mpsc::sync_channel::<ComputedChunk>(1);
        let writer = scope.spawn(|| -> Result<usize, SweepError> {
            let mut failed = 0;
            for chunk in rx {
                failed += save_chunk(spec, &grid, dir, chunk)?;
            }
            Ok(failed)
        });
        for &k in &todo {
            let chunk = compute_chunk(spec, &grid, k, progress)?;
            if tx.send(chunk).is_err() {
                break; // the writer failed; its error is reported below
            }
            computed += 1;
        }
        drop(tx);
        failed += writer.join().expect("the chunk writer does not panic")?;
        Ok(())
    })?;
    progress.finish();
    let cell_files: Vec<PathBuf> = range.clone().map(|k| chunk_path(dir, "cells", k)).collect();
    let map_files: Vec<PathBuf> = range.clone().map(|k| chunk_path(dir, "map", k)).collect();
    // Failed cells of chunks saved by an earlier run, from their footers.
    for &k in &done {
        failed += failed_in(&chunk_path(dir, "cells", k))?;
    }
    if opts.shard.is_whole() {
        write_results(
            spec,
            &grid,
            (&cell_files, &map_files),
            (&cells_out, &map_out),
            &[],
            CHUNKS_PER_ROW_GROUP,
        )?;
    } else {
        let shards_dir = dir.join(SHARDS_DIR);
        fs::create_dir_all(&shards_dir).map_err(|e| SweepError::io(&shards_dir, e))?;
        let extra = [
            ("landshark.shard".to_string(), opts.shard.to_string()),
            (
                "landshark.chunks".to_string(),
                format!("{}..{}", range.start, range.end),
            ),
            (FAILED_KEY.to_string(), failed.to_string()),
        ];
        // Shard files keep one row group per chunk, so that `merge` can
        // group them exactly as a whole run does.
        write_results(
            spec,
            &grid,
            (&cell_files, &map_files),
            (&cells_out, &map_out),
            &extra,
            1,
        )?;
    }
    for f in cell_files.iter().chain(&map_files) {
        remove_if_exists(f)?;
    }
    if opts.shard.is_whole() {
        let _ = fs::remove_dir(&chunks_dir);
    }
    Ok(Outcome {
        cells: cells_out,
        map: map_out,
        complete: opts.shard.is_whole(),
        computed_chunks: computed,
        reused_chunks: range.len() - computed,
        total_cells: total as usize,
        failed_cells: failed,
        already_complete: false,
    })
}

/// Joins chunk (or shard) files into `cells` and `map` outputs with the
/// final footer metadata plus `extra`, `group` input row groups to one.
pub(crate) fn write_results(
    spec: &SweepSpec,
    grid: &Grid,
    (cell_files, map_files): (&[PathBuf], &[PathBuf]),
    (cells_out, map_out): (&Path, &Path),
    extra: &[(String, String)],
    group: usize,
) -> Result<(), SweepError> {
    for (files, out, fields, table) in [
        (cell_files, cells_out, CELLS.fields(), "cells"),
        (map_files, map_out, MAP.fields(), "map"),
    ] {
        let mut md = final_metadata(spec, grid, table);
        md.extend_from_slice(extra);
        concat(files, out, &fields, &md, true, group)?;
    }
    Ok(())
}

/// Number of failed cells recorded in the footer of a chunk or shard file.
pub(crate) fn failed_in(path: &Path) -> Result<usize, SweepError> {
    let md = read_metadata(path)?;
    Ok(md.get(FAILED_KEY).and_then(|v| v.parse().ok()).unwrap_or(0))
}

/// The results of one chunk, on their way to disk.
struct ComputedChunk {
    k: usize,
    cells: Vec<CellResult>,
    rows: Vec<MapRow>,
}

/// Simulates chunk `k`: each grid point (its gaits one after the other,
/// then its map row) is one task for the pool.
fn compute_chunk(
    spec: &SweepSpec,
    grid: &Grid,
    k: usize,
    progress: &dyn Progress,
) -> Result<ComputedChunk, SweepError> {
    let g = grid.gaits.len();
    let per_point: Vec<(Vec<CellResult>, MapRow)> = grid
        .chunk_points(k)
        .into_par_iter()
        .map(|p| {
            // The analysis of the point, once for its cells and its row.
            let part = grid.partition(p)?;
            let cells: Vec<CellResult> = (p * g..(p + 1) * g)
                .map(|c| {
                    let r = simulate_cell(spec, &part, grid.cell(c));
                    progress.advance(1);
                    r
                })
                .collect();
            let row = classify_point(grid, p, &part, &cells);
            Ok((cells, row))
        })
        .collect::<Result<_, SweepError>>()?;
    let mut cells = Vec::with_capacity(per_point.len() * g);
    let mut rows = Vec::with_capacity(per_point.len());
    for (c, r) in per_point {
        cells.extend(c);
        rows.push(r);
    }
    Ok(ComputedChunk { k, cells, rows })
}

/// Saves a computed chunk; returns its number of failed cells.
fn save_chunk(
    spec: &SweepSpec,
    grid: &Grid,
    dir: &Path,
    chunk: ComputedChunk,
) -> Result<usize, SweepError> {
    let ComputedChunk { k, cells, rows } = chunk;
    let failed = cells.iter().filter(|c| c.outcome.is_err()).count();
    let mut md = final_metadata(spec, grid, "cells");
    md.push(("landshark.chunk".into(), k.to_string()));
    md.push((FAILED_KEY.into(), failed.to_string()));
    let mut w = TableWriter::create(&chunk_path(dir, "cells", k), &CELLS.fields(), &md, true)?;
    w.write(&CELLS.columns(&cells))?;
    w.finish()?;
    let mut md = final_metadata(spec, grid, "map");
    md.push(("landshark.chunk".into(), k.to_string()));
    let mut w = TableWriter::create(&chunk_path(dir, "map", k), &MAP.fields(), &md, true)?;
    w.write(&MAP.columns(&rows))?;
    w.finish()?;
    Ok(failed)
}
