#![no_main]
//! cargo +nightly fuzz run params_commands (fuzz/src/lib.rs: the entry point, shared with
//! tests/fuzz_regressions.rs).
libfuzzer_sys::fuzz_target!(|data: &[u8]| ccdrl_fuzz::params_commands(data));
