//! Control laws against hand-written formulas: the φ sign of docs/control.md, the second adaptive
//! layer (34)/(36), the L floor, anti-windup, the observer's applied-torque bookkeeping under
//! delay (docs/discretisation.md), and parameter errors.

use uwml_core::control::{
    validate_gains, AfsmcParams, AstSmcEso, AstSmcEsoParams, Condition, Controller, ObserverInit,
    Reference, RunOptions, Smc, SmcEso, SmcEsoParams, SmcParams,
};
use uwml_core::dynamics::NominalDynamics;
use uwml_core::leg::LegParams;
use uwml_core::math::{mat_vec, Mat3, Vec3};
use uwml_core::traj::Gait;
use uwml_sim::plant::{PlantState, RigidPlant};
use uwml_sim::sim::{run_closed_loop, IdealActuator, IdealSensor, LoopConfig};

/// A constant nominal model, so the expected torque can be written out by hand.
#[derive(Clone, Copy, Debug)]
struct ConstModel {
    m: Mat3,
    b: Vec3,
}

impl NominalDynamics for ConstModel {
    fn mass_matrix(&self, _q: &Vec3) -> Mat3 {
        self.m
    }
    fn bias(&self, _q: &Vec3, _dq: &Vec3) -> Vec3 {
        self.b
    }
}

const MODEL: ConstModel = ConstModel {
    m: [[12.0, 0.5, -0.3], [0.5, 14.0, 4.0], [-0.3, 4.0, 4.5]],
    b: [1.0, 160.0, 2.5],
};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn phi_term_adds_plus_mn_ldot_over_l_times_s() {
    let p = AstSmcEsoParams::table3();
    let mut c = AstSmcEso::new(p, MODEL).unwrap();
    // Large |ueq| makes δ = L − |ueq|/(a β0) − ε < 0, so l̇ = +(ρ0 + ρ) > 0 and L̇ = l̇ (L = l0 > ε).
    c.state.ueq = [40.0, -40.0, 80.0];
    c.state.xi = [0.3, -0.2, 0.1];
    let q = [0.1, 0.2, -0.3];
    let dq = [0.01, -0.02, 0.03];
    let r = Reference {
        q: [0.1005, 0.199, -0.3002],
        dq: [0.02, -0.03, 0.01],
        ddq: [0.5, -0.4, 0.3],
    };
    for i in 0..3 {
        let a = c.adaptation(i);
        assert!(
            a.delta < 0.0 && a.l_dot > 0.0 && a.big_l_dot == a.l_dot,
            "{a:?}"
        );
    }
    let out = c.step(&q, &dq, &r);
    // Measured init: x̂3 = 0 at the first step.
    let mut acc = [0.0; 3];
    let mut v_plus = [0.0; 3]; // with −φ = +(L̇/L) s (docs/control.md)
    let mut v_minus = [0.0; 3]; // with the printed +φ
    for i in 0..3 {
        let e1 = r.q[i] - q[i];
        let e2 = r.dq[i] - dq[i];
        let s = e2 + p.lambda1[i] * e1;
        assert!(close(out.s[i], s, 1e-14));
        let big_l = p.l0[i];
        let l_dot = p.rho0[i];
        let base = big_l.sqrt() * p.alpha0[i] * s.abs().sqrt() * s.signum() + big_l * p.k10[i] * s
            - [0.3, -0.2, 0.1][i];
        v_plus[i] = base + l_dot / big_l * s;
        v_minus[i] = base - l_dot / big_l * s;
        acc[i] = r.ddq[i] + p.lambda1[i] * e2;
    }
    let tau_eq = mat_vec(&MODEL.m, &acc);
    let sw_plus = mat_vec(&MODEL.m, &v_plus);
    let sw_minus = mat_vec(&MODEL.m, &v_minus);
    for i in 0..3 {
        let expect = tau_eq[i] + MODEL.b[i] + sw_plus[i];
        assert!(
            close(out.tau[i], expect, 1e-12),
            "joint {}: {} vs {}",
            i + 1,
            out.tau[i],
            expect
        );
        let wrong = tau_eq[i] + MODEL.b[i] + sw_minus[i];
        assert!(
            !close(out.tau[i], wrong, 1e-6),
            "the printed +φ would give the same torque"
        );
    }
}

