//! Closed-loop check: `paper-sim` with Table 3 (docs/scenarios.md) reaches the paper's
//! accuracy — max joint error ≤ 1e-5 rad and max foot error ≤ 1e-2 mm per axis over 2–100 s —
//! and the baselines run the same scenario without diverging.
//!
//! Run with `--nocapture` to see the per-window figures and the wall time (informational only).

use uwml_core::control::{AfsmcParams, AnyParams, AstSmcEsoParams, SmcEsoParams, SmcParams};
use uwml_sim::scenario::PAPER_SIM;
use uwml_sim::sim::run_scenario;

#[test]
fn paper_sim_table3_meets_the_papers_accuracy() {
    let start = std::time::Instant::now();
    let mut peak_tau_start = [0.0f64; 3];
    let mut l_min = f64::INFINITY;
    let mut rho_seen = false;
    let s = run_scenario(
        &PAPER_SIM,
        &AnyParams::AstSmcEso(AstSmcEsoParams::table3()),
        None,
        0,
        |r| {
            if r.t < 2.0 {
                for i in 0..3 {
                    peak_tau_start[i] = peak_tau_start[i].max(r.out.tau[i].abs());
                }
            }
            for i in 0..3 {
                l_min = l_min.min(r.out.l_gain[i]);
            }
            rho_seen |= r.out.input_fault;
        },
    )
    .expect("paper-sim runs");
    let wall = start.elapsed();
    assert_eq!(s.n_steps, 100_000);
    let m = s.metrics.overall;
    println!(
        "paper-sim Table 3, observer_init=zero, {} steps, wall {:.3} s",
        s.n_steps,
        wall.as_secs_f64()
    );
    println!("  overall 2–100 s: joint err max {:?} rad, foot Me {:?} mm, mu {:?}, sigma {:?}, tau peak {:?}",
        m.joint_err_max, m.foot().me, m.foot().mu_e, m.foot().sigma_e, m.tau_peak);
    for w in s.metrics.windows() {
        println!("  [{:>5.1}, {:>5.1}] s: joint err max {:.3e} {:.3e} {:.3e} rad, foot Me {:.3e} {:.3e} {:.3e} mm, tau peak {:.1} {:.1} {:.1} N·m",
            w.window.t0, w.window.t1, w.joint_err_max[0], w.joint_err_max[1], w.joint_err_max[2],
            w.foot().me[0], w.foot().me[1], w.foot().me[2], w.tau_peak[0], w.tau_peak[1], w.tau_peak[2]);
    }
    println!(
        "  peak |tau| in 0–2 s: {:?} N·m; min L {:.4}",
        peak_tau_start, l_min
    );
    assert!(!rho_seen);
    for i in 0..3 {
        assert!(
            m.joint_err_max[i] <= 1e-5,
            "joint {} error {} rad",
            i + 1,
            m.joint_err_max[i]
        );
        assert!(
            m.foot().me[i] <= 1e-2,
            "axis {} foot error {} mm",
            i,
            m.foot().me[i]
        );
    }
    // L never falls below its floor ε = 0.1
    assert!(l_min >= 0.1 - 1e-15);
}

#[test]
fn paper_sim_baselines_run_and_stay_bounded() {
    let cases = [
        ("SMC-ESO", AnyParams::SmcEso(SmcEsoParams::table6())),
        ("SMC", AnyParams::Smc(SmcParams::table6())),
        ("AFSMC", AnyParams::Afsmc(AfsmcParams::table6())),
        (
            "ASTSMC-ESO Table 6",
            AnyParams::AstSmcEso(AstSmcEsoParams::table6()),
        ),
    ];
    for (name, p) in cases {
        let s = run_scenario(&PAPER_SIM, &p, Some(30.0), 0, |_| {}).expect(name);
        let m = s.metrics.overall;
        println!(
            "{name}: 2–30 s joint err max {:?} rad, foot Me {:?} mm",
            m.joint_err_max,
            m.foot().me
        );
        // All of them track the gait; the loose bound only guards against divergence.
        for i in 0..3 {
            assert!(
                m.joint_err_max[i] < 0.05,
                "{name} joint {} error {}",
                i + 1,
                m.joint_err_max[i]
            );
        }
    }
}
