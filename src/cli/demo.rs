//! `ccdrl demo [mission] [--out DIR]`: starts the bundled SITL and the companion service on
//! loopback, starts the mission over MAVLink as a ground station would (MAV_CMD_MISSION_START),
//! prints the mission's STATUSTEXTs and the flight metrics, and leaves the CSV logs, the .tlog
//! and SVG plots in the output folder.
//!
//! The companion's ground-station traffic is also copied to `--gcs` (127.0.0.1:14550, where
//! QGroundControl and MAVProxy listen), and what comes back from there goes to the companion,
//! so a ground station opened first sees the flight and can talk to both components.
//! `--realtime` flies at wall-clock speed, for watching.
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use ccdrl_mav::codec;
use ccdrl_mav::link::PeerMode;
use ccdrl_mav::messages::text_of;
use ccdrl_mav::msgs::*;
use ccdrl_mav::vehicle::{run_sitl, SitlConfig, SitlReport};
use ccdrl_sitl::frames::euler_zyx;
use ccdrl_sitl::mission::{ArmPlan, Mission};
use ccdrl_sitl::VehicleParams;
use mavlink::MavHeader;
use tokio::net::UdpSocket;

use super::common::VehicleArgs;
use crate::flight::{write_csv, LogRow};
use crate::service::{run_service, ServicePlan, ServiceReport};
use ccdrl_sitl::scenario::Scenario;

/// The paper's narrow-channel mission, the demo's default.
pub const DEFAULT_MISSION: &str = "config/missions/paper_asym.toml";

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Mission file.
    #[arg(default_value = DEFAULT_MISSION)]
    pub mission: PathBuf,
    /// Output folder for CSV, .tlog and plots.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    #[command(flatten)]
    pub ctl: super::common::ControllerArgs,
    /// Run the simulator in real time instead of lockstep (takes the mission's duration).
    #[arg(long)]
    pub realtime: bool,
    /// Scenario file for the simulated vehicle (plant, sensor, wind, initial condition).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Also stream to a ground station here (QGroundControl / MAVProxy listen on 14550).
    #[arg(long, default_value = "127.0.0.1:14550")]
    pub gcs: SocketAddr,
    /// Do not stream to `--gcs`.
    #[arg(long)]
    pub no_gcs: bool,
    #[command(flatten)]
    pub vehicle: VehicleArgs,
}

/// One mission flown over MAVLink on loopback: the bundled SITL, the companion service and a
/// minimal ground station that sends MAV_CMD_MISSION_START, as in-process tasks.
pub struct MavFlight {
    /// Vehicle parameters.
    pub params: VehicleParams,
    /// The mission.
    pub mission: Mission,
    /// Its arm plan, planned.
    pub plan: ArmPlan,
    /// Controller name (`catalog::build`).
    pub controller: String,
    /// Its policies and blend.
    pub controller_opts: crate::catalog::ControllerOpts,
    /// The simulated world (the companion keeps the nominal profile).
    pub scenario: Scenario,
    /// Real-time simulator instead of lockstep.
    pub realtime: bool,
    /// The service's .tlog and CSV (None: no logs).
    pub logs: Option<(PathBuf, PathBuf)>,
    /// Print the STATUSTEXTs.
    pub verbose: bool,
}

/// What a [`MavFlight`] gave.
pub struct MavFlown {
    /// The SITL's report (true trajectory, metrics).
    pub sim: SitlReport,
    /// The service's report.
    pub svc: ServiceReport,
    /// Wall time from MISSION_START to "mission complete".
    pub wall: Duration,
}

/// Flies `f` and returns both sides' reports.
///
/// # Errors
/// A socket cannot be bound, the service fails, or the mission does not complete in time.
pub async fn fly_over_mavlink(f: &MavFlight) -> Result<MavFlown> {
    fly_over_mavlink_with(f, None).await
}

