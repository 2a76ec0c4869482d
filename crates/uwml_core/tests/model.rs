//! Tests of the leg model (`uwml_core::leg`) in layers: the reference values of docs/conventions.md,
//! identities (M SPD, Ṁ − 2C skew, inverse-dynamics columns = M, G = ∇V), a cross-check of the
//! closed form against a generic chain-product model with exact (dual-number) derivatives, the
//! FK/IK round trip and the typed IK errors. Pinocchio cross-checks both from Python
//! (tests/test_pinocchio.py).

mod model_generic;

use model_generic as generic;
use proptest::prelude::*;
use uwml_core::dynamics::NominalDynamics;
use uwml_core::leg::{IkError, LegParams, LinkParams};
use uwml_core::math::{self, Mat3, Vec3};
use uwml_core::traj::Gait;

/// ‖a − b‖∞ / max(1, ‖b‖∞) (the norm form of docs/conventions.md).
fn rel3(a: &Vec3, b: &Vec3) -> f64 {
    math::norm_inf(&math::sub(a, b)) / math::norm_inf(b).max(1.0)
}
fn relm(a: &Mat3, b: &Mat3) -> f64 {
    let mut d = [[0.0; 3]; 3];
    for i in 0..3 {
        d[i] = math::sub(&a[i], &b[i]);
    }
    math::mat_norm_inf(&d) / math::mat_norm_inf(b).max(1.0)
}

fn rot_xyz(a: f64, b: f64, c: f64) -> Mat3 {
    let rx = [
        [1.0, 0.0, 0.0],
        [0.0, a.cos(), -a.sin()],
        [0.0, a.sin(), a.cos()],
    ];
    let ry = [
        [b.cos(), 0.0, b.sin()],
        [0.0, 1.0, 0.0],
        [-b.sin(), 0.0, b.cos()],
    ];
    math::mat_mul(&math::rot_z(c), &math::mat_mul(&ry, &rx))
}

/// A leg with general geometry: hip offset L1, COM off every axis, full (rotated) inertias that
/// obey the triangle inequality. Exercises every term of the closed form the paper's
/// diagonal-inertia, on-axis data leave at zero.
fn general_leg() -> impl Strategy<Value = LegParams> {
    let link = (
        0.5f64..30.0,
        prop::array::uniform3(-0.3f64..0.3),
        prop::array::uniform3(0.05f64..2.0),
        prop::array::uniform3(-3.0f64..3.0),
    )
        .prop_map(|(mass, com, mut pm, ang)| {
            // Principal moments satisfying the triangle inequality: make the largest ≤ sum of others.
            pm.sort_by(|a, b| a.partial_cmp(b).unwrap());
            pm[2] = pm[2].min(pm[0] + pm[1]);
            let r = rot_xyz(ang[0], ang[1], ang[2]);
            let d = [[pm[0], 0.0, 0.0], [0.0, pm[1], 0.0], [0.0, 0.0, pm[2]]];
            let mut inertia = math::mat_mul(&math::mat_mul(&r, &d), &math::transpose(&r));
            for i in 0..3 {
                for j in 0..i {
                    inertia[i][j] = inertia[j][i]; // exact symmetry
                }
            }
            LinkParams { mass, com, inertia }
        });
    (
        0.0f64..0.2,
        0.3f64..1.0,
        0.3f64..1.0,
        link.clone(),
        link.clone(),
        link,
        0.0f64..20.0,
    )
        .prop_map(|(l1, l2, l3, a, b, c, g)| LegParams {
            lengths: [l1, l2, l3],
            links: [a, b, c],
            gravity: g,
        })
}

fn angles() -> impl Strategy<Value = Vec3> {
    prop::array::uniform3(-3.2f64..3.2)
}
fn rates() -> impl Strategy<Value = Vec3> {
    prop::array::uniform3(-5.0f64..5.0)
}

