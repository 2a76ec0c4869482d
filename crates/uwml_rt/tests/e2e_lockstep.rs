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

/// The `[[drives.drive]]` tables of configs/demo.toml reordered (knee_pitch, hip_yaw,
/// hip_pitch; labels and nodes unchanged) run exactly like the original, lock-step: the same
/// true joint trajectory at the plant, cycle for cycle, and the same outcome. Mapping by table
/// order would drive the hip pitch with the knee's commands (seen: −0.517 rad at the hip pitch,
/// below q_min = −0.4 rad, without a limit fault).
#[test]
fn reordered_drive_tables_run_exactly_like_the_original() {
    let orig = std::fs::read_to_string(repo().join("configs/demo.toml")).unwrap();
    let start = orig.find("[[drives.drive]]").unwrap();
    let (head, tables) = orig.split_at(start);
    let t: Vec<&str> = tables
        .split("[[drives.drive]]")
        .filter(|s| !s.trim().is_empty())
        .collect();
    assert_eq!(t.len(), 3);
    assert!(t[2].contains("knee_pitch") && t[0].contains("hip_yaw"));
    let reordered = format!(
        "{head}[[drives.drive]]{}[[drives.drive]]{}[[drives.drive]]{}",
        t[2], t[0], t[1]
    );
    let dir = tmpdir("reordered");
    let cfg = dir.join("reordered.toml");
    std::fs::write(&cfg, &reordered).unwrap();
    let d0 = dir.join("orig");
    let d1 = dir.join("perm");
    std::fs::create_dir_all(&d0).unwrap();
    std::fs::create_dir_all(&d1).unwrap();
    let demo = repo().join("configs/demo.toml");
    let rt = ["--duration", "1"];
    let (c0, r0, t0) = run_pair_cfg("mem://e2e_order0", &d0, &demo, &[], &rt);
    let (c1, r1, t1) = run_pair_cfg("mem://e2e_order1", &d1, &cfg, &[], &rt);
    assert_eq!(c0, 0, "{r0}");
    assert_eq!(c1, 0, "{r1}");
    assert!(t0.lines().count() > 4000);
    assert_eq!(t0.lines().count(), t1.lines().count());
    for (i, (a, b)) in t0.lines().zip(t1.lines()).enumerate() {
        assert_eq!(a, b, "truth row {i} differs");
    }
    for key in ["cycles", "missed_cycles", "max_consecutive_missed"] {
        assert_eq!(json_num(&r0, key), json_num(&r1, key), "{key}");
    }
}
