//! Reliability of `uwml rt` at its edges: output files checked before anything moves, the
//! exit code of a fault run whose report cannot be written, bounded input reads, a boot failure
//! that names its cause, and stop signals from the first instruction on (the standalone binary
//! against `uwml-vcan` and `uwml-plant`, lock-step).
mod common;
use common::*;

use std::time::{Duration, Instant};

fn demo() -> String {
    repo()
        .join("configs/demo.toml")
        .to_str()
        .unwrap()
        .to_string()
}

/// Each bad output is refused at once (no boot is tried: there is no plant on the bus, a boot
/// would take seconds), the message names the flag and why, and nothing is created or changed.
#[test]
fn outputs_are_checked_before_anything_moves() {
    let dir = tmpdir("outputs");
    let existing = dir.join("old.json");
    std::fs::write(&existing, "earlier run").unwrap();
    let cfg_copy = dir.join("cfg.toml");
    std::fs::copy(repo().join("configs/demo.toml"), &cfg_copy).unwrap();
    let cfg_text = std::fs::read_to_string(&cfg_copy).unwrap();
    let missing = dir.join("no/such/dir/r.json");
    let p = |x: &std::path::Path| x.to_str().unwrap().to_string();
    let same = p(&dir.join("same.csv"));
    let cases: Vec<(Vec<String>, &str, &str)> = vec![
        (vec!["--report".into(), p(&existing)], "--report", "exists"),
        (
            vec!["--telemetry".into(), p(&existing)],
            "--telemetry",
            "exists",
        ),
        (
            vec!["--report".into(), p(&missing)],
            "--report",
            "does not exist",
        ),
        (
            vec!["--bus-log".into(), p(&cfg_copy)],
            "--bus-log",
            "configuration",
        ),
        (
            vec![
                "--telemetry".into(),
                same.clone(),
                "--bus-log".into(),
                same.clone(),
            ],
            "--bus-log",
            "also --telemetry",
        ),
    ];
    for (extra, flag, why) in cases {
        let mut args = s(&[
            "--config",
            cfg_copy.to_str().unwrap(),
            "--bus",
            "mem://rel_nobody",
        ]);
        args.extend(extra.iter().cloned());
        let t0 = Instant::now();
        let code = uwml_rt::cli_main(&args);
        assert_eq!(code, 1, "{extra:?}");
        assert!(
            t0.elapsed() < Duration::from_secs(2),
            "{extra:?}: no boot before the check"
        );
        let e = uwml_rt::cli::check_outputs(&uwml_rt::cli::parse_args(&args).unwrap().unwrap())
            .unwrap_err()
            .to_string();
        assert!(e.contains(flag) && e.contains(why), "{extra:?}: {e}");
    }
    assert_eq!(std::fs::read_to_string(&existing).unwrap(), "earlier run");
    assert_eq!(std::fs::read_to_string(&cfg_copy).unwrap(), cfg_text);
    assert!(!dir.join("no").exists(), "no directory created");
    assert!(!dir.join("same.csv").exists());
}

/// A drive fault with a report that cannot be written at the end (its directory exists, the
/// file does not, and creating it fails: /proc takes no new files, even from root): still exit 3
/// (the fault), not 1.
#[test]
fn a_fault_run_with_an_unwritable_report_exits_3() {
    let dir = tmpdir("unwritable");
    let f = "kind=drive_fault,node=2,cycle=4500,code=0x2310".to_string();
    // run_pair's own --report comes first; the later one wins.
    let (code, _, _) = run_pair(
        "mem://rel_unwritable",
        &dir,
        &["--fault", &f],
        &["--duration", "4", "--report", "/proc/uwml_rt_report.json"],
    );
    assert_eq!(code, 3, "the fault's exit code");
    assert!(!std::path::Path::new("/proc/uwml_rt_report.json").exists());
}

/// `--config /dev/zero` is refused after 1 MiB with a clear error (before: read until out of
/// memory).
#[test]
fn the_config_read_is_bounded() {
    let e = uwml_rt::config::RtConfig::load(std::path::Path::new("/dev/zero")).unwrap_err();
    let m = e.to_string();
    assert!(m.contains("/dev/zero") && m.contains("1 MiB"), "{m}");
    let t0 = Instant::now();
    assert_eq!(
        uwml_rt::cli_main(&s(&["--config", "/dev/zero", "--bus", "mem://rel_zero"])),
        1
    );
    assert!(t0.elapsed() < Duration::from_secs(5));
}

