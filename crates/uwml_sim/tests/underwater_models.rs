//! Underwater disturbance models: kinematic cross-check against the leg model, magnitudes along
//! the paper's gait against the figures of docs/disturbances.md, quadrature convergence, nominal/true
//! structure, lookup tables, run-time environment, and property tests.

use proptest::prelude::*;
use uwml_core::dynamics::NominalDynamics;
use uwml_core::leg::LegParams;
use uwml_core::math::{self, Mat3, Vec3, ZERO3};
use uwml_core::traj::Gait;
use uwml_core::underwater::*;
use uwml_sim::plant::PlantDynamics;
use uwml_sim::UnderwaterPlant;

/// A rigid plant for the tests: the leg with no time variation.
#[derive(Clone, Copy, Debug)]
struct Rigid(LegParams);
impl PlantDynamics for Rigid {
    fn mass_matrix(&self, _t: f64, q: &Vec3) -> Mat3 {
        self.0.mass_matrix(q)
    }
    fn bias(&self, _t: f64, q: &Vec3, dq: &Vec3) -> Vec3 {
        NominalDynamics::bias(&self.0, q, dq)
    }
}

const ENV: Environment = Environment::DEPTH_1000M;

fn gait_samples() -> impl Iterator<Item = (f64, uwml_core::traj::JointRef)> {
    let gait = Gait::paper();
    (0..=1600).map(move |k| {
        let t = k as f64 * 0.005;
        (t, gait.joint_ref(t).unwrap())
    })
}

fn max_abs3(acc: &mut Vec3, v: &Vec3) {
    for j in 0..3 {
        acc[j] = acc[j].max(v[j].abs());
    }
}

#[test]
fn link_frames_match_the_leg_model() {
    let leg = LegParams::paper();
    let qs = [
        [0.294, 0.158, -0.105],
        [0.0, 0.0, 0.0],
        [-1.2, 0.7, 1.1],
        [2.5, -0.4, -1.4],
    ];
    for q in qs {
        let frames = link_frames(&q, leg.lengths[1], leg.lengths[2]);
        for i in 0..4 {
            let (r, o) = leg.link_pose(&q, i);
            for a in 0..3 {
                assert!((o[a] - frames[i].1[a]).abs() < 1e-12, "o{i} at {q:?}");
                for b in 0..3 {
                    assert!((r[a][b] - frames[i].0[a][b]).abs() < 1e-12, "R{i} at {q:?}");
                }
            }
        }
        for link in 1..=3 {
            for x in [-0.85, -0.3, 0.0] {
                let (p, jv) = point_on_link(&frames, link, x);
                let (p2, jv2) = leg.point_jacobian(&q, link, &[x, 0.0, 0.0]);
                for a in 0..3 {
                    assert!((p[a] - p2[a]).abs() < 1e-12);
                    for b in 0..3 {
                        assert!((jv[a][b] - jv2[a][b]).abs() < 1e-12);
                    }
                }
            }
        }
        // The distal point of link 3 is the foot of eq. (1).
        let foot = point_on_link(&frames, 3, 0.0).0;
        let fk = leg.fk(&q);
        for a in 0..3 {
            assert!((foot[a] - fk[a]).abs() < 1e-12);
        }
    }
}

#[test]
fn buoyancy_closed_form() {
    // Buoyancy is the generalised force of the upward point forces ρ g V at the cylinder
    // centres: check the quadrature against that closed form with the leg's own Jacobian.
    let leg = LegParams::paper();
    let hp = HydroParams::DEFAULT;
    let only = Terms {
        buoyancy: true,
        ..Terms::NONE
    };
    for q in [[0.294, 0.158, -0.105], [0.5, 0.9, -0.6], [-0.3, -0.2, 0.4]] {
        let h = hydro_terms(&hp, &q, &ZERO3, Quadrature::GaussLegendre8, only);
        let mut expect = ZERO3;
        for l in 0..2 {
            let a = hp.length_m[l];
            let vol = core::f64::consts::PI * hp.diameter_m[l].powi(2) / 4.0 * a;
            let (_, jv) = leg.point_jacobian(&q, l + 2, &[-0.5 * a, 0.0, 0.0]);
            let f = [0.0, 0.0, hp.rho_w * hp.g * vol];
            expect = math::add(&expect, &math::mat_t_vec(&jv, &f));
        }
        for j in 0..3 {
            assert!(
                (h.buoyancy[j] - expect[j]).abs() < 1e-9,
                "{:?} {:?}",
                h.buoyancy,
                expect
            );
        }
    }
}

