//! The closed-form / planar evaluation of the Morison integrals (`hydro_terms`) and the memoised
//! pressure factors of τf, τs (`UnderwaterNominal`, `UnderwaterPlant`) against a plain reference:
//! the straightforward per-node evaluation — a full 3-D point Jacobian at every quadrature node,
//! normal velocity by projection, `Jvᵀ dF` summed node by node — and the seal/oil formulas of
//! docs/disturbances.md written out with std's `exp`/`tanh`. Agreement is required to 1e-12 relative
//! over random states, geometries, depths and oil temperatures, and the memo must be exact
//! (bit-identical) whichever way the environment or the parameters change.

use proptest::prelude::*;
use uwml_core::dynamics::NominalDynamics;
use uwml_core::leg::{LegParams, RigidLeg};
use uwml_core::math::{self, Mat3, Vec3, ZERO3};
use uwml_core::underwater::*;
use uwml_sim::plant::PlantDynamics;
use uwml_sim::plant::RigidPlant;
use uwml_sim::UnderwaterPlant;

/// 8-point Gauss–Legendre nodes and weights on [−1, 1] (Abramowitz & Stegun, Table 25.4).
#[allow(clippy::excessive_precision)]
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (-0.525_532_409_916_329_0, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362_0),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362_0),
    (0.525_532_409_916_329_0, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
];

/// The reference: per quadrature node, the 3-D point Jacobian of `point_on_link`, the normal
/// velocity `(I − eeᵀ) Jv q̇`, the strip forces of docs/disturbances.md and `Jvᵀ dF`, summed.
fn reference_hydro(hp: &HydroParams, q: &Vec3, dq: &Vec3, quad: Quadrature) -> HydroTerms {
    let mut out = HydroTerms {
        drag: ZERO3,
        buoyancy: ZERO3,
        added_mass: [[0.0; 3]; 3],
    };
    let frames = link_frames(q, hp.length_m[0], hp.length_m[1]);
    for l in 0..2 {
        let link = l + 2;
        let len = hp.length_m[l];
        let dia = hp.diameter_m[l];
        let area = std::f64::consts::PI * dia * dia / 4.0;
        let (r, _) = frames[link];
        let e = [r[0][0], r[1][0], r[2][0]];
        let mut nodes: Vec<(f64, f64)> = Vec::new();
        match quad {
            Quadrature::GaussLegendre8 => {
                let half = 0.5 * len;
                for (x, w) in GL8 {
                    nodes.push((-half + half * x, half * w));
                }
            }
            Quadrature::Strips(n) => {
                let n = n.max(1);
                let w = len / n as f64;
                for k in 0..n {
                    nodes.push((-len + (k as f64 + 0.5) * w, w));
                }
            }
        }
        for (x, w) in nodes {
            let (_, jv) = point_on_link(&frames, link, x);
            let v = math::mat_vec(&jv, dq);
            let vn = math::axpy(&v, -math::dot(&e, &v), &e);
            let f_drag = math::scale(-0.5 * hp.rho_w * hp.cd * dia * math::norm2(&vn) * w, &vn);
            out.drag = math::add(&out.drag, &math::mat_t_vec(&jv, &f_drag));
            let f_buoy = [0.0, 0.0, hp.rho_w * hp.g * area * w];
            out.buoyancy = math::add(&out.buoyancy, &math::mat_t_vec(&jv, &f_buoy));
            // Column b of (I − eeᵀ) Jv, dotted with column a of Jv.
            for a in 0..3 {
                for b in 0..3 {
                    let ca = [jv[0][a], jv[1][a], jv[2][a]];
                    let cb = [jv[0][b], jv[1][b], jv[2][b]];
                    let pcb = math::axpy(&cb, -math::dot(&e, &cb), &e);
                    out.added_mass[a][b] += hp.rho_w * hp.ca * area * w * math::dot(&ca, &pcb);
                }
            }
        }
    }
    out
}

/// τf and τs of docs/disturbances.md written out (std `exp`/`tanh`, not the crate's code).
fn reference_resistance(s: &SealParams, o: &OilParams, dq: f64, env: &Environment) -> (f64, f64) {
    let p = env.pressure_mpa;
    let tc = s.tc0 + s.kp * p;
    let ts = s.ts_ratio * tc;
    let bf = s.bf0 * (s.alpha_p * p).exp();
    let tau_f =
        (tc + (ts - tc) * (-(dq / s.w_stribeck).powi(2)).exp()) * (dq / s.w_eps).tanh() + bf * dq;
    let mu = o.mu_ref * (-o.b_temp * (env.temperature_c - o.t_ref_c)).exp() * (o.alpha_p * p).exp();
    (tau_f, o.gear_ratio * o.gear_ratio * o.cv * mu * dq)
}