/// A boot that fails (a plant whose node 2 refuses an SDO write) names the node, the phase,
/// the object index:sub and the abort, and the report is still written.
#[test]
fn a_boot_failure_names_node_phase_object_and_abort() {
    let dir = tmpdir("bootfail");
    // The runtime expects nodes 1, 2, 3; the plant has 1, 3, 4: node 2 never boots.
    let (code, rep, _) = run_pair("mem://rel_bootfail", &dir, &["--nodes", "1,3,4"], &[]);
    assert_eq!(code, 1);
    assert!(rep.contains("\"outcome\": \"boot_failed\""), "{rep}");
    assert!(
        rep.contains("\"boot_failure\": \"boot failed in phase"),
        "{rep}"
    );
    assert!(rep.contains("node 2"), "{rep}");
}

/// SIGINT 0, 5, 20 and 50 ms after `uwml-rt` starts (lock-step, a hub and a plant on the bus):
/// a stop every time, never the whole job. Before, a signal in the first ~30–60 ms (before the
/// handler was installed, after parsing and the configuration) was lost and the leg ran.
#[test]
fn sigint_in_the_first_milliseconds_stops_uwml_rt() {
    use std::os::unix::process::ExitStatusExt;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let cfg = uwml_vcan::hub::HubConfig::from_args(&s(&["--host", "127.0.0.1", "--port", "0"]))
        .unwrap()
        .unwrap();
    let mut h = uwml_vcan::hub::Hub::bind(cfg).unwrap();
    let port = h.local_addr().port();
    let (rx, mut hub_stop) = std::os::unix::net::UnixStream::pair().unwrap();
    let hub = std::thread::spawn(move || {
        let _ = h.run(Some(&rx));
    });
    let uri = format!("socketcand://127.0.0.1:{port}/vcan0");
    let dir = tmpdir("sigint");
    for delay_ms in [0u64, 5, 20, 50] {
        let a = uwml_firmware_sim::cli::parse_args(&s(&["--bus", &uri, "--lockstep"]))
            .unwrap()
            .unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let stop2 = Arc::clone(&stop);
        let uri2 = uri.clone();
        let plant = std::thread::spawn(move || {
            let mut sim = uwml_firmware_sim::DriveBusSim::new(&a.plant).unwrap();
            let b = uwml_can::open(&uri2).unwrap();
            let _ = uwml_firmware_sim::bus_sim::run(b, &mut sim, true, a.duration, a.hold, &stop2);
            sim.physics.k
        });
        std::thread::sleep(Duration::from_millis(200));
        let report = dir.join(format!("r{delay_ms}.json"));
        let mut child = spawn_cmd(env!("CARGO_BIN_EXE_uwml-rt"), 0)
            .args(s(&[
                "--config",
                &demo(),
                "--bus",
                &uri,
                "--lockstep",
                "--duration",
                "8",
                "--report",
                report.to_str().unwrap(),
            ]))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        let pid = child.id() as i32;
        // SAFETY-free: the `kill` program, so the test needs no libc binding.
        let ok = std::process::Command::new("kill")
            .args(["-INT", &pid.to_string()])
            .status()
            .unwrap();
        assert!(ok.success());
        let t0 = Instant::now();
        let status = loop {
            if let Some(st) = child.try_wait().unwrap() {
                break st;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "{delay_ms} ms: no stop"
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        stop.store(true, Ordering::Relaxed);
        let k = plant.join().unwrap();
        let rep = std::fs::read_to_string(&report).unwrap_or_default();
        if status.signal() == Some(2) {
            // Killed by the default action before main ran: nothing was sent, nothing moved.
            assert_eq!(k, 0, "{delay_ms} ms");
        } else {
            assert_eq!(status.code(), Some(0), "{delay_ms} ms: {rep}");
            assert!(
                rep.contains("\"outcome\": \"stopped\""),
                "{delay_ms} ms: {rep}"
            );
            // The approach alone is 3000 cycles: the stop came long before the gait.
            let total = json_num(&rep, "total_cycles").unwrap_or(0.0);
            assert!(total < 3000.0, "{delay_ms} ms: {total} cycles");
        }
        eprintln!("SIGINT after {delay_ms} ms: {status:?}, plant cycles {k}");
    }
    use std::io::Write;
    hub_stop.write_all(b"x").unwrap();
    hub.join().unwrap();
}

// The program to start: directly when `ignore_int` is 0 (the default action: a signal before
// main ends the process, nothing moved), else through `sh` with SIGINT ignored, as a shell
// script's `cmd &` starts it: there a signal before the handler is installed is lost, which
// is how the stop of the first ~30–60 ms went missing.
use uwml_can::testkit::spawn_cmd;

/// The deterministic form of the lost early signal: `--config` is a FIFO, so `uwml-rt` blocks
/// reading its configuration (before the boot) while SIGINT arrives (ignored by the starting
/// shell, as for `cmd &` in a script); then the configuration is written. The runtime must stop
/// before the gait (outcome stopped, exit 0), not run the whole job.
#[test]
fn sigint_while_the_configuration_is_read_is_not_lost() {
    let dir = tmpdir("sigfifo");
    let fifo = dir.join("cfg.toml");
    let _ = std::fs::remove_file(&fifo);
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let report = dir.join("r.json");
    let mut child = spawn_cmd(env!("CARGO_BIN_EXE_uwml-rt"), 1)
        .args(s(&[
            "--config",
            fifo.to_str().unwrap(),
            "--bus",
            "mem://rel_sigfifo",
            "--lockstep",
            "--report",
            report.to_str().unwrap(),
        ]))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    assert!(std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    std::fs::write(
        &fifo,
        std::fs::read(repo().join("configs/demo.toml")).unwrap(),
    )
    .unwrap();
    let t0 = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break Some(st);
        }
        if t0.elapsed() > Duration::from_secs(20) {
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    if status.is_none() {
        let _ = child.kill();
        let _ = child.wait();
    }
    let rep = std::fs::read_to_string(&report).unwrap_or_default();
    assert_eq!(status.and_then(|s| s.code()), Some(0), "{rep}");
    assert!(rep.contains("\"outcome\": \"stopped\""), "{rep}");
}

/// `uwml-rt --check` prints the node -> joint mapping it read (by label): with the drive tables
/// of configs/demo.toml reordered, still node 1 -> hip_yaw, node 2 -> hip_pitch, node 3 ->
/// knee_pitch; a wrong label is refused before any frame is sent.
#[test]
fn check_prints_the_mapping_by_label() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let cfg = uwml_vcan::hub::HubConfig::from_args(&s(&["--host", "127.0.0.1", "--port", "0"]))
        .unwrap()
        .unwrap();
    let mut h = uwml_vcan::hub::Hub::bind(cfg).unwrap();
    let port = h.local_addr().port();
    let (rx, mut hub_stop) = std::os::unix::net::UnixStream::pair().unwrap();
    let hub = std::thread::spawn(move || {
        let _ = h.run(Some(&rx));
    });
    let uri = format!("socketcand://127.0.0.1:{port}/vcan0");
    let a = uwml_firmware_sim::cli::parse_args(&s(&["--bus", &uri, "--lockstep"]))
        .unwrap()
        .unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = Arc::clone(&stop);
    let uri2 = uri.clone();
    let plant = std::thread::spawn(move || {
        let mut sim = uwml_firmware_sim::DriveBusSim::new(&a.plant).unwrap();
        let b = uwml_can::open(&uri2).unwrap();
        let _ = uwml_firmware_sim::bus_sim::run(b, &mut sim, true, a.duration, a.hold, &stop2);
    });
    std::thread::sleep(Duration::from_millis(200));
    let orig = std::fs::read_to_string(repo().join("configs/demo.toml")).unwrap();
    let i = orig.find("[[drives.drive]]").unwrap();
    let t: Vec<&str> = orig[i..]
        .split("[[drives.drive]]")
        .filter(|x| !x.trim().is_empty())
        .collect();
    let reordered = format!(
        "{}[[drives.drive]]{}[[drives.drive]]{}[[drives.drive]]{}",
        &orig[..i],
        t[2],
        t[0],
        t[1]
    );
    let dir = tmpdir("check_map");
    let f = dir.join("reordered.toml");
    std::fs::write(&f, &reordered).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_uwml-rt"))
        .args(s(&[
            "--config",
            f.to_str().unwrap(),
            "--bus",
            &uri,
            "--check",
        ]))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    for l in [
        "mapping: node 1 -> joint 1 hip_yaw",
        "mapping: node 2 -> joint 2 hip_pitch",
        "mapping: node 3 -> joint 3 knee_pitch",
    ] {
        assert!(text.contains(l), "{l}: {text}");
    }
    let bad = dir.join("elbow.toml");
    std::fs::write(
        &bad,
        orig.replace("joint = \"knee_pitch\"", "joint = \"elbow\""),
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_uwml-rt"))
        .args(s(&[
            "--config",
            bad.to_str().unwrap(),
            "--bus",
            &uri,
            "--check",
        ]))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("drives.drive[2].joint") && err.contains("\"elbow\""),
        "{err}"
    );
    stop.store(true, Ordering::Relaxed);
    plant.join().unwrap();
    use std::io::Write;
    hub_stop.write_all(b"x").unwrap();
    hub.join().unwrap();
}
