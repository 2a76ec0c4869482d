//! `paper-sim` end to end: 100 s of the paper's simulation (Table 3, rigid plant with
//! (38)/(39)) through `sim::run_scenario`, at 10 RK4 sub-steps per period (the default of docs/discretisation.md) and
//! at 1, with the agreement of the two joint trajectories (max |q10(t_k) − q1(t_k)| over every
//! step) that decides whether 1 sub-step is admissible (docs/discretisation.md: to 1e-9 rad).
//!
//! `cargo bench -p uwml_core --bench paper_sim -- [--repeats N] [--duration S] [--json]`
//! Prints wall-clock medians over N repeats (default 5) and, with `--json`, one JSON object.
//! Not a criterion harness: one iteration is 0.1–1 s, and the figure of interest is that wall
//! time itself; the median of a few repeats is what BENCHMARKS.md quotes.

use std::hint::black_box;
use std::time::Instant;
use uwml_core::control::{AnyParams, AstSmcEsoParams};
use uwml_sim::scenario::PAPER_SIM;
use uwml_sim::sim::run_scenario;

fn run(substeps: usize, duration: Option<f64>, record: Option<&mut Vec<[f64; 3]>>) -> f64 {
    let mut sc = PAPER_SIM;
    sc.substeps = substeps;
    let params = AnyParams::AstSmcEso(AstSmcEsoParams::table3());
    let mut sink = 0.0;
    let t0 = Instant::now();
    match record {
        Some(v) => {
            run_scenario(&sc, &params, duration, 0, |r| v.push(r.q)).expect("paper-sim runs");
        }
        None => {
            let s = run_scenario(&sc, &params, duration, 0, |r| sink += r.out.tau[1])
                .expect("paper-sim runs");
            black_box(s);
        }
    }
    black_box(sink);
    t0.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite times"));
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let get = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let repeats: usize = get("--repeats")
        .and_then(|s| s.parse().ok())
        .unwrap_or(5)
        .max(1);
    let duration: Option<f64> = get("--duration").and_then(|s| s.parse().ok());
    let json = args.iter().any(|a| a == "--json");
    let sim_s = duration.unwrap_or(PAPER_SIM.duration);

    // Agreement first (recording every q costs a little; not part of the timed runs).
    let mut q10 = Vec::with_capacity(100_001);
    let mut q1 = Vec::with_capacity(100_001);
    run(10, duration, Some(&mut q10));
    run(1, duration, Some(&mut q1));
    let mut max_diff = 0.0f64;
    let mut worst_k = 0usize;
    for (k, (a, b)) in q10.iter().zip(q1.iter()).enumerate() {
        for j in 0..3 {
            let d = (a[j] - b[j]).abs();
            if d > max_diff {
                max_diff = d;
                worst_k = k;
            }
        }
    }

    let mut t10 = Vec::new();
    let mut t1 = Vec::new();
    for i in 0..repeats {
        t10.push(run(10, duration, None));
        t1.push(run(1, duration, None));
        if !json {
            eprintln!(
                "repeat {}/{}: 10 sub-steps {:.3} s, 1 sub-step {:.3} s",
                i + 1,
                repeats,
                t10[i],
                t1[i]
            );
        }
    }
    let (m10, m1) = (median(t10.clone()), median(t1.clone()));
    if json {
        println!(
            "{{\"simulated_s\": {sim_s}, \"repeats\": {repeats}, \
             \"wall_s_10_substeps\": {{\"median\": {m10}, \"min\": {}, \"all\": {:?}}}, \
             \"wall_s_1_substep\": {{\"median\": {m1}, \"min\": {}, \"all\": {:?}}}, \
             \"max_abs_q_diff_1_vs_10_rad\": {max_diff:e}, \"worst_step\": {worst_k}}}",
            t10.iter().cloned().fold(f64::INFINITY, f64::min),
            t10,
            t1.iter().cloned().fold(f64::INFINITY, f64::min),
            t1
        );
    } else {
        println!(
            "paper-sim {sim_s} s: 10 sub-steps median {m10:.4} s, 1 sub-step median {m1:.4} s"
        );
        println!(
            "max |q(10) - q(1)| = {max_diff:.3e} rad at step {worst_k} (admissible if <= 1e-9)"
        );
    }
}
