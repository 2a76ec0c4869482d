//! The fixed-size states hold the Rust controllers with headroom, at an alignment C gives a
//! `uint64_t` array (the compile-time asserts in `abi.rs` are the guarantee; this test reports the
//! figures and fails loudly if someone weakens the asserts).
use core::mem::{align_of, size_of};
use uwml_ffi::*;

#[test]
fn states_hold_the_rust_slots_with_u64_alignment() {
    let words = [
        UWML_ASTSMC_ESO_WORDS,
        UWML_SMC_ESO_WORDS,
        UWML_SMC_WORDS,
        UWML_AFSMC_WORDS,
    ];
    let states = [
        size_of::<UwmlAstSmcEso>(),
        size_of::<UwmlSmcEso>(),
        size_of::<UwmlSmc>(),
        size_of::<UwmlAfsmc>(),
    ];
    for ((slot, w), st) in slot_sizes().iter().zip(words).zip(states) {
        eprintln!("slot {slot} bytes in a state of {w} words ({st} bytes)");
        assert_eq!(st, w * 8);
        assert!(*slot <= st);
    }
    assert!(align_of::<UwmlAstSmcEso>() <= 8);
    assert_eq!(align_of::<UwmlAstSmcEso>(), align_of::<u64>());
}
