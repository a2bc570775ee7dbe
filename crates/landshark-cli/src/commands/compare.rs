//! `landshark compare`: a sweep's map against a stored one, for CI.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use landshark_sweep::compare::{compare_maps, Comparison, PointKey, LABEL_COLUMNS};
use landshark_sweep::layout::{MAP_FILE, SPEC_FILE};
use landshark_sweep::status::{read_final, FinalState};
use landshark_sweep::{Grid, SweepError};
use serde_json::json;

use crate::exit::input;

/// Exit status of `compare` when the maps differ.
pub const DIFFER: u8 = crate::exit::status::DIFFER;

/// Compare a sweep's map with a stored one, point by point: a regression test of the
/// region boundaries, e.g. in CI.
///
/// NEW and GOLDEN are each a sweep's output directory (its map.parquet is verified against the
/// directory's completion marker first) or a map file: a map.parquet (keep a copy of one as the
/// stored map; one rewritten by pandas or polars may not be readable) or a CSV, by its .csv
/// extension, whose header names mass_ratio, length_ratio and the columns compared (as
/// results/golden/ci-coarse-map.csv; numbers as Rust or Python print them; quotes, a byte-order
/// mark and CRLF are fine). Points are matched by their exact (M2/M1, L2/L1) and, for a sweep
/// with [slip], their slip setting by its values (the map's columns slip_model, surface, a1, a2,
/// B, C, D, E, g, v_eps, which a CSV then needs too), so the maps of one spec compare equal
/// whatever split, thread count, setting order or landshark version wrote them; the region
/// labels are compared as text. A map with slip settings is not compared with one without, and a
/// directory a run is working in is refused.
///
/// Exit status: 0 when the maps agree (the same points, the same labels), 6 when they differ
/// (the first differences are listed), 2 when an input is missing, unfinished or not a map, 3
/// when a sweep directory's map fails verification.
///
/// Examples:
///   landshark compare results/ci-coarse results/golden/ci-coarse-map.csv
///   cp results/fig2/map.parquet golden/fig2-map.parquet          # keep today's map
///   landshark compare results/fig2 golden/fig2-map.parquet --json  # every difference
#[derive(clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// The new map: a sweep's output directory, a map.parquet or a map CSV.
    new: PathBuf,
    /// The stored map to compare it with (the same forms).
    golden: PathBuf,
    /// The columns to compare, comma-separated: region_empirical, region_analytic,
    /// region_analytic_in_range.
    #[arg(long, value_delimiter = ',', default_value = "region_empirical")]
    columns: Vec<String>,
    /// How many differences to list (--json lists them all).
    #[arg(long, default_value_t = 20)]
    show: usize,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

/// The map file of `path`: itself, or a finished sweep directory's
/// verified `map.parquet`.
fn map_of(path: &Path) -> anyhow::Result<PathBuf> {
    if !path.is_dir() {
        let what = match std::fs::metadata(path) {
            Ok(m) if m.is_file() => return Ok(path.to_path_buf()),
            Ok(_) => "is not a regular file",
            Err(_) => "does not exist",
        };
        return Err(input(format!(
            "{} {what}; give a sweep's output directory, a map.parquet or a map CSV",
            path.display()
        )));
    }
    // A run working in DIR may be replacing the very files compared.
    if let Some(r) = landshark_sweep::status::running(path).first() {
        return Err(input(format!(
            "a run is working in {} now ({}); compare when it has finished",
            path.display(),
            r.who
        )));
    }
    let spec = landshark_sweep::layout::dir_spec(path)?.ok_or_else(|| {
        input(format!(
            "{} holds no sweep ({} is missing); give a sweep's output directory or a map file",
            path.display(),
            path.join(SPEC_FILE).display()
        ))
    })?;
    let grid = Grid::new(&spec);
    let map = path.join(MAP_FILE);
    match read_final(path, &spec, &grid) {
        FinalState::Matches { .. } => Ok(map),
        FinalState::Absent => Err(input(format!(
            "{} has no finished map yet; `landshark status {}` says how far the sweep is",
            path.display(),
            path.display()
        ))),
        FinalState::Unfinished(r) => Err(input(format!(
            "{}: its results are unfinished ({r}); finish them with `{}`",
            path.display(),
            // Shards are joined again by a merge, not computed again.
            if landshark_sweep::status::shard_counts(path).is_empty() {
                super::sweep_again(path, "--resume")
            } else {
                format!(
                    "landshark merge {}",
                    super::slurm::shell_quote(&path.display().to_string())
                )
            }
        ))),
        FinalState::Mismatch(d) => Err(SweepError::Corrupt {
            path: path.to_path_buf(),
            reason: format!("its results cannot be trusted: {}", d.reason),
        }
        .into()),
        FinalState::SpecChanged(reason) => Err(input(format!(
            "{}: its spec file changed after the results were made ({reason}); \
             `landshark status {}` says how to restore it",
            path.display(),
            path.display()
        ))),
    }
}

fn key_json(p: &PointKey) -> serde_json::Value {
    let slip = (!p.slip.is_empty()).then_some(p.slip.as_str());
    json!({"mass_ratio": p.mass_ratio(), "length_ratio": p.length_ratio(), "slip": slip})
}

fn print_text(c: &Comparison, new: &Path, golden: &Path, show: usize) {
    println!(
        "{} against {}: {} points in both, on {}",
        new.display(),
        golden.display(),
        c.common,
        c.columns.join(", ")
    );
    if !c.differences.is_empty() {
        println!("{} labels differ (golden -> new):", c.differences.len());
        for d in c.differences.iter().take(show) {
            println!("  {}: {} {} -> {}", d.point, d.column, d.golden, d.new);
        }
        if c.differences.len() > show {
            println!(
                "  ... and {} more (--show N, or --json)",
                c.differences.len() - show
            );
        }
    }
    for (list, whose) in [
        (&c.only_new, "the new map"),
        (&c.only_golden, "the stored map"),
    ] {
        if !list.is_empty() {
            println!("{} points only in {whose}, e.g. {}", list.len(), list[0]);
        }
    }
    println!(
        "{}",
        if c.same() {
            "the maps agree"
        } else {
            "the maps differ"
        }
    );
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    for c in &args.columns {
        if !LABEL_COLUMNS.contains(&c.as_str()) {
            return Err(input(format!(
                "--columns {c}: not a column that can be compared; give one or more of {}",
                LABEL_COLUMNS.join(", ")
            )));
        }
    }
    let (new, golden) = (map_of(&args.new)?, map_of(&args.golden)?);
    let c = compare_maps(&new, &golden, &args.columns)?;
    if args.json {
        let v = json!({
            "new": new.display().to_string(),
            "golden": golden.display().to_string(),
            "columns": c.columns,
            "same": c.same(),
            "common_points": c.common,
            "differences": c.differences.iter().map(|d| json!({
                "point": key_json(&d.point),
                "column": d.column,
                "golden": d.golden,
                "new": d.new,
            })).collect::<Vec<_>>(),
            "only_new": c.only_new.iter().map(key_json).collect::<Vec<_>>(),
            "only_golden": c.only_golden.iter().map(key_json).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_text(&c, &new, &golden, args.show);
    }
    Ok(if c.same() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(DIFFER)
    })
}
