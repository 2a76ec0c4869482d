//! "What if" figures for the hot spots BENCHMARKS.md reports (issue 9): the same computation as
//! a uwml figure, restructured as its owner could restructure it, so each proposed fix comes with
//! a measured gain and a checked result. Nothing here is used by uwml itself. (Earlier what-ifs —
//! one `rigid_body_terms` per RK4 stage, the leg's parameter-only products folded once, one
//! quadrature pass for the underwater nominal model — were adopted upstream as
//! `mass_and_bias`, `RigidLeg`/`RigidPlant::prepared()` and `UnderwaterNominal::mass_and_bias`.)
//!
//! - `astsmc_eso_lean`: ASTSMC-ESO's step (control/astsmc.rs, same equations, same order of
//!   state updates, Table 3, no torque limit) on the same `RigidLeg`, with four local changes:
//!   (1) Mn⁻¹ by LDLᵀ with reciprocals; (2) `1/(a β0)` and `1/Tlp` precomputed when the
//!   parameters are set; (3) `α |s|^½ = α0 √(L |s|)`: one square root per joint instead of two;
//!   (4) only τ returned (diagnostics stay readable from the state). Checked against
//!   `AstSmcEso::step` over 20 000 steps (relative torque difference ≤ 1e-9).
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
use uwml_core::control::{AstSmcEso, AstSmcEsoParams, Controller, Reference};
use uwml_core::dynamics::NominalDynamics;
use uwml_core::leg::{LegParams, RigidLeg};
use uwml_core::math::{sub, Mat3, Vec3};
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

/// The lean ASTSMC-ESO (see the module doc); rigid nominal model, no delay, no torque limit.
struct LeanAst {
    p: AstSmcEsoParams,
    inv_abeta0: Vec3,
    inv_tlp: Vec3,
    leg: RigidLeg,
    x: [Vec3; 3],
    init: bool,
    xi: Vec3,
    ueq: Vec3,
    l: Vec3,
    rho: Vec3,
    tau_prev: Vec3,
}

impl LeanAst {
    fn new(p: AstSmcEsoParams) -> Self {
        LeanAst {
            p,
            inv_abeta0: core::array::from_fn(|i| 1.0 / (p.a[i] * p.beta0[i])),
            inv_tlp: core::array::from_fn(|i| 1.0 / p.t_lp[i]),
            leg: RigidLeg::new(LegParams::paper()),
            x: [[0.0; 3]; 3],
            init: false,
            xi: [0.0; 3],
            ueq: [0.0; 3],
            l: [0.0; 3],
            rho: [0.0; 3],
            tau_prev: [0.0; 3],
        }
    }

    /// M⁻¹ b for SPD M by LDLᵀ: d1, d2, d3 > 0 for a rigid body (checked, NaN-free fallback 0).
    #[inline(always)]
    fn solve_ldl(m: &Mat3, b: &Vec3) -> Vec3 {
        let d0 = m[0][0];
        let i0 = 1.0 / d0;
        let l10 = m[1][0] * i0;
        let l20 = m[2][0] * i0;
        let d1 = m[1][1] - l10 * m[1][0];
        let i1 = 1.0 / d1;
        let l21 = (m[2][1] - l20 * m[1][0]) * i1;
        let d2 = m[2][2] - l20 * m[2][0] - l21 * l21 * d1;
        let i2 = 1.0 / d2;
        if !(d0 > 0.0 && d1 > 0.0 && d2 > 0.0) {
            return [0.0; 3];
        }
        let y0 = b[0];
        let y1 = b[1] - l10 * y0;
        let y2 = b[2] - l20 * y0 - l21 * y1;
        let x2 = y2 * i2;
        let x1 = y1 * i1 - l21 * x2;
        let x0 = y0 * i0 - l10 * x1 - l20 * x2;
        [x0, x1, x2]
    }

    #[inline(always)]
    fn sgn(x: f64) -> f64 {
        // Branch-free sign with sign(0) = 0.
        ((x > 0.0) as i32 - (x < 0.0) as i32) as f64
    }

