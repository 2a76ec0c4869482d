//! Criterion benches of the 1 kHz hot paths: one step of each controller with and
//! without underwater compensation, the rigid-body terms compared with Pinocchio, and (once the
//! plant and runner exist) one plant period and `paper-sim`.
//!
//! `cargo bench -p uwml_core --bench core` — medians land in target/criterion/*/new/estimates.json,
//! which `bench/run_all.py` reads. Timing is noisy on a shared machine: BENCHMARKS.md quotes the
//! median and, for stable comparisons, the instruction counts of `benches/icount.rs`.

mod common;

use common::{
    controller, controller_step, dynamics, inputs, output, plant_period, rigid_plant, uw_nominal,
    uw_nominal_terms, CONTROLLERS, DYNAMICS, N_INPUTS, PLANT,
};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::Duration;

fn controllers(c: &mut Criterion) {
    let xs = inputs();
    let mut g = c.benchmark_group("controller_step");
    for name in CONTROLLERS {
        let mut ctrl = controller(name).expect("known controller");
        let mut out = output();
        let mut k = 0usize;
        g.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) & (N_INPUTS - 1);
                controller_step(&mut ctrl, &xs[k], &mut out)
            })
        });
        // When the figure ran (not filtered out), it ran the law, not the fault path of a
        // non-finite input, and overwrote the stale output (no torque limit here: nothing
        // saturates; x̂ and L are NaN by definition for the controllers without them).
        let finite = |v: &[f64; 3]| v.iter().all(|t| t.is_finite());
        assert!(
            k == 0
                || (!out.input_fault
                    && out.saturated == [false; 3]
                    && finite(&out.tau)
                    && finite(&out.tau_unlimited)
                    && finite(&out.s)),
            "{name}"
        );
    }
    g.finish();
}

fn rigid_body(c: &mut Criterion) {
    let xs = inputs();
    let leg = common::Models::paper();
    let mut g = c.benchmark_group("dynamics");
    for name in DYNAMICS {
        let mut k = 0usize;
        g.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) & (N_INPUTS - 1);
                black_box(dynamics(name, black_box(&leg), black_box(&xs[k])))
            })
        });
    }
    let uw = uw_nominal();
    let mut k = 0usize;
    g.bench_function("uw_nominal_m_bias", |b| {
        b.iter(|| {
            k = (k + 1) & (N_INPUTS - 1);
            black_box(uw_nominal_terms(black_box(&uw), black_box(&xs[k])))
        })
    });
    g.finish();
}

fn plant(c: &mut Criterion) {
    let xs = inputs();
    let p = rigid_plant();
    let mut g = c.benchmark_group("plant");
    for (name, n) in PLANT {
        let mut k = 0usize;
        g.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) & (N_INPUTS - 1);
                black_box(plant_period(black_box(&p), n, black_box(&xs[k])))
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    // Short windows: the figures are tens to hundreds of ns, and 8 engineers share 2 cores.
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(50);
    targets = controllers, rigid_body, plant
}
criterion_main!(benches);
