//! `landshark simulate`: one trajectory from a TOML spec to Parquet or CSV.

use std::path::PathBuf;

use anyhow::Context;
use landshark_dynamics::Simulation;
use landshark_store::trajectory::trajectory_for;
use landshark_store::{Format, StoreError, TrajectoryWriter};

use super::{base_metadata, ensure_parent, read_spec, Short};
use crate::exit::input;

/// Simulate one robot along a prescribed gait and write the time series.
///
/// The spec (TOML; unknown keys are errors) has [robot] (m1, l1, mass_ratio
/// or m2, length_ratio or l2, optional j1, j2), one [[gait]] table per
/// segment (amplitude, omega, phase, offset in rad and rad/s; `until` on all
/// but the last, in global time), [sim] (t_end, model = "full" or
/// "reduced", output_dt, rtol, method = "auto", "dop853" or "bdf"), an
/// optional [initial] (x, y, theta, rho) and an optional [slip] (wheel
/// skid: model = "none", "linear" or "linear-directional" with a or a1, a2
/// in rad/N, or "pacejka" with surface = "dry", "wet", "snow", "ice" or B,
/// C, D, E, and g; all take v_eps in m/s; see docs/SPEC.md). See
/// sweeps/table1-row3.toml and sweeps/table1-row3-ice.toml.
///
/// The output has one row per output instant and a final row at t_end,
/// with f64 columns t, x, y, theta, phi, phi_dot, xi_x, xi_y, xi_theta,
/// rho, rho_dot, multiplier1, multiplier2, tau, kinetic_energy, joint_x, joint_y.
/// (x, y) is the centre of mass, xi the body velocity, rho the scaled
/// nonholonomic momentum, multiplier1, multiplier2 the wheel constraint forces, tau the joint
/// torque, joint the position of the revolute joint.
///
/// With [slip] the rows also have delta, gamma (skid angle of the linear
/// law or slip angle of the tyres, rad, wheel pairs 1 and 2), slip_speed1,
/// slip_speed2 (lateral wheel speeds, m/s), dissipated_energy and
/// joint_work (J, cumulative). multiplier1, multiplier2 are then the
/// linear law's multipliers delta/a (the force is -multiplier along the
/// rotated axle normal) or minus the Pacejka lateral forces. rho keeps its
/// ideal definition: the momentum along the direction the ideal
/// constraints leave free; under slip it no longer fixes the velocity.
/// Units and meanings: docs/SCHEMA.md (also in the Parquet footer).
#[derive(clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// The simulation spec (TOML).
    spec: PathBuf,
    /// Output file (.parquet or .csv).
    #[arg(long, short)]
    out: PathBuf,
    /// Overwrite the output if it exists (otherwise it is left untouched).
    #[arg(long)]
    force: bool,
    /// Output format; by default taken from the extension of --out.
    #[arg(long, value_parser = ["parquet", "csv"])]
    format: Option<String>,
}

/// The format named by the extension of `out` (`.csv`, `.parquet`, `.pq`).
pub fn format_from_extension(out: &std::path::Path) -> Option<Format> {
    let ext = out
        .extension()
        .and_then(|e| e.to_str())?
        .to_ascii_lowercase();
    match ext.as_str() {
        "csv" => Some(Format::Csv),
        "parquet" | "pq" => Some(Format::Parquet),
        _ => None,
    }
}

/// Refuses an output that is the spec itself (with `--force` it would be
/// replaced by the trajectory, and the spec lost).
pub fn refuse_spec_as_output(spec: &std::path::Path, out: &std::path::Path) -> anyhow::Result<()> {
    let same = match (std::fs::canonicalize(spec), std::fs::canonicalize(out)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(input(format!(
            "--out {} is the spec itself; give another file, e.g. {}",
            out.display(),
            out.with_extension("parquet").display()
        )));
    }
    Ok(())
}

fn format_of(args: &Args) -> anyhow::Result<Format> {
    if args.out.is_dir() {
        return Err(input(format!(
            "--out {} is a directory; give the file to write, e.g. {}",
            args.out.display(),
            args.out.join("trajectory.parquet").display()
        )));
    }
    if let Some(f) = &args.format {
        let format: Format = f.parse().map_err(input)?;
        // A file named .csv holding Parquet (or the reverse) misleads
        // every reader that goes by the name.
        if let Some(named) = format_from_extension(&args.out) {
            if named != format {
                let name = |f: Format| match f {
                    Format::Parquet => "Parquet",
                    Format::Csv => "CSV",
                };
                return Err(input(format!(
                    "--format {f} writes {}, but --out {} is named as {}; give the file the extension of its format, or leave --format out",
                    name(format),
                    args.out.display(),
                    name(named)
                )));
            }
        }
        return Ok(format);
    }
    format_from_extension(&args.out).ok_or_else(|| {
        input(format!(
            "cannot tell the format of {}; name it .parquet or .csv, or pass --format",
            args.out.display()
        ))
    })
}

/// Runs `sim`, streaming its samples to `out`.
pub fn write_trajectory(
    sim: &Simulation,
    out: &std::path::Path,
    format: Format,
    metadata: &[(String, String)],
    force: bool,
) -> anyhow::Result<landshark_dynamics::simulate::RunSummary> {
    ensure_parent(out)?;
    // Temporaries of killed runs beside the output (their writers' locks
    // are free); those being written by live runs stay.
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => std::path::Path::new("."),
    };
    super::note_removed_temporaries(&landshark_store::atomic::clean_stale_temporaries(dir)?);
    let mut writer =
        TrajectoryWriter::create_for(trajectory_for(&sim.model), out, format, metadata, force)?;
    let mut failure: Option<StoreError> = None;
    let summary = sim
        .run(|s| {
            if failure.is_none() {
                if let Err(e) = writer.push(s) {
                    failure = Some(e);
                }
            }
        })
        .context("simulation failed; nothing was written")?;
    if let Some(e) = failure {
        return Err(e.into());
    }
    writer.finish()?;
    Ok(summary)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    crate::exit::on_interrupt(String::new());
    let text = read_spec(&args.spec)?;
    let sim = landshark_spec::parse_simulation(&text)
        .with_context(|| format!("invalid spec {}", args.spec.display()))?;
    refuse_spec_as_output(&args.spec, &args.out)?;
    let format = format_of(&args)?;
    let mut metadata = base_metadata("simulate", &text);
    metadata.push(("landshark.model".into(), sim.model.to_string()));
    if let Some(law) = sim.model.slip() {
        // The law as it ran, defaults resolved, as a `[slip]` table.
        metadata.push((
            "landshark.slip".into(),
            landshark_spec::slip::slip_table(law),
        ));
    }
    let summary = write_trajectory(&sim, &args.out, format, &metadata, args.force)?;
    let last = summary.last;
    println!(
        "wrote {} rows to {} ({} model, {} steps); at t = {}: x = {:.6} m, y = {:.6} m, rho = {:.6}",
        summary.rows,
        args.out.display(),
        sim.model,
        summary.stats.accepted,
        Short(last.t),
        Short(last.x),
        Short(last.y),
        Short(last.rho)
    );
    if let Some(slip) = last.slip {
        println!(
            "slip: {:.6} J dissipated of {:.6} J done by the joint; kinetic energy {:.6} J",
            Short(slip.dissipated_energy),
            Short(slip.joint_work),
            Short(last.kinetic_energy)
        );
    }
    Ok(())
}
