//! No heap allocation per cycle: a counting global allocator is armed only around the master's
//! cyclic calls (SYNC, poll with TPDOs / heartbeats / EMCY, finish_cycle with RPDO encode, the
//! 402 controllers), over 10 000 cycles after a real boot to operation enabled. Only the test's
//! own thread is counted (as in the runtime's test): the test harness's main thread may allocate
//! meanwhile (output capture), which says nothing about the master.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use uwml_can::Frame;
use uwml_canopen::master::{BootOptions, BootPhase};

struct Counting;

static ARMED: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicU64 = AtomicU64::new(0);
thread_local! {
    /// Set on the thread that runs the master.
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn counts() -> bool {
    ARMED.load(Ordering::Relaxed) && COUNTED.try_with(|c| c.get()).unwrap_or(false)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if counts() {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if counts() {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn no_heap_allocation_per_cycle() {
    COUNTED.with(|c| c.set(true));
    let mut b = common::Bench::new(&[1, 2, 3]);
    b.master.start_boot(BootOptions::default(), 0, &mut b.out);
    for _ in 0..5000 {
        b.cyclic = matches!(
            b.master.boot_phase(),
            BootPhase::Starting | BootPhase::Enabling | BootPhase::Done
        );
        if b.master.boot_phase() == BootPhase::Done {
            break;
        }
        b.step();
    }
    assert_eq!(b.master.boot_phase(), BootPhase::Done);

    // The cycle's inputs, built before arming: TPDO1 of each drive, a heartbeat and an EMCY now
    // and then, a statusword TPDO2 change.
    let tpdo1: [Frame; 3] = core::array::from_fn(|k| {
        Frame::new(
            0x181 + k as u32,
            &[0x10, 0x27, 0, 0, 0xF6, 0xFF, 0xFF, 0xFF],
        )
        .unwrap()
    });
    let hb = Frame::new(0x702, &[0x05]).unwrap();
    let emcy = Frame::new(0x083, &[0x10, 0x23, 0x03, 0, 0, 0, 0, 0]).unwrap();
    let sw = Frame::new(0x281, &[0x37, 0x02]).unwrap();
    let torque = [1.0, -2.0, 3.0];
    let mut t = b.now_us;
    let mut rx = [Frame::default(); 6];
    let mut cycles = 0u64;
    let mut frames_out = 0usize;

    ALLOCS.store(0, Ordering::SeqCst);
    for k in 0..10_000u64 {
        let mut n = 3;
        rx[..3].copy_from_slice(&tpdo1);
        if k % 100 == 0 {
            rx[n] = hb;
            n += 1;
        }
        if k % 1000 == 500 {
            rx[n] = emcy;
            n += 1;
        }
        if k % 777 == 0 {
            rx[n] = sw;
            n += 1;
        }
        ARMED.store(true, Ordering::SeqCst);
        b.out.clear();
        if k % 2 == 0 {
            b.master.on_sync(t, &mut b.out);
        } else {
            b.master.on_sync_stamped(t, t, &mut b.out);
        }
        b.master.poll(t + 300, &rx[..n], &mut b.out);
        let complete = b.master.feedback_complete();
        b.master.finish_cycle(&torque, &mut b.out);
        frames_out += b.out.frames.len();
        ARMED.store(false, Ordering::SeqCst);
        assert!(complete);
        cycles += 1;
        t += 1000;
    }
    let allocs = ALLOCS.load(Ordering::SeqCst);
    println!("{cycles} cycles, {frames_out} frames sent, {allocs} heap allocations in the cycle");
    assert_eq!(allocs, 0);
    // The counter works: an allocation while armed is counted.
    ARMED.store(true, Ordering::SeqCst);
    let v: Vec<u8> = Vec::with_capacity(16);
    ARMED.store(false, Ordering::SeqCst);
    drop(v);
    assert_eq!(ALLOCS.load(Ordering::SeqCst), 1);
    assert!(frames_out >= 40_000);
}
