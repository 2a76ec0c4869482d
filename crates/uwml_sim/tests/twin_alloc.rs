//! Zero heap allocations in a whole twin run (counting global allocator): the twin's 1 kHz
//! step — plant sub-steps, sensors, transport, controller, metrics — never allocates.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use uwml_sim::twin::{run_twin, TwinController, TwinParams};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only this thread's allocations count (the harness allocates on its own threads).
    static COUNT_HERE: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNT_HERE.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_twin_run_does_not_allocate() {
    let text = include_str!("../../../scenarios/twin.prior.toml");
    let mut p = TwinParams::from_toml_str(text).unwrap();
    p.duration_s = 1.0;
    p.window_t0_s = 0.2;
    p.window_t1_s = 1.0;
    let mut steps = 0u64;
    COUNT_HERE.with(|c| c.set(true));
    let before = ALLOCS.load(Ordering::SeqCst);
    for which in [
        TwinController::Smc,
        TwinController::Afsmc,
        TwinController::AstSmcEso,
    ] {
        run_twin(&p, which, 7, |_, _, _, _| steps += 1).unwrap();
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    COUNT_HERE.with(|c| c.set(false));
    assert_eq!(steps, 3000);
    assert_eq!(after - before, 0, "allocations during twin runs");
}
