//! The core (`ccdrl::autopilot`: the autopilot, its pilot, failsafe limits, arm scheduler and
//! replanning) stays pure: its source imports no async runtime, no MAVLink, no file system, no
//! network and no logging, and reaches into no other module of the crate (so no import cycle
//! can pass through it). Seen to fail by adding `use ccdrl_mav::link::Link;` to
//! src/autopilot/tick.rs and `crate::flight::write_csv` to src/autopilot/mod.rs.
use std::path::Path;

/// The code lines of `text` (comments and doc comments dropped).
fn code(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines().enumerate().filter(|(_, l)| !l.trim_start().starts_with("//"))
}

#[test]
fn the_core_imports_neither_tokio_mavlink_fs_net_nor_tracing_nor_any_shell_module() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/autopilot");
    let forbidden = ["tokio", "mavlink", "ccdrl_mav", "std::fs", "std::net", "tracing", "anyhow", "std::time"];
    let mut files = 0;
    let mut bad = Vec::new();
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        if path.extension().and_then(|x| x.to_str()) != Some("rs") {
            continue;
        }
        files += 1;
        let text = std::fs::read_to_string(&path).unwrap();
        for (n, line) in code(&text) {
            for f in forbidden {
                if line.contains(f) {
                    bad.push(format!("{}:{}: {f}: {line}", path.display(), n + 1));
                }
            }
            // `crate::` may name the core itself and the crate root's small helpers only.
            for (i, _) in line.match_indices("crate::") {
                let rest = &line[i + "crate::".len()..];
                if !(rest.starts_with("autopilot") || rest.starts_with("keep_latest")) {
                    bad.push(format!("{}:{}: reaches out of the core: {line}", path.display(), n + 1));
                }
            }
        }
    }
    assert!(files >= 9, "the core's files were found ({files})");
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
