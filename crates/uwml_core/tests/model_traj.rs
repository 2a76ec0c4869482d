//! Tests of the reference trajectories (`uwml_core::traj`, docs/scenarios.md): continuity of the foot
//! path at the phase boundaries, analytic derivatives against finite differences (foot and
//! joint space), periodicity, the joint references against the kinematics, the quintic move and
//! parameter validation.

use proptest::prelude::*;
use uwml_core::leg::{IkError, LegParams};
use uwml_core::math::{self, Vec3};
use uwml_core::traj::{CycloidParams, Gait, QuinticMove, TrajError};

fn d(a: &Vec3, b: &Vec3) -> f64 {
    math::norm_inf(&math::sub(a, b))
}

#[test]
fn paper_path_endpoints() {
    let p = CycloidParams::paper();
    assert_eq!(
        (p.s0, p.h0, p.period, p.t_m, p.z0, p.y0),
        (0.4, 0.2, 8.0, 4.0, -0.61, 0.66)
    );
    let f0 = p.foot(0.0);
    assert!(d(&f0.p, &[-0.2, 0.66, -0.61]) < 1e-15);
    let top = p.foot(2.0);
    assert!(d(&top.p, &[0.0, 0.66, -0.41]) < 1e-15, "{:?}", top.p);
    let tm = p.foot(4.0);
    assert!(d(&tm.p, &[0.2, 0.66, -0.61]) < 1e-15, "{:?}", tm.p);
    let mid_stance = p.foot(6.0);
    assert!(d(&mid_stance.p, &[0.0, 0.66, -0.61]) < 1e-15);
    // The start pose q_ref(0) of docs/scenarios.md.
    let r = Gait::paper().joint_ref(0.0).unwrap();
    assert!(d(&r.q, &[0.2942, 0.3670, -0.2803]) < 5e-5, "{:?}", r.q);
}

/// x, ẋ (and the acceleration) are continuous at 0 (= T, periodic), Tm/2, Tm; the jerk jumps.
#[test]
fn foot_path_is_continuous_at_phase_boundaries() {
    let p = CycloidParams::paper();
    let eps = 1e-7;
    let mut jerk_jump = [0.0f64; 4];
    for (n, tb) in [0.0, 0.5 * p.t_m, p.t_m, p.period].into_iter().enumerate() {
        let l = p.foot(tb - eps);
        let r = p.foot(tb + eps);
        let c = p.foot(tb);
        // Position moves by ≤ v·2ε; velocity by ≤ a·2ε; acceleration by ≤ jerk·2ε.
        assert!(d(&l.p, &r.p) < 1e-7, "p jumps at {tb}: {:?} {:?}", l.p, r.p);
        assert!(d(&l.v, &r.v) < 1e-6, "v jumps at {tb}");
        assert!(d(&l.a, &r.a) < 1e-5, "a jumps at {tb}");
        assert!(d(&c.p, &l.p) < 1e-7 && d(&c.p, &r.p) < 1e-7);
        // Jerk by one-sided differences of a on each side.
        let h = 1e-4;
        let jl = math::scale(
            1.0 / h,
            &math::sub(&p.foot(tb - 1e-9).a, &p.foot(tb - 1e-9 - h).a),
        );
        let jr = math::scale(
            1.0 / h,
            &math::sub(&p.foot(tb + 1e-9 + h).a, &p.foot(tb + 1e-9).a),
        );
        jerk_jump[n] = d(&jl, &jr);
    }
    println!("jerk jumps at 0, Tm/2, Tm, T: {jerk_jump:?} m/s³");
    // docs/scenarios.md: the jerk jumps there (z at 0, Tm/2, Tm; x at 0, Tm).
    for j in jerk_jump {
        assert!(j > 0.05, "{jerk_jump:?}");
    }
}

#[test]
fn without_the_fix_x_would_jump() {
    // The printed stance phase uses t instead of t − Tm: x(Tm⁺) would be S0 − S0 − S0/2 + … .
    let p = CycloidParams::paper();
    let tm = p.t_m;
    let printed = |t: f64| {
        p.s0 - p.s0 / (2.0 * core::f64::consts::PI)
            * (2.0 * core::f64::consts::PI * t / tm - (2.0 * core::f64::consts::PI * t / tm).sin())
            - p.s0 / 2.0
    };
    assert!((printed(tm + 1e-9) - p.foot(tm - 1e-9).p[0]).abs() > 0.39);
    assert!((p.foot(tm + 1e-9).p[0] - p.foot(tm - 1e-9).p[0]).abs() < 1e-8);
}

