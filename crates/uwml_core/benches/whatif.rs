//! "What if" figures for the hot spots BENCHMARKS.md reports (issue 9): the same computation as
//! a uwml figure, restructured as its owner could restructure it, so each proposed fix comes with
//! a measured gain and a checked result. Nothing here is used by uwml itself. (Earlier what-ifs —
//! one `rigid_body_terms` per RK4 stage, the leg's parameter-only products folded once, one
//! quadrature pass for the underwater nominal model — were adopted upstream as
//! `mass_and_bias`, `RigidLeg`/`RigidPlant::prepared()` and `UnderwaterNominal::mass_and_bias`;
//! the "lean ASTSMC-ESO step" — precomputed `1/(a β0)`, `h/Tlp`, one √ per joint, no copy of
//! the output — became `AstSmcEso`'s own step and `Controller::step_into`, and its LDLᵀ solve
//! measured slower than the adjugate `solve_spd_adj` the controllers keep.)
//!
//! - `astsmc_eso_uw_linear`: the real `AstSmcEso` with the underwater nominal model of the
//!   `astsmc_eso_uw` figure whose Morison integrals use that the point Jacobian is linear along
//!   a link, `Jv(x) = J0 + x J1`: two Jacobians per link instead of 8; buoyancy and added mass in
//!   closed form from the moments Σw, Σwx, Σwx² (exact for the 8-point Gauss–Legendre rule); only
//!   drag keeps the 8-point loop, on v(x) = v0 + x v1. Checked against `hydro_terms`
//!   (≤ 1e-10 relative) and the real controller (≤ 1e-9) before timing.
//!
//! `cargo bench -p uwml_core --bench whatif` (criterion), or `whatif --count NAME N` for callgrind.

mod common;

use common::{inputs, N_INPUTS};
use criterion::{criterion_group, Criterion};
use std::hint::black_box;
use std::time::Duration;
use uwml_core::control::{AstSmcEso, AstSmcEsoParams, Controller};
use uwml_core::dynamics::NominalDynamics;
use uwml_core::leg::RigidLeg;
use uwml_core::math::{Mat3, Vec3};
use uwml_core::underwater::{
    hydro_terms, joint_resistance, link_frames, point_on_link, HydroParams, HydroTerms, Quadrature,
    Terms, UnderwaterNominal,
};

/// 8-point Gauss–Legendre nodes and weights on [−1, 1] (Abramowitz & Stegun 25.4, as underwater.rs).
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

