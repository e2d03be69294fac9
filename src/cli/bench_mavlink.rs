//! `ccdrl bench mavlink`: the companion service's state-in -> actuator-out latency on loopback,
//! and the lockstep mission's real-time factor over MAVLink.
//!
//! Latency: this process plays a lockstep vehicle on its own thread (blocking std socket, the
//! bundled physics between steps). Per control step it sends ACTUATOR_OUTPUT_STATUS,
//! LOCAL_POSITION_NED and ATTITUDE_QUATERNION, then ODOMETRY (which completes the state), then
//! the ground-station messages that fell due (the bundled SITL's set at PX4 rates), and times from
//! just before the ODOMETRY datagram is sent until the HIL_ACTUATOR_CONTROLS for that step is
//! received. The first sample of each run (it includes building the controller) is
//! left out. Real-time factor: the mission flown by the bundled SITL, the service and a ground
//! station (as `ccdrl demo`), sim seconds over wall seconds from MISSION_START to "mission
//! complete".
use std::net::{SocketAddr, UdpSocket as StdUdp};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use ccdrl_mav::codec;
use ccdrl_mav::link::PeerMode;
use ccdrl_mav::msgs::{MavMessage, MavModeFlag};
use ccdrl_mav::telemetry;
use ccdrl_sitl::controller::Measurement;
use ccdrl_sitl::mission::{ArmPlan, Mission};
use ccdrl_sitl::scenario::Scenario;
use ccdrl_sitl::stepper::Stepper;
use ccdrl_sitl::{command_wire, wire, VehicleParams};
use mavlink::MavHeader;

use super::demo::{fly_over_mavlink, MavFlight};
use crate::service::{run_service, ServicePlan};

/// What to fly.
pub struct Setup {
    /// Vehicle parameters.
    pub params: VehicleParams,
    /// The mission.
    pub mission: Mission,
    /// Its arm plan.
    pub plan: ArmPlan,
    /// Controller name.
    pub controller: String,
    /// Its options.
    pub opts: crate::catalog::ControllerOpts,
}

/// Runs both measurements and prints them.
///
/// # Errors
/// Sockets, the service, or a flight that does not complete.
pub fn run(s: &Setup, runs: usize) -> Result<()> {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    let mut lat = Vec::new();
    for _ in 0..runs.max(1) {
        lat.extend(rt.block_on(latency_run(s))?);
    }
    lat.sort_by(f64::total_cmp);
    let q = |f: f64| crate::stats::quantile(&lat, f);
    println!(
        "state-in -> actuator-out latency over {} steps ({} runs of {}, {}): p50 {:.0} us, p99 {:.0} us, max {:.0} us \
         (target p99 <= 1000 us: {})",
        lat.len(),
        runs.max(1),
        s.mission.name,
        s.controller,
        q(0.5),
        q(0.99),
        lat[lat.len() - 1],
        if q(0.99) <= 1000.0 { "met" } else { "NOT met" }
    );
    let flight = MavFlight {
        params: s.params,
        mission: s.mission.clone(),
        plan: s.plan.clone(),
        controller: s.controller.clone(),
        controller_opts: s.opts.clone(),
        scenario: Default::default(),
        realtime: false,
        logs: None,
        verbose: false,
    };
    let f = rt.block_on(fly_over_mavlink(&flight))?;
    let wall = f.wall.as_secs_f64();
    println!(
        "lockstep mission {} over MAVLink (SITL + service + ground station, {}): {:.1} sim s in {:.3} wall s, \
         real-time factor {:.0}, {} commands",
        s.mission.name,
        s.controller,
        f.sim.report.duration,
        wall,
        f.sim.report.duration / wall.max(1e-9),
        f.svc.control.commands
    );
    Ok(())
}

