//! The work of one run is bounded before its first step, and an empty metrics window is known
//! before the run (docs/api.md, "Limits").
use uwml_core::control::{AnyParams, AstSmcEsoParams};
use uwml_sim::scenario::PAPER_SIM;
use uwml_sim::sim::{plan_run, run_scenario, SimError, MAX_STEPS};

#[test]
fn too_many_steps_are_refused_before_the_first_step() {
    for h in [1e-9, 1e-300] {
        let p = AnyParams::AstSmcEso(AstSmcEsoParams {
            h,
            ..AstSmcEsoParams::table3()
        });
        let mut n = 0u64;
        let e = run_scenario(&PAPER_SIM, &p, None, 0, |_| n += 1).unwrap_err();
        assert!(matches!(e, SimError::TooManySteps { .. }), "{e}");
        assert_eq!(n, 0);
        let msg = e.to_string();
        assert!(msg.contains("chunks") && msg.len() < 300, "{msg}");
    }
    let p = AnyParams::AstSmcEso(AstSmcEsoParams::table3());
    let e = plan_run(&PAPER_SIM, &p, Some(1e6)).unwrap_err();
    assert!(matches!(e, SimError::TooManySteps { .. }));
    assert!(plan_run(&PAPER_SIM, &p, Some(MAX_STEPS as f64 * 1e-3)).is_ok());
}

#[test]
fn empty_and_cut_short_windows_are_known_before_the_run() {
    let p = AnyParams::AstSmcEso(AstSmcEsoParams::table3());
    let short = plan_run(&PAPER_SIM, &p, Some(1.0)).unwrap();
    assert!(short.metrics_empty);
    assert!(matches!(
        short.require_metrics(),
        Err(SimError::EmptyWindow { .. })
    ));
    let cut = plan_run(&PAPER_SIM, &p, Some(3.0)).unwrap();
    assert!(!cut.metrics_empty && cut.metrics_truncated);
    let full = plan_run(&PAPER_SIM, &p, None).unwrap();
    assert!(!full.metrics_empty && !full.metrics_truncated);
    let s = run_scenario(&PAPER_SIM, &p, Some(3.0), 0, |_| {}).unwrap();
    assert!(s.metrics_truncated && s.metrics.overall.foot_mm.n > 0);
}

#[test]
fn a_cancel_scope_stops_a_run_within_cancel_every_steps() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    use uwml_sim::sim::{CancelScope, CANCEL_EVERY};
    let p = AnyParams::AstSmcEso(AstSmcEsoParams::table3());
    let flag = Arc::new(AtomicBool::new(false));
    // Set from inside the run at step 5000: the run stops at the next look at the flag.
    {
        let _scope = CancelScope::enter(flag.clone());
        let mut n = 0u64;
        let e = run_scenario(&PAPER_SIM, &p, Some(20.0), 0, |_| {
            n += 1;
            if n == 5000 {
                flag.store(true, Ordering::Relaxed);
            }
        })
        .unwrap_err();
        assert!(matches!(e, SimError::Interrupted { .. }), "{e}");
        assert!((5000..=5000 + CANCEL_EVERY).contains(&n), "{n} steps");
        assert!(e.to_string().contains("interrupted at t = "), "{e}");
    }
    // Outside the scope the same flag does not apply: the run completes, as do runs on a thread
    // whose scope flag is clear; an inner scope ends by restoring the outer one.
    let s = run_scenario(&PAPER_SIM, &p, Some(3.0), 0, |_| {}).unwrap();
    assert_eq!(s.n_steps, 3000);
    let clear = Arc::new(AtomicBool::new(false));
    let _outer = CancelScope::enter(flag.clone());
    {
        let _inner = CancelScope::enter(clear);
        assert!(run_scenario(&PAPER_SIM, &p, Some(3.0), 0, |_| {}).is_ok());
    }
    let e = run_scenario(&PAPER_SIM, &p, Some(3.0), 0, |_| {}).unwrap_err();
    assert!(matches!(e, SimError::Interrupted { .. }));
}
