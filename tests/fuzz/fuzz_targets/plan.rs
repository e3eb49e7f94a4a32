#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| xface_tests::fuzz::plan(data));
