//! The master's per-cycle work in the cyclic phase, without I/O: `on_sync` (SYNC frame),
//! `poll` with the three drives' TPDO1 (position + velocity decode, feedback bookkeeping),
//! `feedback_complete`, and `finish_cycle` (torque → per-mille conversion, RPDO encode, the 402
//! controllers) — exactly the calls of uwml_canopen's own no-allocation test, after a real boot
//! to operation enabled against that test's simulated drives (reused from its tests/common).
//!
//! Prints the median ns per cycle over repeats of batches (`--json` for one JSON object), or with
//! `--count N` runs N cycles untimed for callgrind (run_all.py differences two N).

#[allow(dead_code, unused_imports)]
#[path = "../../../crates/uwml_canopen/tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::Instant;
use uwml_can::Frame;
use uwml_canopen::master::{BootOptions, BootPhase};

fn booted() -> common::Bench {
    let mut b = common::Bench::new(&[1, 2, 3]);
    b.master.start_boot(BootOptions::default(), 0, &mut b.out);
    for _ in 0..5000 {
        b.cyclic = matches!(
            b.master.boot_phase(),
            BootPhase::Starting | BootPhase::Enabling | BootPhase::Done
        );
        if b.master.boot_phase() == BootPhase::Done {
            break;
        }
        b.step();
    }
    assert_eq!(b.master.boot_phase(), BootPhase::Done, "master did not boot");
    b
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let json = args.iter().any(|a| a == "--json");
    let count: Option<u64> = args
        .iter()
        .position(|a| a == "--count")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok());
    let mut b = booted();
    // The three TPDO1 of a cycle (position 10000 counts, velocity −10 counts/s), as in the test.
    let tpdo1: [Frame; 3] = core::array::from_fn(|k| {
        Frame::new(0x181 + k as u32, &[0x10, 0x27, 0, 0, 0xF6, 0xFF, 0xFF, 0xFF]).unwrap()
    });
    let mut t = b.now_us;
    let mut frames = 0usize;
    let mut cycle = |b: &mut common::Bench, k: u64| {
        let torque = [1.0 + (k & 7) as f64, -2.0, 3.0];
        b.out.clear();
        b.master.on_sync(t, &mut b.out);
        b.master.poll(t + 300, black_box(&tpdo1), &mut b.out);
        let complete = b.master.feedback_complete();
        b.master.finish_cycle(black_box(&torque), &mut b.out);
        frames += b.out.frames.len();
        t += 1000;
        complete
    };
    if let Some(n) = count {
        let mut ok = 0u64;
        for k in 0..n {
            ok += cycle(&mut b, k) as u64;
        }
        println!("master_cycle {n} complete {ok}");
        return;
    }
    let (repeats, batch) = (201, 2000u64);
    let mut per = Vec::with_capacity(repeats);
    let mut k = 0u64;
    for _ in 0..batch {
        cycle(&mut b, k);
        k += 1;
    }
    let mut incomplete = 0u64;
    for _ in 0..repeats {
        let t0 = Instant::now();
        for _ in 0..batch {
            incomplete += (!cycle(&mut b, k)) as u64;
            k += 1;
        }
        per.push(t0.elapsed().as_secs_f64() * 1e9 / batch as f64);
    }
    per.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let med = per[per.len() / 2];
    let fpc = frames as f64 / k as f64;
    if json {
        println!(
            "{{\"master_cycle\": {{\"median_ns\": {med:.1}, \"min_ns\": {:.1}, \"p90_ns\": {:.1}, \"repeats\": {repeats}, \"batch\": {batch}}}, \"frames_per_cycle\": {fpc:.2}, \"incomplete_cycles\": {incomplete}}}",
            per[0],
            per[per.len() * 9 / 10]
        );
    } else {
        println!("master per-cycle work (SYNC + 3 TPDO1 in + 3 RPDO out): median {med:.1} ns, {fpc:.2} frames/cycle, {incomplete} incomplete");
    }
}
