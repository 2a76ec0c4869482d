#![no_main]
// libFuzzer entry for the `canopen_config` target (crates/uwml_fuzz: the contract it asserts).
libfuzzer_sys::fuzz_target!(|data: &[u8]| uwml_fuzz::canopen_config(data));
