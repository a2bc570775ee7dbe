//! The grid of a sweep: points, gaits, cells, chunks and shards.
//!
//! Cells are numbered point-major: cell `c = p G + g` for grid point `p`
//! (mass-ratio-major: `p = i n_length + j`) and gait `g` (the cartesian
//! product of the family lists, amplitude outermost). A chunk is a run of
//! whole grid points of about `chunk_cells` cells (a spec key); a shard is
//! a contiguous run of chunks. All of this depends on the spec alone.

use std::fmt;
use std::str::FromStr;

use landshark_dynamics::{Partition, Robot, Waveform};

use crate::spec::{Duration, SweepSpec};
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
    /// Grid points per chunk.
    pub points_per_chunk: usize,
}

/// One cell: a grid point and a gait.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellParams {
    /// Cell number (point-major).
    pub index: usize,
    /// Grid point number (mass-ratio-major).
    pub point: usize,
    /// M2/M1.
    pub mass_ratio: f64,
    /// L2/L1.
    pub length_ratio: f64,
    /// The gait.
    pub gait: GaitParams,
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
        Self {
            mass_ratio: spec.mass_ratio.values(),
            length_ratio: spec.length_ratio.values(),
            gaits,
            points_per_chunk,
        }
    }

    /// Number of grid points.
    pub fn points(&self) -> usize {
        self.mass_ratio.len() * self.length_ratio.len()
    }

    /// Number of cells (grid points x gaits).
    pub fn cells(&self) -> usize {
        self.points() * self.gaits.len()
    }

    /// `(mass_ratio, length_ratio)` of point `p`.
    pub fn point(&self, p: usize) -> (f64, f64) {
        let n = self.length_ratio.len();
        (self.mass_ratio[p / n], self.length_ratio[p % n])
    }

    /// Cell `c`.
    pub fn cell(&self, c: usize) -> CellParams {
        let g = self.gaits.len();
        let point = c / g;
        let (mass_ratio, length_ratio) = self.point(point);
        CellParams {
            index: c,
            point,
            mass_ratio,
            length_ratio,
            gait: self.gaits[c % g],
        }
    }

    /// Number of chunks.
    pub fn chunks(&self) -> usize {
        self.points().div_ceil(self.points_per_chunk)
    }

    /// Grid points of chunk `k`.
    pub fn chunk_points(&self, k: usize) -> std::ops::Range<usize> {
        let start = k * self.points_per_chunk;
        start..(start + self.points_per_chunk).min(self.points())
    }

    /// Cells of chunk `k`.
    pub fn chunk_cells(&self, k: usize) -> std::ops::Range<usize> {
        let p = self.chunk_points(k);
        let g = self.gaits.len();
        p.start * g..p.end * g
    }

    /// The analysis of grid point `p` (Lemmas 1-3, Lambda, the rho_dot
    /// scale), computed once per point by the sweep and shared by its cells
    /// and its map row.
    pub fn partition(&self, p: usize) -> Result<Partition, SweepError> {
        let (mass_ratio, length_ratio) = self.point(p);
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

    /// The chunks of this shard: a contiguous, balanced range.
    pub fn chunks(&self, total: usize) -> std::ops::Range<usize> {
        // In u128: I * total overflows usize for large I (an I/N given on
        // the command line is bounded by MAX_SHARDS, but a Shard is public).
        let at = |i: usize| (i as u128 * total as u128 / self.count.max(1) as u128) as usize;
        at(self.index)..at(self.index + 1)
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

    #[test]
    fn shards_tile_the_chunks() {
        for total in [0, 1, 7, 100] {
            for count in 1..12 {
                let mut next = 0;
                for index in 0..count {
                    let r = Shard { index, count }.chunks(total);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, total);
            }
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
        assert_eq!(s.chunks(10), 9..10);
        assert!("x".parse::<Shard>().unwrap_err().contains("I/N"));
    }
}