#[test]
fn foot_path_is_periodic() {
    let p = CycloidParams::paper();
    for k in 0..400 {
        let t = k as f64 * 0.0203;
        let a = p.foot(t);
        for n in [-3.0, -1.0, 1.0, 12.0] {
            let b = p.foot(t + n * p.period);
            assert!(
                d(&a.p, &b.p) < 1e-12 && d(&a.v, &b.v) < 1e-11 && d(&a.a, &b.a) < 1e-10,
                "t = {t}, n = {n}"
            );
        }
    }
}

/// Central differences of the analytic quantities away from phase boundaries.
#[test]
fn analytic_derivatives_match_finite_differences() {
    let gait = Gait::paper();
    let (tm, tp) = (gait.path.t_m, gait.path.period);
    let h = 1e-5;
    let (mut wv, mut wa, mut wdq, mut wddq): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
    for k in 1..4000 {
        let t = k as f64 * tp / 4000.0;
        if [0.5 * tm, tm, tp].iter().any(|b| (t - b).abs() < 2.0 * h) {
            continue;
        }
        let (f, fp, fm) = (gait.foot(t), gait.foot(t + h), gait.foot(t - h));
        wv = wv.max(d(&f.v, &math::scale(0.5 / h, &math::sub(&fp.p, &fm.p))));
        wa = wa.max(d(&f.a, &math::scale(0.5 / h, &math::sub(&fp.v, &fm.v))));
        let (r, rp, rm) = (
            gait.joint_ref(t).unwrap(),
            gait.joint_ref(t + h).unwrap(),
            gait.joint_ref(t - h).unwrap(),
        );
        wdq = wdq.max(d(&r.dq, &math::scale(0.5 / h, &math::sub(&rp.q, &rm.q))));
        wddq = wddq.max(d(&r.ddq, &math::scale(0.5 / h, &math::sub(&rp.dq, &rm.dq))));
    }
    println!("worst |analytic − FD|: v {wv:e}, a {wa:e}, dq {wdq:e}, ddq {wddq:e}");
    assert!(wv < 1e-9 && wa < 1e-8 && wdq < 1e-8 && wddq < 1e-7);
}

/// The joint references reproduce the foot state through the kinematics:
/// FK(q) = p, J q̇ = ṗ, J q̈ + J̇ q̇ = p̈.
#[test]
fn joint_refs_reproduce_the_foot_state() {
    let gait = Gait::paper();
    let leg = gait.leg;
    let mut w: [f64; 3] = [0.0; 3];
    for k in 0..=8000 {
        let t = k as f64 * 1e-3;
        let f = gait.foot(t);
        let r = gait.joint_ref(t).unwrap();
        let j = leg.jacobian(&r.q);
        w[0] = w[0].max(d(&leg.fk(&r.q), &f.p));
        w[1] = w[1].max(d(&math::mat_vec(&j, &r.dq), &f.v));
        let acc = math::add(
            &math::mat_vec(&j, &r.ddq),
            &leg.jacobian_dot_qdot(&r.q, &r.dq),
        );
        w[2] = w[2].max(d(&acc, &f.a));
    }
    println!(
        "worst |FK(q)−p| {:e} m, |Jq̇−ṗ| {:e} m/s, |Jq̈+J̇q̇−p̈| {:e} m/s²",
        w[0], w[1], w[2]
    );
    assert!(w[0] < 1e-12 && w[1] < 1e-12 && w[2] < 1e-12, "{w:?}");
}

#[test]
fn gait_new_validates_and_checks_reachability() {
    assert!(Gait::new(LegParams::paper(), CycloidParams::paper()).is_ok());
    let far = CycloidParams {
        z0: -2.0,
        ..CycloidParams::paper()
    };
    match Gait::new(LegParams::paper(), far) {
        Err(TrajError::Unreachable {
            t,
            err: IkError::OutOfReach { .. },
        }) => assert_eq!(t, 0.0),
        other => panic!("{other:?}"),
    }
    let bad_leg = LegParams {
        gravity: f64::NAN,
        ..LegParams::paper()
    };
    assert!(matches!(
        Gait::new(bad_leg, CycloidParams::paper()),
        Err(TrajError::Leg(_))
    ));
    let e = Gait::new(
        LegParams::paper(),
        CycloidParams {
            t_m: 8.0,
            ..CycloidParams::paper()
        },
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("t_m") && e.to_string().contains(" s "),
        "{e}"
    );
}

