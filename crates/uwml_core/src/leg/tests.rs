//! Unit tests of the leg model.

use super::*;
use crate::leg::*;

#[test]
fn spec_reference_values() {
    let leg = LegParams::paper();
    let q = [0.294, 0.158, -0.105];
    let g = leg.gravity(&q);
    let m = leg.mass_matrix(&q);
    assert!(g[0] == 0.0 && (g[1] - 163.230).abs() < 5e-4 && (g[2] - 2.4748).abs() < 5e-5);
    assert!((m[0][0] - 11.1855).abs() < 1e-4);
    assert!((m[1][1] - 14.6799).abs() < 1e-4);
    assert!((m[2][2] - 4.5128).abs() < 1e-4);
    assert!((m[1][2] - 4.1834).abs() < 1e-4);
}

#[test]
fn rigid_leg_is_bit_identical_to_leg_params() {
    // The paper's leg and one with every term non-zero (L1, off-diagonal inertias, COM
    // offsets along every axis), over a spread of states.
    let mut odd = LegParams::paper();
    odd.lengths[0] = 0.07;
    for (i, link) in odd.links.iter_mut().enumerate() {
        let e = 0.01 * (i as f64 + 1.0);
        link.com = [link.com[0] + e, link.com[1] - e, link.com[2] + 0.5 * e];
        link.inertia[0][1] = e;
        link.inertia[1][0] = e;
        link.inertia[0][2] = -0.5 * e;
        link.inertia[2][0] = -0.5 * e;
        link.inertia[1][2] = 0.3 * e;
        link.inertia[2][1] = 0.3 * e;
    }
    odd.validate().unwrap();
    for leg in [LegParams::paper(), odd] {
        let fast = RigidLeg::new(leg);
        for k in 0..200 {
            let x = k as f64;
            let q = [
                (0.37 * x).sin(),
                1.5 * (0.23 * x).cos(),
                -1.2 * (0.41 * x).sin(),
            ];
            let dq = [
                3.0 * (0.11 * x).cos(),
                -2.0 * (0.29 * x).sin(),
                4.0 * (0.17 * x).cos(),
            ];
            assert_eq!(
                fast.rigid_body_terms(&q, &dq),
                leg.rigid_body_terms(&q, &dq)
            );
            assert_eq!(fast.mass_matrix(&q), leg.mass_matrix(&q));
            assert_eq!(fast.gravity(&q), leg.gravity(&q));
            assert_eq!(fast.coriolis_vector(&q, &dq), leg.coriolis_vector(&q, &dq));
            assert_eq!(
                NominalDynamics::mass_and_bias(&fast, &q, &dq),
                NominalDynamics::mass_and_bias(&leg, &q, &dq)
            );
            assert_eq!(
                NominalDynamics::bias(&fast, &q, &dq),
                NominalDynamics::bias(&leg, &q, &dq)
            );
        }
    }
}

#[test]
fn aligned_path_is_bit_identical_to_the_general_one() {
    let k = LegConsts::new(&LegParams::paper());
    assert!(k.aligned, "the paper's leg takes the aligned path");
    let general = LegConsts {
        aligned: false,
        ..k
    };
    let (mut worst_seen, mut n) = (0.0f64, 0);
    // Wide angles (every quadrant of q2, q3 and of q2 + q3) and fine steps near zero.
    for a in -300..=300 {
        for b in (-300..=300).step_by(7) {
            let q = [0.3, a as f64 * 0.0211, b as f64 * 0.0137];
            let t = Trig23::new(&q);
            let (x, y) = (k.mass_and_partials(&t), general.mass_and_partials(&t));
            assert_eq!(x.m, y.m, "M at {q:?}");
            assert_eq!(
                (x.d2m11, x.d3m11, x.d2m12, x.f, x.h),
                (y.d2m11, y.d3m11, y.d2m12, y.f, y.h),
                "partials at {q:?}"
            );
            worst_seen = worst_seen.max(x.m[0][1].abs());
            n += 1;
        }
    }
    assert!(
        n > 20_000 && worst_seen > 0.1,
        "the sweep exercised the coupling terms"
    );
    // Any one non-zero of the skipped parameters sends a leg down the general path.
    let mut leg = LegParams::paper();
    leg.links[2].inertia[0][2] = 1e-3;
    leg.links[2].inertia[2][0] = 1e-3;
    assert!(!LegConsts::new(&leg).aligned);
    let mut leg = LegParams::paper();
    leg.lengths[0] = 0.05;
    assert!(!LegConsts::new(&leg).aligned);
    let mut leg = LegParams::paper();
    leg.links[1].com[1] = 0.01;
    assert!(!LegConsts::new(&leg).aligned);
}

#[test]
fn fk_ik_round_trip_at_start() {
    let leg = LegParams::paper();
    let q = [0.2942, 0.3670, -0.2803];
    let back = leg.ik(&leg.fk(&q)).unwrap();
    for k in 0..3 {
        assert!((back[k] - q[k]).abs() < 1e-12);
    }
}
