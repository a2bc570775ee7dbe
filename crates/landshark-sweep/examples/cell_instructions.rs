//! The cells of a sweep spec as the engine batches them (64 cells to a
//! `simulate_cells` call, on the calling thread), or only their bare
//! trajectories in lanes: a steady workload for counting instructions,
//! where timings drift with the machine.
//!
//!   cargo build --release -p landshark-sweep --example cell_instructions
//!   valgrind --tool=callgrind target/release/examples/cell_instructions sweeps/bench/cell-64.toml cells
//!   valgrind --tool=callgrind target/release/examples/cell_instructions sweeps/bench/cell-64.toml bare
//!
//! The difference of the two counts is the classification's (the dense
//! reads, the rho_dot samples, the summary); `none` counts the set-up
//! (reading the spec, the grid's analysis) that both include.

mod common;

use landshark_dynamics::Partition;
use landshark_sweep::cell::{bare_trajectories, simulate_cells};
use landshark_sweep::grid::CellParams;

/// Cells per `simulate_cells` call, as the engine's tasks have
/// (`CELLS_PER_TASK`, 16 times the lanes).
const BATCH: usize = 16 * landshark_dynamics::lanes::LANES;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: cell_instructions SPEC cells|bare|none";
    let path = args.next().ok_or(usage)?;
    let mode = args.next().ok_or(usage)?;
    if !["cells", "bare", "none"].contains(&mode.as_str()) {
        return Err(format!("unknown mode {mode:?}; {usage}").into());
    }
    let (spec, cells) = common::spec_cells(&path)?;
    let mut done = 0usize;
    for batch in cells.chunks(BATCH) {
        let refs: Vec<(&Partition, CellParams)> = batch.iter().map(|(p, c)| (p, *c)).collect();
        done += match mode.as_str() {
            "cells" => simulate_cells(&spec, &refs).len(),
            "bare" => bare_trajectories(&spec, &refs).len(),
            _ => 0,
        };
    }
    println!("{path}: {mode}, {done} of {} cells run", cells.len());
    Ok(())
}
