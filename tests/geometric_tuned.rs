//! The geometric controller's gains (issue 19): the shipped tuned gains beat the built-in
//! hand-placed ones on the tuning objective (`ccdrl tune`'s: the mean eq. 20b reward over
//! config/scenarios/tune.toml plus 4 randomised worlds per mission), with and without
//! feedforward; and a bad gains file named as `geometric@FILE` is an error naming the file and
//! the key.
use ccdrl::catalog::{build, ControllerOpts};
use ccdrl::sitl::geometric::GeometricGains;
use ccdrl::sitl::VehicleParams;
use std::path::Path;

/// Measured: geometric 158.68 hand-placed against 178.02 tuned, geometric:noff 160.69 against
/// 173.62 (the values in the files' headers). Seen to fail by pointing it at a gains file
/// holding the built-in values (equal scores).
#[test]
fn the_tuned_geometric_gains_beat_the_hand_placed_ones_on_the_tuning_objective() {
    let p = VehicleParams::paper();
    let set =
        ccdrl::tune::objective::TuneSet::load(Path::new("config/scenarios/tune.toml"), &p, 4, &Default::default())
            .unwrap();
    for (name, file) in
        [("geometric", "config/gains/geometric.toml"), ("geometric:noff", "config/gains/geometric_noff.toml")]
    {
        let tuned = GeometricGains::load(Path::new(file)).unwrap();
        let (a, b) = (set.score(name, &GeometricGains::default()).unwrap(), set.score(name, &tuned).unwrap());
        eprintln!("{name}: hand-placed {a:.4}, tuned {b:.4}");
        assert!(b > a, "{name}: tuned {b} <= hand-placed {a}");
    }
}

/// An unknown key, a pole out of (0, 1) and a negative bound each name the key and the file;
/// a cascade key is unknown to the geometric family. Seen to fail by dropping
/// `deny_unknown_fields` on `GeometricGains` (the unknown keys load).
#[test]
fn a_bad_geometric_gains_file_names_the_file_and_the_key() {
    let p = VehicleParams::paper();
    let dir = std::env::temp_dir().join(format!("ccdrl-geometric-gains-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.toml");
    for (text, key) in [
        ("att_pole = 0.4\n", "att_pole"),
        ("att_poles = [0.4, 0.4, 1.0]\n", "att_poles"),
        ("att_i_limit = -1.0\n", "att_i_limit"),
        ("yaw_weight = 0.5\n", "yaw_weight"),
    ] {
        std::fs::write(&f, text).unwrap();
        let e = build(&format!("geometric@{}", f.display()), &p, &ControllerOpts::default()).err().unwrap();
        let e = format!("{e:#}");
        assert!(e.contains(key) && e.contains("bad.toml"), "{text}: {e}");
    }
    std::fs::write(&f, "att_poles = [0.3, 0.3, 0.8]\n").unwrap();
    assert_eq!(
        build(&format!("geometric:noff@{}", f.display()), &p, &ControllerOpts::default()).unwrap().name(),
        format!("geometric:noff@{}", f.display())
    );
    let _ = std::fs::remove_dir_all(&dir);
}
