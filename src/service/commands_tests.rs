//! The companion's ops machine, as sentences. Each test was seen to fail with the machine
//! broken (`cargo test --release --workspace --lib`), by:
//! - set in range: reporting `v + 1` in `ParamChanged`; out of range: dropping the refusal's
//!   `PARAM_VALUE`; TEL_SYS_HZ: a Default period of `2 / hz`;
//! - unknown command: answering the companion's unknown `Own` commands DENIED;
//! - SET_MESSAGE_INTERVAL: no `SysPeriod` for SYS_STATUS; MESSAGE_INTERVAL: 0 for an Off rate;
//! - AUTOPILOT_VERSION: uid 0; HEARTBEAT: built with MAV_STATE_ACTIVE (the old reply);
//! - modes: NAV_LAND as Hold; the refused mode: ACCEPTED; the deferral: never deferring;
//! - the rate set on the vehicle: letting SYS_STATUS (1) through as if forwarded.
use ccdrl_mav::codec::{self, Signature};
use mavlink::dialects::common::*;
use mavlink::{MavHeader, Message};

use super::*;

const GCS: MavHeader = MavHeader { system_id: 255, component_id: 190, sequence: 0 };

fn frame(msg: MavMessage) -> RxFrame {
    let raw = codec::encode(GCS, &msg, None);
    RxFrame { header: GCS, msg_id: msg.message_id(), msg: Ok(msg), raw, signature: Signature::Unsigned }
}

fn command(command: MavCmd, p1: f32, p2: f32) -> RxFrame {
    frame(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p1,
        param2: p2,
        command,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    }))
}

fn idle() -> ControlStatus {
    ControlStatus { mode: FlightMode::Idle, fault: false, t: 0.0, commands: 0 }
}

/// The machine's answer to `f` from the ground station, idle, no fence download.
fn answer(params: &mut ParamTable<Param>, intervals: &Intervals, f: &RxFrame) -> Vec<OpsOut> {
    let cx = Ctx { status: idle(), intervals, fence_busy: false, from_vehicle: false };
    on_frame(params, &cx, f)
}

fn ack(cmd: MavCmd, result: MavResult) -> OpsOut {
    OpsOut::Ack { cmd: cmd as u16, result, to_vehicle: false }
}

fn param_set(id: &str, value: f32) -> RxFrame {
    let mut param_id = [0u8; 16];
    param_id[..id.len()].copy_from_slice(id.as_bytes());
    frame(MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: value,
        target_system: 1,
        target_component: 191,
        param_id: param_id.into(),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    }))
}

fn value_of(out: &OpsOut) -> Option<f32> {
    match out {
        OpsOut::Gcs(MavMessage::PARAM_VALUE(v)) => Some(v.param_value),
        _ => None,
    }
}

#[test]
fn a_parameter_set_in_range_changes_it_and_answers_with_the_new_value() {
    let (mut t, iv) = (ParamTable::<Param>::new(), Intervals::new());
    let out = answer(&mut t, &iv, &param_set("FS_MAX_TILT", 40.0));
    assert_eq!(out[0], OpsOut::ParamChanged(Param::MaxTilt, 40.0));
    assert_eq!(value_of(&out[1]), Some(40.0));
    assert_eq!(t.get(Param::MaxTilt), 40.0);
    let read = frame(MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: 1,
        target_component: 191,
        param_id: (*b"FS_MAX_TILT\0\0\0\0\0").into(),
    }));
    let out = answer(&mut t, &iv, &read);
    assert_eq!(out.iter().filter_map(value_of).collect::<Vec<_>>(), [40.0]);
}

#[test]
fn a_parameter_set_out_of_range_is_refused_with_the_old_value_and_a_warning() {
    let (mut t, iv) = (ParamTable::<Param>::new(), Intervals::new());
    let before = t.get(Param::MaxTilt);
    let out = answer(&mut t, &iv, &param_set("FS_MAX_TILT", 1e6));
    assert_eq!(value_of(&out[0]), Some(before));
    assert!(matches!(&out[1], OpsOut::Warn(w) if w.contains("FS_MAX_TILT")), "{out:?}");
    assert_eq!(t.get(Param::MaxTilt), before);
}

#[test]
fn the_sys_rate_parameter_sets_the_sys_status_period() {
    let (mut t, iv) = (ParamTable::<Param>::new(), Intervals::new());
    let out = answer(&mut t, &iv, &param_set("TEL_SYS_HZ", 4.0));
    assert!(out.contains(&OpsOut::SysPeriod(Some(Duration::from_millis(250)))), "{out:?}");
}

#[test]
fn an_unknown_command_is_unsupported() {
    let (mut t, iv) = (ParamTable::<Param>::new(), Intervals::new());
    let out = answer(&mut t, &iv, &command(MavCmd::MAV_CMD_DO_SET_SERVO, 1.0, 0.0));
    assert_eq!(out, [ack(MavCmd::MAV_CMD_DO_SET_SERVO, MavResult::MAV_RESULT_UNSUPPORTED)]);
}

