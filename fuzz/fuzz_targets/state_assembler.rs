#![no_main]
//! cargo +nightly fuzz run state_assembler (fuzz/src/lib.rs: the entry point, shared with
//! tests/fuzz_regressions.rs).
libfuzzer_sys::fuzz_target!(|data: &[u8]| ccdrl_fuzz::state_assembler(data));