#[test]
fn l_floor_holds_and_ldot_is_zero_on_the_floor() {
    let p = AstSmcEsoParams::table3();
    let mut c = AstSmcEso::new(p, MODEL).unwrap();
    c.state.l = [-5.0, -0.4, -0.4]; // l0 + l = −4.5, 0.1 = ε, 0.1
    c.state.ueq = [0.0, 0.0, 0.0];
    for i in 0..3 {
        let a = c.adaptation(i);
        assert_eq!(a.l_gain, p.epsilon[i]);
        assert_eq!(a.big_l_dot, 0.0, "joint {}: L is held by the floor", i + 1);
    }
}

#[test]
fn second_layer_rho_grows_by_gamma_abs_delta_when_beyond_dead_zone() {
    let mut p = AstSmcEsoParams::table3();
    p.delta0 = [0.01; 3];
    let mut c = AstSmcEso::new(p, MODEL).unwrap();
    let a0: Vec<_> = (0..3).map(|i| c.adaptation(i)).collect();
    // initially δ = l0 − ε = 0.4 > δ0
    assert!(a0
        .iter()
        .all(|a| (a.delta - 0.4).abs() < 1e-15 && a.rho_dot > 0.0));
    let r = Reference {
        q: [0.0; 3],
        dq: [0.0; 3],
        ddq: [0.0; 3],
    };
    c.step(&[0.0; 3], &[0.0; 3], &r);
    for i in 0..3 {
        assert!(close(c.state.rho[i], p.h * p.gamma[i] * 0.4, 1e-14));
        // l moved by −(ρ0 + ρ(k)) sign δ with ρ(k) = 0 (no new values within the step)
        assert!(close(c.state.l[i], -p.h * p.rho0[i], 1e-14));
    }
    // and with the paper's dead zone it does not move
    let mut d = AstSmcEso::new(AstSmcEsoParams::table3(), MODEL).unwrap();
    d.step(&[0.0; 3], &[0.0; 3], &r);
    assert_eq!(d.state.rho, [0.0; 3]);
}

#[test]
fn second_layer_in_closed_loop_on_the_leg() {
    // δ0 small enough that |δ| > δ0 along the gait: ρ grows and accelerates L's adaptation,
    // and the loop still tracks.
    let leg = LegParams::paper();
    let mut p = AstSmcEsoParams::table3();
    p.delta0 = [0.05; 3];
    p.observer_init = ObserverInit::Measured;
    let mut c = AstSmcEso::new(p, leg).unwrap();
    let gait = Gait::paper();
    let r0 = gait.joint_ref(0.0).unwrap();
    let cfg = LoopConfig {
        x0: PlantState { q: r0.q, dq: r0.dq },
        n_steps: 8000,
        h: 1e-3,
        substeps: 4,
    };
    let mut worst: f64 = 0.0;
    let plant = RigidPlant::paper();
    // read ρ through the output of the next step: L's rate is visible as the change of L
    let mut last_l = [f64::NAN; 3];
    let mut max_l_rate: f64 = 0.0;
    run_closed_loop(
        &mut c,
        &plant,
        &mut IdealSensor,
        &mut IdealActuator::new(0),
        &gait,
        &leg,
        &cfg,
        |rec| {
            for i in 0..3 {
                worst = worst.max((rec.reference.q[i] - rec.q[i]).abs());
                if last_l[i].is_finite() {
                    max_l_rate = max_l_rate.max((rec.out.l_gain[i] - last_l[i]).abs() / 1e-3);
                }
                last_l[i] = rec.out.l_gain[i];
            }
        },
    )
    .unwrap();
    // ρ starts at 0 and only moves while |δ| > δ0
    assert!(
        c.state.rho.iter().all(|&r| r > 0.0),
        "ρ = {:?}",
        c.state.rho
    );
    // |L̇| = ρ0 + ρ exceeds ρ0 once ρ > 0
    assert!(max_l_rate > p.rho0[0] * 1.0001, "max |L̇| = {max_l_rate}");
    assert!(worst < 1e-4, "tracking error {worst}");
}

