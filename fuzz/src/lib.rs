//! The fuzz entry points, one per target in `fuzz_targets/`. The stable regression test
//! (`tests/fuzz_regressions.rs`) includes this file with `#[path]` and replays every file of
//! `tests/fuzz_regressions/<target>/` through the same functions, so CI needs no nightly.
//!
//! Each entry point takes arbitrary bytes and must neither panic nor hang; the assertions in
//! them are properties that hold for any input.
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ccdrl_mav::codec::{self, Signature, MAX_FRAME};
use ccdrl_mav::mission_protocol::{kind, Download, MissionServer, Proto};
use mavlink::MavHeader;

/// The repository's `config/` (from the fuzz crate or from the root crate's tests).
pub fn config_dir() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    for c in [here.join("config"), here.join("../config")] {
        if c.join("service.toml").is_file() {
            return c;
        }
    }
    panic!("no config/ near {}", here.display())
}

struct Fixture {
    params: ccdrl_sitl::VehicleParams,
    mission: ccdrl_sitl::mission::Mission,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let c = config_dir();
        let params = ccdrl::mission_setup::load_vehicle(&c.join("vehicle.toml"), None).expect("vehicle");
        let mission =
            ccdrl::mission_setup::load_mission(&c.join("missions/paper_asym.toml"), &params).expect("mission");
        Fixture { params, mission }
    })
}

/// Every frame of `data` (a datagram) through the codec, unsigned and signed, as the vehicle
/// link (unsigned) and the ground-station link (signed) decode them, then through the router.
pub fn datagram(data: &[u8]) {
    let me = (1u8, 191u8);
    let mut frames = Vec::new();
    let rej = codec::decode_datagram(data, None, |f| {
        assert!(f.raw.len() <= MAX_FRAME && f.raw.len() >= 12);
        assert!(f.signature != Signature::Valid && f.signature != Signature::Invalid);
        frames.push((f.header, f.msg_id, f.msg.ok()));
    });
    assert!(rej.junk_bytes <= data.len());
    for (h, id, msg) in &frames {
        let _ = ccdrl::service::router::route_id(ccdrl::service::router::Source::Vehicle, *id, None, me);
        if let Some(m) = msg {
            let _ = ccdrl::service::router::route(ccdrl::service::router::Source::Gcs, m, me);
            let _ = ccdrl::service::router::route(ccdrl::service::router::Source::Vehicle, m, me);
            // What we decode we can send again, and it decodes to the same id.
            let again = codec::encode(*h, m, None);
            let mut n = 0;
            let r = codec::decode_datagram(again.as_slice(), None, |f| {
                assert_eq!(f.msg_id, *id);
                n += 1;
            });
            assert!(n == 1 && r.is_clean(), "re-encoded frame of id {id}: {n} frames, {r:?}");
        }
    }
    // The signed link: a fresh key state each run, so a run is deterministic.
    let sd = ccdrl::service::signing::signing_data([7u8; 32], 1);
    let mut signed = 0;
    codec::decode_datagram(data, Some(&sd), |f| {
        assert!(f.signature != Signature::Unchecked);
        signed += 1;
    });
    assert_eq!(signed, frames.len(), "signing changes what is checked, not what is framed");
}

/// The vehicle's state messages through the state assembler, the wire decoding and the
/// autopilot (autostart, PID), as the vehicle link and the control task use them.
pub fn state_assembler(data: &[u8]) {
    let fx = fixture();
    let mut asm = ccdrl_mav::telemetry::StateAssembler::default();
    let setup = ccdrl::autopilot::ControlSetup {
        params: fx.params,
        mission: fx.mission.clone(),
        plan: fx.mission.arms.clone(),
        lockstep: true,
        autostart: true,
    };
    let pid = ccdrl::catalog::build("pid", &fx.params, &ccdrl::catalog::ControllerOpts::default())
        .expect("the PID always builds");
    let mut ap = ccdrl::autopilot::Autopilot::new(setup).with_controller(pid);
    let tun = ccdrl::autopilot::Tunables::defaults();
    let mut now = 0.0;
    let mut states = 0;
    codec::decode_datagram(data, None, |f| {
        let Ok(msg) = &f.msg else { return };
        if let Some(w) = asm.feed(msg) {
            states += 1;
            if states > 400 {
                return;
            }
            now += 0.1;
            let m = ccdrl_sitl::wire::decode_state(&w);
            for o in ap.on_state(m, w.time_usec, now, &tun) {
                if let ccdrl::autopilot::Out::Actuate { controls, .. } = o {
                    let ok = ccdrl_sitl::command_wire::controls_in_range(&controls);
                    assert!(ok, "actuator controls out of range: {controls:?}");
                }
            }
            let _ = ap.on_watch(now, &tun);
        }
    });
    let _ = ap.finish();
}

