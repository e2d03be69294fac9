//! The arm scheduler plans feasible missions that pass their own footprint check at every
//! channel entry and exit, and rejects impossible missions before flight with an error naming
//! the channel and the reason (slot too narrow even retracted, too little time to retract).
use ccdrl::autopilot::scheduler::{plan, ScheduleError};
use ccdrl::sitl::mission::{ArmPlan, Mission, ScheduleSpec};
use ccdrl::sitl::trajectory::Reference;
use ccdrl::sitl::world::Channel;
use ccdrl::sitl::VehicleParams;
use std::path::Path;

fn paper() -> Mission {
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/missions/paper_asym.toml");
    Mission::load(&f, &VehicleParams::paper()).unwrap()
}

fn spec(m: &Mission) -> ScheduleSpec {
    match &m.arms {
        ArmPlan::Scheduled(s) => *s,
        _ => panic!("paper_asym must be scheduled"),
    }
}

#[test]
fn the_paper_mission_is_planned_with_every_pass_checked() {
    let m = paper();
    let s = plan(&m, &spec(&m), &VehicleParams::paper()).unwrap();
    assert_eq!(s.windows.len(), 4, "each channel is passed twice");
    assert_eq!(s.checks.len(), 4);
    for c in &s.checks {
        assert!(c.clearance_entry >= 0.01 && c.clearance_exit >= 0.01 && c.min_clearance >= 0.01, "{c:?}");
    }
    let ArmPlan::Timeline { initial, events } = &s.plan else { panic!("a timeline") };
    assert_eq!(*initial, [0.15; 4], "takes off short");
    // Every window is preceded by a full retraction of all four arms and followed by an expansion.
    for w in &s.windows {
        for arm in 1..=4 {
            let last_before = events.iter().rfind(|e| e.arm == arm && e.t <= w.t_in).unwrap();
            assert_eq!(last_before.to, 0.15, "arm {arm} retracted before t = {}", w.t_in);
            // Fully retracted in time under the 0.1 m/s limit: 0.1 m takes 1 s, plus a 0.1 s tick.
            assert!(last_before.t + 1.0 + 0.1 <= w.t_in, "arm {arm} retracts too late for t = {}", w.t_in);
        }
    }
    // Asymmetric: the arms start moving at different times.
    let mut first: Vec<f64> = (1..=4).map(|a| events.iter().find(|e| e.arm == a).unwrap().t).collect();
    first.dedup();
    assert_eq!(first.len(), 4);
    assert!(s.notes.iter().any(|n| n.text == "arms retracting for channel 1"));
}

#[test]
fn a_slot_too_narrow_even_at_l_min_is_rejected_naming_the_channel() {
    let mut m = paper();
    m.channels[1].width = 0.30;
    let e = plan(&m, &spec(&m), &VehicleParams::paper()).unwrap_err();
    assert!(matches!(e, ScheduleError::TooNarrow { channel: 2, .. }), "{e:?}");
    let msg = e.to_string();
    assert!(msg.starts_with("channel 2: slot too narrow even with the arms at 0.150 m"), "{msg}");
}

#[test]
fn a_margin_larger_than_the_retracted_clearance_is_rejected() {
    let m = paper();
    let s = ScheduleSpec { margin: 0.035, ..spec(&m) };
    let e = plan(&m, &s, &VehicleParams::paper()).unwrap_err();
    assert!(matches!(e, ScheduleError::TooNarrow { channel: 1, .. }), "{e:?}");
}

#[test]
fn a_margin_just_inside_the_retracted_clearance_is_accepted() {
    // Retracted and level the clearance is 3.04 cm a side; 3.0 cm still fits.
    let m = paper();
    let s = ScheduleSpec { margin: 0.030, ..spec(&m) };
    assert!(plan(&m, &s, &VehicleParams::paper()).is_ok());
}

#[test]
fn taking_off_long_next_to_a_channel_leaves_too_little_time_to_retract() {
    let mut m = paper();
    // A channel right at the start point (1, 0, 0): the footprint is at the wall from t = 0.
    m.channels = vec![Channel { center: [1.0, 0.0, 0.0], length: 0.3, height: 0.4, width: 0.40 }];
    let s = ScheduleSpec { takeoff: 0.25, ..spec(&m) };
    let e = plan(&m, &s, &VehicleParams::paper()).unwrap_err();
    assert!(matches!(e, ScheduleError::NoTimeToRetract { channel: 1, .. }), "{e:?}");
    assert!(e.to_string().contains("too little time to retract"), "{e}");
}

#[test]
fn channels_too_close_in_time_are_passed_without_expanding_in_between() {
    let mut m = paper();
    // A flat "figure-8" (no z motion) sweeping along x at z = -0.5.
    m.reference = Reference::Figure8 { amplitude_x: 1.0, amplitude_z: 0.0, period: 10.0, center: [0.0, 0.0, -0.5] };
    // Two slots 0.3 m apart on the x axis: about 0.7 s apart at 0.63 m/s.
    m.channels = vec![
        Channel { center: [0.15, 0.0, -0.5], ..Channel::paper(0.0) },
        Channel { center: [-0.15, 0.0, -0.5], ..Channel::paper(0.0) },
    ];
    let s = plan(&m, &spec(&m), &VehicleParams::paper()).unwrap();
    assert!(s.windows.iter().any(|w| w.channels.len() == 2), "{:?}", s.windows);
}

#[test]
fn without_channels_the_arms_expand_to_cruise_and_stay() {
    let mut m = paper();
    m.channels.clear();
    let s = plan(&m, &spec(&m), &VehicleParams::paper()).unwrap();
    assert!(s.windows.is_empty());
    assert_eq!(s.plan.setpoints(10.0, 0.15), [0.25; 4]);
}