#[test]
fn torque_limit_and_anti_windup() {
    let mut p = AstSmcEsoParams::table3();
    p.tau_max = Some([5.0, 5.0, 5.0]);
    let mut c = AstSmcEso::new(p, MODEL).unwrap();
    // A large positive error keeps every joint saturated high; ξ̇ = −β sign s − k2 s < 0 would
    // raise τ further (τ falls with ξ), so ξ must not move, nor ρ; l may only fall.
    let r = Reference {
        q: [1.0; 3],
        dq: [0.0; 3],
        ddq: [0.0; 3],
    };
    for _ in 0..500 {
        let out = c.step(&[0.0; 3], &[0.0; 3], &r);
        assert!(out.saturated.iter().all(|&s| s));
        for i in 0..3 {
            assert!(out.tau[i] == 5.0 && out.tau_unlimited[i] > 5.0);
        }
    }
    assert_eq!(c.state.xi, [0.0; 3]);
    assert_eq!(c.state.rho, [0.0; 3]);
    assert!(c.state.l.iter().all(|&l| l <= 0.0));
}

#[test]
fn observer_uses_the_torque_applied_one_or_two_periods_ago() {
    let mut p = SmcEsoParams::table6();
    p.observer_init = ObserverInit::Measured;
    let mut a = SmcEso::new(p, MODEL).unwrap();
    p.delay_periods = 1;
    let mut b = SmcEso::new(p, MODEL).unwrap();
    let r = Reference {
        q: [0.01, 0.02, -0.01],
        dq: [0.0; 3],
        ddq: [0.0; 3],
    };
    let q = [0.0; 3];
    let t0a = a.step(&q, &q, &r).tau;
    let t0b = b.step(&q, &q, &r).tau;
    assert_eq!(t0a, t0b);
    a.step(&q, &q, &r);
    b.step(&q, &q, &r);
    // At step 1, A advanced x̂2 with τ(0), B with τ(−1) = 0: x̂2 differs by h Mn⁻¹ τ(0).
    let x2a = a.state.eso.x[1];
    let x2b = b.state.eso.x[1];
    let minv = uwml_core::math::inverse(&MODEL.m).unwrap();
    let expect = mat_vec(&minv, &t0a);
    for i in 0..3 {
        assert!(
            close(x2a[i] - x2b[i], 1e-3 * expect[i], 1e-9),
            "joint {}",
            i + 1
        );
    }
}

#[test]
fn zero_observer_init_starts_from_zero() {
    let mut p = AstSmcEsoParams::table3();
    p.observer_init = ObserverInit::Zero;
    let mut c = AstSmcEso::new(p, MODEL).unwrap();
    let r = Reference::default();
    let out = c.step(&[0.3, 0.2, 0.1], &[1.0, 1.0, 1.0], &r);
    assert_eq!(out.x_hat, [[0.0; 3]; 3]);
    c.reset();
    assert_eq!(c.state, Default::default());
}

#[test]
fn non_finite_input_gives_zero_torque_and_moves_nothing() {
    let mut c = AstSmcEso::new(AstSmcEsoParams::table3(), MODEL).unwrap();
    let before = c.state;
    let out = c.step(&[f64::NAN, 0.0, 0.0], &[0.0; 3], &Reference::default());
    assert!(out.input_fault && out.tau == [0.0; 3]);
    assert_eq!(c.state, before);
    let mut s = Smc::new(SmcParams::table6(), MODEL).unwrap();
    let r = Reference {
        q: [0.0; 3],
        dq: [f64::INFINITY, 0.0, 0.0],
        ddq: [0.0; 3],
    };
    assert!(s.step(&[0.0; 3], &[0.0; 3], &r).input_fault);
}

