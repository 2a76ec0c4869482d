//! Lock-step end to end over mem://: plant (paper-experiment bench) and runtime in one process.
mod common;
use common::*;

#[test]
fn mem_lockstep_gait() {
    let dir = tmpdir("mem_gait");
    let (code, rep, truth) = run_pair(
        "mem://e2e_gait",
        &dir,
        &[],
        &[
            "--duration",
            "8",
            "--bus-log",
            dir.join("bus.log").to_str().unwrap(),
        ],
    );
    eprintln!("{rep}");
    assert_eq!(code, 0, "{rep}");
    assert!(json_num(&rep, "cycles").unwrap() >= 8000.0);
    assert_eq!(json_num(&rep, "missed_cycles"), Some(0.0));
    assert!(truth.lines().count() > 8000);
}

#[test]
fn check_reads_back_identity_modes_and_mapping_and_moves_nothing() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let a = uwml_firmware_sim::cli::parse_args(&s(&["--bus", "mem://e2e_check", "--lockstep"]))
        .unwrap()
        .unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = Arc::clone(&stop);
    let plant = std::thread::spawn(move || {
        let mut sim = uwml_firmware_sim::DriveBusSim::new(&a.plant).unwrap();
        let b = uwml_can::open("mem://e2e_check").unwrap();
        let r = uwml_firmware_sim::bus_sim::run(b, &mut sim, true, a.duration, a.hold, &stop2);
        (r, sim.physics.k)
    });
    std::thread::sleep(std::time::Duration::from_millis(200));
    let cfg = repo().join("configs/demo.toml");
    let code = uwml_rt::cli_main(&s(&[
        "--config",
        cfg.to_str().unwrap(),
        "--bus",
        "mem://e2e_check",
        "--check",
    ]));
    stop.store(true, Ordering::Relaxed);
    let (_, k) = plant.join().unwrap();
    assert_eq!(
        code, 0,
        "every read-back matches the configured layout and CST is supported"
    );
    // No SYNC was produced: the lock-step plant never stepped.
    assert_eq!(k, 0);
}
