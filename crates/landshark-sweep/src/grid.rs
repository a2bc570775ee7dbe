//! The grid of a sweep: points, gaits, slip settings, cells, chunks and
//! shards.
//!
//! Cells are numbered point-major: cell `c = p G + g` for grid point `p`
//! (mass-ratio-major: `p = i n_length + j`) and gait `g` (the cartesian
//! product of the family lists, amplitude outermost). With a `[slip]` table
//! of `S` slip settings, each grid point is a run of `S` *map rows*
//! `u = p S + s`, one per setting `s`, and cell `c = u G + g`: a map row is what a
//! grid point is without slip (a run of `G` cells aggregated into one row of
//! `map.parquet`), so everything below — shards, chunks, the split into
//! cells, resume — works on map rows and is the same code with or without
//! slip (without, `S = 1` and a map row is a grid point). The settings of
//! one grid point are neighbours, so a shard holds all the slip levels of
//! its grid points and shards cost about the same. A shard `I/N` is a
//! contiguous run of grid points, balanced by cells (every point has the
//! same number of cells, so shards differ by at most one point); a chunk is
//! a run of at most `chunk_cells` cells (a spec key) of whole grid points
//! of one shard, numbered across the shards of the split: the unit saved
//! and resumed.
//!
//! A split into more shards than grid points (but at most one per cell)
//! cuts the cells instead: shard `I/N` is then the contiguous, balanced run
//! of cells `I C / N .. (I + 1) C / N`, saved as one chunk (it holds fewer
//! cells than a point has gaits, so fewer than any chunk). It writes the
//! cell rows of its cells and the map row of every point whose last cell
//! it owns; to classify the first such point it recomputes that point's
//! cells owned by the shards before it (cells are pure functions of their
//! parameters, so the bits are the same). The extra work is at most one
//! point's cells less one per shard. An unsharded sweep is the split into one shard. The final
//! files' layout (one row group per [`crate::engine::CHUNKS_PER_ROW_GROUP`]
//! chunks of the unsharded split) depends on the spec alone, whatever the
//! split the rows were computed in.

use std::fmt;
use std::str::FromStr;

use landshark_dynamics::{ModelKind, Partition, Robot, Waveform};

use crate::spec::{Duration, SlipSetting, SweepSpec};
use crate::SweepError;

/// One gait of the family.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitParams {
    /// Amplitude (rad).
    pub amplitude: f64,
    /// Angular frequency (rad/s).
    pub omega: f64,
    /// Phase at `t = 0` (rad).
    pub phase: f64,
    /// Mean joint angle (rad).
    pub offset: f64,
}

impl GaitParams {
    /// The gait as a joint waveform.
    pub fn waveform(&self) -> Waveform {
        Waveform::Sinusoid {
            offset: self.offset,
            amplitude: self.amplitude,
            omega: self.omega,
            phase: self.phase,
        }
    }

    /// Duration of a cell with this gait.
    pub fn t_end(&self, d: Duration) -> f64 {
        match d {
            Duration::Cycles(c) => c * std::f64::consts::TAU / self.omega,
            Duration::Seconds(t) => t,
        }
    }
}

/// The expanded grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The M2/M1 values.
    pub mass_ratio: Vec<f64>,
    /// The L2/L1 values.
    pub length_ratio: Vec<f64>,
    /// The gaits of the family, amplitude outermost.
    pub gaits: Vec<GaitParams>,
    /// The slip settings (empty: the ideal constraints, one setting).
    pub slips: Vec<SlipSetting>,
    /// Map rows (grid points x slip settings) per chunk.
    pub points_per_chunk: usize,
    /// The first chunk of each shard of the split, and the number of
    /// chunks: `[0, chunks]` for an unsharded sweep.
    first_chunks: Vec<usize>,
    /// The split cuts cells, not points (more shards than points): each
    /// shard is one chunk.
    by_cells: bool,
}