#[test]
fn spec_reference_values_at_paper_start() {
    let leg = LegParams::paper();
    leg.validate().unwrap();
    let q = [0.294, 0.158, -0.105];
    let g = leg.gravity(&q);
    let m = leg.mass_matrix(&q);
    println!("G = {g:?}\nM = {m:?}");
    assert_eq!(g[0], 0.0);
    assert!((g[1] - 163.230).abs() < 5e-4, "G2 = {}", g[1]);
    assert!((g[2] - 2.4748).abs() < 5e-5, "G3 = {}", g[2]);
    assert!((m[0][0] - 11.1855).abs() < 5e-5, "M11 = {}", m[0][0]);
    assert!((m[1][1] - 14.6799).abs() < 5e-5, "M22 = {}", m[1][1]);
    assert!((m[2][2] - 4.5128).abs() < 5e-5, "M33 = {}", m[2][2]);
    assert!((m[1][2] - 4.1834).abs() < 5e-5, "M23 = {}", m[1][2]);
}

#[test]
fn fk_reproduces_eq1_and_the_dh_chain() {
    let leg = LegParams::paper();
    let (l1, l2, l3) = (leg.lengths[0], leg.lengths[1], leg.lengths[2]);
    let mut worst: f64 = 0.0;
    for k in 0..2000 {
        let t = k as f64 * 0.01;
        let q = [
            1.3 * (0.7 * t).sin(),
            1.1 * (0.31 * t).cos(),
            1.4 * (0.53 * t).sin(),
        ];
        let p = leg.fk(&q);
        // eq. (1) as printed
        let r = l1 + l2 * q[1].cos() + l3 * (q[1] + q[2]).sin();
        let eq1 = [
            -q[0].sin() * r,
            q[0].cos() * r,
            l2 * q[1].sin() - l3 * (q[1] + q[2]).cos(),
        ];
        worst = worst.max(rel3(&p, &eq1));
        worst = worst.max(rel3(&p, &generic::fk(&leg, q)));
        // link_pose(3) and point_jacobian agree with fk
        assert!(rel3(&leg.link_pose(&q, 3).1, &p) < 1e-15);
        assert!(rel3(&leg.point_jacobian(&q, 3, &[0.0; 3]).0, &p) < 1e-15);
    }
    assert!(worst < 1e-15, "FK worst {worst:e}");
}

#[test]
fn link_pose_matches_dh_chain_and_is_a_rotation() {
    let leg = LegParams {
        lengths: [0.12, 0.66, 0.85],
        ..LegParams::paper()
    };
    let q = [0.4, -0.8, 1.1];
    let frames = generic::frames(&leg, q);
    for i in 0..=3 {
        let (r, o) = leg.link_pose(&q, i);
        assert!(relm(&r, &frames[i].0) < 1e-15, "R_0{i}");
        assert!(rel3(&o, &frames[i].1) < 1e-15, "o_{i}");
        let rrt = math::mat_mul(&r, &math::transpose(&r));
        assert!(relm(&rrt, &math::IDENTITY3) < 1e-15);
        assert!((math::det(&r) - 1.0).abs() < 1e-15);
    }
    // Out-of-range indices saturate instead of panicking.
    assert_eq!(leg.link_pose(&q, 7), leg.link_pose(&q, 3));
    assert_eq!(
        leg.point_jacobian(&q, 9, &[0.1, 0.2, 0.3]),
        leg.point_jacobian(&q, 3, &[0.1, 0.2, 0.3])
    );
    let (p0, j0) = leg.point_jacobian(&q, 0, &[0.1, 0.2, 0.3]);
    assert_eq!(p0, [0.1, 0.2, 0.3]);
    assert_eq!(j0, [[0.0; 3]; 3]);
}