#[test]
fn bad_parameters_name_field_joint_and_unit() {
    let mut p = AstSmcEsoParams::table3();
    p.k20[1] = -1.0;
    let e = AstSmcEso::new(p, MODEL).unwrap_err();
    assert_eq!((e.field, e.joint, e.unit), ("k20", Some(2), "1/s²"));
    let msg = e.to_string();
    assert!(
        msg.contains("k20")
            && msg.contains("joint 2")
            && msg.contains("1/s²")
            && msg.contains("> 0"),
        "{msg}"
    );

    let mut p = AstSmcEsoParams::table3();
    p.h = 0.0;
    let e = AstSmcEso::new(p, MODEL).unwrap_err();
    assert_eq!((e.field, e.unit), ("h", "s"));
    let mut p = AstSmcEsoParams::table3();
    p.omega0 = f64::NAN;
    assert_eq!(AstSmcEso::new(p, MODEL).unwrap_err().field, "omega0");
    let mut p = AstSmcEsoParams::table3();
    p.alpha0[0] = f64::INFINITY;
    assert_eq!(AstSmcEso::new(p, MODEL).unwrap_err().field, "alpha0");
    let mut p = AstSmcEsoParams::table3();
    p.delay_periods = 2;
    assert_eq!(AstSmcEso::new(p, MODEL).unwrap_err().field, "delay_periods");
    let mut p = AstSmcEsoParams::table3();
    p.tau_max = Some([1.0, 0.0, 1.0]);
    let e = AstSmcEso::new(p, MODEL).unwrap_err();
    assert_eq!((e.field, e.joint, e.unit), ("tau_max", Some(2), "N·m"));

    let mut s = SmcParams::table6();
    s.delta[2] = 0.0;
    assert_eq!(Smc::new(s, MODEL).unwrap_err().field, "delta");
    let mut a = AfsmcParams::table6();
    a.widths[1] = -0.1;
    assert_eq!(
        uwml_core::control::Afsmc::new(a, MODEL).unwrap_err().field,
        "widths"
    );
    let mut se = SmcEsoParams::table6();
    se.lambda_r[0] = 0.0;
    assert_eq!(SmcEso::new(se, MODEL).unwrap_err().field, "lambda_r");

    // run options are validated too, and a failure leaves the controller unchanged
    let mut c = AstSmcEso::new(AstSmcEsoParams::table3(), MODEL).unwrap();
    let bad = RunOptions {
        observer_init: ObserverInit::Zero,
        delay_periods: 3,
        tau_max: None,
    };
    assert!(c.set_run_options(&bad).is_err());
    assert_eq!(c.params().observer_init, ObserverInit::Measured);
}

#[test]
fn validator_reports_and_never_refuses() {
    // the paper's tables violate the certificate, yet build fine
    assert!(AstSmcEso::new(AstSmcEsoParams::table3(), MODEL).is_ok());
    let f = validate_gains(&AstSmcEsoParams::table3());
    assert!(f.has(Condition::A17, 1));
    let mut p = AstSmcEsoParams::table3();
    p.alpha0 = [1.0; 3];
    p.beta0 = [0.5; 3];
    let f = validate_gains(&p);
    for j in 1..=3 {
        assert!(f.has(Condition::Alpha0, j) && f.has(Condition::Beta0, j));
    }
    assert!(f.iter().all(|x| x.to_string().contains(x.condition.id())));
}

/// The rigid leg plus a constant external torque `d` on every joint (a constant disturbance
/// the nominal model does not know).
struct ConstantDisturbance {
    leg: LegParams,
    d: Vec3,
}

impl uwml_sim::plant::PlantDynamics for ConstantDisturbance {
    fn mass_matrix(&self, _t: f64, q: &Vec3) -> Mat3 {
        self.leg.mass_matrix(q)
    }
    fn bias(&self, _t: f64, q: &Vec3, dq: &Vec3) -> Vec3 {
        let b = NominalDynamics::bias(&self.leg, q, dq);
        [b[0] + self.d[0], b[1] + self.d[1], b[2] + self.d[2]]
    }
}

/// Closed loop on the gait with an injected constant torque: the ESO's x̂3 tracks the true
/// lumped uncertainty x3 = −M(q)⁻¹ d, which varies only through M(q) along the gait; its error
/// stays within the ramp bound 3 max|ẋ3| / ω0 of eq. (11) and shrinks as ω0 grows.
#[test]
fn eso_in_closed_loop_tracks_an_injected_disturbance_within_its_omega0_bound() {
    let leg = LegParams::paper();
    let plant = ConstantDisturbance {
        leg,
        d: [20.0, -40.0, 30.0],
    };
    let gait = Gait::paper();
    let r0 = gait.joint_ref(0.0).unwrap();
    let mut worst = Vec::new();
    for &w in &[30.0, 60.0, 120.0] {
        let mut p = AstSmcEsoParams::table3();
        p.omega0 = w;
        let mut c = AstSmcEso::new(p, leg).unwrap();
        let cfg = LoopConfig {
            x0: PlantState { q: r0.q, dq: r0.dq },
            n_steps: 6000,
            h: 1e-3,
            substeps: 4,
        };
        let mut err: f64 = 0.0;
        let mut rate: f64 = 0.0;
        let mut prev: Option<Vec3> = None;
        run_closed_loop(
            &mut c,
            &plant,
            &mut IdealSensor,
            &mut IdealActuator::new(0),
            &gait,
            &leg,
            &cfg,
            |rec| {
                let minv = uwml_core::math::inverse(&leg.mass_matrix(&rec.q)).unwrap();
                let md = mat_vec(&minv, &plant.d);
                let x3 = [-md[0], -md[1], -md[2]];
                if let Some(p) = prev {
                    for i in 0..3 {
                        rate = rate.max((x3[i] - p[i]).abs() / 1e-3);
                    }
                }
                prev = Some(x3);
                if rec.t >= 1.0 {
                    for i in 0..3 {
                        err = err.max((rec.out.x_hat[2][i] - x3[i]).abs());
                    }
                }
            },
        )
        .unwrap();
        let bound = 3.0 * rate / w;
        println!("ω0 = {w}: max |x̃3| = {err:.3e} rad/s², ramp bound 3 max|ẋ3|/ω0 = {bound:.3e}");
        // the bound is for the observer alone; sampling and the closed loop may add a little
        // (measured: 0.84–0.95 of the bound)
        assert!(err <= 1.05 * bound + 1e-6, "ω0 = {w}: {err} > {bound}");
        worst.push(err);
    }
    // O(1/ω0): quadrupling ω0 cuts the error by at least 3
    assert!(worst[0] / worst[2] > 3.0, "{worst:?}");
}

