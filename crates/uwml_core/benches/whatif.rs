//! "What if" figures for the hot spots BENCHMARKS.md reports (issue 9): the same computation as
//! a uwml figure, restructured as its owner could restructure it, so the proposed fix comes with a
//! measured gain and a checked result. Nothing here is used by uwml itself.
//!
//! - `plant_period_10_fused`: `plant::integrate`'s RK4 with one `rigid_body_terms` call per
//!   evaluation (M, C q̇ and G share the trigonometry and ∂M/∂q) instead of
//!   `PlantDynamics::mass_matrix` + `PlantDynamics::bias`, which evaluate the trigonometry and
//!   the mass matrix twice. Checked bit-for-bit close (≤ 1e-12) against `plant::integrate`.
//!
//! `cargo bench -p uwml_core --bench whatif` (criterion), or `whatif --count NAME N` for callgrind.

mod common;

use common::{inputs, plant_period, rigid_plant, Input, N_INPUTS};
use criterion::{criterion_group, Criterion};
use std::hint::black_box;
use std::time::Duration;
use uwml_core::math::{axpy, solve_spd, sub, Vec3};
use uwml_core::plant::{PlantState, RigidPlant};

/// One fused evaluation of q̈ = M⁻¹(τ − C q̇ − G) for the rigid plant without a schedule.
#[inline(always)]
fn accel_fused(p: &RigidPlant, q: &Vec3, dq: &Vec3, tau: &Vec3) -> Vec3 {
    let t = p.leg.rigid_body_terms(q, dq);
    let b = [t.c_dq[0] + t.g[0], t.c_dq[1] + t.g[1], t.c_dq[2] + t.g[2]];
    solve_spd(&t.m, &sub(tau, &b)).unwrap_or([f64::NAN; 3])
}

/// `plant::integrate` with the fused evaluation (same RK4 arithmetic, same order).
fn integrate_fused(p: &RigidPlant, x: &PlantState, tau: &Vec3, h: f64, n: usize) -> PlantState {
    let dt = h / n as f64;
    let (mut q, mut dq) = (x.q, x.dq);
    for _ in 0..n {
        let k1q = dq;
        let k1v = accel_fused(p, &q, &dq, tau);
        let q2 = axpy(&q, 0.5 * dt, &k1q);
        let v2 = axpy(&dq, 0.5 * dt, &k1v);
        let k2v = accel_fused(p, &q2, &v2, tau);
        let q3 = axpy(&q, 0.5 * dt, &v2);
        let v3 = axpy(&dq, 0.5 * dt, &k2v);
        let k3v = accel_fused(p, &q3, &v3, tau);
        let q4 = axpy(&q, dt, &v3);
        let v4 = axpy(&dq, dt, &k3v);
        let k4v = accel_fused(p, &q4, &v4, tau);
        for j in 0..3 {
            q[j] += dt / 6.0 * (k1q[j] + 2.0 * v2[j] + 2.0 * v3[j] + v4[j]);
            dq[j] += dt / 6.0 * (k1v[j] + 2.0 * k2v[j] + 2.0 * k3v[j] + k4v[j]);
        }
    }
    PlantState { q, dq }
}

#[inline(always)]
fn fused_period(p: &RigidPlant, x: &Input) -> f64 {
    let s = PlantState { q: x.q, dq: x.dq };
    let y = integrate_fused(p, &s, &[5.0, 180.0, 10.0], 1e-3, 10);
    y.q[1] + y.dq[2]
}

fn check() {
    let p = rigid_plant();
    for x in inputs().iter() {
        let a = fused_period(&p, x);
        let b = plant_period(&p, 10, x);
        assert!(
            (a - b).abs() <= 1e-12 * b.abs().max(1.0),
            "fused {a} vs integrate {b}"
        );
    }
}

fn bench(c: &mut Criterion) {
    check();
    let xs = inputs();
    let p = rigid_plant();
    let mut g = c.benchmark_group("whatif");
    let mut k = 0usize;
    g.bench_function("plant_period_10_fused", |b| {
        b.iter(|| {
            k = (k + 1) & (N_INPUTS - 1);
            black_box(fused_period(black_box(&p), black_box(&xs[k])))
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
        let p = rigid_plant();
        let mut sum = 0.0;
        for k in 0..n {
            sum += fused_period(black_box(&p), black_box(&xs[k & (N_INPUTS - 1)]));
        }
        println!(
            "{} {n} checksum {sum:e}",
            args.get(1).map(String::as_str).unwrap_or("?")
        );
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