    #[inline(never)]
    fn step(&mut self, q: &Vec3, dq: &Vec3, r: &Reference) -> Vec3 {
        // The real step's input check is kept (a non-finite input yields zero torque).
        let finite = q
            .iter()
            .chain(dq)
            .chain(&r.q)
            .chain(&r.dq)
            .chain(&r.ddq)
            .all(|v| v.is_finite());
        if !finite {
            return [0.0; 3];
        }
        let p = &self.p;
        let (mn, f) = self.leg.mass_and_bias(q, dq);
        if !self.init {
            self.x = [*q, *dq, [0.0; 3]];
            self.init = true;
        } else {
            let a = Self::solve_ldl(&mn, &sub(&self.tau_prev, &f));
            let w = p.omega0;
            let (g1, g2, g3) = (3.0 * w, 3.0 * w * w, w * w * w);
            for i in 0..3 {
                let e = q[i] - self.x[0][i];
                let d1 = self.x[1][i] + g1 * e;
                let d2 = a[i] + self.x[2][i] + g2 * e;
                self.x[0][i] += p.h * d1;
                self.x[1][i] += p.h * d2;
                self.x[2][i] += p.h * g3 * e;
            }
        }
        let mut acc = [0.0; 3];
        let mut v = [0.0; 3];
        for i in 0..3 {
            let e1 = r.q[i] - q[i];
            let e2 = r.dq[i] - dq[i];
            let s = e2 + p.lambda1[i] * e1;
            let raw = p.l0[i] + self.l[i];
            let big_l = raw.max(p.epsilon[i]);
            let delta = big_l - self.ueq[i].abs() * self.inv_abeta0[i] - p.epsilon[i];
            let l_dot = -(p.rho0[i] + self.rho[i]) * Self::sgn(delta);
            let big_l_dot = if raw > p.epsilon[i] || (raw == p.epsilon[i] && l_dot > 0.0) {
                l_dot
            } else {
                0.0
            };
            let rho_dot = if delta.abs() > p.delta0[i] {
                p.gamma[i] * delta.abs()
            } else {
                0.0
            };
            let sg = Self::sgn(s);
            let k1 = big_l * p.k10[i];
            v[i] = p.alpha0[i] * (big_l * s.abs()).sqrt() * sg + k1 * s - self.xi[i]
                + big_l_dot / big_l * s;
            acc[i] = r.ddq[i] + p.lambda1[i] * e2 - self.x[2][i];
            let beta = big_l * p.beta0[i];
            let k2 = big_l * big_l * p.k20[i];
            let ueq_dot = (beta * sg - self.ueq[i]) * self.inv_tlp[i];
            self.ueq[i] += p.h * ueq_dot;
            self.rho[i] += p.h * rho_dot;
            self.l[i] += p.h * l_dot;
            self.xi[i] += p.h * (-beta * sg - k2 * s);
        }
        let mut tau = [0.0; 3];
        for (j, t) in tau.iter_mut().enumerate() {
            *t = mn[j][0] * (acc[0] + v[0])
                + mn[j][1] * (acc[1] + v[1])
                + mn[j][2] * (acc[2] + v[2])
                + f[j];
        }
        self.tau_prev = tau;
        tau
    }
}

fn check_lean() {
    let xs = inputs();
    let mut a = AstSmcEso::new(AstSmcEsoParams::table3(), RigidLeg::new(LegParams::paper()))
        .expect("table 3");
    let mut b = LeanAst::new(AstSmcEsoParams::table3());
    let mut worst = 0.0f64;
    for k in 0..20_000 {
        let x = &xs[k & (N_INPUTS - 1)];
        let ta = a.step(&x.q, &x.dq, &x.r).tau;
        let tb = b.step(&x.q, &x.dq, &x.r);
        for j in 0..3 {
            worst = worst.max((ta[j] - tb[j]).abs() / ta[j].abs().max(1.0));
        }
    }
    assert!(
        worst <= 1e-9,
        "lean ASTSMC-ESO differs from AstSmcEso::step by {worst:e}"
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
    check_lean();
    check_hydro_linear();
    check_uw_linear();
}

fn bench(c: &mut Criterion) {
    check();
    let xs = inputs();
    let mut g = c.benchmark_group("whatif");
    let mut lean = LeanAst::new(AstSmcEsoParams::table3());
    let mut k = 0usize;
    g.bench_function("astsmc_eso_lean", |b| {
        b.iter(|| {
            k = (k + 1) & (N_INPUTS - 1);
            let x = black_box(&xs[k]);
            black_box(lean.step(&x.q, &x.dq, &x.r))
        })
    });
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
            Some("astsmc_eso_lean") => {
                let mut lean = LeanAst::new(AstSmcEsoParams::table3());
                for k in 0..n {
                    let x = black_box(&xs[k & (N_INPUTS - 1)]);
                    sum += lean.step(&x.q, &x.dq, &x.r)[1];
                }
            }
            Some("astsmc_eso_uw_linear") => {
                let mut uwl = uw_linear();
                for k in 0..n {
                    let x = black_box(&xs[k & (N_INPUTS - 1)]);
                    sum += uwl.step(&x.q, &x.dq, &x.r).tau[1];
                }
            }
            other => {
                eprintln!("whatif --count: unknown figure {other:?} (astsmc_eso_lean, astsmc_eso_uw_linear)");
                std::process::exit(2);
            }
        }
        println!("{} {n} checksum {sum:e}", args[1]);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
