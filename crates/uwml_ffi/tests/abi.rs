//! The ABI's documented behaviour: error codes for null pointers, uninitialised states,
//! non-finite inputs and every invalid parameter; the torque always finite; bumpless parameter
//! changes; the underwater terms; diagnostics; reset.

use core::ptr::{null, null_mut};
use std::ffi::CStr;
use uwml_core::control::{AstSmcEso, AstSmcEsoParams, ControlOutput, Controller, Reference};
use uwml_core::leg::{LegParams, RigidLeg};
use uwml_core::underwater::{
    Environment, NominalSplit, Terms, UnderwaterNominal, UnderwaterParams,
};
use uwml_ffi::*;

fn new_state() -> Box<UwmlAstSmcEso> {
    Box::new(UwmlAstSmcEso {
        _opaque: [0; UWML_ASTSMC_ESO_WORDS],
    })
}

fn table3() -> UwmlAstSmcEsoParams {
    let mut p = core::mem::MaybeUninit::<UwmlAstSmcEsoParams>::uninit();
    // SAFETY (test): valid out pointer.
    assert_eq!(
        unsafe { uwml_astsmc_eso_params_table3(p.as_mut_ptr()) },
        UWML_OK
    );
    // SAFETY (test): written by the call.
    unsafe { p.assume_init() }
}

const Q: [f64; 3] = [0.3, 0.2, -0.1];
const DQ: [f64; 3] = [0.1, -0.2, 0.05];
const QR: [f64; 3] = [0.31, 0.19, -0.12];
const Z: [f64; 3] = [0.0; 3];

fn step(c: &mut UwmlAstSmcEso, q: &[f64; 3], dq: &[f64; 3], qr: &[f64; 3]) -> (i32, [f64; 3]) {
    let mut tau = [f64::NAN; 3];
    // SAFETY (test): valid pointers to locals.
    let rc = unsafe {
        uwml_astsmc_eso_step(
            c,
            q.as_ptr(),
            dq.as_ptr(),
            qr.as_ptr(),
            Z.as_ptr(),
            Z.as_ptr(),
            tau.as_mut_ptr(),
        )
    };
    (rc, tau)
}

#[test]
fn version_and_messages() {
    assert_eq!(
        uwml_abi_version(),
        (UWML_ABI_VERSION_MAJOR << 16) | UWML_ABI_VERSION_MINOR
    );
    let codes = [
        UWML_OK,
        UWML_E_NULL,
        UWML_E_NOT_INITIALISED,
        UWML_E_INPUT_NOT_FINITE,
        UWML_E_OUTPUT_NOT_FINITE,
        UWML_E_OBSERVER_INIT,
        UWML_E_TERMS,
        UWML_E_PRESSURE,
        UWML_E_TEMPERATURE,
        UWML_E_CYCLE_TIME,
        UWML_E_INTERNAL,
    ];
    let mut seen = std::collections::HashSet::new();
    for c in codes
        .into_iter()
        .chain(UWML_E_PARAM_H..=UWML_E_PARAM_THETA_MAX)
    {
        // SAFETY (test): the function returns a static NUL-terminated string.
        let m = unsafe { CStr::from_ptr(uwml_error_message(c)) }
            .to_str()
            .unwrap();
        assert!(!m.is_empty() && m != "unknown error code", "code {c}");
        assert!(seen.insert(m), "code {c} shares its message");
    }
    // SAFETY (test): as above.
    let unknown = unsafe { CStr::from_ptr(uwml_error_message(-77)) };
    assert_eq!(unknown.to_str().unwrap(), "unknown error code");
}

