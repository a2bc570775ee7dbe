//! `landshark`: a thin command line over the landshark library crates.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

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
    propagate_version = true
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
    Reproduce(commands::reproduce::Args),
    Stop(commands::stop::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Regions(a) => commands::regions::run(a),
        Command::Sweep(a) => commands::sweep::run(a),
        Command::Merge(a) => commands::sweep::merge(a),
        Command::Reproduce(a) => commands::reproduce::run(a),
        Command::Stop(a) => commands::stop::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => exit::report(&e),
    }
}
