//! The arm scheduler's plan obeys the laws it is built on, checked from outside its code: each
//! window is exactly the span where the cruise footprint breaks the margin (MODEL.md "Mission
//! world"); every arm finishes each move under the 0.1 m/s limit before its next one, is fully
//! retracted `lead` before every window and starts expanding `lead` after it, in `order`, one
//! `stagger` apart; a partial expansion fills the room exactly; and the errors name the channel
//! with its figures. Seen to fail (each once, by hand) with the stagger's `+` made `-` in
//! `push_move` (the order), `CheckFailed`'s `ch + 1` made `ch - 1`, the retraction's `+ lead`
//! made `- lead` (the kinematics), `merge`'s `<` made `<=`, `length` left out of `full` (the
//! partial expansion from 0.16 m) and `move_time`'s `3.0 * stagger` made `3.0 + stagger`.
use ccdrl::autopilot::scheduler::{cycle, footprint_clearance, merge, move_time, plan, predicted_attitude};
use ccdrl::autopilot::scheduler::{Schedule, ScheduleError, Window};
use ccdrl::sitl::mass::hub_inertia;
use ccdrl::sitl::mission::{ArmEvent, ArmPlan, Mission, ScheduleSpec};
use ccdrl::sitl::world::Channel;
use ccdrl::sitl::VehicleParams;
use nalgebra::{UnitQuaternion, Vector3};
use std::path::Path;

const DT: f64 = 0.01;

fn mission(name: &str) -> Mission {
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("config/missions/{name}.toml"));
    Mission::load(&f, &VehicleParams::paper()).unwrap()
}

fn spec(m: &Mission) -> ScheduleSpec {
    match &m.arms {
        ArmPlan::Scheduled(s) => *s,
        _ => panic!("{} must be scheduled", m.name),
    }
}

/// A shipped mission, its schedule settings and the plan for them.
fn planned(name: &str) -> (Mission, ScheduleSpec, Schedule) {
    let m = mission(name);
    let sp = spec(&m);
    let s = plan(&m, &sp, &VehicleParams::paper()).unwrap();
    (m, sp, s)
}

fn events(s: &Schedule) -> &[ArmEvent] {
    let ArmPlan::Timeline { events, .. } = &s.plan else { panic!("a timeline") };
    events
}

/// The cruise footprint's clearance to channel `ch` at `t`, flying the reference exactly.
fn cruise_clearance(m: &Mission, sp: &ScheduleSpec, ch: usize, t: f64) -> f64 {
    let prm = VehicleParams::paper();
    let r = m.reference.sample(t);
    let q = predicted_attitude(&r.a, prm.gravity);
    footprint_clearance(&prm, &hub_inertia(&prm), &m.channels[ch], &r.p, &q, &[sp.cruise; 4])
}

/// Replays each arm's events under the rate limit: every move ends before that arm's next event,
/// the arm is at retract_to by `t_in - lead` of every window, and the moves after a window start
/// at `t_out + lead`, to cruise, in `order`, `stagger` apart. Times are rounded to 1 ms in the plan.
fn assert_kinematics(s: &Schedule, sp: &ScheduleSpec, duration: f64) {
    let rate = VehicleParams::paper().arm_rate;
    for (j, &arm) in sp.order.iter().enumerate() {
        let mine: Vec<&ArmEvent> = events(s).iter().filter(|e| e.arm == arm).collect();
        let mut length = sp.takeoff;
        // (time the event starts, time the arm arrives, target)
        let mut moves = vec![];
        for (k, e) in mine.iter().enumerate() {
            let done = e.t + (e.to - length).abs() / rate;
            if let Some(next) = mine.get(k + 1) {
                assert!(
                    next.t >= done - 1e-3,
                    "arm {arm}: the move to {} at {} ends at {done}, after the next at {}",
                    e.to,
                    e.t,
                    next.t
                );
            }
            moves.push((e.t, done, e.to));
            length = e.to;
        }
        for w in &s.windows {
            // Without a move before the window the arm is still at its takeoff length.
            let last = moves.iter().rfind(|m| m.0 <= w.t_in).copied().unwrap_or((0.0, 0.0, sp.takeoff));
            assert!(last.2 <= sp.retract_to + 1e-12, "arm {arm} not retracted for the window at {}", w.t_in);
            if last.0 > 0.0 || last.2 != sp.takeoff {
                let by = w.t_in - sp.lead;
                assert!(last.1 <= by + 1e-3, "arm {arm} retracted at {}, after t_in - lead = {by}", last.1);
            }
            let free = w.t_out + sp.lead;
            if free < duration - 1.0 {
                let next = moves
                    .iter()
                    .find(|m| m.0 > w.t_out)
                    .unwrap_or_else(|| panic!("arm {arm}: no move after {}", w.t_out));
                let at = ((free + sp.stagger * j as f64) * 1000.0).round() / 1000.0;
                assert!(
                    (next.0 - at).abs() < 1e-9 && next.2 == sp.cruise,
                    "arm {arm} (#{j}): {next:?}, want {at} to cruise"
                );
            }
        }
    }
}