/// `‖a − b‖∞ / ‖b‖∞` (0 when both vanish).
fn rel3(a: &Vec3, b: &Vec3) -> f64 {
    let d = math::norm_inf(&math::sub(a, b));
    if d == 0.0 {
        0.0
    } else {
        d / math::norm_inf(b)
    }
}

fn rel_mat(a: &Mat3, b: &Mat3) -> f64 {
    let mut d: f64 = 0.0;
    let mut s: f64 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            d = d.max((a[i][j] - b[i][j]).abs());
            s = s.max(b[i][j].abs());
        }
    }
    if d == 0.0 {
        0.0
    } else {
        d / s
    }
}

/// Worst relative differences (drag, buoyancy, added mass) of `hydro_terms` vs the reference.
fn hydro_errors(hp: &HydroParams, q: &Vec3, dq: &Vec3, quad: Quadrature) -> [f64; 3] {
    let a = hydro_terms(hp, q, dq, quad, Terms::ALL);
    let b = reference_hydro(hp, q, dq, quad);
    [
        rel3(&a.drag, &b.drag),
        rel3(&a.buoyancy, &b.buoyancy),
        rel_mat(&a.added_mass, &b.added_mass),
    ]
}

fn hydro_params() -> impl Strategy<Value = HydroParams> {
    (
        900.0f64..1300.0,
        9.7f64..9.9,
        0.0f64..5.0,
        0.0f64..3.0,
        proptest::array::uniform2(0.01f64..0.5),
        proptest::array::uniform2(0.05f64..3.0),
    )
        .prop_map(|(rho_w, g, cd, ca, diameter_m, length_m)| HydroParams {
            rho_w,
            g,
            cd,
            ca,
            diameter_m,
            length_m,
        })
}

fn environment() -> impl Strategy<Value = Environment> {
    (0.0f64..120.0, -5.0f64..80.0).prop_map(|(pressure_mpa, temperature_c)| Environment {
        pressure_mpa,
        temperature_c,
    })
}

/// Joint speeds over six decades, either sign, and exact zeros (rest, single-joint motion).
fn speed() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => Just(0.0),
        6 => (-3.0f64..3.0, -6i32..1).prop_map(|(v, e)| v * 10f64.powi(e)),
    ]
}

/// The agreement figure, printed for the report (`cargo test -p uwml_core --test
/// underwater_closed_form -- --nocapture`): 20 000 deterministic pseudo-random states on the
/// default geometry, GL8 and 16 strips, every term.
#[test]
fn agreement_with_the_per_node_reference_over_many_states() {
    let hp = HydroParams::DEFAULT;
    let mut worst = [[0.0f64; 3]; 2];
    // A small LCG: reproducible without a dependency.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..20_000 {
        let q: Vec3 = std::array::from_fn(|_| -3.2 + 6.4 * next());
        let dq: Vec3 = std::array::from_fn(|_| -3.0 + 6.0 * next());
        for (i, quad) in [Quadrature::GaussLegendre8, Quadrature::Strips(16)]
            .into_iter()
            .enumerate()
        {
            let e = hydro_errors(&hp, &q, &dq, quad);
            for t in 0..3 {
                worst[i][t] = worst[i][t].max(e[t]);
            }
        }
    }
    println!(
        "closed form vs per-node reference, worst relative difference over 20000 states: \
         GL8 drag {:.2e} buoyancy {:.2e} added mass {:.2e}; 16 strips drag {:.2e} buoyancy {:.2e} \
         added mass {:.2e}",
        worst[0][0], worst[0][1], worst[0][2], worst[1][0], worst[1][1], worst[1][2]
    );
    for w in worst.iter().flatten() {
        assert!(*w <= 1e-12, "{worst:?}");
    }
}

