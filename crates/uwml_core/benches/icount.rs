//! Instruction-count driver for callgrind: `icount FIGURE N` runs N iterations of one
//! figure of `common` and prints a checksum. `bench/run_all.py` runs it under
//! `valgrind --tool=callgrind` at two N and takes (Ir(N2) − Ir(N1)) / (N2 − N1): instructions per
//! call, free of start-up cost and of the machine's load (unlike wall time).
//!
//! Also `icount --list` prints the figure names.

mod common;

use common::{
    controller, controller_step, dynamics, inputs, output, plant_period, rigid_plant, uw_nominal,
    uw_nominal_terms, CONTROLLERS, DYNAMICS, N_INPUTS, PLANT,
};
use std::hint::black_box;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // `cargo bench` passes `--bench`; this binary is not a criterion harness, so do nothing then.
    if args.is_empty() || args.iter().any(|a| a == "--bench") {
        return ExitCode::SUCCESS;
    }
    if args[0] == "--list" {
        for n in CONTROLLERS.iter().chain(DYNAMICS.iter()) {
            println!("{n}");
        }
        println!("uw_nominal_m_bias");
        for (n, _) in PLANT {
            println!("{n}");
        }
        return ExitCode::SUCCESS;
    }
    if args[0] == "--time" {
        return time_mode(&args[1..]);
    }
    let name = args[0].as_str();
    let n: usize = match args.get(1).map(|s| s.parse()) {
        Some(Ok(n)) => n,
        _ => {
            eprintln!("usage: icount FIGURE N   (N = iterations, a non-negative integer)");
            return ExitCode::from(2);
        }
    };
    let xs = inputs();
    let mut sum = 0.0;
    if let Some(mut c) = controller(name) {
        let mut out = output();
        for k in 0..n {
            controller_step(&mut c, &xs[k & (N_INPUTS - 1)], &mut out);
            sum += out.tau[1];
        }
    } else if DYNAMICS.contains(&name) {
        let leg = common::Models::paper();
        for k in 0..n {
            sum += dynamics(name, black_box(&leg), black_box(&xs[k & (N_INPUTS - 1)]));
        }
    } else if name == "uw_nominal_m_bias" {
        let uw = uw_nominal();
        for k in 0..n {
            sum += uw_nominal_terms(black_box(&uw), black_box(&xs[k & (N_INPUTS - 1)]));
        }
    } else if let Some(&(_, sub)) = PLANT.iter().find(|(p, _)| *p == name) {
        let p = rigid_plant();
        for k in 0..n {
            sum += plant_period(black_box(&p), sub, black_box(&xs[k & (N_INPUTS - 1)]));
        }
    } else {
        eprintln!("icount: unknown figure {name:?}; `icount --list` prints the names");
        return ExitCode::from(2);
    }
    println!("{name} {n} checksum {sum:e}");
    ExitCode::SUCCESS
}

/// `icount --time FIGURE [REPEATS [BATCH]]`: the dynamics figure timed with the very loop of
/// bench/cpp/pinocchio_leg.cpp's `--time` (median over REPEATS of the mean of BATCH calls,
/// steady clock), so run_all.py can alternate the two programs and pair their medians.
fn time_mode(args: &[String]) -> ExitCode {
    let Some(name) = args
        .first()
        .map(String::as_str)
        .filter(|n| DYNAMICS.contains(n))
    else {
        eprintln!("usage: icount --time FIGURE [REPEATS [BATCH]]  (FIGURE one of {DYNAMICS:?})");
        return ExitCode::from(2);
    };
    let repeats: usize = args
        .get(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(301)
        .max(1);
    let batch: usize = args
        .get(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000)
        .max(1);
    let xs = inputs();
    let leg = common::Models::paper();
    let mut sink = 0.0;
    for k in 0..batch {
        sink += dynamics(name, black_box(&leg), black_box(&xs[k & (N_INPUTS - 1)]));
    }
    let mut per = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        let t0 = std::time::Instant::now();
        for k in 0..batch {
            sink += dynamics(name, black_box(&leg), black_box(&xs[k & (N_INPUTS - 1)]));
        }
        per.push(t0.elapsed().as_secs_f64() * 1e9 / batch as f64);
    }
    black_box(sink);
    per.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    println!(
        "{{\"figure\": \"{name}\", \"median_ns\": {:.2}, \"min_ns\": {:.2}}}",
        per[per.len() / 2],
        per[0]
    );
    ExitCode::SUCCESS
}
