//! The cyclic phase allocates nothing: a counting allocator counts heap allocations made on
//! the runtime's thread while it runs cycles (boot and report excluded), over a full lock-step
//! gait against the simulated drives on mem:// (the plant runs on its own thread, not counted).
mod common;
use common::*;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;
static IN_CYCLE_ALLOCS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if uwml_rt::runtime::IN_CYCLES
            .try_with(|c| c.get())
            .unwrap_or(false)
        {
            IN_CYCLE_ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if uwml_rt::runtime::IN_CYCLES
            .try_with(|c| c.get())
            .unwrap_or(false)
        {
            IN_CYCLE_ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static A: Counting = Counting;

fn allocs_for(gait_s: &str) -> (u64, f64) {
    let dir = tmpdir(&format!("noalloc{gait_s}"));
    IN_CYCLE_ALLOCS.store(0, Ordering::Relaxed);
    let bus = format!("mem://noalloc{gait_s}");
    let (code, rep, _) = run_pair(
        &bus,
        &dir,
        &[],
        &[
            "--duration",
            gait_s,
            "--bus-log",
            dir.join("bus.log").to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{rep}");
    (
        IN_CYCLE_ALLOCS.load(Ordering::Relaxed),
        json_num(&rep, "total_cycles").unwrap(),
    )
}

/// Allocations do not grow with the number of cycles: a 1 s and an 8 s gait make the same
/// (one-time) number — e.g. the in-memory bus's receive queue of the plant growing once to its
/// working size — and at most a couple.
#[test]
fn no_allocation_per_cycle() {
    let (n1, c1) = allocs_for("1");
    let (n8, c8) = allocs_for("8");
    eprintln!(
        "heap allocations on the runtime thread: {n1} over {c1} cycles, {n8} over {c8} cycles"
    );
    assert_eq!(
        n1, n8,
        "allocations grow with the cycles: {n1} over {c1}, {n8} over {c8}"
    );
    assert!(n8 <= 2, "{n8} one-time allocations");
}