#[test]
fn cycloid_validate_names_each_field() {
    let ok = CycloidParams::paper();
    let cases = [
        (CycloidParams { s0: -0.1, ..ok }, "s0"),
        (CycloidParams { h0: f64::NAN, ..ok }, "h0"),
        (CycloidParams { period: 0.0, ..ok }, "period"),
        (CycloidParams { t_m: 0.0, ..ok }, "t_m"),
        (CycloidParams { t_m: 9.0, ..ok }, "t_m"),
        (
            CycloidParams {
                z0: f64::INFINITY,
                ..ok
            },
            "z0",
        ),
        (CycloidParams { y0: f64::NAN, ..ok }, "y0"),
    ];
    for (p, name) in cases {
        match p.validate() {
            Err(TrajError::Param { field, .. }) => assert_eq!(field, name),
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn joint_ref_of_nan_time_is_an_error_not_a_nan() {
    assert!(matches!(
        Gait::paper().joint_ref(f64::NAN),
        Err(IkError::NonFinite { .. })
    ));
}

#[test]
fn quintic_move_errors() {
    assert!(QuinticMove::new([0.0; 3], [1.0; 3], f64::NAN).is_err());
    assert!(QuinticMove::new([0.0; 3], [1.0; 3], -1.0).is_err());
    match QuinticMove::new([0.0, f64::NAN, 0.0], [1.0; 3], 1.0) {
        Err(TrajError::Param { field, unit, .. }) => assert_eq!((field, unit), ("q0[1]", "rad")),
        other => panic!("{other:?}"),
    }
    match QuinticMove::new([0.0; 3], [1.0, 1.0, f64::INFINITY], 1.0) {
        Err(TrajError::Param { field, .. }) => assert_eq!(field, "q1[2]"),
        other => panic!("{other:?}"),
    }
}

proptest! {
    /// The quintic starts and ends at rest on the given poses, stays between them and has
    /// analytic derivatives equal to finite differences.
    #[test]
    fn quintic_move_properties(q0 in prop::array::uniform3(-3.0f64..3.0), q1 in prop::array::uniform3(-3.0f64..3.0),
                               dur in 0.1f64..10.0, s in 0.01f64..0.99) {
        let m = QuinticMove::new(q0, q1, dur).unwrap();
        prop_assert_eq!(m.start(), q0);
        prop_assert!(d(&m.end(), &q1) < 1e-15);
        prop_assert_eq!(m.duration(), dur);
        let a = m.eval(0.0);
        prop_assert!(d(&a.q, &q0) == 0.0 && a.dq == [0.0; 3] && a.ddq == [0.0; 3]);
        let b = m.eval(dur);
        prop_assert!(d(&b.q, &q1) < 1e-15 && d(&b.dq, &[0.0; 3]) < 1e-15 && d(&b.ddq, &[0.0; 3]) < 1e-12);
        prop_assert_eq!(m.eval(-5.0), a);
        prop_assert_eq!(m.eval(dur + 5.0), m.eval(dur));
        prop_assert_eq!(m.eval(f64::NAN), a);
        let t = s * dur;
        let e = m.eval(t);
        for k in 0..3 {
            let (lo, hi) = (q0[k].min(q1[k]), q0[k].max(q1[k]));
            prop_assert!(e.q[k] >= lo - 1e-12 && e.q[k] <= hi + 1e-12);
        }
        let h = 1e-6 * dur;
        let (ep, em) = (m.eval(t + h), m.eval(t - h));
        let scale = math::norm_inf(&math::sub(&q1, &q0)).max(1.0);
        prop_assert!(d(&e.dq, &math::scale(0.5 / h, &math::sub(&ep.q, &em.q))) < 1e-6 * scale / dur);
        prop_assert!(d(&e.ddq, &math::scale(0.5 / h, &math::sub(&ep.dq, &em.dq))) < 1e-6 * scale / (dur * dur));
    }
}