#[test]
fn null_pointers_and_uninitialised_states_are_refused() {
    let p = table3();
    let mut c = new_state();
    let mut tau = [f64::NAN; 3];
    // SAFETY (test): null or valid pointers only.
    unsafe {
        assert_eq!(uwml_astsmc_eso_init(null_mut(), &p), UWML_E_NULL);
        assert_eq!(uwml_astsmc_eso_init(&mut *c, null()), UWML_E_NULL);
        assert_eq!(uwml_astsmc_eso_params_table3(null_mut()), UWML_E_NULL);
        assert_eq!(
            uwml_astsmc_eso_step(
                null_mut(),
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                tau.as_mut_ptr()
            ),
            UWML_E_NULL
        );
        assert_eq!(tau, [0.0; 3], "tau is written (zero) on every error");
        assert_eq!(
            uwml_astsmc_eso_step(
                &mut *c,
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                null_mut()
            ),
            UWML_E_NULL
        );
        tau = [f64::NAN; 3];
        assert_eq!(
            uwml_astsmc_eso_step(
                &mut *c,
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                tau.as_mut_ptr()
            ),
            UWML_E_NOT_INITIALISED
        );
        assert_eq!(tau, [0.0; 3]);
        assert_eq!(
            uwml_astsmc_eso_set_params(&mut *c, &p),
            UWML_E_NOT_INITIALISED
        );
        assert_eq!(
            uwml_astsmc_eso_set_underwater(&mut *c, 0, 10.1, 2.0),
            UWML_E_NOT_INITIALISED
        );
        let mut d = core::mem::MaybeUninit::<UwmlDiagnostics>::uninit();
        assert_eq!(
            uwml_astsmc_eso_diagnostics(&*c, d.as_mut_ptr()),
            UWML_E_NOT_INITIALISED
        );
        uwml_astsmc_eso_reset(null_mut());
        uwml_astsmc_eso_reset(&mut *c);
        assert_eq!(uwml_astsmc_eso_init(&mut *c, &p), UWML_OK);
        assert_eq!(
            uwml_astsmc_eso_step(
                &mut *c,
                null(),
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                tau.as_mut_ptr()
            ),
            UWML_E_NULL
        );
        assert_eq!(uwml_astsmc_eso_diagnostics(&*c, null_mut()), UWML_E_NULL);
        // A state of another controller type is not mistaken for this one.
        let mut smc = Box::new(UwmlSmc {
            _opaque: [0; UWML_SMC_WORDS],
        });
        let mut sp = core::mem::MaybeUninit::<UwmlSmcParams>::uninit();
        uwml_smc_params_table6(sp.as_mut_ptr());
        assert_eq!(uwml_smc_init(&mut *smc, sp.as_ptr()), UWML_OK);
        let as_ast = (&mut *smc as *mut UwmlSmc).cast::<UwmlAstSmcEso>();
        assert_eq!(
            uwml_astsmc_eso_step(
                as_ast,
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                Q.as_ptr(),
                tau.as_mut_ptr()
            ),
            UWML_E_NOT_INITIALISED
        );
    }
}