#[test]
fn nominal_dynamics_trait_is_m_and_c_dq_plus_g() {
    let leg = LegParams::paper();
    let q = [0.3, 0.2, -0.4];
    let dq = [0.5, -1.0, 2.0];
    let nd: &dyn NominalDynamics = &leg;
    assert_eq!(nd.mass_matrix(&q), leg.mass_matrix(&q));
    let want = math::add(&leg.coriolis_vector(&q, &dq), &leg.gravity(&q));
    assert!(rel3(&nd.bias(&q, &dq), &want) < 1e-15);
    let t = leg.rigid_body_terms(&q, &dq);
    assert_eq!(t.m, leg.mass_matrix(&q));
    assert_eq!(t.c_dq, leg.coriolis_vector(&q, &dq));
    assert_eq!(t.g, leg.gravity(&q));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    /// The closed form equals the generic COM-Jacobian model, and C the Christoffel matrix of
    /// the exact ∂M/∂q, for general legs (offsets, full inertias) and states.
    #[test]
    fn closed_form_matches_generic_model(leg in general_leg(), q in angles(), dq in rates()) {
        prop_assert!(leg.validate().is_ok(), "{:?}", leg.validate());
        let m = leg.mass_matrix(&q);
        prop_assert!(relm(&m, &generic::mass_matrix(&leg, q)) < 1e-12);
        let c = leg.coriolis_matrix(&q, &dq);
        let cg = generic::coriolis_matrix(&leg, &q, &dq);
        prop_assert!(relm(&c, &cg) < 1e-12, "C {:?} vs {:?}", c, cg);
        prop_assert!(rel3(&leg.gravity(&q), &generic::gravity(&leg, &q)) < 1e-12);
        prop_assert!(relm(&leg.jacobian(&q), &generic::jacobian(&leg, &q)) < 1e-14);
    }

    /// M is symmetric positive definite.
    #[test]
    fn mass_matrix_is_spd(leg in general_leg(), q in angles()) {
        let m = leg.mass_matrix(&q);
        for i in 0..3 {
            for j in 0..3 {
                prop_assert_eq!(m[i][j], m[j][i]);
            }
        }
        // Cholesky succeeds ⇔ positive definite.
        prop_assert!(math::solve_spd(&m, &[1.0, 1.0, 1.0]).is_some());
        prop_assert!(m[0][0] > 0.0 && math::det(&m) > 0.0);
    }

    /// Ṁ − 2C is skew-symmetric, with Ṁ by central differences along q̇.
    #[test]
    fn mdot_minus_2c_is_skew(leg in general_leg(), q in angles(), dq in rates()) {
        let h = 1e-6;
        let mp = leg.mass_matrix(&math::axpy(&q, h, &dq));
        let mm = leg.mass_matrix(&math::axpy(&q, -h, &dq));
        let c = leg.coriolis_matrix(&q, &dq);
        let mut n = [[0.0; 3]; 3];
        let mut scale: f64 = 1.0;
        for i in 0..3 {
            for j in 0..3 {
                n[i][j] = (mp[i][j] - mm[i][j]) / (2.0 * h) - 2.0 * c[i][j];
                scale = scale.max(c[i][j].abs());
            }
        }
        for i in 0..3 {
            for j in 0..3 {
                prop_assert!((n[i][j] + n[j][i]).abs() < 1e-7 * scale, "N + Nᵀ [{}][{}] = {}", i, j, n[i][j] + n[j][i]);
            }
        }
    }

    /// Inverse dynamics: columns are M (at q̇ = 0, unit q̈), C q̇ at q̈ = 0, G at rest;
    /// coriolis_vector = C q̇.
    #[test]
    fn inverse_dynamics_decomposes(leg in general_leg(), q in angles(), dq in rates(), ddq in rates()) {
        let g = leg.gravity(&q);
        prop_assert!(rel3(&leg.inverse_dynamics(&q, &[0.0; 3], &[0.0; 3]), &g) < 1e-15);
        let m = leg.mass_matrix(&q);
        for k in 0..3 {
            let mut e = [0.0; 3];
            e[k] = 1.0;
            let col = math::sub(&leg.inverse_dynamics(&q, &[0.0; 3], &e), &g);
            let mk = [m[0][k], m[1][k], m[2][k]];
            prop_assert!(math::norm_inf(&math::sub(&col, &mk)) <= 1e-12 * math::norm_inf(&g).max(1.0));
        }
        let c = leg.coriolis_matrix(&q, &dq);
        let cdq = math::mat_vec(&c, &dq);
        prop_assert!(rel3(&leg.coriolis_vector(&q, &dq), &cdq) < 1e-12);
        let tau = leg.inverse_dynamics(&q, &dq, &ddq);
        let want = math::add(&math::add(&math::mat_vec(&m, &ddq), &cdq), &g);
        prop_assert!(rel3(&tau, &want) < 1e-12);
    }

    /// G is the gradient of the potential energy (central differences), and G1 ≡ 0.
    #[test]
    fn gravity_is_potential_gradient(leg in general_leg(), q in angles()) {
        let g = leg.gravity(&q);
        prop_assert_eq!(g[0], 0.0);
        let h = 1e-6;
        for k in 0..3 {
            let mut a = q;
            a[k] += h;
            let mut b = q;
            b[k] -= h;
            let fd = (generic::potential(&leg, a) - generic::potential(&leg, b)) / (2.0 * h);
            prop_assert!((fd - g[k]).abs() < 1e-6 * g[k].abs().max(1.0), "G{} {} vs {}", k + 1, g[k], fd);
        }
    }

    /// J̇ q̇ against central differences of J along q̇; J against differences of FK.
    #[test]
    fn jacobian_and_jdot_match_differences(leg in general_leg(), q in angles(), dq in rates()) {
        let h = 1e-6;
        let jp = leg.jacobian(&math::axpy(&q, h, &dq));
        let jm = leg.jacobian(&math::axpy(&q, -h, &dq));
        let mut fd = [0.0; 3];
        for i in 0..3 {
            for k in 0..3 {
                fd[i] += (jp[i][k] - jm[i][k]) / (2.0 * h) * dq[k];
            }
        }
        prop_assert!(rel3(&leg.jacobian_dot_qdot(&q, &dq), &fd) < 1e-7);
        let v = math::mat_vec(&leg.jacobian(&q), &dq);
        let pv = math::sub(&leg.fk(&math::axpy(&q, h, &dq)), &leg.fk(&math::axpy(&q, -h, &dq)));
        prop_assert!(rel3(&v, &math::scale(0.5 / h, &pv)) < 1e-8);
    }

    /// IK inverts FK on the valid branch (|q3| ≤ π/2, 0 < q2 + φ < π), also with a hip offset.
    #[test]
    fn ik_inverts_fk_on_the_valid_branch(
        q1 in -3.1f64..3.1, q3 in -1.5f64..1.5, u in 0.02f64..0.98, l1 in 0.0f64..0.2,
    ) {
        let leg = LegParams { lengths: [l1, 0.66, 0.85], ..LegParams::paper() };
        let (l2, l3) = (leg.lengths[1], leg.lengths[2]);
        let phi = (l2 + l3 * q3.sin()).atan2(l3 * q3.cos());
        let q = [q1, u * core::f64::consts::PI - phi, q3];
        let p = leg.fk(&q);
        let back = leg.ik(&p).unwrap();
        let err = math::norm_inf(&math::sub(&back, &q));
        // Conditioning: the IK loses accuracy only near the straight leg (q3 → ±π/2).
        prop_assert!(err < 1e-9, "q {:?} → {:?} (err {:e})", q, back, err);
        prop_assert!(math::norm_inf(&math::sub(&leg.fk(&back), &p)) < 1e-12);
    }
}

