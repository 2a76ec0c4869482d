//! The runtime's own per-cycle work WITHOUT I/O: the
//! master's cyclic calls (SYNC, three TPDO1 decoded, three RPDOs encoded, 402 bookkeeping) plus
//! `uwml_rt::cycle::CycleCore::step` (schedule, supervisor, the configured controller of
//! configs/demo.toml with its underwater nominal model, torque clamp, tracking metrics), timed
//! one cycle at a time over ≥ 10^5 cycles. The `uwml rt` report's `compute_us` measures the same
//! span on the real bus and adds the socket write and whatever the host does meanwhile; the
//! difference between the two is the host's and the transport's share.
//!
//! usage: runtime_cycle [CONFIG] [--cycles N] [--json]

#[allow(dead_code, unused_imports)]
#[path = "../../../../crates/uwml_canopen/tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;
use uwml_can::Frame;
use uwml_canopen::master::{BootOptions, BootPhase};
use uwml_core::traj::Gait;
use uwml_rt::cli::build_controller;
use uwml_rt::config::RtConfig;
use uwml_rt::cycle::CycleCore;
use uwml_rt::schedule::Schedule;
use uwml_rt::supervisor::{Observation, Supervisor, SupervisorParams};

fn pct(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() as f64 - 1.0) * q).round() as usize]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let json = args.iter().any(|a| a == "--json");
    let cycles: u64 = args
        .iter()
        .position(|a| a == "--cycles")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(100_000);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let cfg_path = args
        .iter()
        .find(|a| a.ends_with(".toml"))
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("configs/demo.toml"));
    let cfg = RtConfig::load(&cfg_path).unwrap_or_else(|e| panic!("{e}"));
    let h = f64::from(cfg.run.period_us) * 1e-6;
    let controller = build_controller(&cfg).expect("controller");
    let q0 = [0.294, 0.158, -0.105];
    // A gait long enough that every timed cycle is a control cycle of the schedule.
    let gait_s = cycles as f64 * h + 10.0;
    let schedule = Schedule::new(Gait::paper(), q0, cfg.trajectory.approach_s, cfg.trajectory.settle_s, gait_s, h)
        .expect("schedule");
    let sup = Supervisor::new(SupervisorParams {
        missed_tolerance: cfg.safety.missed_cycle_tolerance.unwrap_or(3),
        q_min: cfg.limits.q_min_rad,
        q_max: cfg.limits.q_max_rad,
        dq_max: cfg.limits.dq_max_rad_s,
    });
    let mut core = CycleCore::new(controller, sup, schedule, cfg.limits.tau_max_nm, [0.0, 163.0, 2.5]);

    // A booted master against uwml_canopen's test drives (as in bench/master's main.rs).
    let mut b = common::Bench::new(&[1, 2, 3]);
    b.master.start_boot(BootOptions::default(), 0, &mut b.out);
    for _ in 0..5000 {
        b.cyclic = matches!(b.master.boot_phase(), BootPhase::Starting | BootPhase::Enabling | BootPhase::Done);
        if b.master.boot_phase() == BootPhase::Done {
            break;
        }
        b.step();
    }
    assert_eq!(b.master.boot_phase(), BootPhase::Done, "master did not boot");
    let tpdo1: [Frame; 3] = core::array::from_fn(|k| {
        Frame::new(0x181 + k as u32, &[0x10, 0x27, 0, 0, 0xF6, 0xFF, 0xFF, 0xFF]).unwrap()
    });

    let mut t_us = b.now_us;
    let mut per_us = Vec::with_capacity(cycles as usize);
    let mut controlled = 0u64;
    for k in 0..cycles {
        // The measurement follows the schedule's reference (an ideal plant): the supervisor keeps
        // the controller in the loop, as in a healthy run.
        let (_, r) = core.schedule().at(k);
        let obs = Observation::nominal(k, r.q, r.dq);
        let t0 = Instant::now();
        b.out.clear();
        b.master.on_sync(t_us, &mut b.out);
        b.master.poll(t_us + 300, black_box(&tpdo1), &mut b.out);
        let res = core.step(black_box(&obs));
        b.master.finish_cycle(&res.tau, &mut b.out);
        let dt = t0.elapsed();
        controlled += res.output.is_some() as u64;
        black_box(&b.out);
        per_us.push(dt.as_secs_f64() * 1e6);
        t_us += u64::from(cfg.run.period_us);
    }
    per_us.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let (p50, p99, p999, max) = (pct(&per_us, 0.5), pct(&per_us, 0.99), pct(&per_us, 0.999), per_us[per_us.len() - 1]);
    if json {
        println!(
            "{{\"cycles\": {cycles}, \"controlled_cycles\": {controlled}, \"controller\": \"{}\", \"work_us\": {{\"p50\": {p50:.3}, \"p99\": {p99:.3}, \"p999\": {p999:.3}, \"max\": {max:.3}}}}}",
            cfg.controller.kind.name()
        );
    } else {
        println!("runtime per-cycle work without I/O over {cycles} cycles ({controlled} controlled): p50 {p50:.2} µs, p99 {p99:.2} µs, p99.9 {p999:.2} µs, max {max:.2} µs");
    }
}