#[test]
fn a_move_takes_the_length_over_the_rate_plus_three_staggers_and_a_cycle_two_moves_and_two_leads() {
    let (prm, sp) = (VehicleParams::paper(), spec(&mission("paper_asym")));
    assert!((move_time(&prm, &sp, 0.15, 0.25) - 1.45).abs() < 1e-12);
    assert!((move_time(&prm, &sp, 0.25, 0.15) - 1.45).abs() < 1e-12);
    assert!((move_time(&prm, &sp, 0.2, 0.2) - 0.45).abs() < 1e-12);
    assert!((cycle(&prm, &sp) - 3.3).abs() < 1e-12, "{}", cycle(&prm, &sp));
}

#[test]
fn windows_closer_than_a_cycle_merge_once_per_channel_and_a_cycle_apart_stay_two() {
    let w = |ch: usize, t_in: f64, t_out: f64| Window { channels: vec![ch], t_in, t_out };
    assert_eq!(merge(vec![w(0, 1.0, 2.0), w(1, 4.5, 5.0)], 2.5).len(), 2, "exactly a cycle apart");
    assert_eq!(
        merge(vec![w(0, 1.0, 2.0), w(1, 4.25, 5.0)], 2.5),
        vec![Window { channels: vec![0, 1], t_in: 1.0, t_out: 5.0 }]
    );
    assert_eq!(
        merge(vec![w(0, 1.0, 3.0), w(0, 1.5, 2.0)], 2.5),
        vec![w(0, 1.0, 3.0)],
        "one channel once, the later exit"
    );
    assert_eq!(merge(vec![w(0, 1.0, 2.0), w(1, 2.5, 3.0), w(0, 3.5, 4.0)], 1.0).len(), 1, "a chain merges");
}

#[test]
fn the_prediction_is_level_in_hover_tilts_with_the_acceleration_and_clears_a_level_slot_by_its_geometry() {
    let g = VehicleParams::paper().gravity;
    for a in [Vector3::new(2.0, 0.0, 0.0), Vector3::new(-1.0, 0.5, 3.0), Vector3::new(0.0, -2.0, -4.0)] {
        let q = predicted_attitude(&a, g);
        let f = (a + Vector3::new(0.0, 0.0, g)).normalize();
        assert!((q * Vector3::z() - f).norm() < 1e-12, "body z along a + g e_z for {a:?}");
        assert!((q * Vector3::y()).x.abs() < 1e-12, "zero yaw: body y has no x part for {a:?}");
    }
    assert_eq!(predicted_attitude(&Vector3::zeros(), g), UnitQuaternion::identity());
    assert_eq!(
        predicted_attitude(&Vector3::new(0.0, 0.0, -g), g),
        UnitQuaternion::identity(),
        "free fall: no thrust axis"
    );
    // MODEL.md: 0.15 m arms, level, centred: w/2 - l/sqrt2 - r_prop = 3.04 cm a side.
    let prm = VehicleParams::paper();
    let c = Channel::paper(0.0);
    let p = Vector3::from(c.center);
    let got = footprint_clearance(&prm, &hub_inertia(&prm), &c, &p, &UnitQuaternion::identity(), &[0.15; 4]);
    let want = c.width / 2.0 - 0.15 / 2f64.sqrt() - prm.r_prop;
    assert!((got - want).abs() < 1e-12 && (want - 0.0304).abs() < 1e-4, "{got} vs {want}");
}

