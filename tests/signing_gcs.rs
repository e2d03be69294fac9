//! MAVLink 2 signing on the service's ground-station link (docs/mavlink.md "Signing"), with the
//! key loaded from a `[signing] key_file` the way `ccdrl serve` loads it: a frame signed with
//! the right key is accepted, one signed with a wrong key or unsigned is refused (and not acted
//! on), a replayed frame or an older timestamp of the same stream is refused, and in server mode
//! an unsigned sender cannot take the replies away from a signed ground station. Every answer
//! the ground station checks is verified against its own copy of the key.
mod common;
use std::path::Path;
use std::time::Duration;

use ccdrl::mav::codec::Signature;
use ccdrl::mav::link::PeerMode;
use ccdrl::mav::msgs::*;
use ccdrl::service::{ServiceConfig, ServicePlan};
use common::*;
use tokio::net::UdpSocket;

const S: Duration = Duration::from_secs(1);
const PASSPHRASE: &str = "correct horse battery staple";

/// A service plan from a config file with `[signing] key_file` (a passphrase file next to it),
/// its vehicle link pointed at `vehicle` (a socket that never answers: these commands need no
/// vehicle state).
fn plan_with_key_file(dir: &Path, vehicle: std::net::SocketAddr, gcs: PeerMode) -> ServicePlan {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::write(dir.join("gcs.key"), format!("{PASSPHRASE}\n")).unwrap();
    let cfg = format!(
        "mission = {:?}\nvehicle = {:?}\n[sim]\naddress = \"{vehicle}\"\n\
         [signing]\nkey_file = \"gcs.key\"\nlink_id = 1\n",
        root.join("config/missions/figure8.toml"),
        root.join("config/vehicle.toml"),
    );
    let file = dir.join("service.toml");
    std::fs::write(&file, cfg).unwrap();
    let c = ServiceConfig::load(&file).unwrap();
    let mut plan = ServicePlan::from_config(&c, &file).unwrap();
    plan.gcs_peer = gcs;
    (plan.tlog, plan.csv) = (None, None);
    assert!(plan.signing.is_some(), "the key file switched signing on");
    plan
}

/// The key a ground station derives from the passphrase (MAVProxy's `signing setup`).
fn key() -> [u8; 32] {
    ccdrl::service::signing::key_from_text(PASSPHRASE).unwrap()
}

fn request_version() -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: 148.0,
        command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    })
}

/// The next COMMAND_ACK for REQUEST_MESSAGE within `t`, with its signature status.
async fn ack(gcs: &mut Gcs, t: Duration) -> Option<(MavResult, Signature)> {
    gcs.until(t, |g| match &g.msg {
        MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_REQUEST_MESSAGE => Some((a.result, g.signature)),
        _ => None,
    })
    .await
}

fn fs_crash_dist_id() -> [u8; 16] {
    let mut id = [0u8; 16];
    id[..13].copy_from_slice(b"FS_CRASH_DIST");
    id
}

fn set_crash_dist(v: f32) -> MavMessage {
    MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: v,
        target_system: 1,
        target_component: 191,
        param_id: fs_crash_dist_id().into(),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    })
}

