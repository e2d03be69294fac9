//! The shared command rules, as sentences. Each test was seen to fail with the rules broken
//! (`cargo test --release --workspace --lib`), by: swapping DENIED and UNSUPPORTED in
//! `unoffered` (REQUEST_MESSAGE, SET_MESSAGE_INTERVAL, GET_MESSAGE_INTERVAL); reading the command
//! at bytes 30-31 (both byte tests); GET_MESSAGE_INTERVAL offered all of `SETTABLE` (the offers);
//! a dialect-less command DENIED; `Own` replaced by UNSUPPORTED; accepting any param1 for
//! REQUEST_AUTOPILOT_CAPABILITIES; MESSAGE_INTERVAL's id as 245; no system broadcast in `is_for`.
use mavlink::dialects::common::*;
use mavlink::{MavHeader, Message};

use super::*;
use crate::codec;
use crate::streams::{id, Rate, VEHICLE_GCS_SET};
use crate::vehicle_gcs::VEHICLE_OFFERS;

const COMPANION_LIKE: Offers<'static> =
    Offers { messages: &[0, 1, 148, 244], rates: &[1, 31, 32, 331, 375], intervals: None };

fn long(cmd: MavCmd, p1: f32, p2: f32) -> Command {
    Command {
        carrier: Carrier::Long,
        id: cmd as u16,
        cmd: Some(cmd),
        p: [p1, p2, 0., 0., 0., 0., 0.],
        target: (1, 1),
        from: (255, 190),
    }
}

const GCS: MavHeader = MavHeader { system_id: 255, component_id: 190, sequence: 0 };

/// A frame as a link hands it over.
fn frame(msg: &MavMessage) -> RxFrame {
    let raw = codec::encode(GCS, msg, None);
    RxFrame { header: GCS, msg_id: msg.message_id(), msg: Ok(msg.clone()), raw, signature: codec::Signature::Unsigned }
}

#[test]
fn a_command_the_dialect_does_not_know_is_unsupported() {
    let c = Command { cmd: None, id: 31_999, ..long(MavCmd::MAV_CMD_NAV_LAND, 0., 0.) };
    assert_eq!(decide(&c, &VEHICLE_OFFERS), Decision::Ack(MavResult::MAV_RESULT_UNSUPPORTED));
}

#[test]
fn commands_that_are_not_shared_are_left_to_the_component() {
    let c = long(MavCmd::MAV_CMD_NAV_LAND, 0., 0.);
    assert_eq!(decide(&c, &VEHICLE_OFFERS), Decision::Own(MavCmd::MAV_CMD_NAV_LAND));
}

#[test]
fn request_message_sends_what_is_offered_and_refuses_the_rest() {
    let req = |m: f32| decide(&long(MavCmd::MAV_CMD_REQUEST_MESSAGE, m, 0.), &COMPANION_LIKE);
    assert_eq!(req(148.0), Decision::Send(148));
    assert_eq!(req(0.0), Decision::Send(0));
    assert_eq!(req(30.0), Decision::Ack(MavResult::MAV_RESULT_UNSUPPORTED), "known, not offered");
    assert_eq!(req(9_999.0), Decision::Ack(MavResult::MAV_RESULT_DENIED), "no such message");
    assert_eq!(req(1.5), Decision::Ack(MavResult::MAV_RESULT_DENIED));
    let iv = decide(&long(MavCmd::MAV_CMD_REQUEST_MESSAGE, 244.0, 331.0), &COMPANION_LIKE);
    assert_eq!(iv, Decision::Interval(331));
}

#[test]
#[allow(deprecated)]
fn autopilot_capabilities_is_autopilot_version_when_param1_is_1() {
    let caps = |p1| decide(&long(MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, p1, 0.), &VEHICLE_OFFERS);
    assert_eq!(caps(1.0), Decision::Send(148));
    assert_eq!(caps(0.0), Decision::Ack(MavResult::MAV_RESULT_DENIED));
}

#[test]
fn set_message_interval_off_default_and_an_interval() {
    let set = |m: f32, us: f32| decide(&long(MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL, m, us), &COMPANION_LIKE);
    assert_eq!(set(331.0, -1.0), Decision::SetRate(331, Rate::Off));
    assert_eq!(set(32.0, 0.0), Decision::SetRate(32, Rate::Default));
    assert_eq!(set(1.0, 5e5), Decision::SetRate(1, Rate::Every(500_000)));
    assert_eq!(set(30.0, 5e5), Decision::Ack(MavResult::MAV_RESULT_UNSUPPORTED));
    assert_eq!(set(331.0, -5.0), Decision::Ack(MavResult::MAV_RESULT_DENIED));
    assert_eq!(set(331.0, f32::NAN), Decision::Ack(MavResult::MAV_RESULT_DENIED));
}

