//! Sweep throughput on 1 and 2 threads, and the engine's overhead against
//! the bare loop over the same cells.
//!
//!   cargo bench -p landshark-sweep --bench sweep
//!
//! Grid: 30 x 30 points of sweeps/fig2.toml's range with its nine gaits
//! (8100 full-model cells, 3 cycles each). "bare loop" simulates the same
//! cells one after the other and keeps their results; "engine" is
//! `landshark_sweep::run`: chunking, rayon, classification of every grid
//! point (critical amplitude included), Parquet chunks and their assembly.

use criterion::{criterion_group, criterion_main, Criterion};

use landshark_sweep::cell::simulate_cell;
use landshark_sweep::engine::NoProgress;
use landshark_sweep::{run, Grid, RunOptions, Shard, SweepSpec};

const SPEC: &str = r#"
name = "bench"
model = "full"
rtol = 1e-8
[grid]
mass_ratio   = { logspace = [0.1, 10.0, 30] }
length_ratio = { logspace = [0.1, 10.0, 30] }
[gait]
amplitude = [0.05, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.35, 1.45]
omega = [2.0]
cycles = 3
"#;

fn engine(spec: &SweepSpec, threads: usize) {
    let dir = tempfile::tempdir().unwrap();
    let opts = RunOptions {
        dir: dir.path().to_path_buf(),
        shard: Shard::WHOLE,
        resume: false,
        force: false,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| run(spec, &opts, &NoProgress).unwrap());
}

fn bench(c: &mut Criterion) {
    let spec = SweepSpec::parse(SPEC).unwrap();
    let grid = Grid::new(&spec);
    let mut g = c.benchmark_group("sweep of 8100 full-model cells");
    g.sample_size(10);
    g.bench_function("bare loop, 1 thread", |b| {
        b.iter(|| {
            (0..grid.cells())
                .map(|i| {
                    let point = grid.partition(grid.cell(i).row).unwrap();
                    simulate_cell(&spec, &point, grid.cell(i))
                })
                .collect::<Vec<_>>()
        });
    });
    g.bench_function("engine, 1 thread", |b| b.iter(|| engine(&spec, 1)));
    g.bench_function("engine, 2 threads", |b| b.iter(|| engine(&spec, 2)));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
