//! The MAVLink companion service (MAVLINK.md): flies the morphing quadrotor over MAVLink with
//! the same [`crate::autopilot::Autopilot`] as the in-process flight.
//!
//! Tasks, each the only owner of its state, connected by bounded tokio channels (states 64,
//! ops 256, mode requests and reports 8, the links' tap [`crate::tlog::TAP_CAPACITY`]) and
//! `watch` cells, with two unbounded channels: the flight logger's notices to the ground
//! station (a line per removed flight) and the log thread's `std::sync::mpsc` input
//! ([`crate::flightlog::writer::spawn`], fed from the bounded tap). Locks: a link's peer
//! address is a `std` mutex held for a copy, never across an await; a signing link holds its
//! `tokio::sync::Mutex` from signing a frame until the frame is on the socket (across that
//! send's await), so that signing order is sending order. The tasks:
//! - vehicle link ([`links::vehicle_rx`]): reassembles states for the control task and
//!   forwards telemetry to the ground station at that link's own rates;
//! - ground-station link ([`links::gcs_rx`]): the signing gate and [`router`] rules;
//! - controller loop ([`control::Control`]): failsafes ([`crate::autopilot::monitor`]), the pilot (controller +
//!   arm scheduler), HIL_ACTUATOR_CONTROLS, the companion HEARTBEAT;
//! - parameters and commands ([`ops::Ops`]): the parameter protocol ([`crate::autopilot::limits`]),
//!   COMMAND_LONG ([`commands`]), SYS_STATUS, and the vehicle's geofence kept in step (its
//!   channels re-plan the arms at the next MISSION_START);
//! - logging: every frame in and out through the links' tap to [`crate::tlog`].
//!
//! `tasks` wires their channels and spawns them.
//!
//! Shutdown is a broadcast; the caller's shutdown future (SIGINT/SIGTERM in `ccdrl serve`)
//! triggers it, every task returns its report, and the tlog writer drains and flushes once the
//! last link is dropped.
pub mod commands;
pub mod config;
pub mod control;
pub mod links;
pub mod ops;
pub mod router;
pub mod signing;
mod tasks;
mod vehicle_ops;

use std::future::Future;
use std::net::SocketAddr;
use std::path::PathBuf;

use ccdrl_mav::link::{Link, PeerMode, StatsSnapshot};
use ccdrl_mav::param_protocol::{ParamError, ParamTable};
use ccdrl_sitl::mission::Mission;
use ccdrl_sitl::VehicleParams;
use tokio::net::UdpSocket;
use tokio::sync::broadcast;

pub use config::{LinkMode, ServiceConfig, ServiceError};
use control::{ControlReport, ControlSetup};
use ops::OpsReport;

use ccdrl_sitl::param_def::ParamId;

use crate::autopilot::limits::Param;
use crate::autopilot::Tunables;
use crate::controller_cache::ControllerChoice;

/// The companion's MAVLink identity (MAVLINK.md).
pub const COMPANION: (u8, u8) = (1, 191);

/// A resolved configuration: everything loaded and checked, ready to fly.
#[derive(Debug, Clone)]
pub struct ServicePlan {
    /// What the autopilot flies: vehicle, mission, arm plan, lockstep, autostart.
    pub flight: ControlSetup,
    /// The controller the control task builds for it.
    pub controller: ControllerChoice,
    /// The simulator's address (client mode).
    pub vehicle_peer: SocketAddr,
    /// The ground station: where to send (client) or learn from replies (server).
    pub gcs_peer: PeerMode,
    /// Failsafe and tuning defaults.
    pub tunables: Tunables,
    /// Signing key and link id for the ground-station link.
    pub signing: Option<([u8; 32], u8)>,
    /// The .tlog path.
    pub tlog: Option<PathBuf>,
    /// The companion-side CSV path (the last mission, written at shutdown).
    pub csv: Option<PathBuf>,
    /// Per-flight logs (folder, policy).
    pub flights: Option<crate::flightlog::writer::FlightLogConfig>,
}

impl ServicePlan {
    /// Loads the mission, vehicle, controller and key a configuration names.
    ///
    /// # Errors
    /// [`ServiceError::Config`] naming the key whose file or value is unusable.
    pub fn from_config(c: &ServiceConfig, file: &std::path::Path) -> Result<Self, ServiceError> {
        let bad = |key: &str, reason: String| ServiceError::invalid(file, key, reason);
        let params = crate::mission_setup::load_vehicle(&c.vehicle, c.profile.as_deref())
            .map_err(|e| bad("vehicle", format!("{e:#}")))?;
        let mission =
            crate::mission_setup::load_mission(&c.mission, &params).map_err(|e| bad("mission", format!("{e:#}")))?;
        let mission_name = mission.name.clone();
        let plan = crate::mission_setup::plan_arms(&mission, &params).map_err(|e| bad("mission", format!("{e:#}")))?;
        crate::catalog::build(&c.controller.kind, &params, &c.controller.opts())
            .map_err(|e| bad("controller.kind", format!("{e:#}")))?;
        let mut table = ParamTable::<Param>::new();
        for (p, v) in c.failsafe_values(file)? {
            let key = format!("failsafe.{}", p.def().key.unwrap_or(p.def().id));
            table.set(p, v as f32).map_err(|e| bad(&key, e.to_string()))?;
        }
        let signing = match &c.signing {
            Some(s) => Some((signing::load_key(&s.key_file)?, s.link_id)),
            None => None,
        };
        Ok(ServicePlan {
            flight: ControlSetup { params, mission, plan, lockstep: c.sim.lockstep, autostart: c.autostart },
            controller: ControllerChoice { kind: c.controller.kind.clone(), opts: c.controller.opts() },
            vehicle_peer: c.sim.address,
            gcs_peer: match c.gcs.mode {
                LinkMode::Client => PeerMode::Fixed(c.gcs.address),
                LinkMode::Server => PeerMode::Learn,
            },
            tunables: Tunables::from_values(|p| table.get(p)),
            signing,
            flights: c.log.dir.as_ref().map(|dir| crate::flightlog::writer::FlightLogConfig {
                dir: dir.clone(),
                policy: c.log.policy(),
                csv: c.log.flight_csv,
                mission: mission_name.clone(),
            }),
            tlog: c.log.tlog.clone(),
            csv: c.log.csv.clone(),
        })
    }

