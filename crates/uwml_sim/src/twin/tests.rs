use super::*;

/// The committed prior, compiled in for the tests.
const PRIOR: &str = include_str!("../../../../scenarios/twin.prior.toml");

fn short(mut p: TwinParams) -> TwinParams {
    p.duration_s = 0.6;
    p.window_t0_s = 0.1;
    p.window_t1_s = 0.6;
    p
}

#[test]
fn prior_parses_and_validates() {
    let p = TwinParams::from_toml_str(PRIOR).unwrap();
    assert_eq!(p.gear_ratio, 160.0);
    assert_eq!(p.position_on_output, [1.0, 0.0, 1.0]);
    assert_eq!(p.effects, TwinEffects::ALL);
}

#[test]
fn file_errors_name_key_unit_and_range() {
    let bad = PRIOR.replace("delay_s = 0.002", "delay_s = 0.5");
    let e = TwinParams::from_toml_str(&bad).unwrap_err();
    let msg = std::format!("{e}");
    assert!(msg.contains("transport.delay_s"), "{msg}");
    assert!(msg.contains("[s]") && msg.contains("[0, 0.01]"), "{msg}");
    let missing = PRIOR.replace("jitter_s = 0.0001", "");
    assert_eq!(
        TwinParams::from_toml_str(&missing).unwrap_err(),
        TwinFileError::Missing {
            field: "transport.jitter_s"
        }
    );
    let unknown = PRIOR.replace("[mass]", "[mass]\nfoo = 1");
    assert!(matches!(
        TwinParams::from_toml_str(&unknown).unwrap_err(),
        TwinFileError::UnknownKey { key: "foo", .. }
    ));
}

#[test]
fn same_seed_same_bits_other_seed_differs() {
    let p = short(TwinParams::from_toml_str(PRIOR).unwrap());
    let run = |seed| {
        let mut trace = [0.0f64; 3];
        let s = run_twin(&p, TwinController::Smc, seed, |_, q, _, _| {
            for j in 0..3 {
                trace[j] += q[j];
            }
        })
        .unwrap();
        (s.metrics.overall.foot(), trace)
    };
    let (a, ta) = run(1);
    let (b, tb) = run(1);
    let (c, _) = run(2);
    assert_eq!(a, b);
    assert_eq!(ta.map(f64::to_bits), tb.map(f64::to_bits));
    assert_ne!(a, c);
}

#[test]
fn plant_knows_no_controller_same_torque_same_trajectory() {
    // The plant is driven by a torque sequence only: replaying one gives the same states.
    let p = TwinParams::from_toml_str(PRIOR).unwrap();
    let plant = TwinPlant::new(&p).unwrap();
    let q0 = [0.3, 0.2, -0.4];
    let go = || {
        let mut x = plant.initial_state(&q0, &[0.0; 3]);
        for k in 0..200 {
            let tau = [10.0 * (k as f64 * 0.01).sin(), 120.0, 40.0];
            assert!(plant.step_period(k as f64 * 1e-3, &mut x, |_| tau));
        }
        x
    };
    assert_eq!(go(), go());
}

#[test]
fn every_effect_can_be_switched_off() {
    let base = short(TwinParams::from_toml_str(PRIOR).unwrap());
    for name in TwinEffects::NAMES {
        let mut p = base;
        p.set_effect(name, false).unwrap();
        run_twin(&p, TwinController::AstSmcEso, 1, |_, _, _, _| {}).unwrap();
    }
}

#[test]
fn multirate_matches_the_10x_reference_within_1_percent() {
    // A calm loop (SMC with λ1 × 0.1 and δ × 10: Table 6's chatter on the twin is chaotic, so
    // no integration scheme can be compared on it): the 9 foot numbers of the multi-rate
    // scheme against every term at 10× finer steps.
    let mut p = TwinParams::from_toml_str(PRIOR).unwrap();
    p.duration_s = 4.0;
    p.window_t0_s = 1.0;
    p.window_t1_s = 4.0;
    let mut smc = uwml_core::control::SmcParams::table6();
    smc.lambda1 = smc.lambda1.map(|x| 0.1 * x);
    smc.delta = smc.delta.map(|x| 10.0 * x);
    let params = AnyParams::Smc(smc);
    let fast = run_twin_with(&p, &params, 1, |_, _, _, _| {}).unwrap();
    let mut r = p;
    r.fast_substeps = 10.0 * p.fast_substeps;
    r.slow_every_substep = true;
    let reference = run_twin_with(&r, &params, 1, |_, _, _, _| {}).unwrap();
    let (a, b) = (
        fast.metrics.overall.foot(),
        reference.metrics.overall.foot(),
    );
    for (x, y) in [(a.me, b.me), (a.mu_e, b.mu_e), (a.sigma_e, b.sigma_e)] {
        for j in 0..3 {
            assert!((x[j] / y[j] - 1.0).abs() < 0.01, "{x:?} vs {y:?}");
        }
    }
    assert_eq!(fast.saturated_fraction, 0.0);
}