/// [`fly_over_mavlink`], also relaying the companion's ground-station link to and from the
/// ground station at `external` (see the module docs).
///
/// # Errors
/// As [`fly_over_mavlink`].
pub async fn fly_over_mavlink_with(f: &MavFlight, external: Option<SocketAddr>) -> Result<MavFlown> {
    let sitl_sock = UdpSocket::bind("127.0.0.1:0").await?;
    let sitl_addr = sitl_sock.local_addr()?;
    let gcs = Arc::new(UdpSocket::bind("127.0.0.1:0").await?);
    let v = UdpSocket::bind("127.0.0.1:0").await?;
    let g = UdpSocket::bind("127.0.0.1:0").await?;
    let svc_gcs = g.local_addr()?;
    let relay = match external {
        Some(to) => Some((Arc::new(UdpSocket::bind("127.0.0.1:0").await?), to)),
        None => None,
    };
    // The external ground station's datagrams go to the companion from our own socket.
    let back = relay.as_ref().map(|(ext, _)| {
        let (ext, gcs) = (ext.clone(), gcs.clone());
        tokio::spawn(async move {
            let mut buf = [0u8; 2048];
            loop {
                match ext.recv_from(&mut buf).await {
                    Ok((n, _)) => {
                        let _ = gcs.send_to(&buf[..n], svc_gcs).await;
                    }
                    // ICMP port unreachable while nothing listens there.
                    Err(_) => tokio::time::sleep(Duration::from_millis(50)).await,
                }
            }
        })
    });

    let mut sc = SitlConfig::new(&f.mission, &f.params, &f.scenario);
    sc.fence_check = Some(crate::mission_setup::vehicle_fence_check(&f.mission, &f.params));
    sc.node.lockstep = !f.realtime;
    let (stop_sim, sim_rx) = tokio::sync::oneshot::channel::<()>();
    let sim = tokio::spawn(run_sitl(sc, sitl_sock, async {
        let _ = sim_rx.await;
    }));

    let mut sp = ServicePlan::new(f.params, f.mission.clone(), sitl_addr, PeerMode::Fixed(gcs.local_addr()?));
    sp.flight.plan = f.plan.clone();
    sp.controller.kind = f.controller.clone();
    sp.controller.opts = f.controller_opts.clone();
    sp.flight.lockstep = !f.realtime;
    if let Some((tlog, csv)) = &f.logs {
        sp.tlog = Some(tlog.clone());
        sp.csv = Some(csv.clone());
    }
    let (stop_svc, svc_rx) = tokio::sync::oneshot::channel::<()>();
    let svc = tokio::spawn(run_service(sp, v, g, async {
        let _ = svc_rx.await;
    }));
    if f.verbose {
        eprintln!(
            "demo: SITL on {sitl_addr} ({}), companion ground-station port {svc_gcs}",
            if f.realtime { "real time" } else { "lockstep" }
        );
    }
    let limit = Duration::from_secs_f64(f.mission.duration + 30.0);
    let done = ground_station(&gcs, svc_gcs, relay.as_ref(), limit, f.verbose).await;
    if let Some(r) = &relay {
        // The last words of the flight (the companion's "mission complete") reach it too.
        drain(&gcs, r, Duration::from_millis(500)).await;
    }
    if let Some(b) = back {
        b.abort();
    }
    let _ = stop_svc.send(());
    let _ = stop_sim.send(());
    let svc = svc.await?.context("companion service")?;
    let sim = sim.await?;
    Ok(MavFlown { sim, svc, wall: done? })
}

pub fn run(a: Args) -> Result<()> {
    let params = a.vehicle.load()?;
    let mission = crate::mission_setup::load_mission(&a.mission, &params)?;
    let plan = crate::mission_setup::plan_arms(&mission, &params)?;
    let name = a.ctl.build(&params)?.name();
    let scenario = match &a.scenario {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default(),
    };
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let flight = MavFlight {
        params,
        mission: mission.clone(),
        plan,
        controller: a.ctl.controller.clone(),
        controller_opts: a.ctl.opts().told(&scenario.sensor),
        scenario,
        realtime: a.realtime,
        logs: Some((a.out.join("service.tlog"), a.out.join("service.csv"))),
        verbose: true,
    };
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    let external = (!a.no_gcs).then_some(a.gcs);
    if let Some(to) = external {
        eprintln!("demo: streaming to a ground station at {to} (QGroundControl, MAVProxy)");
    }
    let MavFlown { sim, svc, wall } = rt.block_on(fly_over_mavlink_with(&flight, external))?;

    let rows = truth_rows(&mission, &sim);
    let stem = mission.name.clone();
    let csv = a.out.join(format!("{stem}_mavlink.csv"));
    write_csv(&csv, &rows).with_context(|| format!("writing {}", csv.display()))?;
    std::fs::write(a.out.join(format!("{stem}_metrics.json")), serde_json::to_string_pretty(&sim.report)?)?;
    let plots = crate::flight::plots::write_all(&a.out, &stem, &mission, &[(name.as_str(), &rows)])?;
    print!("{}", super::fly::metrics_table(&name, &sim.report));
    println!(
        "mission             {} over MAVLink ({})",
        mission.name,
        if a.realtime { "real time" } else { "lockstep" }
    );
    println!(
        "wall time (s)       {:.3} (real-time factor {:.0})",
        wall.as_secs_f64(),
        sim.report.duration / wall.as_secs_f64().max(1e-9)
    );
    println!("commands sent       {}", svc.control.commands);
    println!("tlog frames         {}", svc.tlog_frames);
    eprintln!(
        "demo: wrote {}, {}, {}, {} plots in {}",
        csv.display(),
        a.out.join("service.csv").display(),
        a.out.join("service.tlog").display(),
        plots.len(),
        a.out.display()
    );
    Ok(())
}

