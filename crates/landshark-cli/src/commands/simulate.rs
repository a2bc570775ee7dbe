//! `landshark simulate`: one trajectory from a TOML spec to Parquet or CSV.

use std::path::PathBuf;

use anyhow::Context;
use landshark_dynamics::Simulation;
use landshark_store::{Format, StoreError, TrajectoryWriter};

use super::{base_metadata, ensure_parent, read_spec};
use crate::exit::input;

/// Simulate one robot along a prescribed gait and write the time series.
///
/// The spec (TOML; unknown keys are errors) has [robot] (m1, l1, mass_ratio
/// or m2, length_ratio or l2, optional j1, j2), one [[gait]] table per
/// segment (amplitude, omega, phase, offset in rad and rad/s; `until` on all
/// but the last, in global time), [sim] (t_end, model = "full" or
/// "reduced", output_dt, rtol) and an optional [initial] (x, y, theta,
/// rho). See sweeps/table1-row3.toml.
///
/// The output has one row per output instant and a final row at t_end,
/// with f64 columns t, x, y, theta, phi, phi_dot, xi_x, xi_y, xi_theta,
/// rho, rho_dot, multiplier1, multiplier2, tau, kinetic_energy, joint_x, joint_y.
/// (x, y) is the centre of mass, xi the body velocity, rho the scaled
/// nonholonomic momentum, multiplier1, multiplier2 the wheel constraint forces, tau the joint
/// torque, joint the position of the revolute joint.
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

/// What each column means, stored in the Parquet footer.
pub const UNITS: &str = "t [s]; x, y [m]: centre of mass; theta [rad]: heading (bisector of the links); \
phi [rad]: half the inter-link angle; phi_dot [rad/s]; xi_x, xi_y [m/s], xi_theta [rad/s]: body velocity; \
rho [kg m^2/s]: scaled nonholonomic momentum (eqs. 21-22); rho_dot: its rate; \
multiplier1, multiplier2 [N]: wheel constraint multipliers (eq. 13 sign convention); tau [N m]: joint torque; \
kinetic_energy [J]; joint_x, joint_y [m]: the revolute joint (linkage point)";

/// The format named by the extension of `out` (`.csv`, `.parquet`, `.pq`).
pub fn format_from_extension(out: &std::path::Path) -> Option<Format> {
    match out.extension().and_then(|e| e.to_str()) {
        Some("csv") => Some(Format::Csv),
        Some("parquet") | Some("pq") => Some(Format::Parquet),
        _ => None,
    }
}

fn format_of(args: &Args) -> anyhow::Result<Format> {
    if let Some(f) = &args.format {
        return f.parse().map_err(input);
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
    let mut writer = TrajectoryWriter::create(out, format, metadata, force)?;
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
    let text = read_spec(&args.spec)?;
    let sim = landshark_spec::parse_simulation(&text)
        .with_context(|| format!("invalid spec {}", args.spec.display()))?;
    let format = format_of(&args)?;
    let mut metadata = base_metadata("simulate", &text);
    metadata.push(("landshark.model".into(), sim.model.to_string()));
    metadata.push(("landshark.units".into(), UNITS.into()));
    let summary = write_trajectory(&sim, &args.out, format, &metadata, args.force)?;
    let last = summary.last;
    println!(
        "wrote {} rows to {} ({} model, {} steps); at t = {}: x = {:.6} m, y = {:.6} m, rho = {:.6}",
        summary.rows,
        args.out.display(),
        sim.model,
        summary.stats.accepted,
        last.t,
        last.x,
        last.y,
        last.rho
    );
    Ok(())
}
