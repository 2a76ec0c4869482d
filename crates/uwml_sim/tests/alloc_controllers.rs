//! Zero heap allocations per step: 10⁵ steps of every controller (`step` and `step_into`), and a closed-loop run of the
//! `paper-sim` scenario, under a counting global allocator. Only allocations made by this
//! thread while counting is switched on are counted, so the test harness's own threads do not
//! disturb the figure.
#![allow(unsafe_code)] // a GlobalAlloc impl is unsafe by definition; the core itself forbids it

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use uwml_core::control::{
    AfsmcParams, AnyParams, AstSmcEsoParams, Controller, Reference, SmcEsoParams, SmcParams,
};
use uwml_core::leg::LegParams;
use uwml_core::traj::Gait;
use uwml_sim::scenario::PAPER_SIM;
use uwml_sim::sim::run_scenario;

struct Counting;
thread_local! {
    // Both per thread: tests run in parallel threads, each counts only its own allocations.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCS.with(|n| n.set(n.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCS.with(|n| n.set(n.get() + 1));
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn counted<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let before = ALLOCS.with(|n| n.get());
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (r, ALLOCS.with(|n| n.get()) - before)
}

#[test]
fn the_counter_counts() {
    let (_v, n) = counted(|| std::hint::black_box(vec![1u8; 16]));
    assert!(n >= 1);
}

#[test]
fn every_controller_steps_1e5_times_without_allocating() {
    let leg = LegParams::paper();
    let gait = Gait::paper();
    // Precompute the inputs so only the steps run under the counter.
    let refs: Vec<Reference> = (0..1000)
        .map(|k| {
            let j = gait.joint_ref(k as f64 * 8e-3).unwrap();
            Reference {
                q: j.q,
                dq: j.dq,
                ddq: j.ddq,
            }
        })
        .collect();
    let mut limited = AstSmcEsoParams::table6();
    limited.tau_max = Some([50.0, 300.0, 100.0]);
    limited.delay_periods = 1;
    let all = [
        (
            "ASTSMC-ESO",
            AnyParams::AstSmcEso(AstSmcEsoParams::table3()),
        ),
        ("ASTSMC-ESO limited+delay", AnyParams::AstSmcEso(limited)),
        ("SMC-ESO", AnyParams::SmcEso(SmcEsoParams::table6())),
        ("SMC", AnyParams::Smc(SmcParams::table6())),
        ("AFSMC", AnyParams::Afsmc(AfsmcParams::table6())),
    ];
    for (name, p) in all {
        let mut c = p.build(leg).unwrap();
        let mut out = c.step(&refs[0].q, &refs[0].dq, &refs[0]);
        let (sum, n) = counted(|| {
            let mut sum = 0.0;
            for k in 0..100_000usize {
                let r = &refs[k % refs.len()];
                // measurement slightly off the reference so the switching terms act
                let q = [r.q[0] + 1e-4, r.q[1] - 2e-4, r.q[2] + 3e-5];
                // both entries: `step` and the in-place `step_into`
                if k % 2 == 0 {
                    out = c.step(&q, &r.dq, r);
                } else {
                    c.step_into(&q, &r.dq, r, &mut out);
                }
                sum += out.tau[1];
            }
            c.reset();
            sum
        });
        assert!(sum.is_finite());
        assert_eq!(n, 0, "{name}: {n} heap allocations in 1e5 steps");
    }
}

#[test]
fn the_closed_loop_runner_does_not_allocate() {
    let (r, n) = counted(|| {
        run_scenario(
            &PAPER_SIM,
            &AnyParams::AstSmcEso(AstSmcEsoParams::table3()),
            Some(5.0),
            0,
            |rec| {
                std::hint::black_box(rec.out.tau);
            },
        )
    });
    let s = r.unwrap();
    assert_eq!(s.n_steps, 5000);
    assert_eq!(n, 0, "{n} heap allocations in a 5 s closed-loop run");
}
