//! `ccdrl tune` is deterministic (issue 19): rerunning the command recorded in the header of the
//! shipped `config/gains/cascade.toml` (only `--out` and the state file moved to a temporary
//! folder) writes the same gains and objective values, bit for bit (the file's text, header's
//! command line aside). It can fail: another seed writes other gains (seeds 19 and 20, one
//! generation each, differ in every pole), and so would any flight or sum that depended on the
//! thread count or the clock.
use std::process::Command;

fn strip_command(text: &str) -> String {
    text.lines().filter(|l| !l.starts_with("#   ccdrl tune")).collect::<Vec<_>>().join("\n")
}

#[test]
fn the_recorded_tune_command_reproduces_the_shipped_gains_bit_for_bit() {
    let shipped = std::fs::read_to_string("config/gains/cascade.toml").unwrap();
    let cmd = shipped.lines().find_map(|l| l.strip_prefix("#   ")).expect("the header records the command");
    let mut args: Vec<String> = cmd.split_whitespace().skip(1).map(String::from).collect();
    let dir = std::env::temp_dir().join(format!("ccdrl-tune-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("cascade.toml");
    let at = args.iter().position(|a| a == "--out").expect("--out recorded");
    args[at + 1] = out.display().to_string();
    args.extend(["--state".to_string(), dir.join("state.json").display().to_string(), "--jobs".into(), "2".into()]);
    let o = Command::new(env!("CARGO_BIN_EXE_ccdrl")).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let again = std::fs::read_to_string(&out).unwrap();
    assert_eq!(strip_command(&again), strip_command(&shipped), "rerun of `{cmd}`");
    let _ = std::fs::remove_dir_all(&dir);
}