/// `hydro_terms` for GL8 with Jv(x) = J0 + x J1 (see the module doc).
fn hydro_linear(hp: &HydroParams, q: &Vec3, dq: &Vec3, terms: Terms) -> HydroTerms {
    let mut out = HydroTerms {
        drag: [0.0; 3],
        buoyancy: [0.0; 3],
        added_mass: [[0.0; 3]; 3],
    };
    let frames = link_frames(q, hp.length_m[0], hp.length_m[1]);
    for l in 0..2 {
        let link = l + 2;
        let len = hp.length_m[l];
        let dia = hp.diameter_m[l];
        let area = core::f64::consts::PI * dia * dia / 4.0;
        let (r, _) = frames[link];
        let e = [r[0][0], r[1][0], r[2][0]];
        let (_, j0) = point_on_link(&frames, link, 0.0);
        let (_, j1p) = point_on_link(&frames, link, 1.0);
        let mut j1 = [[0.0; 3]; 3];
        for a in 0..3 {
            for b in 0..3 {
                j1[a][b] = j1p[a][b] - j0[a][b];
            }
        }
        // Moments of the weight over x ∈ [−len, 0].
        let (m0, m1, m2) = (len, -0.5 * len * len, len * len * len / 3.0);
        if terms.buoyancy {
            let f = hp.rho_w * hp.g * area;
            for j in 0..3 {
                out.buoyancy[j] += f * (j0[2][j] * m0 + j1[2][j] * m1);
            }
        }
        if terms.added_mass {
            // P = I − eeᵀ; Σ w JᵀPJ = A00 m0 + (A01 + A01ᵀ) m1 + A11 m2.
            let am_k = hp.rho_w * hp.ca * area;
            let pj = |jm: &Mat3| -> Mat3 {
                let mut o = [[0.0; 3]; 3];
                for c in 0..3 {
                    let d = e[0] * jm[0][c] + e[1] * jm[1][c] + e[2] * jm[2][c];
                    for a in 0..3 {
                        o[a][c] = jm[a][c] - d * e[a];
                    }
                }
                o
            };
            let (p0, p1) = (pj(&j0), pj(&j1));
            for a in 0..3 {
                for b in 0..3 {
                    let mut a00 = 0.0;
                    let mut a01 = 0.0;
                    let mut a10 = 0.0;
                    let mut a11 = 0.0;
                    for k in 0..3 {
                        a00 += j0[k][a] * p0[k][b];
                        a01 += j0[k][a] * p1[k][b];
                        a10 += j1[k][a] * p0[k][b];
                        a11 += j1[k][a] * p1[k][b];
                    }
                    out.added_mass[a][b] += am_k * (a00 * m0 + (a01 + a10) * m1 + a11 * m2);
                }
            }
        }
        if terms.drag {
            let k = -0.5 * hp.rho_w * hp.cd * dia;
            let mv = |jm: &Mat3| {
                [
                    jm[0][0] * dq[0] + jm[0][1] * dq[1] + jm[0][2] * dq[2],
                    jm[1][0] * dq[0] + jm[1][1] * dq[1] + jm[1][2] * dq[2],
                    jm[2][0] * dq[0] + jm[2][1] * dq[1] + jm[2][2] * dq[2],
                ]
            };
            let proj = |v: Vec3| {
                let d = e[0] * v[0] + e[1] * v[1] + e[2] * v[2];
                [v[0] - d * e[0], v[1] - d * e[1], v[2] - d * e[2]]
            };
            let (n0, n1) = (proj(mv(&j0)), proj(mv(&j1)));
            let half = 0.5 * len;
            let (mut f0, mut f1) = ([0.0; 3], [0.0; 3]);
            for (xg, wg) in GL8 {
                let x = -half + half * xg;
                let w = half * wg;
                let vn = [n0[0] + x * n1[0], n0[1] + x * n1[1], n0[2] + x * n1[2]];
                let c = k * w * (vn[0] * vn[0] + vn[1] * vn[1] + vn[2] * vn[2]).sqrt();
                for a in 0..3 {
                    f0[a] += c * vn[a];
                    f1[a] += c * x * vn[a];
                }
            }
            for j in 0..3 {
                out.drag[j] += j0[0][j] * f0[0]
                    + j0[1][j] * f0[1]
                    + j0[2][j] * f0[2]
                    + j1[0][j] * f1[0]
                    + j1[1][j] * f1[1]
                    + j1[2][j] * f1[2];
            }
        }
    }
    out
}

/// The underwater nominal model with one pass and the linear-Jacobian integrals.
struct LinearUw(UnderwaterNominal<RigidLeg>);

impl NominalDynamics for LinearUw {
    fn mass_matrix(&self, q: &Vec3) -> Mat3 {
        self.0.mass_matrix(q)
    }
    fn bias(&self, q: &Vec3, dq: &Vec3) -> Vec3 {
        self.0.bias(q, dq)
    }
    fn mass_and_bias(&self, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        let n = &self.0;
        let (mut m, mut b) = n.rigid.mass_and_bias(q, dq);
        let t = n.terms;
        let h = hydro_linear(&n.params.hydro, q, dq, t);
        if t.added_mass {
            for a in 0..3 {
                for c in 0..3 {
                    m[a][c] += h.added_mass[a][c];
                }
            }
        }
        let (tf, ts) = joint_resistance(&n.params, dq, &n.env);
        for j in 0..3 {
            b[j] -= n.split.hydro_factor * (h.drag[j] + h.buoyancy[j]);
            if t.seal {
                b[j] += n.split.seal_factor * tf[j];
            }
            if t.oil {
                b[j] += n.split.oil_factor * ts[j];
            }
        }
        (m, b)
    }
}

