//! Zero heap allocations in the underwater models, the bench stages and a whole bench run
//! (counting global allocator): the 1 kHz paths never allocate.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use uwml_core::control::{AnyParams, AstSmcEsoParams};
use uwml_core::dynamics::NominalDynamics;
use uwml_core::leg::LegParams;
use uwml_core::underwater::*;
use uwml_sim::plant::PlantDynamics;
use uwml_sim::plant::RigidPlant;
use uwml_sim::rig::{BenchParams, Drive, JointSensors};
use uwml_sim::scenario::{PAPER_EXPERIMENT, PAPER_SIM_UW};
use uwml_sim::sim::run_scenario;
use uwml_sim::UnderwaterPlant;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only this thread's allocations count: the test harness allocates on its own threads
    // (output capture, timers) while a test runs.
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

fn underwater_models_and_bench_stages_do_not_allocate() {
    let leg = LegParams::paper();
    let env = Environment::DEPTH_1000M;
    let p = UnderwaterParams::DEFAULT;
    let nominal = UnderwaterNominal::new(leg, p, NominalSplit::DEFAULT, Terms::ALL, env).unwrap();
    let plant = UnderwaterPlant::new(RigidPlant::paper(), p, Terms::ALL, [2.56; 3], env).unwrap();
    let bench = BenchParams::paper_experiment().unwrap();
    let drive = Drive::new(&bench.drive, true, true);
    let mut sensors = JointSensors::new(&bench.sensor, 160.0, true, true, 1);
    let table =
        SpeedPressureTable::from_oil(&OilParams::DEFAULT, 2.0, &[-1.0, 0.0, 1.0], &[0.0, 20.0])
            .unwrap();
    let mut acc = 0.0;
    let before = ALLOCS.load(Ordering::SeqCst);
    for k in 0..1000 {
        let t = k as f64 * 1e-3;
        let q = [0.3 + 0.1 * t, 0.36, -0.28];
        let dq = [0.1, -0.2, 0.3 * t];
        let m = nominal.mass_matrix(&q);
        let b = NominalDynamics::bias(&nominal, &q, &dq);
        let pm = PlantDynamics::mass_matrix(&plant, t, &q);
        let pb = PlantDynamics::bias(&plant, t, &q, &dq);
        let h = hydro_terms(&p.hydro, &q, &dq, Quadrature::Strips(16), Terms::ALL);
        let tau = drive.apply(&pb);
        let (qm, dqm) = sensors.measure(&q, &dq);
        acc += m[1][1]
            + b[1]
            + pm[2][2]
            + h.drag[0]
            + tau[1]
            + qm[0]
            + dqm[2]
            + table.eval(dq[0], 10.0);
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    assert!(acc.is_finite());
    assert_eq!(
        after - before,
        0,
        "allocations in the underwater/bench hot paths"
    );
}

fn underwater_and_bench_runs_do_not_allocate() {
    let params = AnyParams::AstSmcEso(AstSmcEsoParams::table6());
    for sc in [&PAPER_SIM_UW, &PAPER_EXPERIMENT] {
        let mut n = 0u64;
        let before = ALLOCS.load(Ordering::SeqCst);
        run_scenario(sc, &params, Some(0.5), 1, |_| n += 1).unwrap();
        let after = ALLOCS.load(Ordering::SeqCst);
        assert_eq!(n, 500);
        assert_eq!(after - before, 0, "{}: allocations during the run", sc.name);
    }
}

/// One test function: the allocation counter is global, so parallel tests would see each other.
#[test]
fn no_allocations() {
    COUNT_HERE.with(|c| c.set(true));
    underwater_models_and_bench_stages_do_not_allocate();
    underwater_and_bench_runs_do_not_allocate();
    COUNT_HERE.with(|c| c.set(false));
}
