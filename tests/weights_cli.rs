//! `ccdrl weights` prints the 16 weights in mode order 1..16: the `--json` object's `weights`
//! field matches the library, and out-of-range lengths fail with a message naming the arm.
use std::process::Command;

use ccdrl::weights::BlendMethod;

fn ccdrl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ccdrl")).args(args).env("RUST_BACKTRACE", "0").output().unwrap()
}

#[test]
fn json_lists_the_sixteen_weights_of_the_library_in_mode_order() {
    for m in ["maxnorm", "simplex", "multilinear", "nearest"] {
        let out = ccdrl(&["weights", "--lengths", "0.22,0.16,0.19,0.24", "--method", m, "--json"]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let w: Vec<f64> = v["weights"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let expect = m.parse::<BlendMethod>().unwrap().weights(&[0.22, 0.16, 0.19, 0.24], 0.15, 0.25).unwrap();
        // serde_json's default float parser may differ from the printed value in the last bit.
        assert_eq!(w.len(), 16);
        assert!(w.iter().zip(&expect).all(|(a, b)| (a - b).abs() < 1e-15), "{m}: {w:?} vs {expect:?}");
        assert_eq!(v["method"], m);
        assert!(v["objective"].as_f64().is_some() && v["nonzero"].as_u64().is_some());
    }
}

#[test]
fn the_table_has_one_row_per_mode_with_its_bits() {
    let out = ccdrl(&["weights", "--lengths", "0.2,0.2,0.2,0.2"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.lines().any(|l| l.trim_start().starts_with("1  0000")), "{text}");
    assert!(text.lines().any(|l| l.trim_start().starts_with("16  1111")), "{text}");
}

#[test]
fn out_of_range_lengths_fail_naming_the_arm() {
    let out = ccdrl(&["weights", "--lengths", "0.2,0.2,0.3,0.2"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("L3 = 0.3"), "{err}");
}

#[test]
fn three_lengths_are_rejected() {
    let out = ccdrl(&["weights", "--lengths", "0.2,0.2,0.2"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("exactly 4"));
}
