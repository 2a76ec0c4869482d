//! Freestanding proof that uwml_core is `no_std` and allocation-free at link level.
#![no_std]
#![no_main]

use core::panic::PanicInfo;

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    loop {}
}

/// The precompiled `core` of the host target references an unwinding personality routine; with
/// `panic = "abort"` it is never called, so an empty one satisfies the linker.
#[no_mangle]
pub extern "C" fn rust_eh_personality() {}

/// Entry point without libc start files; exercises the core so its code is linked in.
#[no_mangle]
pub extern "C" fn _start() -> ! {
    let m = [[4.0, 1.0, 0.0], [1.0, 3.0, 0.0], [0.0, 0.0, 2.0]];
    let x = uwml_core::math::solve_spd(&m, &[1.0, 2.0, 3.0]);
    let y = core::hint::black_box(x.map(|v| uwml_core::math::sin(v[0])).unwrap_or(0.0));
    core::hint::black_box(y);
    loop {}
}
