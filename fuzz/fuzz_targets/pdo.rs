#![no_main]
// libFuzzer entry for the `pdo` target (crates/uwml_fuzz: the contract it asserts).
libfuzzer_sys::fuzz_target!(|data: &[u8]| uwml_fuzz::pdo(data));
