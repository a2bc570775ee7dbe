//! Per-cell cost of a sweep on one core, split into the bare trajectory
//! (the integration with nothing observed) and the rest of the cell (the
//! rho_dot classification: dense output, samples, summary).
//!
//!   cargo run --release -p landshark-sweep --example cell_timing [-- SPEC [PASSES]]
//!
//! SPEC defaults to `sweeps/bench/cell-64.toml` (issue 9's workload: 64 x 64
//! log grid over [0.2, 5]^2, 0.5 sin(2t), two cycles, rtol 1e-8, full
//! model). Every cell of the spec is run, one after the other on the calling
//! thread, `PASSES` times (default 7); the best time of each batch of 16 cells
//! is kept, which is robust to other load on a shared machine. `landshark
//! per cell` is what the engine runs (`simulate_cells`: full-model cells in
//! batches of four vector lanes); the bare trajectory is given both one at
//! a time and in lanes, and the classification is the cell minus the bare
//! trajectory in lanes (the two timed in turn on each batch, so that both
//! best times come from the same moments of a drifting machine). The figure
//! excludes the engine's chunking, Parquet and assembly (`landshark sweep
//! --threads 1` measures those too). The peers' scripts quote the `landshark per cell`
//! line.

mod common;

use std::time::Instant;

use landshark_dynamics::integrate::{integrate, NoObserver, Scales, Tolerance};
use landshark_dynamics::lanes::LANES;
use landshark_dynamics::simulate::{ModelTask, Probe};
use landshark_dynamics::{Gait, Initial, ModelKind, Partition};
use landshark_sweep::cell::{bare_trajectories, simulate_cell, simulate_cells};
use landshark_sweep::grid::CellParams;
use landshark_sweep::SweepSpec;

/// The bare trajectory of a cell, as `simulate_cell` integrates it.
struct Bare<'a> {
    spec: &'a SweepSpec,
    gait: &'a Gait,
    robot: &'a landshark_dynamics::Robot,
    t_end: f64,
}

impl ModelTask for Bare<'_> {
    type Output = (f64, usize);
    fn run<const N: usize, P: Probe<N>>(self, model: &P) -> Self::Output {
        let mut tol =
            Tolerance::for_model(model, self.spec.rtol, &Scales::new(self.robot, self.gait))
                .expect("the spec's rtol was validated");
        tol.max_steps = self.spec.max_steps as usize;
        let y0 = model.initial_state(&Initial::default(), &self.gait.eval(0.0));
        match integrate(
            model,
            self.gait,
            (0.0, y0),
            self.t_end,
            &tol,
            &mut NoObserver,
        ) {
            Ok(end) => (end.state[0], end.stats.accepted),
            Err(_) => (f64::NAN, 0),
        }
    }
}

fn bare(spec: &SweepSpec, point: &Partition, params: CellParams) -> (f64, usize) {
    let t_end = params.gait.t_end(spec.family.duration);
    let gait = Gait::single(params.gait.waveform()).expect("the spec's gaits were validated");
    let robot = *point.robot();
    spec.model.with_model(
        &robot,
        Bare {
            spec,
            gait: &gait,
            robot: &robot,
            t_end,
        },
    )
}

/// The bare trajectories of full-model cells, [`LANES`] at a time (a lane
/// taking the next cell when its own ends), as `simulate_cells` runs them.
fn bare_lanes(spec: &SweepSpec, batch: &[(Partition, CellParams)]) -> f64 {
    let cells: Vec<(&Partition, CellParams)> = batch.iter().map(|(p, c)| (p, *c)).collect();
    bare_trajectories(spec, &cells)
        .iter()
        .map(|r| r.as_ref().map_or(f64::NAN, |state| state[0]))
        .sum()
}

/// Time per cell: the cells in batches of [`BATCH`], each batch timed
/// `passes` times and its best time kept, summed over the batches. A batch
/// takes about a millisecond, so the best of a few passes is one that no
/// other process interrupted, even on a loaded machine.
fn best_per_cell<T>(
    cells: &[(Partition, CellParams)],
    passes: usize,
    f: impl Fn(&Partition, CellParams) -> T,
) -> f64 {
    let total: f64 = cells
        .chunks(BATCH)
        .map(|batch| {
            (0..passes)
                .map(|_| {
                    let t = Instant::now();
                    for (p, c) in batch {
                        std::hint::black_box(f(p, *c));
                    }
                    t.elapsed().as_secs_f64()
                })
                .fold(f64::INFINITY, f64::min)
        })
        .sum();
    total / cells.len() as f64
}

/// Cells per timed batch.
const BATCH: usize = 16;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../sweeps/bench/cell-64.toml"
        )
        .to_string()
    });
    let passes: usize = match args.next() {
        Some(p) => p.parse().map_err(|e| format!("PASSES = {p:?}: {e}"))?,
        None => 7,
    };
    let (spec, cells) = common::spec_cells(&path)?;

    let results: Vec<_> = cells
        .iter()
        .map(|(p, c)| simulate_cell(&spec, p, *c))
        .collect();
    let ok: Vec<_> = results
        .iter()
        .filter_map(|r| r.outcome.as_ref().ok())
        .collect();
    let steps = ok.iter().map(|m| m.steps as f64).sum::<f64>() / ok.len().max(1) as f64;

    let single = best_per_cell(&cells, passes, |p, c| simulate_cell(&spec, p, c));
    // What the engine runs (simulate_cells) and, for the full model, the
    // same batch's bare trajectories in lanes, timed in turn within each
    // batch so that the two best times come from the same minutes of a
    // drifting machine: their difference, the classification, is then as
    // steady as either.
    let full = spec.model == ModelKind::Full;
    let (cell_total, lanes_total) = cells
        .chunks(BATCH)
        .map(|batch| {
            let refs: Vec<(&Partition, CellParams)> = batch.iter().map(|(p, c)| (p, *c)).collect();
            let time = |f: &dyn Fn()| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64()
            };
            (0..passes).fold((f64::INFINITY, f64::INFINITY), |(c, l), _| {
                let tc = time(&|| {
                    std::hint::black_box(simulate_cells(&spec, &refs));
                });
                let tl = if full {
                    time(&|| {
                        std::hint::black_box(bare_lanes(&spec, batch));
                    })
                } else {
                    0.0
                };
                (c.min(tc), l.min(tl))
            })
        })
        .fold((0.0, 0.0), |(c, l), (tc, tl)| (c + tc, l + tl));
    let cell = cell_total / cells.len() as f64;
    let traj = best_per_cell(&cells, passes, |p, c| bare(&spec, p, c));
    let lanes = full.then(|| lanes_total / cells.len() as f64);
    let rest = cell - lanes.unwrap_or(traj);
    println!(
        "{path}: {} cells ({} failed), model {}, rtol {:e}, {steps:.1} accepted steps per cell; best of {passes} per batch of {BATCH} cells, 1 thread",
        cells.len(),
        cells.len() - ok.len(),
        spec.model,
        spec.rtol,
    );
    println!(
        "  bare trajectory (integration only): {:8.2} us per cell",
        traj * 1e6
    );
    if let Some(l) = lanes {
        println!(
            "  bare trajectory, {LANES} lanes:          {:8.2} us per cell",
            l * 1e6
        );
    }
    println!(
        "  classification (the rest):          {:8.2} us per cell ({:.0} % of the cell)",
        rest * 1e6,
        100.0 * rest / cell
    );
    println!(
        "  one cell at a time (simulate_cell):  {:8.2} us per cell",
        single * 1e6
    );
    println!("landshark per cell: {:.2} us (1 core)", cell * 1e6);
    Ok(())
}
