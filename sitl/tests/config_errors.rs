//! Bad vehicle and mission files give errors that name the file, the key and the reason; the
//! shipped files load.
use ccdrl_sitl::mission::Mission;
use ccdrl_sitl::params::load_profile;
use ccdrl_sitl::VehicleParams;
use std::path::{Path, PathBuf};

fn write(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ccdrl-cfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

#[test]
fn the_shipped_vehicle_profile_is_the_paper() {
    let p = load_profile(&root().join("config/vehicle.toml"), None).unwrap();
    assert_eq!(p, VehicleParams::paper());
    let lag = load_profile(&root().join("config/vehicle.toml"), Some("paper_motor_lag")).unwrap();
    assert_eq!(lag.motor_tau, 0.03);
}

#[test]
fn an_unknown_key_is_named() {
    let f = write("v1.toml", "default = \"a\"\n[profiles.a]\nmas = 1.0\n");
    let e = load_profile(&f, None).unwrap_err().to_string();
    assert!(e.contains("mas") && e.contains("unknown field") && e.contains("v1.toml"), "{e}");
}

#[test]
fn an_out_of_range_value_names_the_key_and_reason() {
    let f = write("v2.toml", "default = \"a\"\n[profiles.a]\nl_min = 0.3\nl_max = 0.2\n");
    let e = load_profile(&f, None).unwrap_err().to_string();
    assert!(e.contains("profiles.a.l_max") && e.contains("must exceed l_min"), "{e}");
    let f = write("v3.toml", "default = \"a\"\n[profiles.a]\nmass = -1.0\n");
    let e = load_profile(&f, None).unwrap_err().to_string();
    assert!(e.contains("profiles.a.mass") && e.contains("> 0"), "{e}");
}

#[test]
fn a_missing_profile_is_named() {
    let e = load_profile(&root().join("config/vehicle.toml"), Some("nope")).unwrap_err().to_string();
    assert!(e.contains("profiles.nope") && e.contains("no such profile"), "{e}");
}

#[test]
fn mission_errors_name_the_key() {
    let p = VehicleParams::paper();
    let f = write(
        "m1.toml",
        "name = \"m\"\nduration = 20.0\n[arms]\nkind = \"fixed\"\nlengths = [0.15, 0.15, 0.3, 0.15]\n",
    );
    let e = Mission::load(&f, &p).unwrap_err().to_string();
    assert!(e.contains("arms.lengths") && e.contains("outside"), "{e}");
    let f = write("m2.toml", "name = \"m\"\nduration = 20.0\n[[channels]]\ncenter = [0.0, 0.0, 0.0]\nlength = 0.3\nheight = 0.4\nwidth = -1.0\n[arms]\nkind = \"fixed\"\nlengths = [0.15, 0.15, 0.15, 0.15]\n");
    let e = Mission::load(&f, &p).unwrap_err().to_string();
    assert!(e.contains("channels[0].width"), "{e}");
    let f = write(
        "m3.toml",
        "name = \"m\"\nduration = 20.0\nspeed = 3\n[arms]\nkind = \"fixed\"\nlengths = [0.15, 0.15, 0.15, 0.15]\n",
    );
    let e = Mission::load(&f, &p).unwrap_err().to_string();
    assert!(e.contains("speed") && e.contains("unknown field"), "{e}");
    let f = write("m4.toml", "name = \"m\"\nduration = 20.0\n[arms]\nkind = \"sinusoid\"\nmean = [0.2, 0.2, 0.2, 0.2]\namplitude = [0.05, 0.0, 0.0, 0.0]\nperiod = [1.0, 1.0, 1.0, 1.0]\nphase = [0.0, 0.0, 0.0, 0.0]\n");
    let e = Mission::load(&f, &p).unwrap_err().to_string();
    assert!(e.contains("arms.amplitude") && e.contains("actuator limit"), "{e}");
}

#[test]
fn the_shipped_missions_load() {
    let p = VehicleParams::paper();
    for entry in std::fs::read_dir(root().join("config/missions")).unwrap() {
        let f = entry.unwrap().path();
        Mission::load(&f, &p).unwrap_or_else(|e| panic!("{e}"));
    }
}