#[test]
fn fk_ik_round_trip_over_the_gait() {
    let gait = Gait::paper();
    let leg = gait.leg;
    let n = 200_000;
    let (mut worst_p, mut worst_q): (f64, f64) = (0.0, 0.0);
    for k in 0..=n {
        let t = k as f64 * gait.path.period / n as f64;
        let p = gait.foot(t).p;
        let q = leg.ik(&p).unwrap();
        worst_p = worst_p.max(math::norm_inf(&math::sub(&leg.fk(&q), &p)));
        let q2 = leg.ik(&leg.fk(&q)).unwrap();
        worst_q = worst_q.max(math::norm_inf(&math::sub(&q2, &q)));
    }
    println!("gait FK∘IK worst |Δp|∞ = {worst_p:e} m, IK∘FK worst |Δq|∞ = {worst_q:e} rad");
    assert!(worst_p <= 1e-12, "FK/IK round trip {worst_p:e} m");
    assert!(worst_q <= 1e-12, "IK/FK round trip {worst_q:e} rad");
}

#[test]
fn ik_errors_outside_the_branch() {
    let leg = LegParams::paper();
    // Non-finite coordinates name the coordinate.
    let e = leg.ik(&[0.1, f64::NAN, -0.6]).unwrap_err();
    assert!(
        matches!(e, IkError::NonFinite { coord: 1, value } if value.is_nan()),
        "{e:?}"
    );
    assert!(
        e.to_string().contains("y") && e.to_string().contains(" m "),
        "{e}"
    );
    assert!(matches!(
        leg.ik(&[0.0, 0.5, f64::INFINITY]),
        Err(IkError::NonFinite { coord: 2, .. })
    ));
    // On the yaw axis.
    let e = leg.ik(&[0.0, 0.0, -1.0]).unwrap_err();
    assert!(matches!(e, IkError::OnYawAxis { .. }), "{e:?}");
    assert!(e.to_string().contains("yaw"));
    // Too far and too close.
    let e = leg.ik(&[0.0, 1.6, -0.2]).unwrap_err();
    match e {
        IkError::OutOfReach { distance, min, max } => {
            assert!(distance > max && (max - 1.51).abs() < 1e-12 && (min - 0.19).abs() < 1e-12);
        }
        _ => panic!("{e:?}"),
    }
    assert!(e.to_string().contains("out of reach") && e.to_string().contains("m"));
    assert!(matches!(
        leg.ik(&[0.0, 0.1, -0.05]),
        Err(IkError::OutOfReach { .. })
    ));
    // Inside the hip offset (L1 > 0): A = r − L1 < 0.
    let off = LegParams {
        lengths: [0.3, 0.66, 0.85],
        ..LegParams::paper()
    };
    let e = off.ik(&[0.0, 0.2, -1.0]).unwrap_err();
    assert!(matches!(e, IkError::InsideHipOffset { .. }), "{e:?}");
    // The whole reachable shell edge is accepted (|q3| = π/2 exactly, up to rounding).
    for q3 in [core::f64::consts::FRAC_PI_2, -core::f64::consts::FRAC_PI_2] {
        let q = [0.2, 0.3, q3];
        let back = leg.ik(&leg.fk(&q)).unwrap();
        assert!(math::norm_inf(&math::sub(&leg.fk(&back), &leg.fk(&q))) < 1e-9);
    }
}