fn check_hydro_linear() {
    let hp = common::uw_nominal().params.hydro;
    let xs = inputs();
    let mut worst = 0.0f64;
    for (i, x) in xs.iter().enumerate() {
        // Larger joint rates than the inputs', so drag is far from zero.
        let dq = [
            x.dq[0] * 100.0,
            x.dq[1] * 10.0 - 0.5 * (i as f64 / 64.0),
            1.0 - x.dq[2],
        ];
        let a = hydro_terms(&hp, &x.q, &dq, Quadrature::GaussLegendre8, Terms::ALL);
        let b = hydro_linear(&hp, &x.q, &dq, Terms::ALL);
        let scale = |v: f64| v.abs().max(1e-3);
        for j in 0..3 {
            worst = worst.max((a.drag[j] - b.drag[j]).abs() / scale(a.drag[j]));
            worst = worst.max((a.buoyancy[j] - b.buoyancy[j]).abs() / scale(a.buoyancy[j]));
            for k in 0..3 {
                worst = worst.max(
                    (a.added_mass[j][k] - b.added_mass[j][k]).abs() / scale(a.added_mass[j][k]),
                );
            }
        }
    }
    assert!(
        worst <= 1e-10,
        "linear-Jacobian Morison integrals differ from hydro_terms by {worst:e}"
    );
}

fn uw_linear() -> AstSmcEso<LinearUw> {
    AstSmcEso::new(AstSmcEsoParams::table3(), LinearUw(common::uw_nominal())).expect("table 3")
}

fn check_uw_linear() {
    let xs = inputs();
    let mut a = AstSmcEso::new(AstSmcEsoParams::table3(), common::uw_nominal()).expect("table 3");
    let mut b = uw_linear();
    let mut worst = 0.0f64;
    for k in 0..5_000 {
        let x = &xs[k & (N_INPUTS - 1)];
        let ta = a.step(&x.q, &x.dq, &x.r).tau;
        let tb = b.step(&x.q, &x.dq, &x.r).tau;
        for j in 0..3 {
            worst = worst.max((ta[j] - tb[j]).abs() / ta[j].abs().max(1.0));
        }
    }
    assert!(
        worst <= 1e-9,
        "linear-Jacobian underwater controller differs by {worst:e}"
    );
}

fn check() {
    check_hydro_linear();
    check_uw_linear();
}

fn bench(c: &mut Criterion) {
    check();
    let xs = inputs();
    let mut g = c.benchmark_group("whatif");
    let mut uwl = uw_linear();
    let mut k = 0usize;
    g.bench_function("astsmc_eso_uw_linear", |b| {
        b.iter(|| {
            k = (k + 1) & (N_INPUTS - 1);
            let x = black_box(&xs[k]);
            black_box(uwl.step(&x.q, &x.dq, &x.r))
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(50);
    targets = bench
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--count") {
        let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
        check();
        let xs = inputs();
        let mut sum = 0.0;
        match args.get(1).map(String::as_str) {
            Some("astsmc_eso_uw_linear") => {
                let mut uwl = uw_linear();
                for k in 0..n {
                    let x = black_box(&xs[k & (N_INPUTS - 1)]);
                    sum += uwl.step(&x.q, &x.dq, &x.r).tau[1];
                }
            }
            other => {
                eprintln!("whatif --count: unknown figure {other:?} (astsmc_eso_uw_linear)");
                std::process::exit(2);
            }
        }
        println!("{} {n} checksum {sum:e}", args[1]);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