#[test]
fn magnitudes_along_the_gait_match_disturbances_md() {
    let leg = LegParams::paper();
    let hp = HydroParams::DEFAULT;
    let p = UnderwaterParams::DEFAULT;
    let (mut drag, mut am, mut buoy, mut seal, mut oil) = (ZERO3, ZERO3, ZERO3, ZERO3, ZERO3);
    let (mut ratio_min, mut ratio_max) = (f64::INFINITY, 0.0f64);
    for (_, r) in gait_samples() {
        let h = hydro_terms(&hp, &r.q, &r.dq, Quadrature::GaussLegendre8, Terms::ALL);
        max_abs3(&mut drag, &h.drag);
        max_abs3(&mut buoy, &h.buoyancy);
        max_abs3(&mut am, &math::mat_vec(&h.added_mass, &r.ddq));
        let (tf, ts) = joint_resistance(&p, &r.dq, &ENV);
        max_abs3(&mut seal, &tf);
        max_abs3(&mut oil, &ts);
        let m = leg.mass_matrix(&r.q);
        for j in 0..3 {
            let ratio = h.added_mass[j][j] / m[j][j];
            ratio_min = ratio_min.min(ratio);
            ratio_max = ratio_max.max(ratio);
        }
    }
    let dmax = math::norm_inf(&drag);
    let amax = math::norm_inf(&am);
    std::println!("drag {drag:?} added-mass torque {am:?} buoyancy {buoy:?}");
    std::println!("seal {seal:?} oil {oil:?} MA/M diag [{ratio_min:.3}, {ratio_max:.3}]");
    // docs/disturbances.md: drag ≲ 1.3 N·m, added-mass torque ≲ 0.7 N·m, buoyancy up to
    // (0, 51, 3.3) N·m, MA 12–28 % of the rigid diagonal, seal ≈ 6 N·m peak, oil 15–22 N·m.
    assert!(dmax > 0.3 && dmax <= 1.4, "drag {dmax}");
    assert!(amax > 0.1 && amax <= 0.8, "added-mass torque {amax}");
    assert!(
        buoy[0] < 1e-9,
        "buoyancy on the vertical joint 1: {}",
        buoy[0]
    );
    assert!((buoy[1] - 51.0).abs() < 2.5, "buoyancy joint 2 {}", buoy[1]);
    assert!((buoy[2] - 3.3).abs() < 0.5, "buoyancy joint 3 {}", buoy[2]);
    assert!(
        ratio_min >= 0.11 && ratio_max <= 0.29,
        "MA ratio [{ratio_min}, {ratio_max}]"
    );
    let smax = math::norm_inf(&seal);
    assert!(smax > 5.0 && smax < 7.0, "seal {smax}");
    let omax = math::norm_inf(&oil);
    assert!(omax > 14.0 && omax < 23.0, "oil {omax}");
}

#[test]
fn point_figures_of_the_friction_models() {
    let s = SealParams::DEFAULT;
    // Coulomb level at 10 MPa ≈ 5 N·m (well above the Stribeck speed).
    // At 1 rad/s (≫ ωSt, ωε) τf = TC + bf·1.
    let tc = s.torque(1.0, 10.0) - s.bf0 * (s.alpha_p * 10.0).exp();
    assert!((tc - 5.0).abs() < 1e-6, "{tc}");
    // Breakaway peak 1.5 TC near ωε, odd symmetry, zero at rest.
    assert_eq!(s.torque(0.0, 10.0), 0.0);
    assert!((s.torque(0.3, 7.0) + s.torque(-0.3, 7.0)).abs() < 1e-12);
    let o = OilParams::DEFAULT;
    let c = o.coefficient(10.0, 2.0);
    assert!((c - 66.0).abs() < 1.5, "oil coefficient {c}");
    // Temperature matters more than pressure: 20 °C is 3–5× lower, 0 → 20 MPa only 1.4×.
    let r_t = o.coefficient(10.1, 2.0) / o.coefficient(10.1, 20.0);
    assert!((3.0..=5.0).contains(&r_t), "{r_t}");
    let r_p = o.coefficient(20.0, 2.0) / o.coefficient(0.0, 2.0);
    assert!(r_p < r_t);
}

