//! `landshark plan`: what a sweep will cost and how it splits, without
//! computing it.

use std::path::PathBuf;

use anyhow::Context;
use landshark_sweep::plan::{calibrate, shares, Calibration, ShardShare};
use landshark_sweep::{Grid, SweepSpec};
use serde_json::json;

use super::read_spec;
use crate::exit::input;

/// Validate a sweep spec and show what running it would take.
///
/// Prints the number of cells, grid points and chunks, an ESTIMATE of the
/// compute time from a short calibration run of a few of the sweep's own
/// cells (one core; real cells vary, so treat it as an order of
/// magnitude), the output files with their approximate sizes, and each
/// shard's share for --shards N. Nothing is written.
///
/// Use it to choose `landshark slurm --tasks N --cpus-per-task C --time T`.
#[derive(clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// The sweep spec (TOML).
    spec: PathBuf,
    /// Number of shards (job-array tasks) to plan for.
    #[arg(long, default_value_t = 1)]
    shards: usize,
    /// Cores per shard, for the wall-time estimate of each shard.
    #[arg(long, default_value_t = 1)]
    cpus_per_task: usize,
    /// Cells simulated to calibrate the estimate (0: no estimate); the
    /// calibration stops after 3 s whatever this says.
    #[arg(long, default_value_t = 200)]
    calibrate: usize,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

/// Seconds as a short human duration.
pub fn human_seconds(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.1} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// Bytes as a short human size.
pub fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b < 1e3 {
        format!("{b:.0} B")
    } else if b < 1e6 {
        format!("{:.1} kB", b / 1e3)
    } else if b < 1e9 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.2} GB", b / 1e9)
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let text = read_spec(&args.spec)?;
    let spec =
        SweepSpec::parse(&text).with_context(|| format!("invalid spec {}", args.spec.display()))?;
    let grid = Grid::new(&spec);
    if args.cpus_per_task == 0 {
        return Err(input("--cpus-per-task 0: give at least 1"));
    }
    let shards =
        shares(&grid, args.shards).map_err(|e| input(format!("--shards {}: {e}", args.shards)))?;
    let calibration = if args.calibrate > 0 {
        let scratch = std::env::temp_dir().join(format!("landshark-plan-{}", std::process::id()));
        Some(calibrate(&spec, &grid, args.calibrate, &scratch)?)
    } else {
        None
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&to_json(
                &spec,
                &grid,
                &shards,
                calibration.as_ref(),
                args.cpus_per_task
            ))?
        );
    } else {
        print_text(
            &spec,
            &grid,
            &shards,
            calibration.as_ref(),
            args.cpus_per_task,
        );
    }
    Ok(())
}

fn to_json(
    spec: &SweepSpec,
    grid: &Grid,
    shards: &[ShardShare],
    cal: Option<&Calibration>,
    cpus: usize,
) -> serde_json::Value {
    let per_cell = cal.map(Calibration::seconds_per_cell);
    let sizes = cal.map(|c| c.output_bytes(grid));
    let mut value = json!({
        "name": spec.name,
        "spec_sha256": spec.hash(),
        "model": spec.model.to_string(),
        "mass_ratios": grid.mass_ratio.len(),
        "length_ratios": grid.length_ratio.len(),
        "gaits": grid.gaits.len(),
        "grid_points": grid.points(),
        "cells": grid.cells(),
        "chunks": grid.chunks(),
        "cells_per_chunk": grid.points_per_chunk * grid.gaits.len(),
        "estimate": cal.map(|c| json!({
            "is_estimate": true,
            "calibration_cells": c.cells,
            "calibration_failed": c.failed,
            "calibration_seconds": c.seconds,
            "seconds_per_cell": c.seconds_per_cell(),
            "core_seconds": c.seconds_per_cell() * grid.cells() as f64,
        })),
        "outputs": {
            "cells.parquet": { "rows": grid.cells(), "approx_bytes": sizes.map(|s| s.0) },
            "map.parquet": { "rows": grid.points(), "approx_bytes": sizes.map(|s| s.1) },
        },
        "shards": shards.iter().map(|s| json!({
            "index": s.shard.index,
            "count": s.shard.count,
            "first_cell": s.cells.start,
            "cells": s.cells.len(),
            "fraction": s.cells.len() as f64 / grid.cells() as f64,
            "first_point": s.points.start,
            "map_rows": s.points.len(),
            "recomputed_cells": s.recomputed,
            "estimated_core_seconds": per_cell.map(|p| p * (s.cells.len() + s.recomputed) as f64),
            "estimated_wall_seconds": per_cell.map(|p| p * (s.cells.len() + s.recomputed) as f64 / cpus as f64),
        })).collect::<Vec<_>>(),
        "cpus_per_task": cpus,
    });
    if !grid.slips.is_empty() {
        // With [slip] a grid point has one map row per slip setting.
        value["grid_points"] = json!(grid.grid_points());
        value["slip_settings"] = json!(grid.slips.len());
        value["map_rows"] = json!(grid.points());
    }
    value
}

