//! Informational timing of the closed-form dynamics (no asserts: timing is noisy on shared
//! machines). Run with
//! `cargo test -p uwml_core --release --test model_timing -- --ignored --nocapture`.
//! The benchmarks (BENCHMARKS.md) report the authoritative medians.

use std::hint::black_box;
use std::time::Instant;

use uwml_core::leg::LegParams;
use uwml_core::math;

fn median_ns(mut f: impl FnMut(usize) -> f64) -> f64 {
    const N: usize = 100_000;
    let mut samples = [0.0f64; 31];
    let mut sink = 0.0;
    for s in samples.iter_mut() {
        let t0 = Instant::now();
        for k in 0..N {
            sink += f(k);
        }
        *s = t0.elapsed().as_nanos() as f64 / N as f64;
    }
    black_box(sink);
    samples.sort_by(|a, b| a.partial_cmp(b).unwrap());
    samples[samples.len() / 2]
}

#[test]
#[ignore = "informational timing; run with --ignored --nocapture"]
fn time_rigid_body_terms() {
    let leg = black_box(LegParams::paper());
    let q0 = [0.294, 0.158, -0.105];
    let state = |k: usize| {
        let x = (k % 1000) as f64 * 1e-3;
        (
            [q0[0] + x, q0[1] - x, q0[2] + 0.5 * x],
            [0.3 - x, 0.2 + x, -0.1],
        )
    };
    let mcg = median_ns(|k| {
        let (q, dq) = state(k);
        let t = leg.rigid_body_terms(black_box(&q), black_box(&dq));
        t.m[1][2] + t.c_dq[0] + t.g[1]
    });
    let separate = median_ns(|k| {
        let (q, dq) = state(k);
        let m = leg.mass_matrix(black_box(&q));
        let c = leg.coriolis_vector(black_box(&q), black_box(&dq));
        let g = leg.gravity(black_box(&q));
        m[1][2] + c[0] + g[1]
    });
    let cmat = median_ns(|k| {
        let (q, dq) = state(k);
        leg.coriolis_matrix(black_box(&q), black_box(&dq))[1][2]
    });
    let fk_ik = median_ns(|k| {
        let (q, _) = state(k);
        let p = leg.fk(black_box(&q));
        leg.ik(black_box(&p)).map(|q| q[1]).unwrap_or(0.0)
    });
    let sincos = median_ns(|k| {
        let (q, _) = state(k);
        let (s, c) = math::sin_cos(black_box(q[1]));
        s + c
    });
    println!("rigid_body_terms (M, C q̇, G shared trig): {mcg:.1} ns/call (median of 31×1e5)");
    println!("mass_matrix + coriolis_vector + gravity separately: {separate:.1} ns");
    println!(
        "coriolis_matrix: {cmat:.1} ns; fk + ik: {fk_ik:.1} ns; one libm sincos: {sincos:.1} ns"
    );
}