#[test]
fn quadrature_converges_and_gauss_legendre_agrees_with_strips() {
    let hp = HydroParams::DEFAULT;
    let mut worst_gl_vs_16: f64 = 0.0;
    for (_, r) in gait_samples().step_by(20) {
        let gl = hydro_terms(&hp, &r.q, &r.dq, Quadrature::GaussLegendre8, Terms::ALL);
        let fine = hydro_terms(&hp, &r.q, &r.dq, Quadrature::Strips(4096), Terms::ALL);
        let s16 = hydro_terms(&hp, &r.q, &r.dq, Quadrature::Strips(16), Terms::ALL);
        // Buoyancy and MA are polynomial along the link: GL8 is exact, strips converge to it.
        for j in 0..3 {
            assert!((gl.buoyancy[j] - fine.buoyancy[j]).abs() < 1e-6);
            for k in 0..3 {
                assert!((gl.added_mass[j][k] - fine.added_mass[j][k]).abs() < 1e-6);
            }
        }
        let scale = math::norm_inf(&fine.drag).max(1e-3);
        let e_gl = math::norm_inf(&math::sub(&gl.drag, &fine.drag)) / scale;
        assert!(e_gl < 0.01, "GL8 drag error {e_gl} at {:?}", r.q);
        let e16 = math::norm_inf(&math::sub(&gl.drag, &s16.drag)) / scale;
        worst_gl_vs_16 = worst_gl_vs_16.max(e16);
        // The strip sums converge monotonically in n for this smooth case (second order).
        let mut prev = f64::INFINITY;
        for n in [4u16, 16, 64, 256] {
            let s = hydro_terms(&hp, &r.q, &r.dq, Quadrature::Strips(n), Terms::ALL);
            let e = math::norm_inf(&math::sub(&s.buoyancy, &fine.buoyancy))
                + math::mat_norm_inf(&mat_sub(&s.added_mass, &fine.added_mass));
            assert!(e <= prev + 1e-12);
            prev = e;
        }
    }
    assert!(worst_gl_vs_16 < 0.01, "GL8 vs 16 strips {worst_gl_vs_16}");
}

fn mat_sub(a: &Mat3, b: &Mat3) -> Mat3 {
    math::mat_add(a, &math::mat_scale(-1.0, b))
}

#[test]
fn drag_dissipates_and_added_mass_is_positive_semidefinite() {
    let hp = HydroParams::DEFAULT;
    for (_, r) in gait_samples().step_by(7) {
        let h = hydro_terms(&hp, &r.q, &r.dq, Quadrature::GaussLegendre8, Terms::ALL);
        assert!(math::dot(&h.drag, &r.dq) <= 1e-12, "drag does work");
        for a in 0..3 {
            for b in 0..3 {
                assert!((h.added_mass[a][b] - h.added_mass[b][a]).abs() < 1e-12);
            }
        }
        // xᵀ MA x ≥ 0 along the reference acceleration and the unit axes.
        for x in [
            r.ddq,
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, -1.0, 1.0],
        ] {
            assert!(math::dot(&x, &math::mat_vec(&h.added_mass, &x)) >= -1e-12);
        }
    }
}

#[test]
fn nominal_and_plant_split() {
    let leg = LegParams::paper();
    let p = UnderwaterParams::DEFAULT;
    let nominal = UnderwaterNominal::new(leg, p, NominalSplit::DEFAULT, Terms::ALL, ENV).unwrap();
    let rigid_only =
        UnderwaterNominal::new(leg, p, NominalSplit::DEFAULT, Terms::NONE, ENV).unwrap();
    let plant = UnderwaterPlant::new(Rigid(leg), p, Terms::ALL, [2.56; 3], ENV).unwrap();
    for (t, r) in gait_samples().step_by(50) {
        let q = r.q;
        let dq = r.dq;
        assert_eq!(rigid_only.mass_matrix(&q), leg.mass_matrix(&q));
        assert_eq!(
            NominalDynamics::bias(&rigid_only, &q, &dq),
            NominalDynamics::bias(&leg, &q, &dq)
        );
        let (tf, ts, tw, ma) = plant.disturbance(&q, &dq);
        let rb = NominalDynamics::bias(&leg, &q, &dq);
        let pb = PlantDynamics::bias(&plant, t, &q, &dq);
        let nb = NominalDynamics::bias(&nominal, &q, &dq);
        for j in 0..3 {
            assert!((pb[j] - (rb[j] + tf[j] + ts[j] - tw[j])).abs() < 1e-9);
            assert!((nb[j] - (rb[j] + 0.9 * tf[j] + 0.9 * ts[j] - tw[j])).abs() < 1e-9);
        }
        let pm = PlantDynamics::mass_matrix(&plant, t, &q);
        let nm = nominal.mass_matrix(&q);
        let m = leg.mass_matrix(&q);
        for a in 0..3 {
            for b in 0..3 {
                let rotor = if a == b { 2.56 } else { 0.0 };
                assert!((pm[a][b] - (m[a][b] + ma[a][b] + rotor)).abs() < 1e-9);
                assert!((nm[a][b] - (m[a][b] + ma[a][b])).abs() < 1e-9);
            }
        }
    }
}

