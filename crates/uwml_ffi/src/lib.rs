//! # uwml_ffi
//!
//! The C ABI of the uwml controllers, for PLC runtimes (TwinCAT 3, CODESYS, Linux soft-PLCs) and
//! any C or C++ host: the four joint-space controllers of the paper (ASTSMC-ESO, SMC-ESO, SMC,
//! AFSMC), each as a fixed-size state the caller declares (a static, a global of a PLC task, a
//! member of a C++ module), validated at `init` with documented error codes, stepped once per
//! cycle, with bumpless parameter changes at a cycle boundary and diagnostics. The header
//! `include/uwml.h` is generated from this crate by cbindgen (`scripts/check_ffi.sh` checks it is
//! current); docs/plc.md describes the integration, docs/control.md the control laws.
//!
//! Why this crate is not `forbid(unsafe_code)` like the core: a C ABI takes raw pointers, and
//! reading or writing through them is `unsafe` in Rust by definition. The unsafe code is confined
//! to the pointer handling in [`abi`]: every pointer is checked for null before it is
//! dereferenced, every `unsafe` block states why it is sound (`SAFETY:`), and the state words are
//! reinterpreted as the Rust controller only after its size and alignment were checked at
//! compile time and an `init` wrote it (a magic word tells an initialised state from a zeroed or
//! foreign one).
//!
//! No panic can cross the ABI: `catch_unwind` does not exist in `no_std`, so panics are made
//! impossible by construction instead -- the ABI code does no slice indexing, no `unwrap`, no
//! arithmetic that can overflow (clippy's `indexing_slicing`, `unwrap_used`, `expect_used` and
//! `panic` lints are denied below), and the core's step neither fails nor allocates. The
//! freestanding check build (scripts/check_ffi.sh: default features off, `panic = "abort"`)
//! is built that way, and the check counts the calls into `core::panicking` in its linked image:
//! none. In hosted builds a panic reaching an `extern "C"` function would abort the process
//! (Rust's rule since 1.81), so it could never unwind into C either.
#![no_std]
#![deny(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]
#![deny(
    clippy::undocumented_unsafe_blocks,
    clippy::indexing_slicing,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic
)]

#[cfg(feature = "std")]
extern crate std;

pub mod abi;
pub mod codes;
pub mod params;

pub use abi::*;
pub use codes::*;
pub use params::*;

/// Without std (the freestanding build) the library is its own final artefact (staticlib,
/// cdylib) and needs a panic handler. It is never reached: the ABI cannot panic by construction
/// (above), and the freestanding build uses `panic = "abort"`.
#[cfg(all(not(feature = "std"), not(test)))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}

/// The host target's precompiled `core` references an unwinding personality routine even with
/// `panic = "abort"`, where it is never called; freestanding only.
#[cfg(all(not(feature = "std"), not(test)))]
#[no_mangle]
pub extern "C" fn rust_eh_personality() {}