#[test]
fn each_window_is_exactly_where_the_cruise_footprint_breaks_the_margin() {
    for name in ["paper_asym", "paper_sym"] {
        let (m, sp, s) = planned(name);
        assert_eq!(s.windows.len(), 4, "{name}");
        for w in &s.windows {
            let ch = w.channels[0];
            assert_eq!(w.channels.len(), 1);
            assert!(cruise_clearance(&m, &sp, ch, w.t_in) < sp.margin, "{name}: inside at entry {}", w.t_in);
            assert!(cruise_clearance(&m, &sp, ch, w.t_out) < sp.margin, "{name}: inside at exit {}", w.t_out);
            assert!(cruise_clearance(&m, &sp, ch, w.t_in - DT) >= sp.margin, "{name}: outside before {}", w.t_in);
            assert!(cruise_clearance(&m, &sp, ch, w.t_out + DT) >= sp.margin, "{name}: outside after {}", w.t_out);
        }
        for c in &s.checks {
            let w = s.windows.iter().find(|w| w.t_in == c.t_entry).unwrap();
            assert_eq!((c.channel, c.t_exit), (w.channels[0], w.t_out));
            assert!(
                c.min_clearance <= c.clearance_entry.min(c.clearance_exit) && c.min_clearance >= sp.margin,
                "{c:?}"
            );
        }
    }
}

#[test]
fn every_arm_moves_in_order_at_the_rate_limit_retracted_a_lead_before_each_window() {
    for name in ["paper_asym", "paper_sym"] {
        let (m, sp, s) = planned(name);
        assert_kinematics(&s, &sp, m.duration);
        // The first expansion is partial (the first window leaves 0.245 m of room in
        // paper_asym, with its staggers); the rest of the plan is full moves.
        let first = events(&s)[0].to;
        assert!(first > sp.retract_to && first <= sp.cruise, "{first}");
        let texts: Vec<String> = s.notes.iter().map(|n| n.text.clone()).collect();
        let mut want = vec![format!("arms expanding to {first:.3} m")];
        for ch in [1, 2, 1, 2] {
            want.push(format!("arms retracting for channel {ch}"));
            want.push(format!("channel {ch} passed, arms expanding"));
        }
        assert_eq!(texts, want, "{name}");
    }
}

#[test]
fn a_short_room_expands_partly_so_that_going_out_and_back_fills_it_from_any_takeoff() {
    let mut m = mission("paper_asym");
    // Slots 5 cm wider, so that arms at 0.20 m pass too (at 0.40 m they fit below 0.193 m).
    for c in &mut m.channels {
        c.width = 0.45;
    }
    let prm = VehicleParams::paper();
    let rate = prm.arm_rate;
    // A lead of 1-1.4 s leaves 2-2.5 s before the first window: too little for 0.25 m and back.
    for (takeoff, retract_to, lead) in [(0.15, 0.15, 1.0), (0.16, 0.15, 1.0), (0.15, 0.20, 1.4)] {
        let sp = ScheduleSpec { lead, takeoff, retract_to, ..spec(&m) };
        let s = plan(&m, &sp, &prm).unwrap();
        let room = s.windows[0].t_in - sp.lead;
        let first: Vec<f64> = sp.order.iter().map(|a| events(&s).iter().find(|e| e.arm == *a).unwrap().to).collect();
        let got = first[0];
        assert_eq!(first, [got; 4], "{takeoff}/{retract_to}");
        assert!(got < sp.cruise - 0.01 && got > sp.retract_to, "a partial expansion: {got}");
        let out_and_back = (got - takeoff) / rate + (got - retract_to) / rate + 6.0 * sp.stagger;
        assert!((out_and_back - room).abs() < 1e-9, "{takeoff}/{retract_to}: {out_and_back} s of {room}");
        assert_eq!(s.notes[0].text, format!("arms expanding to {got:.3} m"));
        assert_kinematics(&s, &sp, m.duration);
    }
    // With 2 s of lead there is no way out and back above 0.20 m: straight to it, and no further.
    let sp = ScheduleSpec { lead: 2.0, takeoff: 0.15, retract_to: 0.20, ..spec(&m) };
    let s = plan(&m, &sp, &prm).unwrap();
    assert_eq!(s.plan.setpoints(s.windows[0].t_in - sp.lead, 0.15), [0.20; 4]);
    assert!(!s.notes.iter().any(|n| n.text.starts_with("arms retracting")), "{:?}", s.notes);
    assert_kinematics(&s, &sp, m.duration);
}