#[test]
fn every_invalid_field_has_its_code_and_leaves_the_state_alone() {
    let good = table3();
    type Edit = fn(&mut UwmlAstSmcEsoParams);
    let cases: [(Edit, i32); 17] = [
        (|p| p.h = 0.0, UWML_E_PARAM_H),
        (|p| p.h = f64::NAN, UWML_E_PARAM_H),
        (|p| p.omega0 = -1.0, UWML_E_PARAM_OMEGA0),
        (|p| p.lambda1[2] = 0.0, UWML_E_PARAM_LAMBDA1),
        (|p| p.k10[0] = f64::INFINITY, UWML_E_PARAM_K10),
        (|p| p.k20[1] = -2.0, UWML_E_PARAM_K20),
        (|p| p.alpha0[0] = 0.0, UWML_E_PARAM_ALPHA0),
        (|p| p.beta0[0] = 0.0, UWML_E_PARAM_BETA0),
        (|p| p.t_lp[0] = 0.0, UWML_E_PARAM_T_LP),
        (|p| p.a[0] = 0.0, UWML_E_PARAM_A),
        (|p| p.l0[0] = 0.0, UWML_E_PARAM_L0),
        (|p| p.rho0[0] = 0.0, UWML_E_PARAM_RHO0),
        (|p| p.gamma[0] = 0.0, UWML_E_PARAM_GAMMA),
        (|p| p.delta0[0] = -1.0, UWML_E_PARAM_DELTA0),
        (|p| p.epsilon[0] = 0.0, UWML_E_PARAM_EPSILON),
        (|p| p.tau_max[1] = f64::NAN, UWML_E_PARAM_TAU_MAX),
        (|p| p.observer_init = 2, UWML_E_OBSERVER_INIT),
    ];
    let mut c = new_state();
    // SAFETY (test): valid pointers.
    unsafe {
        assert_eq!(uwml_astsmc_eso_init(&mut *c, &good), UWML_OK);
    }
    let before = step(&mut c, &Q, &DQ, &QR);
    for (edit, code) in cases {
        let mut p = good;
        edit(&mut p);
        let mut fresh = new_state();
        // SAFETY (test): valid pointers.
        unsafe {
            assert_eq!(uwml_astsmc_eso_init(&mut *fresh, &p), code);
            assert_eq!(uwml_astsmc_eso_set_params(&mut *c, &p), code);
        }
    }
    let mut p = good;
    p.delay_periods = 2;
    // SAFETY (test): valid pointers.
    unsafe {
        assert_eq!(
            uwml_astsmc_eso_set_params(&mut *c, &p),
            UWML_E_PARAM_DELAY_PERIODS
        )
    };
    // The rejected changes did not touch the controller: it steps as an untouched one does.
    let mut twin = new_state();
    // SAFETY (test): valid pointers.
    unsafe { uwml_astsmc_eso_init(&mut *twin, &good) };
    assert_eq!(step(&mut twin, &Q, &DQ, &QR), before);
    assert_eq!(step(&mut c, &Q, &DQ, &QR), step(&mut twin, &Q, &DQ, &QR));
}

#[test]
fn non_finite_inputs_give_zero_torque_and_keep_the_state() {
    let mut c = new_state();
    let mut twin = new_state();
    // SAFETY (test): valid pointers.
    unsafe {
        uwml_astsmc_eso_init(&mut *c, &table3());
        uwml_astsmc_eso_init(&mut *twin, &table3());
    }
    step(&mut c, &Q, &DQ, &QR);
    step(&mut twin, &Q, &DQ, &QR);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let (rc, tau) = step(&mut c, &[0.3, bad, 0.0], &DQ, &QR);
        assert_eq!((rc, tau), (UWML_E_INPUT_NOT_FINITE, [0.0; 3]));
        let (rc, tau) = step(&mut c, &Q, &DQ, &[bad, 0.0, 0.0]);
        assert_eq!((rc, tau), (UWML_E_INPUT_NOT_FINITE, [0.0; 3]));
    }
    let mut d = core::mem::MaybeUninit::<UwmlDiagnostics>::uninit();
    // SAFETY (test): valid pointers; written on success.
    let d = unsafe {
        assert_eq!(uwml_astsmc_eso_diagnostics(&*c, d.as_mut_ptr()), UWML_OK);
        d.assume_init()
    };
    assert_eq!(
        (d.input_fault, d.last_code, d.steps),
        (1, UWML_E_INPUT_NOT_FINITE, 7)
    );
    assert_eq!(step(&mut c, &Q, &DQ, &QR), step(&mut twin, &Q, &DQ, &QR));
    // Finite but absurd inputs (beyond the core's input bounds): refused like a NaN — zero
    // torque, the input code, and the state unchanged (the next step equals the twin's).
    let (rc, tau) = step(&mut c, &[1e300, -1e300, 1e300], &[1e300; 3], &QR);
    assert!(tau.iter().all(|t| t.is_finite()));
    assert_eq!((rc, tau), (UWML_E_INPUT_NOT_FINITE, [0.0; 3]));
    assert_eq!(step(&mut c, &Q, &DQ, &QR), step(&mut twin, &Q, &DQ, &QR));
}

