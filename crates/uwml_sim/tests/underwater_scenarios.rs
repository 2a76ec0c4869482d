//! Closed-loop check: `paper-sim-uw` with Table 3 keeps the paper's accuracy
//! (max joint error ≤ 1e-5 rad, max foot error ≤ 1e-2 mm per axis over 2–100 s), and the
//! emulated `paper-experiment` runs every controller, reproducibly for a seed.
//!
//! Run with `--nocapture` to see the figures (informational).

use uwml_core::control::{AfsmcParams, AnyParams, AstSmcEsoParams, SmcEsoParams, SmcParams};
use uwml_sim::rig::{bench_scenario, BenchParams, BenchSetup, Effects};
use uwml_sim::scenario::{by_name, PAPER_EXPERIMENT, PAPER_SIM_UW};
use uwml_sim::sim::run_scenario;

#[test]
fn paper_sim_uw_table3_meets_the_papers_accuracy() {
    let s = run_scenario(
        &PAPER_SIM_UW,
        &AnyParams::AstSmcEso(AstSmcEsoParams::table3()),
        None,
        0,
        |_| {},
    )
    .expect("paper-sim-uw runs");
    assert_eq!(s.n_steps, 100_000);
    let m = s.metrics.overall;
    println!(
        "paper-sim-uw: joint err max {:?} rad, foot Me {:?} mm",
        m.joint_err_max,
        m.foot().me
    );
    for i in 0..3 {
        assert!(
            m.joint_err_max[i] <= 1e-5,
            "joint {} {}",
            i + 1,
            m.joint_err_max[i]
        );
        assert!(m.foot().me[i] <= 1e-2, "foot axis {} {}", i, m.foot().me[i]);
    }
    assert!(by_name("paper-sim-uw").is_some() && by_name("paper-experiment").is_some());
}

/// docs/scenarios.md: with the added mass in the plant only (not in Mn), an independent implementation
/// finds ≈ 1.04e-5 rad — the choice matters. Same loop as `paper-sim-uw` with the nominal's
/// added mass switched off.
#[test]
fn paper_sim_uw_without_added_mass_in_mn_matches_the_documented_figure() {
    use uwml_core::leg::LegParams;
    use uwml_core::traj::Gait;
    use uwml_core::underwater::*;
    use uwml_sim::plant::{PaperConditions, PlantState, RigidPlant};
    use uwml_sim::sim::{run_closed_loop, IdealActuator, IdealSensor, LoopConfig};
    use uwml_sim::UnderwaterPlant;

    let leg = LegParams::paper();
    let env = Environment::DEPTH_1000M;
    let uw = UnderwaterParams::DEFAULT;
    let plant = UnderwaterPlant::new(
        RigidPlant {
            leg,
            conditions: PaperConditions::paper(),
        },
        uw,
        Terms::ALL,
        [0.0; 3],
        env,
    )
    .unwrap();
    let terms = Terms {
        added_mass: false,
        ..Terms::ALL
    };
    let nominal = UnderwaterNominal::new(leg, uw, NominalSplit::DEFAULT, terms, env).unwrap();
    let resolved = uwml_sim::sim::with_run_options(
        &AnyParams::AstSmcEso(AstSmcEsoParams::table3()),
        &PAPER_SIM_UW,
    )
    .unwrap();
    let mut ctrl = resolved.build(nominal).unwrap();
    let cfg = LoopConfig {
        x0: PlantState {
            q: [0.294, 0.158, -0.105],
            dq: [0.0; 3],
        },
        n_steps: 100_000,
        h: 1e-3,
        substeps: 10,
    };
    let mut jmax = [0.0f64; 3];
    run_closed_loop(
        &mut ctrl,
        &plant,
        &mut IdealSensor,
        &mut IdealActuator::new(0),
        &Gait::paper(),
        &leg,
        &cfg,
        |r| {
            if r.t >= 2.0 {
                for i in 0..3 {
                    jmax[i] = jmax[i].max((r.reference.q[i] - r.q[i]).abs());
                }
            }
        },
    )
    .unwrap();
    let worst = jmax.iter().cloned().fold(0.0, f64::max);
    println!("added mass in the plant only: joint err max {jmax:?} rad");
    assert!((worst - 1.04e-5).abs() < 0.05 * 1.04e-5, "{worst}");
}

fn controllers() -> [(&'static str, AnyParams); 4] {
    [
        ("SMC", AnyParams::Smc(SmcParams::table6())),
        ("AFSMC", AnyParams::Afsmc(AfsmcParams::table6())),
        ("SMC-ESO", AnyParams::SmcEso(SmcEsoParams::table6())),
        (
            "ASTSMC-ESO",
            AnyParams::AstSmcEso(AstSmcEsoParams::table6()),
        ),
    ]
}

#[test]
fn paper_experiment_runs_every_controller_reproducibly() {
    let dur = Some(10.0);
    for (name, p) in controllers() {
        let mut taus = Vec::new();
        let a = run_scenario(&PAPER_EXPERIMENT, &p, dur, 1, |r| taus.push(r.tau_applied)).unwrap();
        let mut i = 0;
        let mut same = true;
        let b = run_scenario(&PAPER_EXPERIMENT, &p, dur, 1, |r| {
            same &= r.tau_applied == taus[i];
            i += 1;
        })
        .unwrap();
        assert!(same, "{name}: same seed must give identical torques");
        assert_eq!(a.metrics.overall.foot(), b.metrics.overall.foot());
        let c = run_scenario(&PAPER_EXPERIMENT, &p, dur, 2, |_| {}).unwrap();
        assert_ne!(
            a.metrics.overall.foot(),
            c.metrics.overall.foot(),
            "{name}: another seed gives other noise"
        );
        // The bench imposes its run options: one period of delay and the drive limit.
        assert_eq!(a.params.h(), 0.001);
        let f = a.metrics.overall.foot();
        println!(
            "{name}: Me {:?} mu {:?} sigma {:?} mm",
            f.me, f.mu_e, f.sigma_e
        );
        for k in 0..3 {
            assert!(
                f.me[k].is_finite() && f.me[k] < 50.0,
                "{name} Me {:?}",
                f.me
            );
        }
    }
}

#[test]
fn bench_applies_torque_limit_resolution_and_delay() {
    let params = BenchParams::paper_experiment().unwrap();
    let limit = params.drive.joint_torque_limit();
    let step = params.drive.torque_step();
    assert!((limit - 384.0).abs() < 1e-9 && (step - 0.192).abs() < 1e-12);
    for name in ["torque", "delay"] {
        let setup = BenchSetup {
            params,
            effects: Effects::only(name).unwrap(),
        };
        let sc = bench_scenario(setup);
        let mut applied = Vec::new();
        let mut commanded = Vec::new();
        run_scenario(
            &sc,
            &AnyParams::Smc(SmcParams::table6()),
            Some(0.2),
            1,
            |r| {
                applied.push(r.tau_applied);
                commanded.push(r.out.tau);
            },
        )
        .unwrap();
        if name == "torque" {
            for (a, c) in applied.iter().zip(&commanded) {
                for j in 0..3 {
                    let k = a[j] / step;
                    assert!((k - k.round()).abs() < 1e-9, "not on the per-mille grid");
                    assert!(a[j].abs() <= limit);
                    assert!((a[j] - c[j]).abs() <= 0.5 * step + 1e-12);
                }
            }
        } else {
            assert_eq!(applied[0], [0.0; 3]);
            for k in 1..applied.len() {
                assert_eq!(applied[k], commanded[k - 1]);
            }
        }
    }
}