/// `step_into` is the same law as `step`: every controller (with a torque limit that clips, a
/// delay, and a non-finite input on the way) gives bit-identical outputs and states through
/// either entry, and `step_into` overwrites every field of a stale output.
#[test]
fn step_into_equals_step_for_every_controller() {
    use uwml_core::control::{AnyParams, ControlOutput};
    let gait = Gait::paper();
    let mut limited = AstSmcEsoParams::table6();
    limited.tau_max = Some([50.0, 120.0, 30.0]);
    limited.delay_periods = 1;
    let mut smceso = SmcEsoParams::table6();
    smceso.tau_max = Some([40.0, 150.0, 20.0]);
    let all = [
        AnyParams::AstSmcEso(AstSmcEsoParams::table3()),
        AnyParams::AstSmcEso(limited),
        AnyParams::SmcEso(smceso),
        AnyParams::Smc(SmcParams::table6()),
        AnyParams::Afsmc(AfsmcParams::table6()),
    ];
    // Bitwise comparison, so NaN diagnostics compare equal to themselves.
    let bits = |o: &ControlOutput| {
        let mut v: Vec<u64> = o.tau.iter().map(|x| x.to_bits()).collect();
        for a in [&o.tau_unlimited, &o.s, &o.l_gain]
            .into_iter()
            .chain(o.x_hat.iter())
        {
            v.extend(a.iter().map(|x| x.to_bits()));
        }
        (v, o.saturated, o.input_fault)
    };
    for p in all {
        let mut a = p.build(LegParams::paper()).unwrap();
        let mut b = p.build(LegParams::paper()).unwrap();
        // A stale output: every field must be overwritten.
        let mut out = ControlOutput {
            tau: [7.0; 3],
            tau_unlimited: [7.0; 3],
            s: [7.0; 3],
            x_hat: [[7.0; 3]; 3],
            l_gain: [7.0; 3],
            saturated: [true, false, true],
            input_fault: true,
        };
        let mut clipped = false;
        for k in 0..3000 {
            let j = gait.joint_ref(k as f64 * 1e-3).unwrap();
            let r = Reference {
                q: j.q,
                dq: j.dq,
                ddq: j.ddq,
            };
            // Start off the reference so the limit clips early on.
            let off = 0.05 * (-(k as f64) * 2e-3).exp();
            let mut q = [j.q[0] + off, j.q[1] - off, j.q[2] + 0.5 * off];
            if k == 1500 {
                q[1] = f64::NAN;
            }
            let o1 = a.step(&q, &j.dq, &r);
            b.step_into(&q, &j.dq, &r, &mut out);
            assert_eq!(bits(&o1), bits(&out), "{p:?} step {k}");
            clipped |= out.saturated.iter().any(|&s| s);
        }
        let limited = matches!(
            p,
            AnyParams::AstSmcEso(AstSmcEsoParams {
                tau_max: Some(_),
                ..
            }) | AnyParams::SmcEso(SmcEsoParams {
                tau_max: Some(_),
                ..
            })
        );
        assert!(clipped || !limited, "{p:?}: the limit never clipped");
    }
}