/// PARAM_*, COMMAND_LONG and COMMAND_INT frames through the companion's ops machine
/// (`service::commands::on_frame`: parameter table and command decisions), as the ops task
/// hands them in.
pub fn params_commands(data: &[u8]) {
    use ccdrl::autopilot::limits::Param;
    use ccdrl::service::commands::{on_frame, ControlStatus, Ctx, FlightMode, Intervals};
    let mut table = ccdrl_mav::param_protocol::ParamTable::<Param>::new();
    let intervals = Intervals::new();
    let status = ControlStatus { mode: FlightMode::Idle, fault: false, t: 0.0, commands: 0 };
    codec::decode_datagram(data, None, |f| {
        let mut raw = codec::FrameBuf { bytes: [0; MAX_FRAME], len: f.raw.len() };
        raw.bytes[..f.raw.len()].copy_from_slice(f.raw);
        let rx = ccdrl_mav::link::RxFrame {
            header: f.header,
            msg_id: f.msg_id,
            msg: f.msg.map_err(|e| e.to_string()),
            raw,
            signature: f.signature,
        };
        for from_vehicle in [false, true] {
            let cx = Ctx { status, intervals: &intervals, fence_busy: from_vehicle, from_vehicle };
            let _ = on_frame(&mut table, &cx, &rx);
        }
    });
    // Whatever was set, every value stays in its range and the tunables can be built.
    for p in Param::ALL {
        let (v, d) = (table.get(p), ccdrl_sitl::param_def::ParamId::def(p));
        assert!(v.is_finite() && v >= d.min && v <= d.max, "{} = {v}", d.id);
    }
    let _ = ccdrl::autopilot::Tunables::from_values(|p| table.get(p));
    for i in 0..table.len() {
        let _ = table.value_msg(i);
    }
}

/// Mission-protocol frames through the vehicle's mission server (fence uploads checked as the
/// SITL checks them) and the companion's fence download.
pub fn mission_fence(data: &[u8]) {
    let fx = fixture();
    let origin = ccdrl_mav::geo::Origin::new(fx.mission.home);
    let current = fx.mission.channels.clone();
    let mut server = MissionServer::default();
    server.set_items(kind::FENCE, ccdrl_mav::fence::to_fence(&current, &origin));
    let (mut dl, _) = Download::start(kind::FENCE, 0.0);
    let mut now = 0.0;
    let mut check = |mt: u8, items: &[ccdrl_mav::mission_wire::Item]| {
        if mt == kind::FENCE {
            ccdrl_mav::fence::from_fence(items, &origin, &current).map(|_| ()).map_err(|e| (e.result, e.why))
        } else {
            Ok(())
        }
    };
    codec::decode_datagram(data, None, |f| {
        now += 0.05;
        let Some((p, _target)) = Proto::parse(f.msg_id, f.payload) else { return };
        let from = (f.header.system_id as u8, f.header.component_id);
        let (id, _, payload) = p.encode((1, 1));
        assert!(Proto::parse(id, &payload).is_some(), "what we encode parses: {p:?}");
        let _ = server.handle(from, &p, now, &mut check);
        let _ = server.tick(now);
        let _ = dl.on(&p, now);
        let _ = dl.tick(now);
    });
    let _ = ccdrl_mav::fence::from_fence(server.items(kind::FENCE), &origin, &current);
    let _ = MavHeader::default();
}

fn scratch() -> PathBuf {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| {
        let base = if Path::new("/dev/shm").is_dir() { PathBuf::from("/dev/shm") } else { std::env::temp_dir() };
        let d = base.join(format!("ccdrl-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("scratch dir");
        d
    })
    .clone()
}

/// The bytes as the text of every TOML file the project loads: vehicle profiles, mission,
/// service configuration, PPO configuration, scenario and scenario sweep.
pub fn toml_configs(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let fx = fixture();
    let dir = scratch();
    let file = dir.join("f.toml");
    std::fs::write(&file, text).expect("scratch file");
    let _ = ccdrl_sitl::params::load_profile(&file, None);
    let _ = ccdrl_sitl::mission::Mission::load(&file, &fx.params);
    if let Ok(c) = ccdrl::service::ServiceConfig::parse(text, &file) {
        let _ = c.log.policy();
    }
    let _ = ccdrl::service::ServiceConfig::load(&file);
    let _ = ccdrl::ppo::config::PpoConfig::from_toml(text, std::path::Path::new("fuzz.toml"));
    let _ = ccdrl_sitl::scenario::Scenario::load(&file);
    let opts = ccdrl::catalog::ControllerOpts { policies: config_dir().join("policies"), ..Default::default() };
    let _ = ccdrl::scenarios::Sweep::load(&file, &fx.params, &opts);
}