#[test]
fn environment_is_a_run_time_input() {
    let leg = LegParams::paper();
    let p = UnderwaterParams::DEFAULT;
    let mut n = UnderwaterNominal::new(leg, p, NominalSplit::DEFAULT, Terms::ALL, ENV).unwrap();
    let q = [0.294, 0.367, -0.280];
    let dq = [0.1, 0.2, -0.1];
    let deep = NominalDynamics::bias(&n, &q, &dq);
    n.set_environment(Environment {
        pressure_mpa: 0.1,
        temperature_c: 20.0,
    })
    .unwrap();
    let shallow = NominalDynamics::bias(&n, &q, &dq);
    assert!(
        (deep[1] - shallow[1]).abs() > 5.0,
        "{deep:?} vs {shallow:?}"
    );
    let err = n
        .set_environment(Environment {
            pressure_mpa: -1.0,
            temperature_c: 2.0,
        })
        .unwrap_err();
    let msg = std::format!("{err}");
    assert!(
        msg.contains("pressure_mpa") && msg.contains("MPa") && msg.contains("[0, 120]"),
        "{msg}"
    );
    // The rejected environment is not applied.
    assert_eq!(n.env.pressure_mpa, 0.1);
}

#[test]
fn validation_names_field_unit_and_range() {
    let mut p = UnderwaterParams::DEFAULT;
    p.hydro.cd = f64::NAN;
    let msg = std::format!("{}", p.validate().unwrap_err());
    assert!(msg.contains("hydro.cd") && msg.contains("[0, 5]"), "{msg}");
    let mut p = UnderwaterParams::DEFAULT;
    p.seal[2] = SealModel::Parametric(SealParams {
        w_eps: 0.0,
        ..SealParams::DEFAULT
    });
    let msg = std::format!("{}", p.validate().unwrap_err());
    assert!(msg.contains("seal.w_eps") && msg.contains("rad/s"), "{msg}");
    let mut p = UnderwaterParams::DEFAULT;
    p.oil[0] = OilModel::Parametric(OilParams {
        gear_ratio: 0.5,
        ..OilParams::DEFAULT
    });
    assert_eq!(p.validate().unwrap_err().field, "oil.gear_ratio");
    let r = UnderwaterPlant::new(
        Rigid(LegParams::paper()),
        UnderwaterParams::DEFAULT,
        Terms::ALL,
        [0.0, -1.0, 0.0],
        ENV,
    );
    assert_eq!(r.unwrap_err().field, "plant.rotor_inertia");
}