fn model_bias_reference(
    rigid: &RigidLeg,
    params: &UnderwaterParams,
    split: &NominalSplit,
    env: &Environment,
    q: &Vec3,
    dq: &Vec3,
) -> (Mat3, Vec3) {
    let (mut m, mut b) = rigid.mass_and_bias(q, dq);
    let h = reference_hydro(&params.hydro, q, dq, Quadrature::GaussLegendre8);
    m = math::mat_add(&m, &h.added_mass);
    for j in 0..3 {
        let (SealModel::Parametric(s), OilModel::Parametric(o)) = (&params.seal[j], &params.oil[j])
        else {
            unreachable!("parametric models only");
        };
        let (tf, ts) = reference_resistance(s, o, dq[j], env);
        b[j] += -split.hydro_factor * (h.drag[j] + h.buoyancy[j])
            + split.seal_factor * tf
            + split.oil_factor * ts;
    }
    (m, b)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// `hydro_terms` equals the per-node reference on random geometries and states, for GL8
    /// and for strip rules (1, 3, 16 strips), every term.
    #[test]
    fn hydro_terms_match_the_per_node_reference(
        hp in hydro_params(),
        q in proptest::array::uniform3(-7.0f64..7.0),
        dq in proptest::array::uniform3(speed()),
        n in prop_oneof![Just(1u16), Just(3), Just(16)],
    ) {
        for quad in [Quadrature::GaussLegendre8, Quadrature::Strips(n)] {
            let e = hydro_errors(&hp, &q, &dq, quad);
            prop_assert!(e.iter().all(|&x| x <= 1e-12), "{quad:?}: {e:?} at q {q:?} dq {dq:?}");
        }
        // The terms are computed independently: selecting one gives the same value as ALL.
        let all = hydro_terms(&hp, &q, &dq, Quadrature::GaussLegendre8, Terms::ALL);
        let drag = hydro_terms(&hp, &q, &dq, Quadrature::GaussLegendre8, Terms { drag: true, ..Terms::NONE });
        prop_assert_eq!(drag.drag, all.drag);
        prop_assert_eq!(drag.buoyancy, ZERO3);
        prop_assert_eq!(drag.added_mass, [[0.0; 3]; 3]);
    }

    /// The nominal model (memoised pressure factors, closed-form hydrodynamics) equals the
    /// reference composition `Mn = M + MA`, `Fn = bias + kf τf + ks τs − kw τw` at random depths
    /// and temperatures, to 1e-12 relative.
    #[test]
    fn nominal_model_matches_the_reference_at_random_operating_points(
        q in proptest::array::uniform3(-3.2f64..3.2),
        dq in proptest::array::uniform3(speed()),
        env in environment(),
        seal_factor in 0.0f64..2.0,
    ) {
        let rigid = RigidLeg::new(LegParams::paper());
        let params = UnderwaterParams::DEFAULT;
        let split = NominalSplit { seal_factor, ..NominalSplit::DEFAULT };
        let n = UnderwaterNominal::new(rigid, params, split, Terms::ALL, env).unwrap();
        let (m, b) = n.mass_and_bias(&q, &dq);
        let (mr, br) = model_bias_reference(&rigid, &params, &split, &env, &q, &dq);
        prop_assert!(rel_mat(&m, &mr) <= 1e-12, "Mn {m:?} vs {mr:?}");
        prop_assert!(rel3(&b, &br) <= 1e-12, "Fn {b:?} vs {br:?}");
    }

    /// Memoised and direct pressure factors are bit-identical, and so are `mass_and_bias`,
    /// `mass_matrix` and `bias`; a model that reached its environment by `set_environment`, by
    /// direct assignment of `env`, or by direct changes to `params` equals a freshly built one.
    #[test]
    fn memo_is_exact_whichever_way_the_operating_point_changes(
        q in proptest::array::uniform3(-3.2f64..3.2),
        dq in proptest::array::uniform3(speed()),
        env0 in environment(),
        env1 in environment(),
        alpha_p in 0.0f64..0.05,
    ) {
        let rigid = RigidLeg::new(LegParams::paper());
        let p = UnderwaterParams::DEFAULT;
        let split = NominalSplit::DEFAULT;
        let fresh = UnderwaterNominal::new(rigid, p, split, Terms::ALL, env1).unwrap();
        let mut by_setter = UnderwaterNominal::new(rigid, p, split, Terms::ALL, env0).unwrap();
        by_setter.set_environment(env1).unwrap();
        let mut by_field = UnderwaterNominal::new(rigid, p, split, Terms::ALL, env0).unwrap();
        by_field.env = env1;
        let (m, b) = fresh.mass_and_bias(&q, &dq);
        for other in [&by_setter, &by_field] {
            prop_assert_eq!(other.mass_and_bias(&q, &dq), (m, b));
            prop_assert_eq!(other, &fresh);
        }
        prop_assert_eq!(fresh.mass_matrix(&q), m);
        prop_assert_eq!(NominalDynamics::bias(&fresh, &q, &dq), b);
        // Bit-identical to the public, unmemoised functions composed as the model documents.
        let h = hydro_terms(&p.hydro, &q, &dq, Quadrature::GaussLegendre8, Terms::ALL);
        let (tf, ts) = joint_resistance(&p, &dq, &env1);
        let (_, mut expect) = rigid.mass_and_bias(&q, &dq);
        expect = math::axpy(&expect, -split.hydro_factor, &math::add(&h.drag, &h.buoyancy));
        expect = math::axpy(&expect, split.seal_factor, &tf);
        expect = math::axpy(&expect, split.oil_factor, &ts);
        prop_assert_eq!(b, expect);
        // A parameter changed behind the memo's back (a pub field) is still honoured.
        let mut changed = p;
        for j in 0..3 {
            changed.seal[j] = SealModel::Parametric(SealParams { alpha_p, ..SealParams::DEFAULT });
            changed.oil[j] = OilModel::Parametric(OilParams { alpha_p, ..OilParams::DEFAULT });
        }
        let mut behind = fresh;
        behind.params = changed;
        let rebuilt = UnderwaterNominal::new(rigid, changed, split, Terms::ALL, env1).unwrap();
        prop_assert_eq!(behind.mass_and_bias(&q, &dq), rebuilt.mass_and_bias(&q, &dq));
        // The plant: same memo, same exactness.
        let pf = UnderwaterPlant::new(RigidPlant::paper(), p, Terms::ALL, [2.56; 3], env1).unwrap();
        let mut ps = UnderwaterPlant::new(RigidPlant::paper(), p, Terms::ALL, [2.56; 3], env0).unwrap();
        ps.set_environment(env1).unwrap();
        let mut pd = UnderwaterPlant::new(RigidPlant::paper(), p, Terms::ALL, [2.56; 3], env0).unwrap();
        pd.env = env1;
        let t = 0.25;
        let want = PlantDynamics::mass_and_bias(&pf, t, &q, &dq);
        prop_assert_eq!(PlantDynamics::mass_and_bias(&ps, t, &q, &dq), want);
        prop_assert_eq!(PlantDynamics::mass_and_bias(&pd, t, &q, &dq), want);
        let (dtf, dts, _, _) = pf.disturbance(&q, &dq);
        prop_assert_eq!((dtf, dts), (tf, ts));
    }
}

