//! Signing, the rest of it (docs/mavlink.md "Signing"): on a signed ground-station link every
//! frame the service sends is signed with the key, through a whole mission (telemetry forwarded
//! from the vehicle, heartbeats, parameters, acks, STATUSTEXTs); and `ccdrl serve` refuses to
//! start, naming the key file, when the file is missing, unreadable, empty, a short passphrase
//! or a cut hex key. (A tampered payload under a valid-looking signature is refused by the
//! decoder: `tests/properties_wire.rs`.)
mod common;
use std::collections::BTreeSet;
use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use ccdrl::mav::codec::Signature;
use ccdrl::mav::link::PeerMode;
use ccdrl::mav::msgs::*;
use ccdrl::service::ServicePlan;
use ccdrl::sitl::VehicleParams;
use common::*;
use mavlink::Message;

const PASSPHRASE: &str = "correct horse battery staple";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_frame_the_service_sends_on_a_signed_link_is_signed_with_the_key() {
    let p = VehicleParams::paper();
    let mission = figure8(&p);
    let sitl = SitlTask::start(sitl_config(&p, &mission)).await;
    let mut gcs = Gcs::bind().await;
    let mut plan = ServicePlan::new(p, mission, sitl.addr, PeerMode::Fixed(gcs.addr()));
    let key = ccdrl::service::signing::key_from_text(PASSPHRASE).unwrap();
    plan.signing = Some((key, 1));
    plan.flight.autostart = true; // lockstep: the mission starts on the first state
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);
    gcs.signing = Some(ccdrl::service::signing::signing_data(key, 2));

    // Every frame received is recorded, from the first on: no helper that reads frames unchecked.
    let mut ids = BTreeSet::new();
    let mut unsigned = Vec::new();
    let mut frames = 0usize;
    let mut said = Vec::new();
    let mut record = |g: &Got| {
        frames += 1;
        if let MavMessage::STATUSTEXT(s) = &g.msg {
            said.push(String::from_utf8_lossy(&s.text.to_vec()).trim_end_matches('\0').to_string());
        }
        ids.insert(g.msg.message_id());
        if g.signature != Signature::Valid {
            unsigned.push((g.msg.message_id(), g.signature));
        }
    };
    gcs.send(&MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA { target_system: 1, target_component: 191 }))
        .await;
    gcs.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
        param1: 148.0,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    }))
    .await;
    let mut ack = None;
    let done = gcs
        .until(Duration::from_secs(60), |g| {
            record(g);
            match &g.msg {
                MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_REQUEST_MESSAGE => {
                    ack = Some(a.result);
                    None
                }
                MavMessage::STATUSTEXT(s) if String::from_utf8_lossy(&s.text.to_vec()).contains("mission complete") => {
                    Some(())
                }
                _ => None,
            }
        })
        .await;
    assert_eq!(ack, Some(MavResult::MAV_RESULT_ACCEPTED), "a signed REQUEST_MESSAGE is accepted: {said:?}");
    let _ = svc.stop().await;
    let _ = sitl.stop().await;
    assert!(done.is_some(), "the mission completed ({frames} frames seen)");
    assert!(unsigned.is_empty(), "frames not signed with the key: {unsigned:?}");
    // The sample is the whole traffic, not one message: heartbeats, parameters, the ack,
    // AUTOPILOT_VERSION, STATUSTEXTs and the forwarded vehicle telemetry (ATTITUDE 30,
    // GLOBAL_POSITION_INT 33).
    for id in [0u32, 22, 77, 148, 253, 30, 33] {
        assert!(ids.contains(&id), "no message {id} among {ids:?} ({frames} frames)");
    }
}

/// `ccdrl serve` with `[signing] key_file = key` exits with an error that names the key file
/// within 20 s; its stderr.
fn serve_with_key(dir: &Path, key: &Path) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cfg = format!(
        "mission = {:?}\nvehicle = {:?}\nautostart = false\n[controller]\nkind = \"pid\"\n\
         [sim]\naddress = \"127.0.0.1:9\"\nbind = \"127.0.0.1:0\"\n\
         [gcs]\naddress = \"127.0.0.1:9\"\nbind = \"127.0.0.1:0\"\nmode = \"client\"\n\
         [signing]\nkey_file = {:?}\nlink_id = 1\n",
        root.join("config/missions/figure8.toml"),
        root.join("config/vehicle.toml"),
        key,
    );
    let file = dir.join("service.toml");
    std::fs::write(&file, cfg).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_ccdrl"))
        .args(["serve", "--config"])
        .arg(&file)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starting ccdrl serve");
    let end = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > end {
            let _ = child.kill();
            panic!("ccdrl serve started with the key file {}", key.display());
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert!(!status.success(), "{err}");
    assert!(err.contains(&key.display().to_string()), "the error names the key file: {err}");
    err
}

#[test]
fn a_missing_unreadable_empty_short_or_cut_key_file_is_refused_at_start_naming_the_file() {
    let dir = temp_dir("signing-key-files");
    let write = |name: &str, text: &[u8]| {
        let f = dir.join(name);
        std::fs::write(&f, text).unwrap();
        f
    };
    let cases: Vec<(std::path::PathBuf, &str)> = vec![
        (dir.join("missing.key"), "No such file"),
        (write("empty.key", b"  \n"), "the file is empty"),
        (write("short.key", b"secret\n"), "a passphrase of 6 characters"),
        (write("cut.key", "ab".repeat(31).as_bytes()), "62 hex digits"),
        (write("binary.key", &[0xff, 0xfe, 0x00, 0x80, 0x81, 0x82, 0x83, 0x84, 0x85]), "UTF-8"),
        (
            {
                let d = dir.join("a-directory.key");
                std::fs::create_dir_all(&d).unwrap();
                d
            },
            "directory",
        ),
    ];
    for (key, why) in cases {
        let err = serve_with_key(&dir, &key);
        assert!(err.contains(why), "{}: expected {why:?} in {err}", key.display());
    }
    let _ = std::fs::remove_dir_all(dir);
}
