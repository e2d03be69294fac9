//! Subcommands of the `ccdrl` binary, one per file. Each has a clap `Args` and a `run`.
pub mod bench;
pub mod bench_mavlink;
pub mod bench_tick;
pub mod common;
pub mod demo;
pub mod eval;
pub mod fly;
pub mod logs;
pub mod scenarios;
pub mod schedule;
pub mod serve;
pub mod sim;
pub mod train;
pub mod train_plan;
pub mod tune;
pub mod weights;

/// Logs go to stderr, filtered by `RUST_LOG` (default `info`).
pub fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).try_init();
}
