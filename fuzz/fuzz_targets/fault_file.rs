#![no_main]
// libFuzzer entry for the `fault_file` target (crates/uwml_fuzz: the contract it asserts).
libfuzzer_sys::fuzz_target!(|data: &[u8]| uwml_fuzz::fault_file(data));