fn print_text(
    spec: &SweepSpec,
    grid: &Grid,
    shards: &[ShardShare],
    cal: Option<&Calibration>,
    cpus: usize,
) {
    println!(
        "sweep {} ({} model), spec sha256 {}",
        spec.name,
        spec.model,
        &spec.hash()[..16]
    );
    let slips = if grid.slips.is_empty() {
        String::new()
    } else {
        format!(
            " x {} slip settings = {} map rows",
            grid.slips.len(),
            grid.points()
        )
    };
    println!(
        "  {} mass ratios x {} length ratios = {} grid points{slips}, x {} gaits = {} cells",
        grid.mass_ratio.len(),
        grid.length_ratio.len(),
        grid.grid_points(),
        grid.gaits.len(),
        grid.cells()
    );
    println!(
        "  {} chunks of up to {} cells (the unit saved and resumed)",
        grid.chunks(),
        grid.points_per_chunk * grid.gaits.len()
    );
    let per_cell = cal.map(Calibration::seconds_per_cell);
    match cal {
        Some(c) => {
            let total = c.seconds_per_cell() * grid.cells() as f64;
            println!(
                "ESTIMATE (from {} calibration cells simulated and classified on one core of this machine in {:.2} s{}; other cells may be slower or faster, and other machines too):",
                c.cells,
                c.seconds,
                if c.failed > 0 { format!(", {} of them failed", c.failed) } else { String::new() }
            );
            println!(
                "  {:.3} ms per cell, {} of compute in all ({:.2} core-hours)",
                c.seconds_per_cell() * 1e3,
                human_seconds(total),
                total / 3600.0
            );
        }
        None => println!("no estimate (--calibrate 0)"),
    }
    let sizes = cal.map(|c| c.output_bytes(grid));
    println!("outputs:");
    for (name, rows, size) in [
        ("cells.parquet", grid.cells(), sizes.map(|s| s.0)),
        ("map.parquet", grid.points(), sizes.map(|s| s.1)),
    ] {
        println!(
            "  {name}: {rows} rows{}",
            size.map_or(String::new(), |b| format!(
                ", about {} (estimate)",
                human_bytes(b)
            ))
        );
    }
    println!("  map.png, map.svg: the drawn map");
    let n = shards.len();
    if n == 1 {
        println!("1 shard (the whole sweep); plan a job array with --shards N");
        return;
    }
    println!("{n} shards (balanced by cells):");
    if n > grid.points() {
        let extra: usize = shards.iter().map(|s| s.recomputed).sum();
        println!(
            "  more shards than grid points: each shard is a run of cells; the shard owning a point's last cell writes its map row and simulates that point's earlier cells again to classify it (at most {} extra cells per shard, {extra} in all)",
            grid.gaits.len() - 1
        );
    }
    let show: Vec<&ShardShare> = if n <= 12 {
        shards.iter().collect()
    } else {
        shards
            .iter()
            .take(5)
            .chain(shards.iter().skip(n - 5))
            .collect()
    };
    for (i, s) in show.iter().enumerate() {
        if n > 12 && i == 5 {
            println!("  ... ({} more)", n - 10);
        }
        println!(
            "  shard {:>4}: cells {}..{} ({} cells, {:.1}%), {} map row{}{}{}",
            s.shard.index,
            s.cells.start,
            s.cells.end,
            s.cells.len(),
            100.0 * s.cells.len() as f64 / grid.cells() as f64,
            s.points.len(),
            if s.points.len() == 1 { "" } else { "s" },
            if s.recomputed > 0 {
                format!(", +{} cells recomputed", s.recomputed)
            } else {
                String::new()
            },
            per_cell.map_or(String::new(), |p| format!(
                ", about {} on {cpus} core{} (estimate)",
                human_seconds(p * (s.cells.len() + s.recomputed) as f64 / cpus as f64),
                if cpus == 1 { "" } else { "s" }
            ))
        );
    }
}