/// One cell: a grid point, a slip setting and a gait.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellParams {
    /// Cell number (point-major).
    pub index: usize,
    /// Map row number: `point * slip settings + slip setting` (the grid
    /// point without slip).
    pub row: usize,
    /// Grid point number (mass-ratio-major).
    pub point: usize,
    /// The slip setting; `None` for the ideal constraints.
    pub slip: Option<SlipSetting>,
    /// M2/M1.
    pub mass_ratio: f64,
    /// L2/L1.
    pub length_ratio: f64,
    /// The gait.
    pub gait: GaitParams,
}

impl CellParams {
    /// The model of this cell: the spec's, or the slip law of its setting.
    pub fn model(&self, spec: &SweepSpec) -> ModelKind {
        self.slip.map_or(spec.model, |s| ModelKind::Slip(s.law))
    }
}

impl Grid {
    /// The grid of `spec`.
    pub fn new(spec: &SweepSpec) -> Self {
        let f = &spec.family;
        let mut gaits = Vec::new();
        for &amplitude in &f.amplitude {
            for &omega in &f.omega {
                for &phase in &f.phase {
                    for &offset in &f.offset {
                        gaits.push(GaitParams {
                            amplitude,
                            omega,
                            phase,
                            offset,
                        });
                    }
                }
            }
        }
        let points_per_chunk = (spec.chunk_cells as usize / gaits.len()).max(1);
        let mut grid = Self {
            mass_ratio: spec.mass_ratio.values(),
            length_ratio: spec.length_ratio.values(),
            gaits,
            slips: spec
                .slip
                .as_ref()
                .map_or_else(Vec::new, |s| s.settings.clone()),
            points_per_chunk,
            first_chunks: Vec::new(),
            by_cells: false,
        };
        grid.first_chunks = vec![0, grid.points().div_ceil(points_per_chunk)];
        grid
    }

    /// The grid split into `count` shards (at least 1): each shard's
    /// points are cut into chunks of their own.
    pub fn split(spec: &SweepSpec, count: usize) -> Self {
        let mut grid = Self::new(spec);
        let count = count.max(1);
        if count > grid.points() {
            // One chunk per shard, each a run of cells (see the module).
            grid.by_cells = true;
            grid.first_chunks = (0..=count).collect();
            return grid;
        }
        let mut first = Vec::with_capacity(count + 1);
        first.push(0);
        for index in 0..count {
            let n = Shard { index, count }.points(grid.points()).len();
            first.push(first[index] + n.div_ceil(grid.points_per_chunk));
        }
        grid.first_chunks = first;
        grid
    }

    /// Shards of the split.
    pub fn shards(&self) -> usize {
        self.first_chunks.len() - 1
    }

    /// The chunks of shard `index` of the split.
    pub fn shard_chunks(&self, index: usize) -> std::ops::Range<usize> {
        self.first_chunks[index]..self.first_chunks[index + 1]
    }

    /// Number of map rows: grid points x slip settings (the grid points
    /// without slip). The shards, chunks and map rows of the rest of this
    /// type count these.
    pub fn points(&self) -> usize {
        self.grid_points() * self.slip_settings()
    }

    /// Number of grid points (M2/M1, L2/L1).
    pub fn grid_points(&self) -> usize {
        self.mass_ratio.len() * self.length_ratio.len()
    }

    /// Number of slip settings (1 for the ideal constraints).
    pub fn slip_settings(&self) -> usize {
        self.slips.len().max(1)
    }

    /// Number of cells (map rows x gaits).
    pub fn cells(&self) -> usize {
        self.points() * self.gaits.len()
    }

    /// The grid point and the slip setting of map row `u`.
    pub fn row(&self, u: usize) -> (usize, Option<SlipSetting>) {
        let s = self.slip_settings();
        (u / s, self.slips.get(u % s).copied())
    }