#[test]
fn set_message_interval_turns_sys_status_off_back_to_default_and_to_an_interval() {
    let (mut t, iv) = (ParamTable::<Param>::new(), Intervals::new());
    let set = MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL;
    let accepted = ack(set, MavResult::MAV_RESULT_ACCEPTED);
    let cases = [
        (-1.0, Rate::Off, None),
        (0.0, Rate::Default, Some(Duration::from_secs(1))),
        (2e5, Rate::Every(200_000), Some(Duration::from_millis(200))),
    ];
    for (us, rate, period) in cases {
        let out = answer(&mut t, &iv, &command(set, 1.0, us));
        assert_eq!(out, [OpsOut::SysPeriod(period), OpsOut::SetInterval(1, rate), accepted.clone()], "{us}");
    }
    let out = answer(&mut t, &iv, &command(set, 331.0, 0.0));
    assert_eq!(out, [OpsOut::SetInterval(331, Rate::Default), accepted]);
}

#[test]
fn message_interval_reports_what_was_set_and_the_defaults() {
    let mut t = ParamTable::<Param>::new();
    let mut iv = Intervals::new();
    iv.insert(331, Rate::Off);
    let get = |t: &mut ParamTable<Param>, iv: &Intervals, m: f32| match &answer(
        t,
        iv,
        &command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 244.0, m),
    )[0]
    {
        OpsOut::Gcs(MavMessage::MESSAGE_INTERVAL(i)) => i.interval_us,
        o => panic!("{o:?}"),
    };
    assert_eq!(get(&mut t, &iv, 331.0), -1);
    assert_eq!(get(&mut t, &iv, 31.0), 100_000, "ATTITUDE_QUATERNION forwarded at 10 Hz");
    assert_eq!(get(&mut t, &iv, 1.0), 1_000_000, "SYS_STATUS at TEL_SYS_HZ");
}

#[test]
fn autopilot_version_is_sent_on_request_message() {
    let (mut t, iv) = (ParamTable::<Param>::new(), Intervals::new());
    let out = answer(&mut t, &iv, &command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 148.0, 0.0));
    assert_eq!(
        out,
        [OpsOut::Gcs(autopilot_version(UID)), ack(MavCmd::MAV_CMD_REQUEST_MESSAGE, MavResult::MAV_RESULT_ACCEPTED)]
    );
}

#[test]
fn the_requested_heartbeat_is_the_periodic_one_and_says_standby_when_idle() {
    let (mut t, iv) = (ParamTable::<Param>::new(), Intervals::new());
    let out = answer(&mut t, &iv, &command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 0.0, 0.0));
    let OpsOut::Gcs(MavMessage::HEARTBEAT(hb)) = &out[0] else { panic!("{out:?}") };
    assert_eq!(hb.system_status, MavState::MAV_STATE_STANDBY);
    // The control task's periodic HEARTBEAT (control.rs) is companion_heartbeat of its status.
    assert_eq!(out[0], OpsOut::Gcs(companion_heartbeat(&idle())));
}

#[test]
fn mission_start_land_and_set_mode_ask_the_control_task_for_the_mode() {
    let (mut t, iv) = (ParamTable::<Param>::new(), Intervals::new());
    for (cmd, p1, p2, mode) in [
        (MavCmd::MAV_CMD_MISSION_START, 0.0, 0.0, FlightMode::Mission),
        (MavCmd::MAV_CMD_NAV_LAND, 0.0, 0.0, FlightMode::Land),
        (MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 2.0, FlightMode::Hold),
    ] {
        let out = answer(&mut t, &iv, &command(cmd, p1, p2));
        assert_eq!(out, [OpsOut::Mode { mode, cmd: cmd as u16, to_vehicle: false }], "{cmd:?}");
    }
    for (cmd, p1, p2) in [
        (MavCmd::MAV_CMD_DO_SET_MODE, 0.0, 2.0),
        (MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 9.0),
        (MavCmd::MAV_CMD_MISSION_START, 3.0, 0.0),
    ] {
        assert_eq!(
            answer(&mut t, &iv, &command(cmd, p1, p2)),
            [ack(cmd, MavResult::MAV_RESULT_DENIED)],
            "{cmd:?} {p1} {p2}"
        );
    }
}

#[test]
fn a_refused_mode_is_temporarily_rejected_with_the_reason() {
    let out = mode_answer(300, true, Err("not idle".into()));
    assert_eq!(out[0], OpsOut::Ack { cmd: 300, result: MavResult::MAV_RESULT_TEMPORARILY_REJECTED, to_vehicle: true });
    let OpsOut::Gcs(MavMessage::STATUSTEXT(s)) = &out[1] else { panic!("{out:?}") };
    assert_eq!(ccdrl_mav::messages::text_of(s), "cmd 300 rejected: not idle");
}

#[test]
fn a_mission_start_waits_for_a_fence_download() {
    let (mut t, iv) = (ParamTable::<Param>::new(), Intervals::new());
    let cx = Ctx { status: idle(), intervals: &iv, fence_busy: true, from_vehicle: true };
    assert_eq!(on_frame(&mut t, &cx, &command(MavCmd::MAV_CMD_MISSION_START, 0.0, 0.0)), [OpsOut::Defer]);
}

#[test]
fn a_rate_the_ground_station_sets_on_the_vehicle_is_applied_to_forwarded_messages_only() {
    let (mut t, iv) = (ParamTable::<Param>::new(), Intervals::new());
    let to_vehicle = |m: f32| {
        frame(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: m,
            param2: -1.0,
            command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }))
    };
    assert_eq!(answer(&mut t, &iv, &to_vehicle(331.0)), [OpsOut::SetInterval(331, Rate::Off)]);
    assert_eq!(answer(&mut t, &iv, &to_vehicle(1.0)), []);
}
