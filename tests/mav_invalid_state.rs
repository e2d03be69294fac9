//! Invalid vehicle state (issue 5, "NaN state"): the test plays the vehicle and sends the
//! service states with NaN, infinite or degenerate values in the middle of a lockstep mission.
//! The service stops commanding and says so, never sends a NaN or out-of-range actuator value,
//! and resumes when the state is valid again. Flown with the PID and with the deployed cc-DRL
//! controller (`..::pid`, `..::ccdrl`).
mod common;
use std::net::SocketAddr;
use std::time::Duration;

use ccdrl::mav::codec;
use ccdrl::mav::link::PeerMode;
use ccdrl::mav::msgs::*;
use ccdrl::mav::telemetry;
use ccdrl::service::ServicePlan;
use ccdrl::sitl::command_wire::{self, controls_in_range};
use ccdrl::sitl::controller::Measurement;
use ccdrl::sitl::scenario::Scenario;
use ccdrl::sitl::stepper::Stepper;
use ccdrl::sitl::wire::{self, WireState};
use ccdrl::sitl::VehicleParams;
use common::*;
use mavlink::MavHeader;
use tokio::net::UdpSocket;

struct FakeVehicle {
    sock: UdpSocket,
    to: SocketAddr,
    seq: u8,
}

impl FakeVehicle {
    async fn send_state(&mut self, w: &WireState) {
        for m in [telemetry::actuator_status(w), telemetry::odometry(w)] {
            let f = codec::encode(MavHeader { system_id: 1, component_id: 1, sequence: self.seq }, &m, None);
            self.seq = self.seq.wrapping_add(1);
            self.sock.send_to(f.as_slice(), self.to).await.unwrap();
        }
    }

    /// Every HIL_ACTUATOR_CONTROLS within `timeout` (checked: finite and in range), until one
    /// for `t_us` arrives.
    async fn controls_for(&self, t_us: u64, timeout: Duration) -> Option<[f32; 8]> {
        let end = tokio::time::Instant::now() + timeout;
        let mut buf = [0u8; 2048];
        loop {
            let (n, _) = tokio::time::timeout_at(end, self.sock.recv_from(&mut buf)).await.ok()?.unwrap();
            let mut got = None;
            codec::decode_datagram(&buf[..n], None, |f| {
                if let Ok(MavMessage::HIL_ACTUATOR_CONTROLS(c)) = f.msg {
                    let mut x = [0f32; 8];
                    x.copy_from_slice(&c.controls[..8]);
                    assert!(controls_in_range(&x), "the service sent {x:?}");
                    if c.time_usec == t_us {
                        got = Some(x);
                    }
                }
            });
            if got.is_some() {
                return got;
            }
        }
    }
}

per_controller!(nan_or_degenerate_state_stops_the_commands_with_a_statustext_and_valid_state_resumes_them);

async fn nan_or_degenerate_state_stops_the_commands_with_a_statustext_and_valid_state_resumes_them(controller: &str) {
    let p = VehicleParams::paper();
    let m = figure8(&p);
    let sock = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let mut gcs = Gcs::bind().await;
    let mut plan = ServicePlan::new(p, m.clone(), sock.local_addr().unwrap(), PeerMode::Fixed(gcs.addr()));
    plan.controller.kind = controller.into();
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);
    let mut veh = FakeVehicle { sock, to: svc.vehicle_addr, seq: 0 };

    let mut v = Stepper::for_mission(&m, &p, &Scenario::default());
    let state = |st: &Stepper, k: usize| {
        let v = &st.vehicle;
        wire::encode_state(&Measurement {
            t: k as f64 * p.control_dt,
            state: v.state,
            arms: v.arms,
            rotors: v.rotors,
            ages: Default::default(),
        })
    };
    veh.send_state(&state(&v, 0)).await;
    tokio::time::sleep(Duration::from_millis(100)).await;
    assert_eq!(gcs.command(MavCmd::MAV_CMD_MISSION_START, p7(0.0, 0.0)).await, Some(MavResult::MAV_RESULT_ACCEPTED));
    let mut k = 0;
    let fly_one = |st: &mut Stepper, c: [f32; 8]| {
        st.step(&command_wire::decode_command(&c, &p).unwrap());
    };
    let c = veh.controls_for(state(&v, 0).time_usec, Duration::from_secs(3)).await.expect("first command");
    fly_one(&mut v, c);

    type Spoil = fn(&mut WireState);
    let spoilers: [(&str, Spoil); 5] = [
        ("NaN position", |w| w.pos_ned[2] = f32::NAN),
        ("infinite velocity", |w| w.vel_frd[0] = f32::INFINITY),
        ("zero quaternion", |w| w.q_ned = [0.0; 4]),
        ("NaN rates", |w| w.rates_frd[1] = f32::NAN),
        ("NaN arm length", |w| w.arms[3] = f32::NAN),
    ];
    for (what, spoil) in spoilers {
        k += 1;
        // Two valid steps, then the bad state of the same step, then the valid one again.
        for _ in 0..2 {
            let w = state(&v, k);
            veh.send_state(&w).await;
            let c = veh.controls_for(w.time_usec, Duration::from_secs(3)).await.expect("commands while valid");
            fly_one(&mut v, c);
            k += 1;
        }
        let good = state(&v, k);
        let mut bad = good;
        spoil(&mut bad);
        veh.send_state(&bad).await;
        let text = gcs.statustext("invalid state", Duration::from_secs(3)).await;
        assert!(text.is_some_and(|t| t.contains("not commanding")), "{what}: no statement");
        assert_eq!(
            veh.controls_for(bad.time_usec, Duration::from_millis(300)).await,
            None,
            "{what}: commanded on an invalid state"
        );
        veh.send_state(&good).await;
        gcs.statustext("valid again", Duration::from_secs(3)).await.unwrap_or_else(|| panic!("{what}: no recovery"));
        let c = veh.controls_for(good.time_usec, Duration::from_secs(3)).await.expect("commands resume");
        fly_one(&mut v, c);
    }
    let r = svc.stop().await;
    assert_eq!(r.control.invalid_states, spoilers.len() as u64);
    let started = format!("started: {controller},");
    assert!(r.control.events.iter().any(|e| e.contains(&started)), "{:?}", r.control.events);
    // An invalid state never reaches the controller, so it never produces a faulty output to
    // withhold. (The counter is live: tests/faults_controller.rs sees it count a NaN output.)
    assert_eq!(r.control.withheld, 0, "{controller}: a faulty output was withheld: {:?}", r.control.events);
    assert!(
        !r.control.events.iter().any(|e| e.contains("withheld") || e.contains("recovery")),
        "{:?}",
        r.control.events
    );
    // Every valid state was answered: the first, two per spoiler before it and one after it.
    assert_eq!(r.control.commands, 1 + 3 * spoilers.len() as u64, "{controller}");
}