#[test]
#[allow(deprecated)]
fn get_message_interval_is_limited_to_the_offered_ids() {
    let get = |m: f32| decide(&long(MavCmd::MAV_CMD_GET_MESSAGE_INTERVAL, m, 0.), &VEHICLE_OFFERS);
    assert_eq!(get(30.0), Decision::Interval(30));
    assert_eq!(get(331.0), Decision::Ack(MavResult::MAV_RESULT_UNSUPPORTED));
    assert_eq!(get(-1.0), Decision::Ack(MavResult::MAV_RESULT_DENIED));
}

#[test]
fn the_vehicles_offers_are_its_stream_set_and_the_forwarded_set() {
    let mut want: Vec<u32> = VEHICLE_GCS_SET.iter().chain(FORWARDED_STATE_SET.iter()).map(|s| s.0).collect();
    let mut have = VEHICLE_OFFERS.rates.to_vec();
    want.sort_unstable();
    have.sort_unstable();
    assert_eq!(have, want);
    let mut set: Vec<u32> = VEHICLE_GCS_SET.iter().map(|s| s.0).collect();
    let mut iv = VEHICLE_OFFERS.intervals.unwrap_or(&[]).to_vec();
    set.sort_unstable();
    iv.sort_unstable();
    assert_eq!(iv, set);
}

#[test]
fn the_message_ids_are_the_dialects() {
    let ids = [
        (id::HEARTBEAT, MavMessage::HEARTBEAT(Default::default())),
        (id::SYS_STATUS, MavMessage::SYS_STATUS(Default::default())),
        (id::AUTOPILOT_VERSION, MavMessage::AUTOPILOT_VERSION(Default::default())),
        (id::MESSAGE_INTERVAL, MavMessage::MESSAGE_INTERVAL(Default::default())),
        (id::HOME_POSITION, MavMessage::HOME_POSITION(Default::default())),
        (id::ODOMETRY, MavMessage::ODOMETRY(Default::default())),
        (COMMAND_LONG_ID, MavMessage::COMMAND_LONG(Default::default())),
        (COMMAND_INT_ID, MavMessage::COMMAND_INT(Default::default())),
        (COMMAND_ACK_ID, MavMessage::COMMAND_ACK(Default::default())),
    ];
    for (i, m) in ids {
        assert_eq!(i, m.message_id(), "{m:?}");
    }
}

#[test]
fn a_command_reads_the_same_from_the_decoded_message_and_from_its_bytes() {
    let int = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        param1: 1.5,
        param4: -2.0,
        x: 473_977_420,
        y: -85_000,
        z: 12.5,
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    });
    let long = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: 244.0,
        param2: 331.0,
        param7: 3.0,
        command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    for m in [int, long] {
        let f = frame(&m);
        let decoded = Command::of_frame(&f).expect("a command");
        let raw = Command::of_bytes(f.msg_id, f.payload(), decoded.from).expect("a command");
        assert_eq!(raw, Command { cmd: None, ..decoded }, "{m:?}");
        assert_eq!(frame_target(&f), Some(decoded.target));
    }
}

#[test]
fn a_command_is_for_a_component_by_its_ids_or_a_broadcast() {
    let mut c = long(MavCmd::MAV_CMD_NAV_LAND, 0., 0.);
    for (t, mine) in [((1, 191), true), ((0, 0), true), ((1, 0), true), ((1, 1), false), ((2, 191), false)] {
        c.target = t;
        assert_eq!(c.is_for((1, 191)), mine, "{t:?}");
    }
}

#[test]
fn a_command_id_the_dialect_lacks_is_read_from_the_bytes() {
    let mut p = [0u8; 33];
    p[0..4].copy_from_slice(&2.5f32.to_le_bytes());
    p[28..30].copy_from_slice(&31_999u16.to_le_bytes());
    p[30..32].copy_from_slice(&[1, 191]);
    let raw = codec::encode_payload(GCS, COMMAND_LONG_ID, MavMessage::extra_crc(COMMAND_LONG_ID), &p, None);
    let f = RxFrame {
        header: GCS,
        msg_id: COMMAND_LONG_ID,
        msg: Err("unknown".into()),
        raw,
        signature: codec::Signature::Unsigned,
    };
    let c = Command::of_frame(&f).expect("a command");
    assert_eq!((c.id, c.cmd, c.p[0], c.target, c.from), (31_999, None, 2.5, (1, 191), (255, 190)));
}