/// FS_CRASH_DIST as the companion reports it (PARAM_REQUEST_READ), with the reply's signature.
async fn read_crash_dist(gcs: &mut Gcs) -> Option<(f32, Signature)> {
    gcs.send(&MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: 1,
        target_component: 191,
        param_id: fs_crash_dist_id().into(),
    }))
    .await;
    gcs.until(3 * S, |g| match &g.msg {
        MavMessage::PARAM_VALUE(v) if v.param_id[..13] == fs_crash_dist_id()[..13] => {
            Some((v.param_value, g.signature))
        }
        _ => None,
    })
    .await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_right_key_is_accepted_and_a_wrong_key_or_no_signature_is_refused_and_not_acted_on() {
    let dir = temp_dir("signing-keys");
    let vehicle = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let mut gcs = Gcs::bind().await;
    let plan = plan_with_key_file(&dir, vehicle.local_addr().unwrap(), PeerMode::Fixed(gcs.addr()));
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);

    // Unsigned: refused with DENIED and a reason; the parameter is not changed.
    assert_eq!(gcs.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, p7(148.0, 0.0)).await, Some(MavResult::MAV_RESULT_DENIED));
    gcs.statustext("signing required", 3 * S).await.expect("the refusal is explained");
    gcs.send(&set_crash_dist(0.07)).await;

    // A wrong key (another passphrase): dropped unanswered, the parameter not changed.
    gcs.signing =
        Some(ccdrl::service::signing::signing_data(ccdrl::service::signing::key_from_text("Tr0ub4dor&3").unwrap(), 2));
    gcs.send(&request_version()).await;
    assert_eq!(ack(&mut gcs, S).await, None, "a command signed with a wrong key is not answered");
    gcs.send(&set_crash_dist(0.06)).await;
    assert_eq!(read_crash_dist(&mut gcs).await, None, "a wrongly signed PARAM_REQUEST_READ is not answered");

    // The right key: answered, the answer signed with the same key.
    gcs.signing = Some(ccdrl::service::signing::signing_data(key(), 2));
    gcs.send(&request_version()).await;
    assert_eq!(ack(&mut gcs, 3 * S).await, Some((MavResult::MAV_RESULT_ACCEPTED, Signature::Valid)));
    let (v, sig) = read_crash_dist(&mut gcs).await.expect("a signed PARAM_REQUEST_READ is answered");
    assert_eq!((v, sig), (5.0, Signature::Valid), "neither refused PARAM_SET changed FS_CRASH_DIST");
    gcs.send(&set_crash_dist(0.08)).await;
    let (v, _) = read_crash_dist(&mut gcs).await.unwrap();
    assert_eq!(v, 0.08, "a signed PARAM_SET is applied");

    let svc = svc.stop().await;
    // Refused: the unsigned command and PARAM_SET (2), the wrongly signed command, PARAM_SET
    // and PARAM_REQUEST_READ (3).
    assert_eq!(svc.gcs.refused_unsigned, 5, "{:?}", svc.gcs);
    assert_eq!(svc.ops.param_changes, vec![("FS_CRASH_DIST".to_string(), 0.08)]);
    assert_eq!(svc.ops.acks, vec![(512, 0)], "only the signed command reached the companion");
    let _ = std::fs::remove_dir_all(dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_replayed_frame_or_an_older_timestamp_of_the_same_stream_is_refused() {
    let dir = temp_dir("signing-replay");
    let vehicle = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let mut gcs = Gcs::bind().await;
    let plan = plan_with_key_file(&dir, vehicle.local_addr().unwrap(), PeerMode::Fixed(gcs.addr()));
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);
    gcs.signing = Some(ccdrl::service::signing::signing_data(key(), 2));

    // Three frames signed in this order, so with increasing timestamps.
    let older = gcs.encode(&request_version());
    let newer = gcs.encode(&request_version());
    let accepted = Some((MavResult::MAV_RESULT_ACCEPTED, Signature::Valid));

    gcs.send_raw(newer.as_slice()).await;
    assert_eq!(ack(&mut gcs, 3 * S).await, accepted, "a fresh signed command");
    gcs.send_raw(newer.as_slice()).await;
    assert_eq!(ack(&mut gcs, S).await, None, "the same frame replayed");
    gcs.send_raw(older.as_slice()).await;
    assert_eq!(ack(&mut gcs, S).await, None, "a frame older than the last accepted one of its stream");

    // The same key on another link id is another stream: its first frame may be older.
    let mut other = ccdrl::service::signing::signing_data(key(), 7);
    std::mem::swap(gcs.signing.as_mut().unwrap(), &mut other);
    let other_stream = gcs.encode(&request_version());
    std::mem::swap(gcs.signing.as_mut().unwrap(), &mut other);
    let newest = gcs.encode(&request_version());
    gcs.send_raw(newest.as_slice()).await;
    assert_eq!(ack(&mut gcs, 3 * S).await, accepted, "a newer frame of the first stream");
    gcs.send_raw(other_stream.as_slice()).await;
    assert_eq!(ack(&mut gcs, 3 * S).await, accepted, "another stream's first frame");
    gcs.send_raw(other_stream.as_slice()).await;
    assert_eq!(ack(&mut gcs, S).await, None, "and that one replayed");

    let svc = svc.stop().await;
    assert_eq!(svc.gcs.refused_unsigned, 3, "{:?}", svc.gcs);
    assert_eq!(svc.ops.acks, vec![(512, 0); 3]);
    let _ = std::fs::remove_dir_all(dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn in_server_mode_an_unsigned_sender_cannot_take_the_replies_from_a_signed_ground_station() {
    let dir = temp_dir("signing-server");
    let vehicle = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let plan = plan_with_key_file(&dir, vehicle.local_addr().unwrap(), PeerMode::Learn);
    let svc = ServiceTask::start(plan).await;
    let mut intruder = Gcs::bind().await;
    intruder.peer = Some(svc.gcs_addr);
    let mut gcs = Gcs::bind().await;
    gcs.peer = Some(svc.gcs_addr);
    gcs.signing = Some(ccdrl::service::signing::signing_data(key(), 2));

    // While nobody is connected, an unsigned sender is told that signing is required.
    let r = intruder.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, p7(148.0, 0.0)).await;
    assert_eq!(r, Some(MavResult::MAV_RESULT_DENIED));
    // A signed ground station takes the link over.
    gcs.send(&request_version()).await;
    assert_eq!(ack(&mut gcs, 3 * S).await, Some((MavResult::MAV_RESULT_ACCEPTED, Signature::Valid)));
    // What the unsigned sender was sent before the takeover (its refusal's STATUSTEXT, a
    // companion HEARTBEAT) is read away first.
    while intruder.until(Duration::from_millis(300), |_| Some(())).await.is_some() {}
    // The unsigned sender again: the replies stay with the signed ground station.
    intruder.send(&request_version()).await;
    let stolen = intruder.until(S, |g| Some(g.msg.clone())).await;
    assert!(stolen.is_none(), "the unsigned sender got {stolen:?}");
    gcs.send(&request_version()).await;
    assert_eq!(ack(&mut gcs, 3 * S).await, Some((MavResult::MAV_RESULT_ACCEPTED, Signature::Valid)));

    let svc = svc.stop().await;
    assert_eq!(svc.gcs.refused_unsigned, 2, "{:?}", svc.gcs);
    assert_eq!(svc.ops.acks, vec![(512, 0); 2]);
    let _ = std::fs::remove_dir_all(dir);
}