#[test]
fn validate_names_field_unit_and_range() {
    let ok = LegParams::paper();
    assert_eq!(ok.validate(), Ok(()));
    let cases: [(LegParams, &str, &str); 9] = [
        (
            LegParams {
                lengths: [-0.1, 0.66, 0.85],
                ..ok
            },
            "lengths[0] (L1)",
            "m",
        ),
        (
            LegParams {
                lengths: [0.0, 0.0, 0.85],
                ..ok
            },
            "lengths[1] (L2)",
            "m",
        ),
        (
            LegParams {
                lengths: [0.0, 0.66, f64::NAN],
                ..ok
            },
            "lengths[2] (L3)",
            "m",
        ),
        (
            LegParams {
                gravity: -9.81,
                ..ok
            },
            "gravity",
            "m/s²",
        ),
        (
            {
                let mut l = ok;
                l.links[1].mass = 0.0;
                l
            },
            "links[1].mass",
            "kg",
        ),
        (
            {
                let mut l = ok;
                l.links[2].com[1] = f64::INFINITY;
                l
            },
            "links[2].com[1]",
            "m",
        ),
        (
            {
                let mut l = ok;
                l.links[0].inertia[0][1] = 0.01; // asymmetric
                l
            },
            "links[0].inertia",
            "kg·m²",
        ),
        (
            {
                let mut l = ok;
                l.links[1].inertia[2][2] = -1.0; // not positive definite: the 3×3 minor fails
                l
            },
            "links[1].inertia",
            "kg³·m⁶",
        ),
        (
            {
                let mut l = ok;
                l.links[2].inertia[0][0] = 10.0; // violates Iyy + Izz ≥ Ixx
                l
            },
            "links[2].inertia",
            "kg·m²",
        ),
    ];
    for (p, field, unit) in cases {
        let e = p.validate().unwrap_err();
        assert_eq!(e.field, field);
        let s = e.to_string();
        assert!(
            s.contains(field) && s.contains(unit) && s.contains(": must be "),
            "{s}"
        );
    }
}
