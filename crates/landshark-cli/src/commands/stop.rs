//! `landshark stop`: bring the robot to rest by halting the joint.

use std::path::PathBuf;

use anyhow::Context;
use landshark_dynamics::stop::{plan_stop, StopPlan};
use landshark_dynamics::{Partition, Waveform};
use landshark_store::Format;

use super::simulate::{format_from_extension, refuse_spec_as_output, write_trajectory};
use super::{base_metadata, read_spec, Short};

/// Run a simulate spec and stop the robot the way the paper's section 3.4
/// describes.
///
/// At the first instant after the start at which the scaled momentum rho
/// returns to zero (after having left zero), found by root finding on the
/// integrator's dense output, the joint is halted (phi_dot = 0 from then on)
/// and the robot stays at rest. Prints the stopping instant and the pose of
/// the centre of mass there (--json: {t_stop, x, y, theta, rho, distance},
/// distance = straight-line distance of the centre of mass from its start).
/// With --out, writes the halted trajectory, running on past the stop to
/// show the robot at rest. Where rho never returns to zero before t_end it
/// says so and, in a gait-dependent region, names the critical amplitude
/// past which the last segment's sinusoid would reverse the momentum.
///
/// With [slip] rho is still found and halted at its zero, but rho = 0 no
/// longer means rest: the wheels' lateral motion is not part of rho. The
/// robot then moves on after the halt (the Pacejka tyres dissipate the
/// remaining kinetic energy, the workless linear law never does), and
/// rho may never return exactly to zero. The report gives the kinetic
/// energy at the stop and how far the centre of mass drifts in the rest
/// period (--json: kinetic_energy_after_halt, drift_after_stop).
#[derive(clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// The simulation spec (TOML), as `landshark simulate` takes it.
    spec: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Write the trajectory (.parquet or .csv).
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Overwrite --out if it exists.
    #[arg(long)]
    force: bool,
    /// How long to keep simulating after the stop, at least (s).
    #[arg(long, default_value_t = 5.0)]
    rest: f64,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    crate::exit::on_interrupt(String::new());
    let text = read_spec(&args.spec)?;
    let sim = landshark_spec::parse_simulation(&text)
        .with_context(|| format!("invalid spec {}", args.spec.display()))?;
    let max_rest = landshark_dynamics::simulate::MAX_T_END - sim.t_end;
    if !(args.rest.is_finite() && args.rest >= 0.0 && args.rest <= max_rest) {
        return Err(crate::exit::input(format!(
            "--rest {}: give a time >= 0 and at most {} s (t_end + rest is at most {} s)",
            landshark_dynamics::Num(args.rest),
            landshark_dynamics::Num(max_rest),
            landshark_dynamics::simulate::MAX_T_END
        )));
    }
    // The output runs on over the rest: bounded like any output, and said
    // before the simulation rather than after it.
    let end = sim.t_end + args.rest;
    if let Err(landshark_dynamics::SimError::TooManyRows { rows, max, .. }) =
        landshark_dynamics::simulate::OutputGrid::new(sim.output_dt, end)
    {
        let n = landshark_dynamics::Num;
        return Err(crate::exit::input(format!(
            "--rest {}: the output runs up to t_end + rest = {} s, at output_dt = {} s up to {rows:.0} rows, more than {max}; give --rest at most {} s, or a larger output_dt in the spec",
            n(args.rest),
            n(end),
            n(sim.output_dt),
            n(((max - 1) as f64 * sim.output_dt - sim.t_end).max(0.0))
        )));
    }
    // The format from the name, as simulate takes it (which also has
    // --format): before the simulation, not after it.
    let format = match &args.out {
        Some(out) => {
            refuse_spec_as_output(&args.spec, out)?;
            format_from_extension(out).ok_or_else(|| {
                crate::exit::input(format!(
                    "--out {}: cannot tell the format; name it .parquet or .csv",
                    out.display()
                ))
            })?
        }
        None => Format::Parquet,
    };
    let plan = plan_stop(&sim, args.rest).context("simulation failed")?;
    let (x0, y0) = (sim.initial.x, sim.initial.y);
    let mut metadata = base_metadata("stop", &text);
    metadata.push(("landshark.model".into(), sim.model.to_string()));
    match plan {
        StopPlan::Stops { event, halted } => {
            let s = event.sample;
            let distance = (s.x - x0).hypot(s.y - y0);
            let mut end = None;
            if let Some(out) = &args.out {
                metadata.push(("landshark.t_stop".into(), format!("{:?}", event.t)));
                end = Some(write_trajectory(&halted, out, format, &metadata, args.force)?.last);
            }
            // Under slip rho = 0 is not rest: follow the halted robot.
            let drift = match sim.model.slip() {
                Some(_) => {
                    let mut after = None;
                    let run = halted
                        .run(|x| {
                            if x.t > event.t && after.is_none() {
                                after = Some(*x);
                            }
                        })
                        .context("simulation failed")?;
                    let last = end.unwrap_or(run.last);
                    let ke = after.map_or(last.kinetic_energy, |a| a.kinetic_energy);
                    Some(((last.x - s.x).hypot(last.y - s.y), ke))
                }
                None => None,
            };
            if args.json {
                let mut v = serde_json::json!({
                    "t_stop": event.t, "x": s.x, "y": s.y, "theta": s.theta, "rho": s.rho, "distance": distance,
                });
                if let Some((d, ke)) = drift {
                    v["kinetic_energy_after_halt"] = ke.into();
                    v["drift_after_stop"] = d.into();
                }
                println!("{v}");
            } else if let Some((d, ke)) = drift {
                println!(
                    "rho returns to zero at t_stop = {:.9} s, at x = {:.6} m, y = {:.6} m, theta = {:.6} rad ({:.6} m from its start). \
                     With slip this is not rest: just after halting the joint {:.6e} J of kinetic energy remain, and the centre of mass \
                     moves on by {:.6} m until t = {}",
                    Short(event.t),
                    Short(s.x),
                    Short(s.y),
                    Short(s.theta),
                    Short(distance),
                    ke,
                    Short(d),
                    Short(halted.t_end)
                );
            } else {
                println!(
                    "rho returns to zero at t_stop = {:.9} s; halting the joint there leaves the robot at rest with its centre of mass at x = {:.6} m, y = {:.6} m, theta = {:.6} rad ({:.6} m from its start in a straight line)",
                    Short(event.t),
                    Short(s.x),
                    Short(s.y),
                    Short(s.theta),
                    Short(distance)
                );
            }
            if !args.json {
                if let Some(out) = &args.out {
                    println!(
                        "wrote the halted trajectory to {} (until t = {})",
                        out.display(),
                        Short(halted.t_end)
                    );
                }
            }
        }
        StopPlan::NeverReturns { last } => {
            let part = Partition::new(&sim.robot);
            let region = part.region();
            let a_star = part.critical_amplitude();
            let last_amp = match sim.gait.segments().last().map(|s| s.waveform) {
                Some(Waveform::Sinusoid { amplitude, .. }) => Some(amplitude.abs()),
                _ => None,
            };
            if let Some(out) = &args.out {
                write_trajectory(&sim, out, format, &metadata, args.force)?;
            }
            let distance = (last.x - x0).hypot(last.y - y0);
            if args.json {
                let v = serde_json::json!({
                    "t_stop": null, "x": last.x, "y": last.y, "theta": last.theta, "rho": last.rho,
                    "distance": distance, "t_end": sim.t_end, "region": region.label(),
                    "critical_amplitude": a_star, "last_amplitude": last_amp,
                });
                println!("{v}");
            } else {
                println!(
                    "rho never returns to zero before t_end = {} s (rho = {:.6} there; the centre of mass is {:.6} m from its start in a straight line).",
                    Short(sim.t_end),
                    Short(last.rho),
                    Short(distance)
                );
                match a_star {
                    Some(a) => println!(
                        "This robot is in region {}: a last segment a sin(wt) with amplitude a > a* = {a:.9} rad would reverse the momentum{}.",
                        region.label(),
                        last_amp.map_or(String::new(), |l| format!(" (the last segment has a = {l})"))
                    ),
                    None => println!(
                        "This robot is in region {}: no sinusoidal gait reverses its momentum, so halting the joint cannot stop it.",
                        region.label()
                    ),
                }
            }
        }
    }
    Ok(())
}
