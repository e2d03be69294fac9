//! `ccdrl serve --config config/service.toml`: runs the MAVLink companion service until
//! SIGINT/SIGTERM, then flushes the .tlog and writes the companion-side CSV.
use crate::service::{bind, run_service, ServiceConfig, ServicePlan};
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Service configuration.
    #[arg(long, default_value = "config/service.toml")]
    pub config: PathBuf,
}

/// Resolves on SIGINT or SIGTERM.
pub async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
            }
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

pub fn run(a: Args) -> Result<()> {
    let cfg = ServiceConfig::load(&a.config)?;
    let plan = ServicePlan::from_config(&cfg, &a.config)?;
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    let report = rt.block_on(async {
        let (v, g) = bind(&cfg).await?;
        eprintln!(
            "ccdrl serve: vehicle link {} -> {}, ground station {} -> {}{}",
            v.local_addr()?,
            cfg.sim.address,
            g.local_addr()?,
            cfg.gcs.address,
            if plan.signing.is_some() { " (signed)" } else { "" }
        );
        let start = if plan.flight.autostart {
            "autostart: the mission starts as soon as the vehicle's state arrives".to_string()
        } else {
            format!(
                "waiting for MAV_CMD_MISSION_START (to 1/191, or to the vehicle 1/1) from the ground station at {}",
                cfg.gcs.address
            )
        };
        eprintln!(
            "ccdrl serve: mission {} ({:.0} s, {} channels) with {}; {start}",
            plan.flight.mission.name,
            plan.flight.mission.duration,
            plan.flight.mission.channels.len(),
            plan.flight.controller
        );
        let r = run_service(plan, v, g, shutdown_signal()).await.context("running the service")?;
        anyhow::Ok(r)
    })?;
    eprintln!(
        "ccdrl serve: stopped; {} commands sent, {} flight-log frames, {} tlog frames, {} bad datagrams (vehicle) / {} (gcs), {} refused unsigned",
        report.control.commands, report.flight_frames, report.tlog_frames, report.vehicle.bad_datagrams, report.gcs.bad_datagrams, report.gcs.refused_unsigned
    );
    Ok(())
}
