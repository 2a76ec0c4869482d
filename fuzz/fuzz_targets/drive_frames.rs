#![no_main]
// libFuzzer entry for the `drive_frames` target (crates/uwml_fuzz: the contract it asserts).
libfuzzer_sys::fuzz_target!(|data: &[u8]| uwml_fuzz::drive_frames(data));