#[test]
fn set_params_is_bumpless_and_tau_max_infinity_means_no_limit() {
    // Same parameters set mid-run: the run continues exactly as without the call.
    let mut a = new_state();
    let mut b = new_state();
    let p = table3();
    // SAFETY (test): valid pointers.
    unsafe {
        uwml_astsmc_eso_init(&mut *a, &p);
        uwml_astsmc_eso_init(&mut *b, &p);
    }
    for k in 0..50 {
        let q = [0.3 + 1e-3 * k as f64, 0.2, -0.1];
        if k == 25 {
            // SAFETY (test): valid pointers.
            assert_eq!(unsafe { uwml_astsmc_eso_set_params(&mut *a, &p) }, UWML_OK);
        }
        assert_eq!(step(&mut a, &q, &DQ, &QR), step(&mut b, &q, &DQ, &QR));
    }
    // New gains take effect at the next step, from the kept state (not from a reset).
    let mut p2 = p;
    p2.k10 = [24.0, 40.0, 8.0];
    let mut r = new_state();
    // SAFETY (test): valid pointers.
    unsafe {
        uwml_astsmc_eso_set_params(&mut *a, &p2);
        uwml_astsmc_eso_init(&mut *r, &p2);
    }
    let mut got = core::mem::MaybeUninit::<UwmlAstSmcEsoParams>::uninit();
    // SAFETY (test): valid pointers.
    unsafe { uwml_astsmc_eso_get_params(&*a, got.as_mut_ptr()) };
    // SAFETY (test): written by the call.
    assert_eq!(unsafe { got.assume_init() }, p2);
    assert_ne!(step(&mut a, &Q, &DQ, &QR), step(&mut r, &Q, &DQ, &QR));
    // tau_max: one finite joint limits that joint only; INFINITY everywhere = unlimited.
    let mut lim = p;
    lim.tau_max = [f64::INFINITY, 1.0, f64::INFINITY];
    let mut l = new_state();
    let mut u = new_state();
    // SAFETY (test): valid pointers.
    unsafe {
        uwml_astsmc_eso_init(&mut *l, &lim);
        uwml_astsmc_eso_init(&mut *u, &p);
    }
    step(&mut l, &Q, &DQ, &QR);
    step(&mut u, &Q, &DQ, &QR);
    let (_, tl) = step(&mut l, &[0.2, 0.1, 0.0], &DQ, &QR);
    let (_, tu) = step(&mut u, &[0.2, 0.1, 0.0], &DQ, &QR);
    assert!(
        tu[1].abs() > 1.0,
        "the test point must need more than 1 N·m on joint 2"
    );
    assert_eq!((tl[0], tl[1].abs(), tl[2]), (tu[0], 1.0, tu[2]));
}

