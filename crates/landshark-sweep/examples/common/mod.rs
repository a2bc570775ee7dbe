//! What the per-cell examples share: a spec's cells with their grid
//! points' analyses, read from a TOML file.

use landshark_dynamics::Partition;
use landshark_sweep::grid::CellParams;
use landshark_sweep::{Grid, SweepSpec};

/// Every cell of a grid, beside the analysis of its grid point.
pub type Cells = Vec<(Partition, CellParams)>;

/// The spec at `path` and its grid's [`Cells`], in the grid's order.
pub fn spec_cells(path: &str) -> Result<(SweepSpec, Cells), Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let spec = SweepSpec::parse(&text).map_err(|e| format!("{path}: {e}"))?;
    let grid = Grid::new(&spec);
    let cells = (0..grid.cells())
        .map(|i| {
            let c = grid.cell(i);
            Ok((grid.partition(c.point)?, c))
        })
        .collect::<Result<_, landshark_sweep::SweepError>>()?;
    Ok((spec, cells))
}
