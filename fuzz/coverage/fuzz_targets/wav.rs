//! libFuzzer over vxn-fuzz's `wav` target.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| vxn_fuzz_coverage::fuzz_one("wav", data));