#[test]
fn underwater_terms_match_the_core_model_and_reject_bad_operating_points() {
    let p = table3();
    let mut c = new_state();
    // SAFETY (test): valid pointers.
    unsafe {
        uwml_astsmc_eso_init(&mut *c, &p);
        assert_eq!(
            uwml_astsmc_eso_set_underwater(&mut *c, 64, 10.1, 2.0),
            UWML_E_TERMS
        );
        assert_eq!(
            uwml_astsmc_eso_set_underwater(&mut *c, UWML_TERMS_ALL, 121.0, 2.0),
            UWML_E_PRESSURE
        );
        assert_eq!(
            uwml_astsmc_eso_set_underwater(&mut *c, UWML_TERMS_ALL, 10.1, f64::NAN),
            UWML_E_TEMPERATURE
        );
        assert_eq!(
            uwml_astsmc_eso_set_underwater(&mut *c, UWML_TERMS_ALL, 20.0, 5.0),
            UWML_OK
        );
    }
    let env = Environment {
        pressure_mpa: 20.0,
        temperature_c: 5.0,
    };
    let model = UnderwaterNominal::new(
        RigidLeg::new(LegParams::paper()),
        UnderwaterParams::DEFAULT,
        NominalSplit::DEFAULT,
        Terms::ALL,
        env,
    )
    .unwrap();
    let mut rust = AstSmcEso::new(p.to_core().unwrap(), model).unwrap();
    let mut o = ControlOutput {
        tau: [0.0; 3],
        tau_unlimited: [0.0; 3],
        s: [0.0; 3],
        x_hat: [[0.0; 3]; 3],
        l_gain: [0.0; 3],
        saturated: [false; 3],
        input_fault: false,
    };
    for k in 0..20 {
        let q = [0.3, 0.2 + 1e-3 * k as f64, -0.1];
        rust.step_into(
            &q,
            &DQ,
            &Reference {
                q: QR,
                dq: Z,
                ddq: Z,
            },
            &mut o,
        );
        let (rc, tau) = step(&mut c, &q, &DQ, &QR);
        assert_eq!(rc, UWML_OK);
        assert_eq!(tau.map(f64::to_bits), o.tau.map(f64::to_bits));
    }
    let mut d = core::mem::MaybeUninit::<UwmlDiagnostics>::uninit();
    // SAFETY (test): valid pointers; written on success.
    let d = unsafe {
        uwml_astsmc_eso_diagnostics(&*c, d.as_mut_ptr());
        d.assume_init()
    };
    assert_eq!(
        (d.underwater_terms, d.pressure_mpa, d.temperature_c),
        (UWML_TERMS_ALL, 20.0, 5.0)
    );
    assert_eq!(d.s, o.s);
    assert_eq!(d.x_hat, o.x_hat);
    assert_eq!(d.l_gain, o.l_gain);
    // Reset keeps parameters and terms, restarts the state.
    // SAFETY (test): valid pointers.
    unsafe { uwml_astsmc_eso_reset(&mut *c) };
    rust.reset();
    rust.step_into(
        &Q,
        &DQ,
        &Reference {
            q: QR,
            dq: Z,
            ddq: Z,
        },
        &mut o,
    );
    assert_eq!(step(&mut c, &Q, &DQ, &QR).1, o.tau);
}

#[test]
fn presets_are_the_core_tables() {
    let p = table3();
    assert_eq!(p.to_core().unwrap(), AstSmcEsoParams::table3());
    assert_eq!(p.tau_max, [f64::INFINITY; 3]);
    assert_eq!(p.observer_init, UWML_OBSERVER_INIT_MEASURED);
}

