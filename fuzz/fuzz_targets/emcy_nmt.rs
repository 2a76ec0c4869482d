#![no_main]
// libFuzzer entry for the `emcy_nmt` target (crates/uwml_fuzz: the contract it asserts).
libfuzzer_sys::fuzz_target!(|data: &[u8]| uwml_fuzz::emcy_nmt(data));
