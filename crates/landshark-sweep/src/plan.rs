//! What a sweep will cost before it runs: its size, how it splits into
//! shards, and an estimate of time and output size calibrated on a few
//! of its own cells.
//!
//! The estimate is only that: cells near folding or with many cycles take
//! longer than others, so a sample of a few cells can be off by a factor.
//! The sample is spread over the grid and cycles through the gaits so that
//! it sees both cheap and expensive cells.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use landshark_dynamics::Partition;
use landshark_store::TableWriter;

use crate::cell::{simulate_cells, CellResult};
use crate::classify::classify_point;
use crate::engine::{final_metadata, CELLS_PER_TASK};
use crate::grid::{CellParams, Grid, Shard};
use crate::spec::SweepSpec;
use crate::tables::{cells_table, map_table};
use crate::SweepError;

/// Largest calibration sample.
pub const MAX_CALIBRATION_CELLS: usize = 10_000;
/// Calibration stops after this long (having simulated at least one cell):
/// planning must stay a matter of seconds even when cells are slow.
pub const CALIBRATION_BUDGET_SECONDS: f64 = 3.0;

/// One shard's part of the sweep.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShardShare {
    /// Which shard.
    pub shard: Shard,
    /// Cells it writes.
    pub cells: std::ops::Range<usize>,
    /// Map rows it writes (the points whose last cell it owns).
    pub points: std::ops::Range<usize>,
    /// Cells of another shard it simulates again to classify a point it
    /// shares (only when there are more shards than grid points).
    pub recomputed: usize,
}

/// Refuses a split into `count` shards that would leave a shard empty:
/// zero shards, or more shards than cells. (Up to as many shards as grid
/// points, a shard holds whole points; beyond, it holds a run of cells.)
pub fn check_split(grid: &Grid, count: usize) -> Result<(), SweepError> {
    let (cells, points) = (grid.cells(), grid.points());
    if count == 0 || count > cells {
        return Err(SweepError::Split {
            count,
            points,
            cells,
        });
    }
    Ok(())
}

/// How a sweep splits into `count` shards (see [`check_split`]).
pub fn shares(grid: &Grid, count: usize) -> Result<Vec<ShardShare>, SweepError> {
    check_split(grid, count)?;
    Ok((0..count)
        .map(|index| {
            let shard = Shard { index, count };
            let cells = shard.cells(grid);
            let g = grid.gaits.len();
            ShardShare {
                shard,
                points: cells.start / g..cells.end / g,
                cells,
                recomputed: shard.recomputed_cells(grid),
            }
        })
        .collect())
}

/// The calibration sample: `n` cells spread evenly over the grid points,
/// cycling through the gaits.
pub fn calibration_cells(grid: &Grid, n: usize) -> Vec<usize> {
    let (points, gaits) = (grid.points(), grid.gaits.len());
    let n = n.min(grid.cells());
    let mut cells: Vec<usize> = (0..n)
        .map(|i| (i * points / n.max(1)) * gaits + i % gaits)
        .collect();
    cells.sort_unstable();
    cells.dedup();
    cells
}

/// What the calibration run measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Cells simulated (one after the other, on one thread).
    pub cells: usize,
    /// Of which failed (the integrator gave up).
    pub failed: usize,
    /// Wall time of the sample on one thread.
    pub seconds: f64,
    /// Of which simulating the cells.
    pub cell_seconds: f64,
    /// Of which the map rows' own work (a row is a grid point, with a slip
    /// setting if any): the analysis (Lemmas 1-3, the critical amplitude)
    /// and the classification, once per row.
    pub point_seconds: f64,
    /// Map rows the sample touched.
    pub points: usize,
    /// Map rows per cell of the sweep (1 / its gaits): a sweep does a row's
    /// work once for all its cells, the sample (about one cell per row)
    /// once per cell.
    pub points_per_cell: f64,
    /// Parquet bytes per row of `cells.parquet`, from the sample.
    pub cell_row_bytes: f64,
    /// Parquet bytes per row of `map.parquet`, from the sample.
    pub map_row_bytes: f64,
    /// Size of the footer (schema and metadata) of `cells.parquet`.
    pub cells_footer_bytes: u64,
    /// Size of the footer of `map.parquet`.
    pub map_footer_bytes: u64,
}