/// The plant's true torques against the reference formulas at a few operating points (the
/// plant side shares the evaluation, so simulations change only by rounding).
#[test]
fn plant_disturbance_matches_the_reference() {
    let p = UnderwaterParams::DEFAULT;
    let (SealModel::Parametric(s), OilModel::Parametric(o)) = (p.seal[0], p.oil[0]) else {
        unreachable!()
    };
    for env in [
        Environment::DEPTH_1000M,
        Environment {
            pressure_mpa: 0.0,
            temperature_c: 20.0,
        },
        Environment {
            pressure_mpa: 120.0,
            temperature_c: -5.0,
        },
    ] {
        let plant =
            UnderwaterPlant::new(RigidPlant::paper(), p, Terms::ALL, [0.0; 3], env).unwrap();
        for (q, dq) in [
            ([0.294, 0.158, -0.105], [0.1, -0.2, 0.35]),
            ([0.0, 1.2, -2.0], [0.0, 0.0, 1e-4]),
            ([-1.0, -0.5, 0.7], [-2.0, 1.5, -0.01]),
        ] {
            let (tf, ts, tw, ma) = plant.disturbance(&q, &dq);
            let h = reference_hydro(&p.hydro, &q, &dq, Quadrature::GaussLegendre8);
            assert!(rel3(&tw, &math::add(&h.drag, &h.buoyancy)) <= 1e-12);
            assert!(rel_mat(&ma, &h.added_mass) <= 1e-12);
            for j in 0..3 {
                let (rf, rs) = reference_resistance(&s, &o, dq[j], &env);
                assert!(
                    (tf[j] - rf).abs() <= 1e-12 * rf.abs().max(1e-300),
                    "{tf:?} {rf}"
                );
                assert!(
                    (ts[j] - rs).abs() <= 1e-12 * rs.abs().max(1e-300),
                    "{ts:?} {rs}"
                );
            }
        }
    }
}

/// Structure the closed form exposes, checked on the reference: hydrodynamics does not depend
/// on q1 and the added mass does not couple joint 1 to joints 2–3.
#[test]
fn reference_shows_the_planar_structure() {
    let hp = HydroParams::DEFAULT;
    for q in [[0.294, 0.158, -0.105], [1.9, -0.7, 2.2]] {
        let dq = [0.4, -0.3, 0.2];
        let a = reference_hydro(&hp, &q, &dq, Quadrature::GaussLegendre8);
        let b = reference_hydro(
            &hp,
            &[q[0] - 2.5, q[1], q[2]],
            &dq,
            Quadrature::GaussLegendre8,
        );
        assert!(rel3(&a.drag, &b.drag) < 1e-13 && rel3(&a.buoyancy, &b.buoyancy) < 1e-13);
        assert!(rel_mat(&a.added_mass, &b.added_mass) < 1e-13);
        let scale = a.added_mass[0][0].abs();
        for j in 1..3 {
            assert!(a.added_mass[0][j].abs() < 1e-14 * scale);
            assert!(a.added_mass[j][0].abs() < 1e-14 * scale);
        }
    }
}