/// One mission against the service with this thread's fake lockstep vehicle; latencies in µs.
async fn latency_run(s: &Setup) -> Result<Vec<f64>> {
    let vsock = StdUdp::bind("127.0.0.1:0").context("binding the bench vehicle socket")?;
    let gcs_sink = StdUdp::bind("127.0.0.1:0").context("binding the bench ground-station socket")?;
    let v = tokio::net::UdpSocket::bind("127.0.0.1:0").await?;
    let g = tokio::net::UdpSocket::bind("127.0.0.1:0").await?;
    let svc_addr = v.local_addr()?;
    let mut plan =
        ServicePlan::new(s.params, s.mission.clone(), vsock.local_addr()?, PeerMode::Fixed(gcs_sink.local_addr()?));
    plan.flight.plan = s.plan.clone();
    plan.controller.kind = s.controller.clone();
    plan.controller.opts = s.opts.clone();
    plan.flight.autostart = true;
    let (stop, rx) = tokio::sync::oneshot::channel::<()>();
    let svc = tokio::spawn(run_service(plan, v, g, async {
        let _ = rx.await;
    }));
    let (p, m, arm_plan) = (s.params, s.mission.clone(), s.plan.clone());
    let lat = tokio::task::spawn_blocking(move || fake_vehicle(&vsock, svc_addr, &p, &m, &arm_plan)).await?;
    let _ = stop.send(());
    svc.await?.context("companion service")?;
    drop(gcs_sink);
    lat
}

fn fake_vehicle(sock: &StdUdp, svc: SocketAddr, p: &VehicleParams, m: &Mission, plan: &ArmPlan) -> Result<Vec<f64>> {
    sock.set_read_timeout(Some(Duration::from_secs(2)))?;
    let _ = plan;
    let mut st = Stepper::for_mission(m, p, &Scenario::default());
    let mut seq = 0u8;
    let mut send = |msg: &MavMessage| -> Result<()> {
        let f = codec::encode(MavHeader { system_id: 1, component_id: 1, sequence: seq }, msg, None);
        seq = seq.wrapping_add(1);
        sock.send_to(f.as_slice(), svc)?;
        Ok(())
    };
    let mut buf = [0u8; 2048];
    let mut out = Vec::with_capacity(m.steps(p) + 1);
    let mut gcs_set = ccdrl_mav::streams::StreamSet::new(&ccdrl_mav::streams::VEHICLE_GCS_SET);
    let (origin, mut due) = (ccdrl_mav::geo::Origin::new(m.home), Vec::new());
    for k in 0..=m.steps(p) {
        let v = &st.vehicle;
        let w = wire::encode_state(&Measurement {
            t: st.t(),
            state: v.state,
            arms: v.arms,
            rotors: v.rotors,
            ages: Default::default(),
        });
        send(&telemetry::actuator_status(&w))?;
        send(&telemetry::local_position(&w))?;
        send(&telemetry::attitude(&w))?;
        let t0 = Instant::now();
        send(&telemetry::odometry(&w))?;
        due.clear();
        gcs_set.due(w.time_usec, &mut due);
        for &(id, at) in &due {
            send(&ccdrl_mav::gcs_telemetry::by_id(id, &w, &origin, at, p.n_max))?;
        }
        let c = loop {
            let n = match sock.recv_from(&mut buf) {
                Ok((n, _)) => n,
                Err(e) => bail!("no HIL_ACTUATOR_CONTROLS for step {k} within 2 s: {e}"),
            };
            let mut got = None;
            codec::decode_datagram(&buf[..n], None, |f| {
                if let Ok(MavMessage::HIL_ACTUATOR_CONTROLS(c)) = f.msg {
                    if c.time_usec == w.time_usec {
                        got = Some(c);
                    }
                }
            });
            if let Some(c) = got {
                break c;
            }
        };
        if k > 0 {
            out.push(t0.elapsed().as_secs_f64() * 1e6);
        }
        if !c.mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED) {
            break; // mission complete: disarmed
        }
        let Some(cmd) = command_wire::decode_command(&c.controls[..8], p) else {
            bail!("the service sent an invalid actuator command at step {k}: {:?}", &c.controls[..8]);
        };
        if st.step(&cmd).end.is_over() {
            break;
        }
    }
    if out.is_empty() {
        bail!("no latency samples");
    }
    Ok(out)
}