    /// `(mass_ratio, length_ratio)` of map row `u`'s grid point.
    pub fn point(&self, u: usize) -> (f64, f64) {
        let p = self.row(u).0;
        let n = self.length_ratio.len();
        (self.mass_ratio[p / n], self.length_ratio[p % n])
    }

    /// Cell `c`.
    pub fn cell(&self, c: usize) -> CellParams {
        let g = self.gaits.len();
        let row = c / g;
        let (point, slip) = self.row(row);
        let (mass_ratio, length_ratio) = self.point(row);
        CellParams {
            index: c,
            row,
            point,
            slip,
            mass_ratio,
            length_ratio,
            gait: self.gaits[c % g],
        }
    }

    /// Chunks of the split.
    pub fn chunks(&self) -> usize {
        self.first_chunks[self.shards()]
    }

    /// True when the split cuts cells rather than points (it has more
    /// shards than grid points).
    pub fn splits_cells(&self) -> bool {
        self.by_cells
    }

    /// The grid points whose map rows chunk `k` writes: those whose last
    /// cell it holds (for chunks of whole points, its points).
    pub fn chunk_points(&self, k: usize) -> std::ops::Range<usize> {
        if !self.by_cells {
            return self.whole_chunk_points(k);
        }
        let c = self.chunk_cells(k);
        let g = self.gaits.len();
        c.start / g..c.end / g
    }

    /// The grid points chunk `k` simulates cells of: those of its map rows
    /// and the one its last cells start, if it does not end there.
    pub fn chunk_touched_points(&self, k: usize) -> std::ops::Range<usize> {
        let c = self.chunk_cells(k);
        let g = self.gaits.len();
        c.start / g..c.end.div_ceil(g)
    }

    /// Grid points of chunk `k` of a split into whole points.
    fn whole_chunk_points(&self, k: usize) -> std::ops::Range<usize> {
        // The shard holding chunk k (the last whose first chunk is <= k).
        let s = self.first_chunks.partition_point(|&f| f <= k).max(1) - 1;
        let s = s.min(self.shards() - 1);
        let points = Shard {
            index: s,
            count: self.shards(),
        }
        .points(self.points());
        let start = points.start + (k - self.first_chunks[s]) * self.points_per_chunk;
        start.min(points.end)..(start + self.points_per_chunk).min(points.end)
    }

    /// Cells of chunk `k`.
    pub fn chunk_cells(&self, k: usize) -> std::ops::Range<usize> {
        if self.by_cells {
            let shard = Shard {
                index: k,
                count: self.shards(),
            };
            return shard.cells(self);
        }
        let p = self.whole_chunk_points(k);
        let g = self.gaits.len();
        p.start * g..p.end * g
    }

    /// The analysis of map row `u`'s grid point (Lemmas 1-3, Lambda, the
    /// rho_dot scale), computed once per row by the sweep and shared by its
    /// cells and its map row.
    pub fn partition(&self, u: usize) -> Result<Partition, SweepError> {
        let (mass_ratio, length_ratio) = self.point(u);
        let robot = Robot::paper(mass_ratio, length_ratio).map_err(|source| SweepError::Point {
            mass_ratio,
            length_ratio,
            source,
        })?;
        Ok(Partition::new(&robot))
    }

    /// The largest amplitude of the family (rad).
    pub fn max_amplitude(&self) -> f64 {
        self.gaits
            .iter()
            .map(|g| g.amplitude.abs())
            .fold(0.0, f64::max)
    }

    /// The `|phi|` hull reached by the family: `[min |phi|, max |phi|]`.
    pub fn phi_range(&self) -> (f64, f64) {
        let lo = self
            .gaits
            .iter()
            .map(|g| g.waveform().min_abs_phi())
            .fold(f64::INFINITY, f64::min);
        let hi = self
            .gaits
            .iter()
            .map(|g| g.waveform().max_abs_phi())
            .fold(0.0, f64::max);
        (lo, hi)
    }
}

