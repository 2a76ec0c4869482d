#![no_main]
// libFuzzer entry for the `sdo_client` target (crates/uwml_fuzz: the contract it asserts).
libfuzzer_sys::fuzz_target!(|data: &[u8]| uwml_fuzz::sdo_client(data));
