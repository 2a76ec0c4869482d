//! The fixed-size states hold the Rust controllers with headroom, at an alignment C gives a
//! `uint64_t` array (the compile-time asserts in `abi/*.rs` are the guarantee; this test reports the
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

#[test]
fn parameter_structs_have_no_implicit_padding() {
    // Field bytes (f64 = 8, u8 = 1) equal the struct size: a PLC STRUCT with the same fields
    // in the same order (docs/plc.md) has the same layout whatever its packing rule.
    assert_eq!(size_of::<UwmlAstSmcEsoParams>(), (2 + 13 * 3) * 8 + 2 + 6);
    assert_eq!(size_of::<UwmlSmcEsoParams>(), (2 + 5 * 3) * 8 + 2 + 6);
    assert_eq!(size_of::<UwmlSmcParams>(), (1 + 5 * 3) * 8 + 1 + 7);
    assert_eq!(size_of::<UwmlAfsmcParams>(), (1 + 6 * 3) * 8 + 1 + 7);
    assert_eq!(
        size_of::<UwmlDiagnostics>(),
        (21 + 2 + 1) * 8 + 4 + 4 + 3 + 1 + 4
    );
}
