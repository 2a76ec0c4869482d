//! Freestanding proof that uwml_canopen (the sans-I/O master and the protocol codecs) is
//! `no_std` and allocation-free at link level.
#![no_std]
#![no_main]

use core::panic::PanicInfo;

use uwml_canopen::cob::NodeId;
use uwml_canopen::drive::{DriveConfig, MasterConfig, Scaling};
use uwml_canopen::master::{Actions, Master};

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    loop {}
}

/// The precompiled `core` of the host target references an unwinding personality routine; with
/// `panic = "abort"` it is never called, so an empty one satisfies the linker.
#[no_mangle]
pub extern "C" fn rust_eh_personality() {}

// The memory routines LLVM emits calls to for struct copies. A bare-metal target gets them from
// compiler_builtins' `mem` feature; the host target's expects libc, which `-nostdlib` leaves
// out, so this binary supplies byte loops (volatile, so LLVM does not turn them back into calls
// to themselves). The binary is only linked, never run; they are correct all the same.

/// `memcpy(3)`.
///
/// # Safety
/// `d` and `s` valid for `n` bytes, not overlapping.
#[no_mangle]
pub unsafe extern "C" fn memcpy(d: *mut u8, s: *const u8, n: usize) -> *mut u8 {
    for i in 0..n {
        // SAFETY: the caller guarantees both ranges are valid for n bytes.
        unsafe { core::ptr::write_volatile(d.add(i), core::ptr::read_volatile(s.add(i))) };
    }
    d
}

/// `memmove(3)`.
///
/// # Safety
/// `d` and `s` valid for `n` bytes; they may overlap.
#[no_mangle]
pub unsafe extern "C" fn memmove(d: *mut u8, s: *const u8, n: usize) -> *mut u8 {
    if (d as usize) < (s as usize) {
        for i in 0..n {
            // SAFETY: as memcpy; copying forwards is safe when the destination is below.
            unsafe { core::ptr::write_volatile(d.add(i), core::ptr::read_volatile(s.add(i))) };
        }
    } else {
        for i in (0..n).rev() {
            // SAFETY: as memcpy; copying backwards is safe when the destination is above.
            unsafe { core::ptr::write_volatile(d.add(i), core::ptr::read_volatile(s.add(i))) };
        }
    }
    d
}

/// `memset(3)`.
///
/// # Safety
/// `d` valid for `n` bytes.
#[no_mangle]
pub unsafe extern "C" fn memset(d: *mut u8, c: i32, n: usize) -> *mut u8 {
    for i in 0..n {
        // SAFETY: the caller guarantees the range is valid for n bytes.
        unsafe { core::ptr::write_volatile(d.add(i), c as u8) };
    }
    d
}

/// `memcmp(3)`.
///
/// # Safety
/// `a` and `b` valid for `n` bytes.
#[no_mangle]
pub unsafe extern "C" fn memcmp(a: *const u8, b: *const u8, n: usize) -> i32 {
    for i in 0..n {
        // SAFETY: the caller guarantees both ranges are valid for n bytes.
        let (x, y) = unsafe { (core::ptr::read_volatile(a.add(i)), core::ptr::read_volatile(b.add(i))) };
        if x != y {
            return i32::from(x) - i32::from(y);
        }
    }
    0
}

/// `bcmp(3)`: zero when equal.
///
/// # Safety
/// `a` and `b` valid for `n` bytes.
#[no_mangle]
pub unsafe extern "C" fn bcmp(a: *const u8, b: *const u8, n: usize) -> i32 {
    // SAFETY: same contract as memcmp.
    unsafe { memcmp(a, b, n) }
}

/// Entry point without libc start files; runs a SYNC and a cycle of the master so its code
/// (and the frame type of uwml_can_core) is linked in.
#[no_mangle]
pub extern "C" fn _start() -> ! {
    let node = NodeId::new(core::hint::black_box(1)).unwrap_or(uwml_canopen::drive::DEFAULT_MASTER_NODE);
    let drive = DriveConfig::new(node, Scaling::leg_joint(0.0603, 4096.0, 0.9));
    let mut m = Master::new(MasterConfig::new(&[drive]));
    let mut out = Actions::new();
    m.on_sync(0, &mut out);
    m.poll(10, &[], &mut out);
    m.finish_cycle(&[core::hint::black_box(1.5)], &mut out);
    core::hint::black_box(out.frames.as_slice().len());
    loop {}
}