#[test]
fn the_baselines_validate_change_and_report_the_same_way() {
    let mut tau = [0.0; 3];
    let mut d = core::mem::MaybeUninit::<UwmlDiagnostics>::uninit();
    // SAFETY (test): valid pointers to boxed states and locals only.
    unsafe {
        let mut c = Box::new(UwmlSmcEso {
            _opaque: [0; UWML_SMC_ESO_WORDS],
        });
        let mut p = core::mem::MaybeUninit::<UwmlSmcEsoParams>::uninit();
        uwml_smc_eso_params_table3(p.as_mut_ptr());
        let mut p = p.assume_init();
        p.delta = [-1.0; 3];
        assert_eq!(uwml_smc_eso_init(&mut *c, &p), UWML_E_PARAM_DELTA);
        p.delta = [0.0; 3];
        assert_eq!(uwml_smc_eso_init(&mut *c, &p), UWML_OK);
        assert_eq!(
            uwml_smc_eso_step(
                &mut *c,
                Q.as_ptr(),
                DQ.as_ptr(),
                QR.as_ptr(),
                Z.as_ptr(),
                Z.as_ptr(),
                tau.as_mut_ptr()
            ),
            UWML_OK
        );
        p.lambda2 = [20.0; 3];
        assert_eq!(uwml_smc_eso_set_params(&mut *c, &p), UWML_OK);
        assert_eq!(
            uwml_smc_eso_set_underwater(&mut *c, UWML_TERM_SEAL | UWML_TERM_OIL, 10.1, 2.0),
            UWML_OK
        );
        assert_eq!(
            uwml_smc_eso_step(
                &mut *c,
                Q.as_ptr(),
                DQ.as_ptr(),
                QR.as_ptr(),
                Z.as_ptr(),
                Z.as_ptr(),
                tau.as_mut_ptr()
            ),
            UWML_OK
        );
        assert_eq!(uwml_smc_eso_diagnostics(&*c, d.as_mut_ptr()), UWML_OK);
        let dd = d.assume_init();
        assert_eq!(
            (dd.steps, dd.underwater_terms),
            (2, UWML_TERM_SEAL | UWML_TERM_OIL)
        );
        assert!(dd.x_hat[0].iter().all(|x| x.is_finite()) && dd.l_gain[0].is_nan());
        uwml_smc_eso_reset(&mut *c);

        let mut c = Box::new(UwmlSmc {
            _opaque: [0; UWML_SMC_WORDS],
        });
        let mut p = core::mem::MaybeUninit::<UwmlSmcParams>::uninit();
        uwml_smc_params_table6(p.as_mut_ptr());
        let mut p = p.assume_init();
        p.lambda_r[1] = f64::NAN;
        assert_eq!(uwml_smc_init(&mut *c, &p), UWML_E_PARAM_LAMBDA_R);
        p.lambda_r[1] = 180.0;
        p.delta = [0.0; 3];
        assert_eq!(uwml_smc_init(&mut *c, &p), UWML_E_PARAM_DELTA);
        p.delta = [0.1; 3];
        assert_eq!(uwml_smc_init(&mut *c, &p), UWML_OK);
        assert_eq!(
            uwml_smc_step(
                &mut *c,
                Q.as_ptr(),
                DQ.as_ptr(),
                QR.as_ptr(),
                Z.as_ptr(),
                Z.as_ptr(),
                tau.as_mut_ptr()
            ),
            UWML_OK
        );
        assert_eq!(uwml_smc_diagnostics(&*c, d.as_mut_ptr()), UWML_OK);
        assert!(d.assume_init().x_hat[0][0].is_nan(), "SMC has no observer");

        let mut c = Box::new(UwmlAfsmc {
            _opaque: [0; UWML_AFSMC_WORDS],
        });
        let mut p = core::mem::MaybeUninit::<UwmlAfsmcParams>::uninit();
        uwml_afsmc_params_table6(p.as_mut_ptr());
        let mut p = p.assume_init();
        p.widths[2] = 0.0;
        assert_eq!(uwml_afsmc_init(&mut *c, &p), UWML_E_PARAM_WIDTHS);
        p.widths[2] = 0.2;
        p.theta_max[0] = -1.0;
        assert_eq!(uwml_afsmc_init(&mut *c, &p), UWML_E_PARAM_THETA_MAX);
        p.theta_max[0] = 500.0;
        assert_eq!(uwml_afsmc_init(&mut *c, &p), UWML_OK);
        assert_eq!(
            uwml_afsmc_step(
                &mut *c,
                Q.as_ptr(),
                DQ.as_ptr(),
                QR.as_ptr(),
                Z.as_ptr(),
                Z.as_ptr(),
                tau.as_mut_ptr()
            ),
            UWML_OK
        );
        let mut got = core::mem::MaybeUninit::<UwmlAfsmcParams>::uninit();
        assert_eq!(uwml_afsmc_get_params(&*c, got.as_mut_ptr()), UWML_OK);
        assert_eq!(got.assume_init(), p);
        assert_eq!(
            uwml_afsmc_set_underwater(&mut *c, UWML_TERMS_ALL, -1.0, 2.0),
            UWML_E_PRESSURE
        );
    }
}
