//! `landshark reproduce`: the paper's Table 1, Figs. 3, 4 and 6, and its claims.

use std::path::PathBuf;

use anyhow::Context;

use crate::exit::input;

/// Reproduce the paper's simulations and check its claims.
///
/// Runs the four Table 1 robots with their gaits on the full model (global
/// time: the two-segment gaits switch at t = 10 pi and end at 20 pi) and
/// writes, into DIR (files there are replaced):
///   table1-row{1,2,3,4}.parquet  the time series (simulate columns)
///   fig3.png, fig3.svg           x_dot against t for the four robots
///   fig4.png, fig4.svg           the x-y path of the row 3 robot's joint
///   fig6.png, fig6.svg           x against t with slip: ideal, linear (a matched
///                                and fitted), Pacejka on ice; fig6-*.parquet
///   claims.json                  each claim: paper vs simulation, agrees
///   report.md                    the reproduction in words and pictures
/// Verdicts are computed from the simulated numbers; where the model
/// disagrees with the paper the report says what gait does what the paper
/// meant (e.g. an amplitude past the critical amplitude).
/// Nothing is written until every simulation is done, so an interruption
/// (exit 130) before that leaves DIR as it was; report.md and claims.json
/// are removed first and written last (report.md the very last), so that
/// they never describe the files of another run.
#[derive(clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// Output directory.
    #[arg(long, short, default_value = "results/paper")]
    out: PathBuf,
    /// Relative tolerance of the integrator.
    #[arg(long, default_value_t = 1e-10)]
    rtol: f64,
    /// Sampling interval of the time series (s).
    #[arg(long, default_value_t = 0.01)]
    output_dt: f64,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    // The integrator's range, capped at 1e-4: looser runs cannot judge the
    // paper's claims.
    let (lo, hi) = (landshark_dynamics::integrate::RTOL_RANGE.0, 1e-4);
    if !(args.rtol.is_finite() && (lo..=hi).contains(&args.rtol)) {
        return Err(input(format!(
            "--rtol {}: give a value in [{lo:e}, {hi:e}]",
            landshark_dynamics::Num(args.rtol)
        )));
    }
    if !(args.output_dt.is_finite() && args.output_dt > 0.0 && args.output_dt <= 1.0) {
        return Err(input(format!(
            "--output-dt {}: give a value in (0, 1] s",
            landshark_dynamics::Num(args.output_dt)
        )));
    }
    // Every run of the paper lasts END: its rows are bounded like any
    // output's, and said before the simulations rather than after them.
    let end = landshark_paper::table1::END;
    if let Err(landshark_dynamics::SimError::TooManyRows {
        rows, max, min_dt, ..
    }) = landshark_dynamics::simulate::OutputGrid::new(args.output_dt, end)
    {
        let n = landshark_dynamics::Num;
        return Err(input(format!(
            "--output-dt {}: the paper's runs last 20 pi s, which would be {rows:.0} rows each, more than {max}; give --output-dt at least {}",
            n(args.output_dt),
            n(min_dt)
        )));
    }
    // Before the simulations, not after them: a DIR that cannot be one.
    super::refuse_file_as_dir(
        "--out ",
        &args.out,
        "give a directory (it is created if missing)",
    )?;
    let dir = args.out.display();
    crate::exit::on_interrupt(format!(
        "interrupted while simulating: nothing was written, {dir} is as it was"
    ));
    let mut repro =
        landshark_paper::reproduce(args.rtol, args.output_dt).context("simulation failed")?;
    repro.add_fig6(
        landshark_paper::fig6::fig6(args.rtol, args.output_dt)
            .context("Fig. 6 simulation failed")?,
    );
    crate::exit::set_interrupt_note(format!(
        "interrupted while writing: {dir} holds some of this run's files but not report.md, which is \
         written last; run the same command again"
    ));
    // Temporaries of killed runs there (their writers' locks are free).
    if args.out.is_dir() {
        super::note_removed_temporaries(&landshark_store::atomic::clean_stale_temporaries(
            &args.out,
        )?);
    }
    let files = landshark_paper::write(&repro, &args.out, args.output_dt)?;
    crate::exit::set_interrupt_note(String::new());
    for c in &repro.claims {
        println!(
            "{:<18} {}  {}",
            c.id,
            if c.agrees { "agrees   " } else { "DISAGREES" },
            c.simulated
        );
    }
    println!(
        "\nwrote {} files to {} (see report.md)",
        files.len(),
        args.out.display()
    );
    Ok(())
}
