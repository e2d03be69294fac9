//! Shared pieces of the ground-station tests (`tests/gcs_*.rs`): the Python of the test venv
//! and running a client script to its JSON summary. The clients are installed by
//! `scripts/install-test-deps.sh`; a missing one fails the test, with that advice.
#![allow(dead_code)]
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

use tokio::io::{AsyncBufReadExt, AsyncReadExt, BufReader};
use tokio::process::{Child, Command};

/// The Python of the test venv: `$CCDRL_VENV/bin/python`, else `.venv-test/bin/python`, else
/// `python3`.
pub fn python() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let venv = std::env::var_os("CCDRL_VENV").map(PathBuf::from).unwrap_or_else(|| root.join(".venv-test"));
    let py = venv.join("bin/python");
    if py.exists() {
        py
    } else {
        PathBuf::from("python3")
    }
}

/// The folder of this build's binaries, with `ccdrl-sitl` (package `ccdrl-mav`) built into it if
/// `cargo test` has not built it (a clean clone's test run builds only the tested packages').
pub fn bin_dir_with_sitl() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bin_dir = Path::new(env!("CARGO_BIN_EXE_ccdrl")).parent().unwrap().to_path_buf();
    if !bin_dir.join("ccdrl-sitl").exists() {
        let ok = std::process::Command::new(env!("CARGO"))
            .args(["build", "--release", "-p", "ccdrl-mav", "--bin", "ccdrl-sitl"])
            .current_dir(root)
            .status()
            .unwrap()
            .success();
        assert!(ok, "building ccdrl-sitl");
    }
    bin_dir
}

/// Panics, with the install advice, unless `module` imports in the test Python.
pub fn require(module: &str) {
    let py = python();
    match std::process::Command::new(&py).args(["-c", &format!("import {module}")]).output() {
        Ok(o) if o.status.success() => {}
        Ok(o) => panic!(
            "{module} is not installed for {}: run scripts/install-test-deps.sh ({})",
            py.display(),
            String::from_utf8_lossy(&o.stderr).trim()
        ),
        Err(e) => panic!("cannot run {}: {e}; run scripts/install-test-deps.sh", py.display()),
    }
}

/// A free UDP port on loopback (bound and released).
pub fn free_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// Starts `tests/py/<script>` with `args`, stdout and stderr piped.
pub fn spawn(script: &str, args: &[String]) -> Child {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py").join(script);
    let mut cmd = Command::new(python());
    cmd.arg(&path).args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).stdin(Stdio::null());
    cmd.kill_on_drop(true);
    cmd.spawn().unwrap_or_else(|e| panic!("starting {}: {e}", path.display()))
}

/// Reads the child's stdout until a line equal to `marker` (at most `timeout`).
pub async fn wait_line(child: &mut Child, marker: &str, timeout: Duration) {
    let out = child.stdout.as_mut().expect("piped stdout");
    let mut lines = BufReader::new(out).lines();
    let found = tokio::time::timeout(timeout, async {
        while let Ok(Some(l)) = lines.next_line().await {
            if l.trim() == marker {
                return true;
            }
        }
        false
    })
    .await;
    assert_eq!(found, Ok(true), "the client did not print {marker}");
}

/// Waits for the child (at most `timeout`) and parses the last stdout line as JSON; panics
/// with its output if it failed.
pub async fn summary(mut child: Child, timeout: Duration) -> serde_json::Value {
    let mut out = String::new();
    let mut err = String::new();
    let (mut so, mut se) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let status = tokio::time::timeout(timeout, async {
        let (a, b, s) = tokio::join!(so.read_to_string(&mut out), se.read_to_string(&mut err), child.wait());
        let _ = (a, b);
        s
    })
    .await
    .unwrap_or_else(|_| panic!("the client did not finish within {timeout:?}"))
    .expect("waiting for the client");
    assert!(status.success(), "the client failed ({status}):\n{err}\n{out}");
    let last = out.lines().last().unwrap_or_else(|| panic!("no output:\n{err}"));
    serde_json::from_str(last).unwrap_or_else(|e| panic!("summary is not JSON ({e}): {last}\n{err}"))
}

/// Checks measured rates against expected ones (±`tol`, relative); the failures, one a line.
pub fn rate_errors(measured: &serde_json::Value, expected: &[(&str, f64)], tol: f64) -> Vec<String> {
    let mut bad = Vec::new();
    for (name, hz) in expected {
        match measured[*name].as_f64() {
            Some(r) if (r - hz).abs() <= tol * hz => {}
            Some(r) => bad.push(format!("{name}: {r:.2} Hz, expected {hz} Hz ±{:.0} %", tol * 100.0)),
            None => bad.push(format!("{name}: not received")),
        }
    }
    bad
}

/// The ground-station link's rates (MAVLINK.md "Rates"; PX4 Normal mode), plus this project's
/// ODOMETRY and ACTUATOR_OUTPUT_STATUS.
pub const GCS_RATES: [(&str, f64); 11] = [
    ("ATTITUDE", 15.0),
    ("ATTITUDE_QUATERNION", 10.0),
    ("GLOBAL_POSITION_INT", 5.0),
    ("VFR_HUD", 4.0),
    ("SYS_STATUS", 1.0),
    ("EXTENDED_SYS_STATE", 1.0),
    ("LOCAL_POSITION_NED", 1.0),
    ("HOME_POSITION", 0.5),
    ("GPS_RAW_INT", 1.0),
    ("ODOMETRY", 2.0),
    ("ACTUATOR_OUTPUT_STATUS", 2.0),
];
