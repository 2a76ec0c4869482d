#![no_main]
// libFuzzer entry for the `socketcand` target (crates/uwml_fuzz: the contract it asserts).
libfuzzer_sys::fuzz_target!(|data: &[u8]| uwml_fuzz::socketcand(data));
