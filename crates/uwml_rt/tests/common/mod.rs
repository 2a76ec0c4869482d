//! Shared helpers of the end-to-end tests: a plant in a thread, the runtime, the report.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

pub fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("uwml_rt_{name}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run the plant (in a thread) and the runtime on `bus`, both lock-step; returns the runtime's
/// exit code, the report JSON text and the truth CSV text.
pub fn run_pair(
    bus: &str,
    dir: &Path,
    plant_extra: &[&str],
    rt_extra: &[&str],
) -> (i32, String, String) {
    run_pair_cfg(
        bus,
        dir,
        &repo().join("configs/demo.toml"),
        plant_extra,
        rt_extra,
    )
}

/// [`run_pair`] with another runtime configuration file.
pub fn run_pair_cfg(
    bus: &str,
    dir: &Path,
    cfg: &Path,
    plant_extra: &[&str],
    rt_extra: &[&str],
) -> (i32, String, String) {
    let truth = dir.join("truth.csv");
    let report = dir.join("report.json");
    // The plant as a library with its own stop flag: on mem:// it cannot see the master leave,
    // and a signal would stop other tests' plants too.
    let mut pargs = s(&[
        "--bus",
        bus,
        "--lockstep",
        "--truth",
        truth.to_str().unwrap(),
    ]);
    pargs.extend(s(plant_extra));
    let a = uwml_firmware_sim::cli::parse_args(&pargs).unwrap().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = Arc::clone(&stop);
    let bus_s = bus.to_string();
    let plant = std::thread::spawn(move || {
        let mut sim = uwml_firmware_sim::DriveBusSim::new(&a.plant).unwrap();
        sim.set_truth(
            uwml_firmware_sim::bus_sim::Truth::create(a.truth.as_ref().unwrap()).unwrap(),
        );
        let b = uwml_can::open(&bus_s).unwrap();
        uwml_firmware_sim::bus_sim::run(b, &mut sim, true, a.duration, a.hold, &stop2)
    });
    // Let the plant join the bus before the master resets the nodes.
    std::thread::sleep(std::time::Duration::from_millis(200));
    let mut rargs = s(&[
        "--config",
        cfg.to_str().unwrap(),
        "--bus",
        bus,
        "--lockstep",
        "--report",
        report.to_str().unwrap(),
        "--telemetry",
        dir.join("telemetry.csv").to_str().unwrap(),
    ]);
    rargs.extend(s(rt_extra));
    let code = uwml_rt::cli_main(&rargs);
    stop.store(true, Ordering::Relaxed);
    let _ = plant.join();
    let rep = std::fs::read_to_string(&report).unwrap_or_default();
    let tr = std::fs::read_to_string(&truth).unwrap_or_default();
    (code, rep, tr)
}

/// A number after `"key": ` in the JSON text (first occurrence).
pub fn json_num(j: &str, key: &str) -> Option<f64> {
    let pat = format!("\"{key}\": ");
    let i = j.find(&pat)? + pat.len();
    let rest = &j[i..];
    let end = rest.find([',', '}', '\n']).unwrap_or(rest.len());
    rest[..end].trim().parse().ok()
}
