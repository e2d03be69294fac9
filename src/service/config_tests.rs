//! Tests of the service configuration ([`super`]).
use super::*;

fn parse(s: &str) -> Result<ServiceConfig, ServiceError> {
    ServiceConfig::parse(s, Path::new("service.toml"))
}

#[test]
fn a_minimal_config_gets_the_documented_defaults() {
    let c = parse("mission = \"m.toml\"").unwrap();
    assert_eq!(c.sim.address.port(), 14560);
    assert_eq!(c.gcs.address.port(), 14550);
    assert!(c.sim.lockstep && c.signing.is_none() && c.controller.kind == "pid");
}

#[test]
fn an_unknown_key_is_an_error_naming_it() {
    let e = parse("mission = \"m.toml\"\n[failsafe]\nstate_timeot = 1.0").unwrap_err().to_string();
    assert!(e.contains("state_timeot"), "{e}");
}

#[test]
fn an_out_of_range_value_is_an_error_naming_the_key() {
    let e = parse("mission = \"m.toml\"\n[failsafe]\nstate_timeout = -1.0").unwrap_err().to_string();
    assert!(e.contains("failsafe.state_timeout"), "{e}");
}

#[test]
fn relative_paths_are_relative_to_the_config_file() {
    let dir = std::env::temp_dir().join(format!("ccdrl-cfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("s.toml");
    std::fs::write(&f, "mission = \"m.toml\"\n[log]\ntlog = \"logs/a.tlog\"\ncsv = \"/abs/a.csv\"").unwrap();
    let c = ServiceConfig::load(&f).unwrap();
    assert_eq!(c.mission, dir.join("m.toml"));
    // Seen to fail before `kind`'s DIR was resolved: it stayed `ccdrl@sets/robust`.
    std::fs::write(&f, "mission = \"m.toml\"\n[controller]\nkind = \"ccdrl@sets/robust\"").unwrap();
    let k = ServiceConfig::load(&f).unwrap().controller.kind;
    assert_eq!(k, format!("ccdrl@{}", dir.join("sets/robust").display()));
    std::fs::write(&f, "mission = \"m.toml\"\n[controller]\nkind = \"single:2@/abs/set\"").unwrap();
    assert_eq!(ServiceConfig::load(&f).unwrap().controller.kind, "single:2@/abs/set");
    std::fs::write(&f, "mission = \"m.toml\"\n[log]\ntlog = \"logs/a.tlog\"\ncsv = \"/abs/a.csv\"").unwrap();
    let c = ServiceConfig::load(&f).unwrap();
    assert_eq!(c.log.tlog, Some(dir.join("logs/a.tlog")));
    assert_eq!(c.log.csv, Some(PathBuf::from("/abs/a.csv")));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_shipped_config_flies_cc_drl_through_the_papers_channels() {
    let file = Path::new("config/service.toml");
    let c = ServiceConfig::load(file).unwrap();
    assert!(c.mission.ends_with("missions/paper_asym.toml"), "{:?}", c.mission);
    assert_eq!((c.controller.kind.as_str(), c.autostart), ("ccdrl", false));
    let plan = super::super::ServicePlan::from_config(&c, file).unwrap();
    assert_eq!(plan.flight.mission.channels.len(), 2);
    assert!(matches!(plan.flight.plan, ccdrl_sitl::mission::ArmPlan::Timeline { .. }), "planned");
}

#[test]
fn flight_logs_are_on_by_default_with_caps_and_idle_off() {
    let c = parse("mission = \"m.toml\"").unwrap();
    assert_eq!(c.log.dir, Some(PathBuf::from("out/flights")));
    assert!(c.log.tlog.is_none() && c.log.csv.is_none());
    let p = c.log.policy();
    assert!(!p.idle && p.tail_us == 3_000_000);
    assert_eq!((p.max_file_bytes, p.max_total_bytes), (64 << 20, 1 << 30));
    let e = parse("mission = \"m.toml\"\n[log]\nmax_total_mb = 0").unwrap_err().to_string();
    assert!(e.contains("log.max_total_mb"), "{e}");
    let e = parse("mission = \"m.toml\"\n[log]\ntail = -1").unwrap_err().to_string();
    assert!(e.contains("log.tail"), "{e}");
}

#[test]
fn a_bad_address_is_an_error_naming_the_key() {
    let e = parse("mission = \"m.toml\"\n[sim]\naddress = \"localhost\"").unwrap_err().to_string();
    assert!(e.contains("address"), "{e}");
}

#[test]
fn the_sensor_noise_reaches_the_observer_and_a_bad_one_is_refused() {
    let c = parse("mission = \"m.toml\"\n[controller]\nsensor_noise = { sigma_p = 0.005, sigma_att = 0.005 }").unwrap();
    let o = c.controller.opts();
    assert_eq!((o.sensor_noise.sigma_p, o.sensor_noise.sigma_v, o.sensor_noise.sigma_att), (0.005, 0.0, 0.005));
    assert_eq!(parse("mission = \"m.toml\"").unwrap().controller.opts().sensor_noise, Default::default());
    let e = parse("mission = \"m.toml\"\n[controller]\nsensor_noise = { sigma_v = -1.0 }").unwrap_err().to_string();
    assert!(e.contains("controller.sensor_noise.sigma_v"), "{e}");
    let e = parse("mission = \"m.toml\"\n[controller]\nsensor_noise = { latency = 1 }").unwrap_err().to_string();
    assert!(e.contains("controller.sensor_noise.latency"), "{e}");
}

/// Seen to fail with the old start table (only the FS_* values copied, `let _ =` on each set):
/// CC_CTRL read 0 and the infinite tilt was dropped silently.
#[test]
fn the_start_table_shows_every_tunable_of_the_plan_and_refuses_one_out_of_range() {
    use crate::autopilot::limits::Param;
    let mut t = crate::autopilot::Tunables::defaults();
    t.force_pid = true;
    t.max_rate = 7.5;
    let table = crate::service::param_table(&t).unwrap();
    assert_eq!((table.get(Param::CtrlKind), table.get(Param::MaxRate)), (1.0, 7.5));
    t.max_tilt = f64::INFINITY;
    let e = crate::service::param_table(&t).unwrap_err().to_string();
    assert!(e.contains("FS_MAX_TILT"), "{e}");
}

#[test]
fn a_failsafe_key_is_spelled_as_the_parameter_declares_it_and_checked_against_its_range() {
    let c = parse("mission = \"m.toml\"\n[failsafe]\nmax_tilt_deg = 30").unwrap();
    assert_eq!(c.failsafe_values(std::path::Path::new("s.toml")).unwrap().len(), 1);
    // FS_MAX_TILT's minimum is 5 deg, over MAVLink and in the file alike.
    let e = parse("mission = \"m.toml\"\n[failsafe]\nmax_tilt_deg = 3").unwrap_err().to_string();
    assert!(e.contains("failsafe.max_tilt_deg") && e.contains("[5, 180]"), "{e}");
}
