//! Replays every file of `tests/fuzz_regressions/<target>/` through the fuzz entry point of
//! that target (`fuzz/src/lib.rs`, included here so stable CI runs it without nightly or
//! libFuzzer). Each file is an input that once crashed or hung a target (docs/reliability.md);
//! the seeds of `fuzz/seeds/<target>/` are replayed too, so the entry points keep accepting
//! real traffic.
#[allow(dead_code)]
#[path = "../fuzz/src/lib.rs"]
mod entries;

use std::path::Path;

/// A fuzz entry point.
type Entry = fn(&[u8]);

const TARGETS: [(&str, Entry); 5] = [
    ("datagram", entries::datagram),
    ("state_assembler", entries::state_assembler),
    ("params_commands", entries::params_commands),
    ("mission_fence", entries::mission_fence),
    ("toml_configs", entries::toml_configs),
];

fn replay(dir: &Path, f: Entry) -> usize {
    let Ok(rd) = std::fs::read_dir(dir) else { return 0 };
    let mut files: Vec<_> = rd.flatten().map(|e| e.path()).filter(|p| p.is_file()).collect();
    files.sort();
    for p in &files {
        let data = std::fs::read(p).unwrap();
        let r = std::panic::catch_unwind(|| f(&data));
        assert!(r.is_ok(), "{} crashes its target again", p.display());
    }
    files.len()
}

#[test]
fn every_crash_the_fuzzers_found_stays_fixed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut n = 0;
    for (t, f) in TARGETS {
        n += replay(&root.join("tests/fuzz_regressions").join(t), f);
    }
    eprintln!("{n} regression inputs replayed");
}

#[test]
fn the_seed_corpora_run_through_every_target() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (t, f) in TARGETS {
        let n = replay(&root.join("fuzz/seeds").join(t), f);
        assert!(n > 0, "no seeds for {t}");
    }
}

#[test]
fn the_entry_points_refuse_garbage_without_panicking() {
    for (_, f) in TARGETS {
        f(&[]);
        f(&[0xFD; 300]);
        f(b"[[[[ not toml");
    }
}
