//! `landshark`: a thin command line over the landshark library crates.

use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};

mod commands;
mod exit;

/// Motion analysis of two-link nonholonomic swimmers (the Land-shark, and
/// the Roller Racer as its light-link special case).
///
/// Two planar links joined by an actuated revolute joint, a passive wheel
/// pair at each link's centre of mass, propelled only by oscillating the
/// joint angle phi (half the inter-link angle). landshark integrates the
/// full constrained Euler-Lagrange model or the reduced scaled-momentum
/// model, classifies the (M2/M1, L2/L1) parameter space by the sign of
/// rho_dot, and writes results as Parquet for pandas, polars or DuckDB.
#[derive(Parser)]
#[command(
    name = "landshark",
    version,
    about,
    long_about,
    propagate_version = true,
    after_long_help = "Examples:
  landshark simulate sweeps/table1-row3.toml --out results/row3.parquet
  landshark regions --mass-ratio 2.1 --length-ratio 0.5 --json
  landshark sweep sweeps/fig2.toml                       # Fig. 2, measured, into results/fig2/
  landshark sweep sweeps/fig2.toml --out DIR --shard 3/8 # one job of a job array
  landshark merge DIR                                    # when all 8 shards are done
  landshark plan sweeps/fig2.toml --shards 8             # cells, cost estimate, shard shares
  landshark slurm sweeps/fig2.toml --tasks 8 --out DIR   # job array + merge job on Slurm
  landshark status DIR                                   # complete / running / missing shards
  landshark compare DIR golden/map.parquet               # regression of the map (exit 6: differs)
  landshark reproduce                                    # Table 1, Figs. 3, 4, 6 -> results/paper/
  landshark stop SPEC.toml --json                        # halt the joint where rho returns to zero
  landshark completions bash > ~/.local/share/bash-completion/completions/landshark
  landshark man | man -l -                               # this help as a manual page

Exit status:
  0    success
  1    the computation or the file system failed (a full disk, an I/O error),
       or every cell of a sweep failed
  2    the input is at fault: spec, arguments, or an output in the way
       (an existing file, another spec's outputs, an unfinished run)
  3    a saved file (results, shard) failed verification; it is named, with
       the command that computes it again (a chunk that fails is computed
       again by --resume, with a note)
  4    another landshark run holds the output directory
  5    `landshark status`: the sweep is not complete yet (shards missing or running)
  6    `landshark compare`: the maps differ
  130  interrupted (SIGINT, SIGTERM, SIGHUP); its temporary files are removed
  141  the reader of the output went away (`| head`); nothing more is printed"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Simulate(commands::simulate::Args),
    Regions(commands::regions::Args),
    Sweep(commands::sweep::Args),
    Merge(commands::sweep::MergeArgs),
    Plan(commands::plan::Args),
    Slurm(commands::slurm::Args),
    Status(commands::status::Args),
    Compare(commands::compare::Args),
    Reproduce(commands::reproduce::Args),
    Stop(commands::stop::Args),
    Completions(commands::completions::Args),
    Man(commands::man::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    exit::quiet_on_closed_pipe();
    let run = std::panic::AssertUnwindSafe(|| dispatch(cli));
    match std::panic::catch_unwind(run) {
        Ok(code) => code,
        Err(payload) if exit::is_closed_pipe(payload.as_ref()) => exit::closed_pipe(),
        Err(payload) => std::panic::resume_unwind(payload),
    }
}

fn dispatch(cli: Cli) -> ExitCode {
    let threads_given = matches!(&cli.command, Command::Sweep(a) if a.threads_given());
    if !threads_given {
        if let Err(e) = commands::sweep::check_thread_env() {
            return exit::report(&e);
        }
    }
    let result = match cli.command {
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Regions(a) => commands::regions::run(a),
        Command::Sweep(a) => commands::sweep::run(a),
        Command::Merge(a) => commands::sweep::merge(a),
        Command::Plan(a) => commands::plan::run(a),
        Command::Slurm(a) => commands::slurm::run(a),
        Command::Status(a) => match commands::status::run(a) {
            Ok(code) => return code,
            Err(e) => Err(e),
        },
        Command::Compare(a) => match commands::compare::run(a) {
            Ok(code) => return code,
            Err(e) => Err(e),
        },
        Command::Reproduce(a) => commands::reproduce::run(a),
        Command::Stop(a) => commands::stop::run(a),
        Command::Completions(a) => commands::completions::run(a, Cli::command()),
        Command::Man(a) => commands::man::run(a, Cli::command()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => exit::report(&e),
    }
}