    /// A plan for tests and the demo: `mission` on `params` with the PID, lockstep, no
    /// signing, no logs, the given peers.
    pub fn new(params: VehicleParams, mission: Mission, vehicle_peer: SocketAddr, gcs_peer: PeerMode) -> Self {
        let plan = mission.arms.clone();
        ServicePlan {
            flight: ControlSetup { params, mission, plan, lockstep: true, autostart: false },
            controller: ControllerChoice::default(),
            vehicle_peer,
            gcs_peer,
            tunables: Tunables::defaults(),
            signing: None,
            tlog: None,
            csv: None,
            flights: None,
        }
    }
}

/// What the service did, returned when it shuts down.
#[derive(Debug, Clone)]
pub struct ServiceReport {
    /// The control task's report (log, commands, events).
    pub control: ControlReport,
    /// The ops task's report (acks, parameter changes).
    pub ops: OpsReport,
    /// Vehicle link counters.
    pub vehicle: StatsSnapshot,
    /// Ground-station link counters.
    pub gcs: StatsSnapshot,
    /// Frames written to the session .tlog (`[log] tlog`).
    pub tlog_frames: u64,
    /// Frames written to the flights' .tlogs (`[log] dir`).
    pub flight_frames: u64,
}

/// Binds the two sockets a configuration asks for.
///
/// # Errors
/// [`ServiceError::Bind`].
pub async fn bind(c: &ServiceConfig) -> Result<(UdpSocket, UdpSocket), ServiceError> {
    let v = UdpSocket::bind(c.sim.bind).await.map_err(|source| ServiceError::Bind {
        what: "sim",
        addr: c.sim.bind,
        source,
    })?;
    let g = UdpSocket::bind(c.gcs.bind).await.map_err(|source| ServiceError::Bind {
        what: "gcs",
        addr: c.gcs.bind,
        source,
    })?;
    Ok((v, g))
}

/// Runs the service on two bound sockets until `shutdown` resolves.
///
/// # Errors
/// The .tlog cannot be created.
pub async fn run_service(
    plan: ServicePlan,
    vehicle_sock: UdpSocket,
    gcs_sock: UdpSocket,
    shutdown: impl Future<Output = ()>,
) -> std::io::Result<ServiceReport> {
    let (mut logs, notices) = tasks::Logging::start(&plan)?;
    let sd = plan.signing.map(|(k, id)| signing::signing_data(k, id));
    let vehicle =
        Link::new("vehicle", vehicle_sock, PeerMode::Fixed(plan.vehicle_peer), COMPANION, None, logs.tap.clone());
    let gcs = Link::new("gcs", gcs_sock, plan.gcs_peer, COMPANION, sd, logs.tap.take());
    let (stop, _) = broadcast::channel::<()>(1);
    let tasks = tasks::Tasks::spawn(&plan, &vehicle, &gcs, logs.rows.take(), notices, &stop)?;
    tracing::info!(
        vehicle = %vehicle.local_addr().map_or("?".into(), |a| a.to_string()),
        gcs = %gcs.local_addr().map_or("?".into(), |a| a.to_string()),
        lockstep = plan.flight.lockstep,
        "companion service up"
    );

    shutdown.await;
    let _ = stop.send(());
    let (control, ops) = tasks.join().await;
    let (vs, gs) = (vehicle.stats.snapshot(), gcs.stats.snapshot());
    drop(vehicle);
    drop(gcs);
    let (tlog_frames, flight_frames) = logs.finish().await;
    if let Some(p) = &plan.csv {
        if let Some(d) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(d)?;
        }
        crate::flight::write_csv(p, &control.log)?;
    }
    Ok(ServiceReport { control, ops, vehicle: vs, gcs: gs, tlog_frames, flight_frames })
}

/// The parameter table the ground station sees: every parameter the plan's tunables hold, at
/// their values (CC_CTRL = 1 for a plan that forces the PID).
///
/// # Errors
/// A value outside its declared range (a plan built in code with a bad tunable).
pub fn param_table(t: &Tunables) -> Result<ParamTable<Param>, ParamError> {
    let mut table = ParamTable::<Param>::new();
    for p in Param::ALL {
        if let Some(v) = t.value(p) {
            table.set(p, v as f32)?;
        }
    }
    Ok(table)
}