/// Most shards a sweep is split into (a job array of a million tasks is
/// already beyond any scheduler's limit).
pub const MAX_SHARDS: usize = 1_000_000;

/// A slice `index` of `count` of a sweep, for job arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, from 0.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// True for the whole sweep (one shard).
    pub fn is_whole(&self) -> bool {
        self.count == 1
    }

    /// The grid points of this shard among `total`: a contiguous range,
    /// the shards' sizes differing by at most one point (for a split into
    /// at most `total` shards; beyond, see [`Shard::cells`]).
    pub fn points(&self, total: usize) -> std::ops::Range<usize> {
        let at = |i: usize| (i as u128 * total as u128 / self.count.max(1) as u128) as usize;
        at(self.index)..at(self.index + 1)
    }

    /// The cells of this shard: those of its grid points or, for a split
    /// into more shards than points, a balanced run of cells.
    pub fn cells(&self, grid: &Grid) -> std::ops::Range<usize> {
        if self.count > grid.points() {
            let total = grid.cells();
            let at = |i: usize| (i as u128 * total as u128 / self.count as u128) as usize;
            return at(self.index)..at(self.index + 1);
        }
        let p = self.points(grid.points());
        let g = grid.gaits.len();
        p.start * g..p.end * g
    }

    /// Cells this shard simulates beyond its own, to classify the point
    /// whose last cell it owns: that point's cells before the shard's
    /// first (none for a split into whole points).
    pub fn recomputed_cells(&self, grid: &Grid) -> usize {
        let c = self.cells(grid);
        let g = grid.gaits.len();
        if c.is_empty() || c.start.is_multiple_of(g) || c.end / g == c.start / g {
            return 0;
        }
        c.start % g
    }

    /// File stem of this shard's outputs.
    pub fn stem(&self) -> String {
        format!("shard-{:04}-of-{:04}", self.index, self.count)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let err = || {
            format!("\"{s}\" is not a shard: give I/N with 0 <= I < N, e.g. 3/8 (I counts from 0, as SLURM_ARRAY_TASK_ID)")
        };
        let (i, n) = s.split_once('/').ok_or_else(err)?;
        let index: usize = i.trim().parse().map_err(|_| err())?;
        let count: usize = n.trim().parse().map_err(|_| err())?;
        if count == 0 || index >= count {
            return Err(err());
        }
        if count > MAX_SHARDS {
            return Err(format!(
                "\"{s}\": N = {count} is more than {MAX_SHARDS} shards; split into fewer"
            ));
        }
        Ok(Shard { index, count })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(points: (usize, usize), gaits: usize, chunk_cells: u32) -> SweepSpec {
        let amps: Vec<String> = (0..gaits)
            .map(|i| format!("{}", 0.1 + 0.1 * i as f64))
            .collect();
        SweepSpec::parse(&format!(
            "name = \"t\"\nchunk_cells = {chunk_cells}\n[grid]\nmass_ratio = {{ logspace = [0.2, 5.0, {}] }}\nlength_ratio = {{ logspace = [0.2, 5.0, {}] }}\n[gait]\namplitude = [{}]\nomega = [2.0]\ncycles = 1\n",
            points.0,
            points.1,
            amps.join(", ")
        ))
        .unwrap()
    }

    #[test]
    fn a_split_tiles_the_points_with_balanced_shards_of_whole_chunks() {
        for (points, gaits, chunk_cells) in [
            ((5, 4), 3, 6),
            ((1, 3), 2, 100),
            ((7, 7), 1, 5),
            ((2, 2), 5, 1),
        ] {
            let s = spec(points, gaits, chunk_cells);
            let whole = Grid::new(&s);
            let p = whole.points();
            for count in 1..=p {
                let grid = Grid::split(&s, count);
                assert_eq!(grid.shards(), count);
                let mut next_point = 0;
                let mut next_chunk = 0;
                for index in 0..count {
                    let shard = Shard { index, count };
                    let pts = shard.points(p);
                    // No empty shard, sizes within one point.
                    assert!(!pts.is_empty(), "{count}: shard {index} is empty");
                    assert!(pts.len() == p / count || pts.len() == p / count + 1);
                    assert_eq!(pts.start, next_point);
                    next_point = pts.end;
                    // Its chunks cover exactly its points, in order.
                    let chunks = grid.shard_chunks(index);
                    assert_eq!(chunks.start, next_chunk);
                    next_chunk = chunks.end;
                    let mut at = pts.start;
                    for k in chunks {
                        let c = grid.chunk_points(k);
                        assert_eq!(c.start, at);
                        assert!(!c.is_empty() && c.len() <= grid.points_per_chunk);
                        at = c.end;
                    }
                    assert_eq!(at, pts.end);
                }
                assert_eq!(next_point, p);
                assert_eq!(next_chunk, grid.chunks());
            }
            // The split into one is the unsharded grid.
            assert_eq!(Grid::split(&s, 1), whole);
            for k in 0..whole.chunks() {
                let start = k * whole.points_per_chunk;
                assert_eq!(
                    whole.chunk_points(k),
                    start..(start + whole.points_per_chunk).min(p)
                );
            }
        }
    }

    #[test]
    fn a_split_into_more_shards_than_points_tiles_the_cells() {
        for (points, gaits) in [((1, 1), 9), ((1, 2), 3), ((2, 2), 5)] {
            let s = spec(points, gaits, 4);
            let whole = Grid::new(&s);
            let (p, c) = (whole.points(), whole.cells());
            for count in p + 1..=c {
                let grid = Grid::split(&s, count);
                assert!(grid.splits_cells());
                assert_eq!((grid.shards(), grid.chunks()), (count, count));
                let (mut next_cell, mut next_point) = (0, 0);
                for k in 0..count {
                    assert_eq!(grid.shard_chunks(k), k..k + 1);
                    let cells = grid.chunk_cells(k);
                    assert_eq!(cells, Shard { index: k, count }.cells(&grid));
                    // No empty shard, sizes within one cell.
                    assert!(cells.len() == c / count || cells.len() == c / count + 1);
                    assert_eq!(cells.start, next_cell);
                    next_cell = cells.end;
                    // Map rows: exactly the points whose last cell it owns.
                    let rows = grid.chunk_points(k);
                    assert_eq!(rows.start, next_point);
                    next_point = rows.end;
                    for q in rows.clone() {
                        assert!(cells.contains(&((q + 1) * gaits - 1)));
                    }
                    // It simulates its cells and the earlier cells of its
                    // first row's point, no more.
                    let touched = grid.chunk_touched_points(k);
                    assert!(touched.start <= rows.start && rows.end <= touched.end);
                    assert!(touched.len() <= 2);
                    let extra = Shard { index: k, count }.recomputed_cells(&grid);
                    assert!(extra < gaits);
                    if let Some(q) = rows.clone().next() {
                        assert_eq!(extra, cells.start.saturating_sub(q * gaits));
                    } else {
                        assert_eq!(extra, 0);
                    }
                }
                assert_eq!((next_cell, next_point), (c, p));
            }
            // Up to one shard per point, the split is the one by points.
            assert!(!Grid::split(&s, p).splits_cells());
        }
    }

    #[test]
    fn shard_parsing() {
        assert_eq!(
            "3/8".parse::<Shard>().unwrap(),
            Shard { index: 3, count: 8 }
        );
        assert!("8/8".parse::<Shard>().is_err());
        let huge = "18446744073709551614/18446744073709551615";
        assert!(huge.parse::<Shard>().unwrap_err().contains("fewer"));
        let s = Shard {
            index: usize::MAX - 1,
            count: usize::MAX,
        };
        assert_eq!(s.points(10), 9..10);
        assert!("x".parse::<Shard>().unwrap_err().contains("I/N"));
    }
}
