//! 10,000 random or truncated datagrams thrown at each port of a lockstep flight (the SITL's,
//! the service's vehicle port and its ground-station port) while the mission flies: nothing
//! panics, every rejected datagram is counted and logged, and the flight is exactly the
//! undisturbed one (the quantised in-process flight of the same mission). Flown with the PID and
//! with the deployed cc-DRL controller (`..::pid`, `..::ccdrl`), one after the other.
mod common;
use std::io::Write;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use ccdrl::flight::FlyOptions;
use ccdrl::mav::codec;
use ccdrl::mav::msgs::*;
use ccdrl::mav::{command_msg, telemetry};
use ccdrl::sitl::VehicleParams;
use common::*;
use mavlink::MavHeader;
use rand::{Rng, SeedableRng};

const N: usize = 10_000;

/// Captures everything the process logs (the links log rejected input through `tracing`).
#[derive(Clone, Default)]
struct Capture(Arc<Mutex<Vec<u8>>>);

impl Write for Capture {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// One bad datagram: random bytes without a frame start, a truncated valid frame, or a valid
/// frame with one bit flipped in its payload or checksum (so its CRC cannot match).
fn junk(rng: &mut rand_chacha::ChaCha8Rng, frame: &[u8]) -> Vec<u8> {
    match rng.gen_range(0..3) {
        0 => {
            let n = rng.gen_range(1..300);
            (0..n).map(|_| rng.gen::<u8>()).map(|b| if b == 0xFD || b == 0xFE { 0 } else { b }).collect()
        }
        1 => frame[..rng.gen_range(1..frame.len())].to_vec(),
        _ => {
            let mut f = frame.to_vec();
            let i = rng.gen_range(10..f.len());
            f[i] ^= 1 << rng.gen_range(0..8);
            f
        }
    }
}

/// Throws bad datagrams at `to` until the flight is over (`over`) and at least [`N`] are thrown:
/// the flood outlasts the flight by construction, whatever a loaded machine does to either.
async fn flood(to: SocketAddr, seed: u64, progress: Arc<AtomicUsize>, over: Arc<AtomicBool>) -> usize {
    let sock = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let w = ccdrl::sitl::wire::WireState {
        time_usec: 1_000_000,
        state_usec: 1_000_000,
        feedback_usec: 1_000_000,
        pos_ned: [1.0, 2.0, -3.0],
        q_ned: [1.0, 0.0, 0.0, 0.0],
        vel_frd: [0.0; 3],
        rates_frd: [0.0; 3],
        rotors: [500.0; 4],
        arms: [0.15; 4],
    };
    let h = MavHeader { system_id: 1, component_id: 1, sequence: 0 };
    let frames: Vec<Vec<u8>> = [
        telemetry::odometry(&w),
        command_msg::actuator_controls(1_000_000, &[0.5; 8], true, true),
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_MISSION_START,
            target_system: 1,
            target_component: 191,
            ..Default::default()
        }),
    ]
    .iter()
    .map(|m| codec::encode(h, m, None).as_slice().to_vec())
    .collect();
    let mut sent = 0;
    let mut k = 0;
    while k < N || !over.load(Ordering::Relaxed) {
        let d = junk(&mut rng, &frames[k % frames.len()]);
        if sock.send_to(&d, to).await.is_ok() {
            sent += 1;
        }
        progress.store(k + 1, Ordering::Relaxed);
        // Paced, so the receiver's socket buffer does not overflow (the kernel would drop
        // datagrams before they can be counted).
        if k % 16 == 15 {
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
        k += 1;
    }
    sent
}

/// The kernel's receive queue (bytes) and drop count of the UDP socket bound to 127.0.0.1:`port`
/// (`/proc/net/udp`): what a loaded machine's kernel dropped before the socket's owner could
/// read it, so the test accounts for every datagram thrown instead of allowing a margin.
fn udp_queue_and_drops(port: u16) -> Option<(u64, u64)> {
    let table = std::fs::read_to_string("/proc/net/udp").ok()?;
    let want = format!("0100007F:{port:04X}");
    table.lines().skip(1).find_map(|l| {
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.get(1) != Some(&want.as_str()) {
            return None;
        }
        let rx = u64::from_str_radix(f.get(4)?.split(':').nth(1)?, 16).ok()?;
        Some((rx, f.last()?.parse().ok()?))
    })
}

/// The process-wide log capture (one global subscriber per test binary).
fn log_capture() -> &'static Capture {
    static LOG: std::sync::OnceLock<Capture> = std::sync::OnceLock::new();
    LOG.get_or_init(|| {
        let log = Capture::default();
        let l = log.clone();
        let sub = tracing_subscriber::fmt().with_writer(move || l.clone()).with_ansi(false).finish();
        tracing::subscriber::set_global_default(sub).unwrap();
        log
    })
}

/// One flood at a time: they share the log capture (and the CPU).
static SERIAL: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

