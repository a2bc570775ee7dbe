//! The cells of a sweep spec on rayon's pool and nothing else: no chunks,
//! no files, no writer thread, no assembly. Run on 1 and on 2 threads, it
//! tells how far this machine lets a purely parallel computation scale,
//! the ceiling against which `landshark sweep --threads 2` is judged
//! (`scripts/bench/issue9_targets.sh` runs both in the same rounds).
//!
//!   cargo build --release -p landshark-sweep --example cell_scaling
//!   target/release/examples/cell_scaling sweeps/fig2.toml 2
//!
//! Cells go to the pool in batches of 64 (the engine's task size), each
//! through `simulate_cells` as the engine runs them; the spec's reading and
//! its grid points' analyses are excluded from the time. Prints one line:
//! `N cells in S s on T threads`.

mod common;

use std::time::Instant;

use landshark_dynamics::Partition;
use landshark_sweep::cell::simulate_cells;
use landshark_sweep::engine::CELLS_PER_TASK;
use landshark_sweep::grid::CellParams;
use rayon::prelude::*;

/// More threads than this is a typo, not a machine.
const MAX_THREADS: usize = 1024;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let usage = "usage: cell_scaling SPEC THREADS (THREADS from 1 to 1024)";
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or(usage)?;
    let threads: usize = args
        .next()
        .ok_or(usage)?
        .parse()
        .map_err(|_| format!("THREADS is not a whole number; {usage}"))?;
    if !(1..=MAX_THREADS).contains(&threads) {
        return Err(format!("THREADS is {threads}; {usage}").into());
    }
    let (spec, cells) = common::spec_cells(&path)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let start = Instant::now();
    let done: usize = pool.install(|| {
        cells
            .par_chunks(CELLS_PER_TASK)
            .map(|batch| {
                let refs: Vec<(&Partition, CellParams)> =
                    batch.iter().map(|(p, c)| (p, *c)).collect();
                simulate_cells(&spec, &refs).len()
            })
            .sum()
    });
    println!(
        "{done} cells in {:.3} s on {threads} threads",
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