impl Calibration {
    /// Mean seconds per cell of the sweep on one core: a cell's
    /// simulation, and its share of its grid point's work.
    pub fn seconds_per_cell(&self) -> f64 {
        self.cell_seconds / self.cells.max(1) as f64
            + self.point_seconds / self.points.max(1) as f64 * self.points_per_cell
    }

    /// Approximate sizes of `cells.parquet` and `map.parquet` for `grid`.
    pub fn output_bytes(&self, grid: &Grid) -> (u64, u64) {
        (
            self.cells_footer_bytes + (self.cell_row_bytes * grid.cells() as f64) as u64,
            self.map_footer_bytes + (self.map_row_bytes * grid.points() as f64) as u64,
        )
    }
}

/// The order in which the sample is simulated: any prefix (what fits in
/// the time budget) is itself spread over the grid.
fn spread_order(n: usize) -> Vec<usize> {
    // A stride near n / golden ratio, coprime to n, visits every index once.
    let mut stride = ((n as f64 * 0.618_034) as usize).max(1);
    while n > 1 && gcd(stride, n) != 1 {
        stride += 1;
    }
    (0..n).map(|i| i * stride % n.max(1)).collect()
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// Simulates up to `n` cells of the sweep (at most
/// [`MAX_CALIBRATION_CELLS`], and no longer than
/// [`CALIBRATION_BUDGET_SECONDS`]) on the calling thread, classifies their
/// grid points, and measures the time and the Parquet size of the
/// results. Scratch files go to `scratch` (created, then removed).
pub fn calibrate(
    spec: &SweepSpec,
    grid: &Grid,
    n: usize,
    scratch: &Path,
) -> Result<Calibration, SweepError> {
    let sample = calibration_cells(grid, n.clamp(1, MAX_CALIBRATION_CELLS));
    let started = Instant::now();
    let mut results: Vec<CellResult> = Vec::with_capacity(sample.len());
    // Each sampled point's analysis, once, as a chunk of the engine does it.
    let mut parts: std::collections::BTreeMap<usize, Partition> = Default::default();
    let (mut cell_time, mut point_time) = (Duration::ZERO, Duration::ZERO);
    // A task's worth of cells at a time, as the engine runs them (in the
    // batched integrator's lanes), so that the time measured is the engine's.
    for batch in spread_order(sample.len()).chunks(CELLS_PER_TASK) {
        let t = Instant::now();
        let cells: Vec<CellParams> = batch.iter().map(|&i| grid.cell(sample[i])).collect();
        for c in &cells {
            if let std::collections::btree_map::Entry::Vacant(e) = parts.entry(c.row) {
                e.insert(grid.partition(c.row)?);
            }
        }
        point_time += t.elapsed();
        let t = Instant::now();
        let refs: Vec<(&Partition, CellParams)> =
            cells.iter().map(|c| (&parts[&c.row], *c)).collect();
        results.extend(simulate_cells(spec, &refs));
        cell_time += t.elapsed();
        if started.elapsed().as_secs_f64() > CALIBRATION_BUDGET_SECONDS {
            break;
        }
    }
    results.sort_by_key(|r| r.params.index);
    // One map row per sampled point, from the cells sampled there: the
    // classification (critical amplitude included) is part of the cost.
    let t = Instant::now();
    let mut rows = Vec::new();
    for group in results.chunk_by(|a, b| a.params.row == b.params.row) {
        let p = group[0].params.row;
        rows.push(classify_point(grid, p, &parts[&p], group));
    }
    point_time += t.elapsed();
    let seconds = started.elapsed().as_secs_f64();
    let failed = results.iter().filter(|r| r.outcome.is_err()).count();
    fs::create_dir_all(scratch).map_err(|e| SweepError::io(scratch, e))?;
    let measured = measure_sizes(spec, grid, scratch, &results, &rows);
    let _ = fs::remove_dir_all(scratch);
    let (cells_sizes, map_sizes) = measured?;
    let per_row = |(empty, full): (u64, u64), rows: usize| {
        full.saturating_sub(empty) as f64 / rows.max(1) as f64
    };
    Ok(Calibration {
        cells: results.len(),
        failed,
        seconds,
        cell_seconds: cell_time.as_secs_f64(),
        point_seconds: point_time.as_secs_f64(),
        points: rows.len(),
        points_per_cell: grid.points() as f64 / grid.cells().max(1) as f64,
        cell_row_bytes: per_row(cells_sizes, results.len()),
        map_row_bytes: per_row(map_sizes, rows.len()),
        cells_footer_bytes: cells_sizes.0,
        map_footer_bytes: map_sizes.0,
    })
}

/// Bytes of a table written without rows and with the sample's rows.
type Sizes = (u64, u64);

/// Sizes of the sample tables written empty and full: the difference is
/// what the rows take, the empty size is the footer.
fn measure_sizes(
    spec: &SweepSpec,
    grid: &Grid,
    scratch: &Path,
    cells: &[CellResult],
    rows: &[crate::classify::MapRow],
) -> Result<(Sizes, Sizes), SweepError> {
    let write = |name: &str,
                 table: &str,
                 fields: &[landshark_store::Field],
                 columns: Option<Vec<landshark_store::Values>>|
     -> Result<u64, SweepError> {
        let path: PathBuf = scratch.join(name);
        let mut w = TableWriter::create(&path, fields, &final_metadata(spec, grid, table), true)?;
        if let Some(c) = columns {
            w.write(c)?;
        }
        w.finish()?;
        let len = fs::metadata(&path)
            .map_err(|e| SweepError::io(&path, e))?
            .len();
        Ok(len)
    };
    let (cells_def, map_def) = (cells_table(spec), map_table(spec));
    let cells_sizes = (
        write("cells-empty.parquet", "cells", &cells_def.fields(), None)?,
        write(
            "cells.parquet",
            "cells",
            &cells_def.fields(),
            Some(cells_def.columns(cells)),
        )?,
    );
    let map_sizes = (
        write("map-empty.parquet", "map", &map_def.fields(), None)?,
        write(
            "map.parquet",
            "map",
            &map_def.fields(),
            Some(map_def.columns(rows)),
        )?,
    );
    Ok((cells_sizes, map_sizes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(points: (usize, usize), gaits: usize, chunk_cells: u32) -> Grid {
        let amps: Vec<String> = (0..gaits)
            .map(|i| format!("{}", 0.1 + 0.1 * i as f64))
            .collect();
        let text = format!(
            "name = \"t\"\nchunk_cells = {chunk_cells}\n[grid]\nmass_ratio = {{ logspace = [0.2, 5.0, {}] }}\nlength_ratio = {{ logspace = [0.2, 5.0, {}] }}\n[gait]\namplitude = [{}]\nomega = [2.0]\ncycles = 1\n",
            points.0,
            points.1,
            amps.join(", ")
        );
        Grid::new(&SweepSpec::parse(&text).unwrap())
    }

    #[test]
    fn shares_tile_the_cells_and_refuse_impossible_counts() {
        let g = grid((5, 4), 3, 6);
        let gaits = g.gaits.len();
        for n in 1..=g.cells() {
            let s = shares(&g, n).unwrap();
            assert_eq!(s.len(), n);
            let (mut next, mut next_point) = (0, 0);
            for share in &s {
                assert_eq!(share.cells.start, next);
                assert_eq!(share.points.start, next_point);
                next = share.cells.end;
                next_point = share.points.end;
                assert!(!share.cells.is_empty(), "{n}: {share:?}");
                let ideal = g.cells() as f64 / n as f64;
                if n <= g.points() {
                    // Whole points, within one point of the mean.
                    assert!(
                        (share.cells.len() as f64 - ideal).abs() <= gaits as f64,
                        "{n}: {share:?}"
                    );
                    assert_eq!(share.cells.len() % gaits, 0);
                    assert_eq!(share.recomputed, 0);
                } else {
                    // Runs of cells, within one cell of the mean; the extra
                    // work is less than one point.
                    assert!(
                        (share.cells.len() as f64 - ideal).abs() < 1.0,
                        "{n}: {share:?}"
                    );
                    assert!(share.recomputed < gaits, "{n}: {share:?}");
                    // It recomputes exactly the earlier cells of the first
                    // point whose row it writes.
                    if share.recomputed > 0 {
                        let p = share.points.start;
                        assert_eq!(share.cells.start - share.recomputed, p * gaits);
                    }
                }
            }
            assert_eq!(next, g.cells());
            assert_eq!(next_point, g.points());
        }
        let e = shares(&g, 0).unwrap_err().to_string();
        assert!(e.contains("at least 1") && e.contains("at most 60"), "{e}");
        let e = shares(&g, g.cells() + 1).unwrap_err().to_string();
        assert!(
            e.contains("only 60 cells") && e.contains("at most 60"),
            "{e}"
        );
    }

    #[test]
    fn the_spread_order_visits_every_sample_once() {
        for n in [1, 2, 7, 12, 100, 1000] {
            let mut o = spread_order(n);
            // The first few already span the sample.
            if n >= 10 {
                let head: Vec<usize> = o[..4].to_vec();
                assert!(
                    head.iter().any(|&i| i < n / 2) && head.iter().any(|&i| i >= n / 2),
                    "{head:?}"
                );
            }
            o.sort_unstable();
            assert_eq!(o, (0..n).collect::<Vec<_>>());
        }
    }

    #[test]
    fn the_calibration_sample_spans_the_grid_and_the_gaits() {
        let g = grid((10, 10), 4, 2048);
        let s = calibration_cells(&g, 12);
        assert_eq!(s.len(), 12);
        let gaits: std::collections::BTreeSet<usize> = s.iter().map(|c| c % 4).collect();
        assert_eq!(gaits.len(), 4);
        assert!(s[0] < g.cells() / 10 && *s.last().unwrap() > g.cells() * 8 / 10);
        assert!(s.iter().all(|&c| c < g.cells()));
        // Never more cells than the sweep has.
        assert_eq!(calibration_cells(&grid((1, 1), 2, 10), 50).len(), 2);
    }

    /// The sample does a row's work for about every cell; the sweep does it
    /// once for the row's cells (here 4 gaits), and the estimate says so.
    #[test]
    fn a_rows_work_is_shared_by_its_cells_in_the_estimate() {
        let spec = SweepSpec::parse(FOUR_GAITS).unwrap();
        let g = Grid::new(&spec);
        let dir = tempfile::tempdir().unwrap();
        let c = calibrate(&spec, &g, 8, dir.path()).unwrap();
        assert_eq!((c.cells, c.points), (8, 8));
        assert_eq!(c.points_per_cell, 0.25);
        assert!(c.cell_seconds > 0.0 && c.point_seconds > 0.0);
        assert!(c.cell_seconds + c.point_seconds <= c.seconds);
        let per_cell = c.cell_seconds / 8.0 + c.point_seconds / 8.0 / 4.0;
        assert!((c.seconds_per_cell() - per_cell).abs() <= 1e-12 * per_cell);
        assert!(c.seconds_per_cell() < c.seconds / 8.0);
    }

    const FOUR_GAITS: &str = "name = \"t\"\n[grid]\nmass_ratio = { logspace = [0.2, 5.0, 4] }\nlength_ratio = { logspace = [0.2, 5.0, 5] }\n[gait]\namplitude = [0.1, 0.2, 0.3, 0.4]\nomega = [2.0]\ncycles = 1\n";
}
