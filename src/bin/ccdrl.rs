//! The `ccdrl` command line: one subcommand per file in `ccdrl::cli`.
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "ccdrl",
    version,
    about = "cc-DRL flight control for a morphing quadrotor"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Open-loop flight from rest at the origin; writes a trajectory CSV.
    Sim(ccdrl::cli::sim::Args),
    /// Fly a mission in-process and print its flight metrics.
    Fly(ccdrl::cli::fly::Args),
}

fn main() -> anyhow::Result<()> {
    ccdrl::cli::init_tracing();
    match Cli::parse().cmd {
        Cmd::Sim(a) => ccdrl::cli::sim::run(a),
        Cmd::Fly(a) => ccdrl::cli::fly::run(a),
    }
}
