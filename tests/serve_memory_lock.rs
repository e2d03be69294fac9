//! `ccdrl serve` locks its memory when it may and says so when it may not (docs/mavlink.md
//! "Memory"). As root (or with an unlimited RLIMIT_MEMLOCK) it prints "memory locked
//! (mlockall)". As a user under a finite RLIMIT_MEMLOCK it prints "memory not locked
//! (RLIMIT_MEMLOCK is 64 kB, not unlimited)" and runs on. When the test runs as root, it drops
//! to `nobody` with `setpriv` for the second case.
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

/// A service config in `dir` that sends to ports nobody listens on (the service need not fly).
fn config(dir: &Path) -> std::path::PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cfg = format!(
        "mission = {:?}\nvehicle = {:?}\nautostart = false\n[controller]\nkind = \"pid\"\n\
         [sim]\naddress = \"127.0.0.1:9\"\nbind = \"127.0.0.1:0\"\nlockstep = true\n\
         [gcs]\naddress = \"127.0.0.1:9\"\nbind = \"127.0.0.1:0\"\nmode = \"client\"\n\
         [log]\ndir = \"flights\"\n",
        root.join("config/missions/figure8.toml"),
        root.join("config/vehicle.toml"),
    );
    let f = dir.join("service.toml");
    std::fs::write(&f, cfg).unwrap();
    f
}

/// Runs `cmd` (a `ccdrl serve`) until its stderr has said `until` (at most 15 s), then kills
/// it; the stderr lines read.
fn stderr_until(mut cmd: Command, until: &str) -> Vec<String> {
    let mut child = cmd.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().expect("starting ccdrl serve");
    let (tx, rx) = mpsc::channel();
    let err = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let mut lines = Vec::new();
    while let Ok(l) = rx.recv_timeout(Duration::from_secs(15)) {
        let done = l.contains(until);
        lines.push(l);
        if done {
            break;
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    lines
}

fn is_root() -> bool {
    Command::new("id").arg("-u").output().map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0").unwrap_or(false)
}

#[test]
fn serve_locks_its_memory_when_it_may_and_says_so_and_runs_on_when_it_may_not() {
    let dir = std::env::temp_dir().join(format!("ccdrl-memlock-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // `nobody` writes its flight logs here.
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o777)).unwrap();
    let cfg = config(&dir);
    let bin = env!("CARGO_BIN_EXE_ccdrl");
    let root = is_root();

    // The locked branch needs root or an unlimited RLIMIT_MEMLOCK; without either this test
    // cannot do what it promises, and it fails saying so (it used to skip the branch silently).
    let limit = Command::new("sh")
        .args(["-c", "ulimit -l"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    let may_lock = root || limit.as_deref().is_ok_and(|l| l == "unlimited");
    assert!(
        may_lock,
        "cannot test `memory locked`: not root and RLIMIT_MEMLOCK is {limit:?}; run as root or under `ulimit -l unlimited`"
    );
    let mut c = Command::new(bin);
    c.args(["serve", "--config"]).arg(&cfg);
    let lines = stderr_until(c, "vehicle link");
    assert!(lines.iter().any(|l| l == "ccdrl serve: memory locked (mlockall)"), "{lines:?}");

    // A user under a 64 kB RLIMIT_MEMLOCK: refused, said, and the service goes on to bind.
    let script = "ulimit -l 64 && exec \"$0\" serve --config \"$1\"";
    let mut c = if root {
        let mut c = Command::new("setpriv");
        c.args(["--reuid=65534", "--regid=65534", "--clear-groups", "sh", "-c", script]);
        c
    } else {
        let mut c = Command::new("sh");
        c.args(["-c", script]);
        c
    };
    c.arg(bin).arg(&cfg);
    let lines = stderr_until(c, "vehicle link");
    assert!(
        lines.iter().any(|l| l.starts_with("ccdrl serve: memory not locked (RLIMIT_MEMLOCK is 64 kB, not unlimited)")),
        "{lines:?}"
    );
    assert!(lines.last().is_some_and(|l| l.contains("vehicle link")), "it runs on: {lines:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
