//! The `ccdrl` command line: one subcommand per file in `ccdrl::cli`.
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "ccdrl", version, about = "cc-DRL flight control for a morphing quadrotor")]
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
    /// Measure performance and print the figures.
    Bench(ccdrl::cli::bench::Args),
    /// Plan the arms of a scheduled mission and print the plan and its checks.
    Schedule(ccdrl::cli::schedule::Args),
    /// Prints the 16 convex-combination weights of given arm lengths (eq. 25a/25b).
    Weights(ccdrl::cli::weights::Args),
    /// PPO training of mode policies (Algorithm 1).
    Train(ccdrl::cli::train::Args),
    /// Evaluate a policy file: nominal reward, seeded random starts, flight metrics.
    Eval(ccdrl::cli::eval::Args),
    /// Run the MAVLink companion service until SIGINT/SIGTERM.
    Serve(ccdrl::cli::serve::Args),
    /// Fly a mission over MAVLink with the bundled SITL and print the metrics.
    Demo(ccdrl::cli::demo::Args),
    /// The flight logs: `list` the stored flights, `show FLIGHT` one flight's report.
    Logs(ccdrl::cli::logs::Args),
    /// Fly a scenario sweep (grid or Monte Carlo, optionally one shard) or merge shard outputs.
    Scenarios(ccdrl::cli::scenarios::Args),
    /// Tune a classical controller's gains by CMA-ES on the episode reward over a scenario set.
    Tune(ccdrl::cli::tune::Args),
}

fn main() -> anyhow::Result<()> {
    ccdrl::cli::init_tracing();
    match Cli::parse().cmd {
        Cmd::Sim(a) => ccdrl::cli::sim::run(a),
        Cmd::Fly(a) => ccdrl::cli::fly::run(a),
        Cmd::Bench(a) => ccdrl::cli::bench::run(a),
        Cmd::Schedule(a) => ccdrl::cli::schedule::run(a),
        Cmd::Weights(a) => ccdrl::cli::weights::run(a),
        Cmd::Train(a) => ccdrl::cli::train::run(a),
        Cmd::Eval(a) => ccdrl::cli::eval::run(a),
        Cmd::Serve(a) => ccdrl::cli::serve::run(a),
        Cmd::Demo(a) => ccdrl::cli::demo::run(a),
        Cmd::Scenarios(a) => ccdrl::cli::scenarios::run(a),
        Cmd::Logs(a) => ccdrl::cli::logs::run(a),
        Cmd::Tune(a) => ccdrl::cli::tune::run(a),
    }
}
