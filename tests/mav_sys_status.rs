//! The companion's SYS_STATUS reports measured figures (docs/mavlink.md): `drop_rate_comm` is
//! the share of received datagrams it rejected since the previous SYS_STATUS (c%),
//! `errors_comm` the running count of rejected datagrams, and `load` the share of its runtime's
//! worker time spent busy (‰): near 0 when idle, high when a task keeps a worker busy.
//! One test in its own binary, so that no other test shares the runtime it measures.
mod common;
use std::time::Duration;

use ccdrl::mav::link::PeerMode;
use ccdrl::mav::msgs::*;
use ccdrl::service::ServicePlan;
use ccdrl::sitl::VehicleParams;
use common::*;
use tokio::net::UdpSocket;

/// The companion's next SYS_STATUS: (load ‰, drop rate c%, errors_comm).
async fn next_sys_status(gcs: &mut Gcs) -> (u16, u16, u16) {
    gcs.until(Duration::from_secs(5), |g| match &g.msg {
        MavMessage::SYS_STATUS(s) if g.header.component_id == 191 => Some((s.load, s.drop_rate_comm, s.errors_comm)),
        _ => None,
    })
    .await
    .expect("SYS_STATUS at 1 Hz")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sys_status_measures_the_drop_rate_and_the_load() {
    let p = VehicleParams::paper();
    let vehicle = UdpSocket::bind("127.0.0.1:0").await.unwrap(); // silent: no vehicle traffic
    let mut gcs = Gcs::bind().await;
    let plan = ServicePlan::new(p, figure8(&p), vehicle.local_addr().unwrap(), PeerMode::Fixed(gcs.addr()));
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);

    // Idle: nothing received, nothing dropped, the workers mostly parked.
    next_sys_status(&mut gcs).await;
    let (load, drop, errors) = next_sys_status(&mut gcs).await;
    eprintln!("idle: load {load} permille, drop rate {drop} c%, errors {errors}");
    assert_eq!((drop, errors), (0, 0));
    assert!(load < 100, "idle load {load} permille");

    // Three malformed datagrams for every valid one (a HEARTBEAT), for 1.5 s: a window between two
    // SYS_STATUS holds nothing else, so its drop rate is 75%.
    let sender = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let hb = ccdrl::mav::messages::heartbeat(false, false, MavState::MAV_STATE_ACTIVE, 0);
    let good = gcs.encode(&hb);
    let bad = {
        let mut b = good.as_slice().to_vec();
        b[12] ^= 0x40; // payload bit flipped: the CRC fails
        b
    };
    let to = svc.gcs_addr;
    // The flood runs until the test has seen its whole window (not for a fixed wall time, which a
    // loaded machine's late SYS_STATUS could outlast).
    let (stop_flood, flooding) = tokio::sync::watch::channel(true);
    let sent_so_far = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let flood = tokio::spawn({
        let sent_so_far = sent_so_far.clone();
        async move {
            let mut sent_bad = 0u64;
            while *flooding.borrow() {
                for _ in 0..3 {
                    sender.send_to(&bad, to).await.unwrap();
                    sent_bad += 1;
                }
                sent_so_far.store(sent_bad, std::sync::atomic::Ordering::Relaxed);
                sender.send_to(good.as_slice(), to).await.unwrap();
                tokio::time::sleep(Duration::from_millis(2)).await;
            }
            sent_bad
        }
    });
    next_sys_status(&mut gcs).await; // its window began before the flood
    let (_, drop, errors) = next_sys_status(&mut gcs).await;
    let sent_then = sent_so_far.load(std::sync::atomic::Ordering::Relaxed);
    stop_flood.send(false).unwrap();
    eprintln!("flood: drop rate {drop} c%, errors {errors} of {sent_then} sent by then");
    assert!((7000..=8000).contains(&drop), "drop rate {drop} c% for 3 bad datagrams in 4");
    // A running count: at least the window's own (a loaded machine may flood slowly, so no
    // fixed number), at most what was sent; exactly what was sent once the flood is over (below).
    assert!(errors >= 3 && u64::from(errors) <= sent_then, "errors_comm {errors} of {sent_then} sent");
    let sent_bad = flood.await.unwrap();
    next_sys_status(&mut gcs).await; // its window ended the flood
    let (_, drop, errors) = next_sys_status(&mut gcs).await;
    eprintln!("after: drop rate {drop} c%, errors {errors} of {sent_bad} sent");
    assert_eq!(drop, 0, "nothing dropped since the previous SYS_STATUS");
    assert_eq!(errors as u64, sent_bad.min(u16::MAX as u64), "every bad datagram counted");

    // A task that keeps one of the two workers busy: about half the workers' time.
    // It spins until the test has seen its whole window.
    let spinning = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let spin = tokio::spawn({
        let spinning = spinning.clone();
        async move {
            while spinning.load(std::sync::atomic::Ordering::Relaxed) {
                let t = std::time::Instant::now();
                while t.elapsed() < Duration::from_millis(5) {
                    std::hint::spin_loop();
                }
                tokio::task::yield_now().await;
            }
        }
    });
    next_sys_status(&mut gcs).await; // its window began before the spin
    let (load, _, _) = next_sys_status(&mut gcs).await;
    spinning.store(false, std::sync::atomic::Ordering::Relaxed);
    spin.await.unwrap();
    eprintln!("busy: load {load} permille");
    // One of two workers spinning is about 500 permille (measured here: see the eprintln); 1000,
    // which the old bar allowed, would mean the idle worker counted as busy.
    assert!((400..=750).contains(&load), "load {load} permille with one of two workers spinning");
    let (load_after, _, _) = {
        next_sys_status(&mut gcs).await;
        next_sys_status(&mut gcs).await
    };
    assert!(load_after < 100, "load {load_after} permille after the spin");
    svc.stop().await;
}