/// A minimal ground station: waits for the companion, starts the mission, prints STATUSTEXTs
/// until the flight is over ("mission complete" or "motors off" from the companion, "flight
/// over" or "crash" from the vehicle); returns the wall time from the accepted MISSION_START.
async fn ground_station(
    sock: &UdpSocket,
    companion: SocketAddr,
    relay: Option<&(Arc<UdpSocket>, SocketAddr)>,
    limit: Duration,
    verbose: bool,
) -> Result<Duration> {
    let end = tokio::time::Instant::now() + limit;
    let mut buf = [0u8; 2048];
    let mut started = false;
    let mut seq = 0u8;
    let mut start_sent = None::<tokio::time::Instant>;
    loop {
        let Ok(r) = tokio::time::timeout_at(end, sock.recv_from(&mut buf)).await else {
            bail!("the mission did not complete within {:.0}s", limit.as_secs_f64());
        };
        let (n, _) = r?;
        if let Some((ext, to)) = relay {
            let _ = ext.send_to(&buf[..n], to).await;
        }
        let mut texts = Vec::new();
        let mut have_state = false;
        let mut accepted = false;
        codec::decode_datagram(&buf[..n], None, |f| match f.msg {
            Ok(MavMessage::STATUSTEXT(s)) => texts.push((f.header.component_id, text_of(&s))),
            Ok(MavMessage::ODOMETRY(_) | MavMessage::ATTITUDE_QUATERNION(_) | MavMessage::LOCAL_POSITION_NED(_)) => {
                have_state = true
            }
            Ok(MavMessage::COMMAND_ACK(a)) if a.command == MavCmd::MAV_CMD_MISSION_START => {
                accepted = a.result == MavResult::MAV_RESULT_ACCEPTED;
            }
            _ => {}
        });
        for (comp, t) in &texts {
            if verbose {
                eprintln!("  [{}] {t}", if *comp == 1 { "vehicle" } else { "companion" });
            }
            let over = if *comp == 1 {
                t.starts_with("flight over") || t.starts_with("crash")
            } else {
                t.contains("mission complete") || t.contains("motors off")
            };
            if verbose && *comp == 191 && t.starts_with("abort") {
                eprintln!("demo: the companion aborted the mission");
            }
            if over && started {
                return Ok(start_sent.map_or(Duration::ZERO, |t| t.elapsed()));
            }
        }
        started |= accepted;
        let retry = start_sent.is_none_or(|t| t.elapsed() > Duration::from_secs(1));
        if have_state && !started && retry {
            let cmd = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                command: MavCmd::MAV_CMD_MISSION_START,
                target_system: 1,
                target_component: 191,
                ..Default::default()
            });
            let f = codec::encode(MavHeader { system_id: 255, component_id: 190, sequence: seq }, &cmd, None);
            seq = seq.wrapping_add(1);
            sock.send_to(f.as_slice(), companion).await?;
            start_sent = Some(tokio::time::Instant::now());
        }
    }
}

/// Relays what the companion still sends for `wait`.
async fn drain(sock: &UdpSocket, (ext, to): &(Arc<UdpSocket>, SocketAddr), wait: Duration) {
    let end = tokio::time::Instant::now() + wait;
    let mut buf = [0u8; 2048];
    while let Ok(Ok((n, _))) = tokio::time::timeout_at(end, sock.recv_from(&mut buf)).await {
        let _ = ext.send_to(&buf[..n], to).await;
    }
}

/// The vehicle's true trajectory in the `ccdrl fly` CSV layout.
fn truth_rows(mission: &Mission, sim: &SitlReport) -> Vec<LogRow> {
    sim.trajectory
        .iter()
        .map(|s| {
            let r = mission.reference.sample(s.t);
            LogRow {
                t: s.t,
                p: s.state.p.into(),
                v: s.state.v.into(),
                euler: euler_zyx(&s.state.q),
                w: s.state.w.into(),
                p_ref: r.p.into(),
                v_ref: r.v.into(),
                rotors: s.cmd.rotors,
                arms: s.arms,
                arm_sp: s.cmd.arm_setpoints,
                reward: s.reward,
                state_age: 0.0,
                clock_offset: f64::NAN,
            }
        })
        .collect()
}