per_controller!(ten_thousand_bad_datagrams_at_each_port_are_counted_and_logged_and_the_flight_is_unchanged);

async fn ten_thousand_bad_datagrams_at_each_port_are_counted_and_logged_and_the_flight_is_unchanged(controller: &str) {
    let _one_at_a_time = SERIAL.lock().await;
    let log = log_capture();
    log.0.lock().unwrap().clear();

    let p = VehicleParams::paper();
    let mut m = figure8(&p);
    m.duration = 10.0;
    let (sitl, svc, mut gcs) = rig_with(&p, &m, controller).await;
    until_vehicle_time(&mut gcs, 0.0, Duration::from_secs(5)).await.expect("telemetry");
    gcs.quiet().await; // telemetry off: the flood keeps this ground station busy
    let progress: Vec<_> = (0..3).map(|_| Arc::new(AtomicUsize::new(0))).collect();
    let over = Arc::new(AtomicBool::new(false));
    let floods: Vec<_> = [sitl.addr, svc.vehicle_addr, svc.gcs_addr]
        .into_iter()
        .enumerate()
        .map(|(i, a)| tokio::spawn(flood(a, i as u64 + 1, progress[i].clone(), over.clone())))
        .collect();
    // Start once every flood is well under way, and check they still are at the end.
    while progress.iter().any(|p| p.load(Ordering::Relaxed) < N / 10) {
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    assert_eq!(gcs.command(MavCmd::MAV_CMD_MISSION_START, p7(0.0, 0.0)).await, Some(MavResult::MAV_RESULT_ACCEPTED));
    let done = gcs.statustext("mission complete", Duration::from_secs(60)).await;
    let at_end: Vec<_> = progress.iter().map(|p| p.load(Ordering::Relaxed)).collect();
    over.store(true, Ordering::Relaxed);
    let mut sent = Vec::new();
    for f in floods {
        sent.push(f.await.unwrap());
    }
    eprintln!("datagrams thrown per port when the mission completed: {at_end:?}");
    // Every datagram thrown was read or dropped by the kernel: wait for the queues to empty.
    let ports = [sitl.addr.port(), svc.vehicle_addr.port(), svc.gcs_addr.port()];
    let mut drops = [0u64; 3];
    for _ in 0..500 {
        let q: Vec<_> = ports.iter().map(|&p| udp_queue_and_drops(p).expect("the socket in /proc/net/udp")).collect();
        drops = std::array::from_fn(|i| q[i].1);
        if q.iter().all(|&(rx, _)| rx == 0) {
            break;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let svc = svc.stop().await;
    let sim = sitl.stop().await;
    assert!(
        done.is_some(),
        "the flight did not complete: {} steps, {:?}, {:?}",
        sim.steps,
        sim.events,
        svc.control.events
    );
    // The whole flight flew under the flood: each started before MISSION_START (above) and
    // stops only after "mission complete" (`over`).

    let counted = [sim.stats.bad_datagrams, svc.vehicle.bad_datagrams, svc.gcs.bad_datagrams];
    eprintln!(
        "sent {sent:?} bad datagrams; counted (sitl, service vehicle port, service gcs port) {counted:?}; \
         dropped by the kernel {drops:?}"
    );
    for (i, ((&s, &c), &d)) in sent.iter().zip(&counted).zip(&drops).enumerate() {
        assert!(s >= N, "port {i}: {s} sent, fewer than {N}");
        // Every datagram that reached the socket is counted as bad (none of them is valid); the
        // ones a loaded machine's kernel dropped before they arrived are in its drop count (which
        // may also hold a dropped valid datagram: the lockstep vehicle then sends its state again).
        // Broken by not counting bad datagrams under 20 bytes (`if !rej.is_clean() && n >= 20` in
        // mav/src/link.rs): "port 0: counted 8916 + dropped 0 of 10000" (2026-12-22).
        assert!(c as usize <= s && c as usize + d as usize >= s, "port {i}: counted {c} + dropped {d} of {s}");
    }
    let text = String::from_utf8_lossy(&log.0.lock().unwrap()).into_owned();
    for link in ["sitl", "vehicle", "gcs"] {
        assert!(
            text.lines()
                .any(|l| l.contains("rejected malformed MAVLink input") && l.contains(&format!("link=\"{link}\""))),
            "no log line for link {link}"
        );
    }

    let started = format!("started: {controller},");
    assert!(svc.control.events.iter().any(|e| e.contains(&started)), "{:?}", svc.control.events);
    let q = fly_in_process(&p, &m, controller, &FlyOptions { quantise: true, ..Default::default() });
    assert_eq!(sim.trajectory.len(), m.steps(&p));
    assert_eq!(sim.report, q.report, "the flooded flight is the undisturbed one");
    for i in 0..3 {
        assert_eq!(sim.final_state.p[i].to_bits(), q.final_state.p[i].to_bits());
    }
}
