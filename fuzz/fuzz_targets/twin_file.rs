#![no_main]
// libFuzzer entry for the `twin_file` target (crates/uwml_fuzz: the contract it asserts).
libfuzzer_sys::fuzz_target!(|data: &[u8]| uwml_fuzz::twin_file(data));