#[test]
fn already_short_at_a_channels_mouth_nothing_retracts_and_long_there_the_error_gives_the_time() {
    let mut m = mission("paper_asym");
    // A channel right at the start point (1, 0, 0): inside the margin from t = 0.
    m.channels = vec![Channel { center: [1.0, 0.0, 0.0], length: 0.3, height: 0.4, width: 0.40 }];
    let sp = spec(&m);
    let s = plan(&m, &sp, &VehicleParams::paper()).unwrap();
    assert_eq!(s.windows[0].t_in, 0.0);
    let first = &s.windows[0];
    assert!(!s.notes.iter().any(|n| n.t <= first.t_out && n.text.starts_with("arms retracting")), "{:?}", s.notes);
    assert_eq!(s.plan.setpoints(0.0, 0.15), [0.15; 4]);
    assert_kinematics(&s, &sp, m.duration);
    // Further along the path the window opens after t = 0, still too soon to retract from 0.25.
    let p = m.reference.sample(0.5).p;
    m.channels = vec![Channel { center: [p.x, 0.0, p.z], length: 0.3, height: 0.4, width: 0.40 }];
    let long = ScheduleSpec { takeoff: 0.25, ..sp };
    match plan(&m, &long, &VehicleParams::paper()).unwrap_err() {
        ScheduleError::NoTimeToRetract { channel, t_in, from, to, needed, available } => {
            assert_eq!((channel, from, to), (1, 0.25, 0.15));
            assert!(t_in > 0.0 && (available - t_in).abs() < 1e-12, "t_in {t_in}, available {available}");
            assert!((needed - 1.65).abs() < 1e-12, "1 s + 3 staggers + lead: {needed}");
        }
        e => panic!("{e:?}"),
    }
}

#[test]
fn arms_longer_than_cruise_go_to_cruise_and_where_that_is_too_late_the_check_names_the_channel() {
    let mut m = mission("paper_asym");
    m.channels.clear();
    let sp = ScheduleSpec { takeoff: 0.25, cruise: 0.20, ..spec(&m) };
    let s = plan(&m, &sp, &VehicleParams::paper()).unwrap();
    assert_eq!(s.plan.setpoints(10.0, 0.15), [0.20; 4]);
    assert_eq!(s.notes[0].text, "arms retracting to cruise for flight");
    let level = ScheduleSpec { takeoff: 0.25, cruise: 0.25, ..spec(&m) };
    assert!(events(&plan(&m, &level, &VehicleParams::paper()).unwrap()).is_empty(), "at cruise already");
    // Cruise at 0.15 m clears a slot at the start point, so it opens no window; the arms taking
    // off at 0.25 m there do not, and the plan's own check says so for channel 2.
    m.channels = vec![
        Channel { center: [0.0, 0.0, 5.0], ..Channel::paper(0.0) },
        Channel { center: [1.0, 0.0, 0.0], length: 0.3, height: 0.4, width: 0.40 },
    ];
    let sp = ScheduleSpec { takeoff: 0.25, cruise: 0.15, ..spec(&m) };
    let e = plan(&m, &sp, &VehicleParams::paper()).unwrap_err();
    assert!(matches!(e, ScheduleError::CheckFailed { channel: 2, t, .. } if t == 0.0), "{e:?}");
    assert!(e.to_string().starts_with("channel 2: the plan's own check failed"), "{e}");
}
