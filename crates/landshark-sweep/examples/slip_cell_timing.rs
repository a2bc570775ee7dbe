//! Per-cell cost of sweeps with and without wheel skid, on one core.
//!
//!   cargo run --release -p landshark-sweep --example slip_cell_timing [-- PASSES]
//!
//! The workload: an 8 x 8 log grid over [0.2, 5]^2, the gait 0.5 sin(2t),
//! two cycles from rest, rtol 1e-8 (issue 9's per-cell workload on a
//! coarser grid), swept with the ideal constraints, the paper's linear law
//! at three skid compliances and the Pacejka tyres on the four surfaces.
//! Every cell of each variant is run with `simulate_cell` (the whole cell:
//! integration, rho_dot samples, summary, and for slip the ideal
//! prediction) one after the other on the calling thread, `PASSES` times
//! (default 3); the best pass is kept. Prints one Markdown row per
//! variant: mean, median and largest time per cell, mean accepted steps,
//! failed cells.

use std::time::Instant;

use landshark_sweep::cell::simulate_cell;
use landshark_sweep::{Grid, SweepSpec};

const BASE: &str = r#"
name = "slip-cell-timing"
model = "full"
rtol = 1e-8
[grid]
mass_ratio = { logspace = [0.2, 5.0, 8] }
length_ratio = { logspace = [0.2, 5.0, 8] }
[gait]
amplitude = [0.5]
omega = [2.0]
cycles = 2
"#;

const VARIANTS: [(&str, &str); 8] = [
    ("ideal (full model)", ""),
    ("linear, a = 0.3 rad/N", "model = \"linear\"\na = 0.3"),
    ("linear, a = 0.1 rad/N", "model = \"linear\"\na = 0.1"),
    ("linear, a = 0.03 rad/N", "model = \"linear\"\na = 0.03"),
    ("pacejka, ice", "model = \"pacejka\"\nsurface = \"ice\""),
    ("pacejka, snow", "model = \"pacejka\"\nsurface = \"snow\""),
    ("pacejka, wet", "model = \"pacejka\"\nsurface = \"wet\""),
    ("pacejka, dry", "model = \"pacejka\"\nsurface = \"dry\""),
];

fn main() {
    let passes: usize = std::env::args()
        .nth(1)
        .map_or(3, |a| a.parse().expect("PASSES is a whole number"));
    println!("| variant | mean per cell | median | largest | mean steps | failed |");
    println!("|---|---|---|---|---|---|");
    for (name, slip) in VARIANTS {
        let text = if slip.is_empty() {
            BASE.to_string()
        } else {
            format!("{BASE}[slip]\n{slip}\n")
        };
        let spec = SweepSpec::parse(&text).expect("the workload is a valid spec");
        let grid = Grid::new(&spec);
        let cells: Vec<_> = (0..grid.cells())
            .map(|c| {
                let p = grid.cell(c);
                (grid.partition(p.row).expect("valid grid"), p)
            })
            .collect();
        let mut best: Option<Vec<f64>> = None;
        let (mut steps, mut failed) = (0u64, 0usize);
        for _ in 0..passes.max(1) {
            let mut times = Vec::with_capacity(cells.len());
            (steps, failed) = (0, 0);
            for (part, p) in &cells {
                let t0 = Instant::now();
                let r = simulate_cell(&spec, part, *p);
                times.push(t0.elapsed().as_secs_f64());
                match r.outcome {
                    Ok(m) => steps += m.steps,
                    Err(_) => failed += 1,
                }
            }
            let total: f64 = times.iter().sum();
            if best.as_ref().is_none_or(|b| total < b.iter().sum::<f64>()) {
                best = Some(times);
            }
        }
        let mut times = best.unwrap_or_default();
        times.sort_by(f64::total_cmp);
        let n = times.len().max(1) as f64;
        let mean = times.iter().sum::<f64>() / n;
        let median = times.get(times.len() / 2).copied().unwrap_or(0.0);
        let largest = times.last().copied().unwrap_or(0.0);
        let ok = (cells.len() - failed).max(1) as f64;
        println!(
            "| {name} | {} | {} | {} | {:.0} | {failed} |",
            human(mean),
            human(median),
            human(largest),
            steps as f64 / ok
        );
    }
}

fn human(s: f64) -> String {
    if s < 1e-3 {
        format!("{:.1} us", s * 1e6)
    } else if s < 1.0 {
        format!("{:.2} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}