#[test]
fn lookup_tables_reproduce_the_parametric_models() {
    let seal = SealParams::DEFAULT;
    let oil = OilParams::DEFAULT;
    let speeds: std::vec::Vec<f64> = (0..25).map(|k| -0.6 + 0.05 * k as f64).collect();
    let pressures = [0.1, 5.0, 10.0, 15.0, 20.0];
    let ts = SpeedPressureTable::from_seal(&seal, &speeds, &pressures).unwrap();
    let to = SpeedPressureTable::from_oil(&oil, 2.0, &speeds, &pressures).unwrap();
    // At the nodes: exact.
    for &v in &speeds {
        for &pr in &pressures {
            assert!((ts.eval(v, pr) - seal.torque(v, pr)).abs() < 1e-9);
            assert!((to.eval(v, pr) - oil.torque(v, pr, 2.0)).abs() < 1e-9);
        }
    }
    // Between nodes: the viscous oil torque is linear in speed (exact) and smooth in pressure.
    for k in 0..200 {
        let v = -0.9 + 0.009 * k as f64; // includes extrapolation beyond ±0.6
        let pr = 10.1;
        let rel = (to.eval(v, pr) - oil.torque(v, pr, 2.0)).abs() / oil.coefficient(pr, 2.0);
        assert!(rel < 2e-3, "oil table at {v}: {rel}");
    }
    // A table swapped into the model gives the same torques at the bench grid.
    let mut p = UnderwaterParams::DEFAULT;
    p.seal = [SealModel::Table(ts); 3];
    p.oil = [OilModel::Table(to); 3];
    let env = Environment {
        pressure_mpa: 10.0,
        temperature_c: 2.0,
    };
    let (tf, tso) = joint_resistance(&p, &[0.1, -0.2, 0.35], &env);
    let (tf0, ts0) = joint_resistance(&UnderwaterParams::DEFAULT, &[0.1, -0.2, 0.35], &env);
    for j in 0..3 {
        assert!((tf[j] - tf0[j]).abs() < 1e-9);
        assert!((tso[j] - ts0[j]).abs() < 1e-9);
    }
    // Bad tables are rejected with the field named.
    let e = SpeedPressureTable::new(&[0.0, 0.0], &[1.0], &[0.0, 0.0]).unwrap_err();
    assert_eq!(e.field, "table.speed");
    let e = SpeedPressureTable::new(&[0.0, 1.0], &[1.0], &[0.0]).unwrap_err();
    assert_eq!(e.field, "table.torque (count)");
    let e = SpeedPressureTable::new(&[0.0, 1.0], &[1.0], &[0.0, f64::NAN]).unwrap_err();
    assert_eq!(e.field, "table.torque");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Bounded inputs give finite torques within physical bounds, for every term.
    #[test]
    fn bounded_inputs_give_finite_bounded_torques(
        q in proptest::array::uniform3(-3.2f64..3.2),
        dq in proptest::array::uniform3(-3.0f64..3.0),
        p_mpa in 0.0f64..120.0,
        t_c in -5.0f64..80.0,
    ) {
        let env = Environment { pressure_mpa: p_mpa, temperature_c: t_c };
        let hp = HydroParams::DEFAULT;
        let h = hydro_terms(&hp, &q, &dq, Quadrature::GaussLegendre8, Terms::ALL);
        prop_assert!(math::is_finite3(&h.drag) && math::is_finite3(&h.buoyancy));
        // Buoyancy is bounded by (total buoyant force) × (reach 1.51 m).
        prop_assert!(math::norm_inf(&h.buoyancy) <= 118.1 * 1.51);
        // Drag ≤ ½ ρ CD Σ D a (v_max)² × reach, v_max = reach × ‖q̇‖₁.
        let vmax = 1.51 * (dq[0].abs() + dq[1].abs() + dq[2].abs());
        let bound = 0.5 * 1025.0 * 1.2 * (0.12 * 0.66 + 0.08 * 0.85) * vmax * vmax * 1.51 + 1e-9;
        prop_assert!(math::norm_inf(&h.drag) <= bound);
        let (tf, ts) = joint_resistance(&UnderwaterParams::DEFAULT, &dq, &env);
        prop_assert!(math::is_finite3(&tf) && math::is_finite3(&ts));
        let s = SealParams::DEFAULT;
        for j in 0..3 {
            let tc = s.tc0 + s.kp * p_mpa;
            let bf = s.bf0 * (s.alpha_p * p_mpa).exp();
            prop_assert!(tf[j].abs() <= 1.5 * tc + bf * dq[j].abs() + 1e-9);
            // Dissipative: τ has the sign of q̇.
            prop_assert!(tf[j] * dq[j] >= 0.0 && ts[j] * dq[j] >= 0.0);
        }
        for a in 0..3 { for b in 0..3 { prop_assert!(h.added_mass[a][b].is_finite()); } }
    }

    /// Tables never produce non-finite values, whatever finite speed and pressure they get.
    #[test]
    fn tables_are_finite(v in -1e6f64..1e6, p in -10.0f64..200.0) {
        let t = SpeedPressureTable::from_oil(&OilParams::DEFAULT, 2.0, &[-1.0, 0.0, 1.0], &[0.0, 20.0]).unwrap();
        prop_assert!(t.eval(v, p).is_finite());
    }
}
