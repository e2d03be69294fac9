//! `ccdrl-sitl`: the bundled simulated vehicle on MAVLink (MAVLINK.md). Loads a mission's
//! world, waits for the companion on `--bind` (default 127.0.0.1:14560) and flies whatever
//! HIL_ACTUATOR_CONTROLS it sends, in lockstep (default) or real time (`--realtime`, with its
//! own failsafe). To ground stations (through the companion) it is an autopilot: a global
//! position about the mission's `home` (or `--home`), the mission protocol with the channels as
//! its geofence (an uploaded fence is checked for slots wider than the retracted vehicle; the
//! companion's scheduler checks the rest). On SIGINT/SIGTERM it prints a one-line JSON summary.
use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::{Context, Result};
use ccdrl_mav::vehicle::{run_sitl, SitlConfig};
use ccdrl_sitl::mission::{Home, Mission};
use ccdrl_sitl::scenario::Scenario;
use clap::Parser;

#[derive(Parser, Debug)]
#[command(name = "ccdrl-sitl", version, about = "Simulated morphing quadrotor speaking MAVLink (HIL)")]
struct Args {
    /// Mission file: its world (channels) and reference score the flight; the vehicle starts
    /// at rest at the reference's first point.
    #[arg(long, default_value = "config/missions/figure8.toml")]
    mission: PathBuf,
    /// Vehicle profiles file.
    #[arg(long, default_value = "config/vehicle.toml")]
    vehicle: PathBuf,
    /// Profile name (default: the file's default).
    #[arg(long)]
    profile: Option<String>,
    /// UDP address to listen on.
    #[arg(long, default_value = "127.0.0.1:14560")]
    bind: SocketAddr,
    /// Send to this companion address instead of replying to whoever sends.
    #[arg(long)]
    companion: Option<SocketAddr>,
    /// Real-time physics (default: lockstep).
    #[arg(long)]
    realtime: bool,
    /// Real time: failsafe after this many seconds without a command.
    #[arg(long, default_value_t = 0.5)]
    failsafe_timeout: f64,
    /// Scenario file (`config/scenarios/`-style single scenario: plant, sensor, wind, initial
    /// condition, ground); default: the nominal world.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// The local frame's origin on the map, `lat,lon,alt` (degrees, degrees, m AMSL); default:
    /// the mission's `home`.
    #[arg(long, value_parser = parse_home)]
    home: Option<Home>,
    /// Run the vehicle's clock (every time stamp, TIMESYNC) this many ms ahead of the simulated
    /// (lockstep) or wall (real time) time, to test the companion's clock sync.
    #[arg(long, default_value_t = 0)]
    clock_offset_ms: u64,
}

fn parse_home(s: &str) -> Result<Home, String> {
    let v: Vec<f64> =
        s.split(',').map(|x| x.trim().parse::<f64>().map_err(|e| format!("{x:?}: {e}"))).collect::<Result<_, _>>()?;
    let [lat, lon, alt] = v[..] else { return Err("expected lat,lon,alt".into()) };
    let h = Home { lat, lon, alt };
    h.validate().map_err(|(k, why)| format!("{k} {why}"))?;
    Ok(h)
}

fn main() -> Result<()> {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).try_init();
    let a = Args::parse();
    let params = ccdrl_sitl::params::load_profile(&a.vehicle, a.profile.as_deref())?;
    let mission = Mission::load(&a.mission, &params)?;
    let scenario = match &a.scenario {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default(),
    };
    // The one start rule (`ccdrl_sitl::stepper::start_vehicle`): the reference at t = 0 plus the
    // scenario's offsets, arms at the mission's take-off lengths.
    let mut cfg = SitlConfig::new(&mission, &params, &scenario);
    cfg.node.lockstep = !a.realtime;
    cfg.node.failsafe_timeout = a.failsafe_timeout;
    cfg.node.record = false;
    cfg.companion = a.companion;
    cfg.clock_offset_us = a.clock_offset_ms.saturating_mul(1000);
    if let Some(h) = a.home {
        cfg.home = h;
    }
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    let report = rt.block_on(async {
        let sock = tokio::net::UdpSocket::bind(a.bind).await.with_context(|| format!("binding {}", a.bind))?;
        let addr = sock.local_addr()?;
        tracing::info!(%addr, lockstep = cfg.node.lockstep, "ccdrl-sitl listening");
        println!("LISTEN {addr}");
        anyhow::Ok(run_sitl(cfg, sock, shutdown_signal()).await)
    })?;
    let summary = serde_json::json!({
        "steps": report.steps,
        "failsafes": report.failsafes,
        "rejected_commands": report.rejected_commands,
        "bad_datagrams": report.stats.bad_datagrams,
        "frames_in": report.stats.frames_in,
        "events": report.events,
        "report": report.report,
    });
    println!("{summary}");
    Ok(())
}

async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        let mut term = signal(SignalKind::terminate()).expect("SIGTERM handler");
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = term.recv() => {}
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}
