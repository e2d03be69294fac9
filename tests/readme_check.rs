//! `scripts/readme.sh --check` (scripts/readme.py) passes on the committed README.md and
//! docs/results.md and fails, naming the block, when one generated figure is changed by hand.
use std::path::Path;
use std::process::Command;

fn check(docs: &Path) -> (bool, String) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new("python3")
        .arg(root.join("scripts/readme.py"))
        .args(["--check", "--docs"])
        .arg(docs)
        .env("CCDRL_BIN", env!("CARGO_BIN_EXE_ccdrl"))
        .output()
        .expect("python3 runs");
    (out.status.success(), String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr))
}

#[test]
fn the_generated_tables_match_the_code_and_a_figure_changed_by_hand_is_named() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("ccdrl-readme-check-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("docs")).unwrap();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    std::fs::write(dir.join("README.md"), &readme).unwrap();
    std::fs::copy(root.join("docs/results.md"), dir.join("docs/results.md")).unwrap();
    let (ok, said) = check(&dir);
    assert!(ok, "the committed tables are stale:\n{said}");

    // One figure of the headline block changed by hand: the check fails and names the block.
    let start = readme.find("<!-- gen:headline -->").expect("README has the headline block");
    let end = readme.find("<!-- /gen:headline -->").unwrap();
    let block = &readme[start..end];
    let at = start + block.find("| ccdrl | ").expect("ccdrl row") + "| ccdrl | ".len();
    let mut changed = readme.clone().into_bytes();
    changed[at] = if changed[at] == b'1' { b'2' } else { b'1' };
    std::fs::write(dir.join("README.md"), changed).unwrap();
    let (ok, said) = check(&dir);
    assert!(!ok && said.contains("README.md: headline"), "{said}");
    std::fs::remove_dir_all(&dir).unwrap();
}
