//! Lock-step end to end over the socketcand-protocol hub (TCP on loopback): the gait, and the
//! hub going away under the runtime (the "disconnect" fault seen by the master itself).
mod common;
use common::*;

use std::io::Write;
use std::os::unix::net::UnixStream;

/// Start a hub on a free loopback port in a thread; returns its URI and the stop handle.
fn hub() -> (String, UnixStream, std::thread::JoinHandle<()>) {
    let cfg = uwml_vcan::hub::HubConfig::from_args(&s(&["--host", "127.0.0.1", "--port", "0"]))
        .unwrap()
        .unwrap();
    let mut h = uwml_vcan::hub::Hub::bind(cfg).unwrap();
    let port = h.local_addr().port();
    let (rx, tx) = UnixStream::pair().unwrap();
    let j = std::thread::spawn(move || {
        let _ = h.run(Some(&rx));
    });
    (format!("socketcand://127.0.0.1:{port}/vcan0"), tx, j)
}

#[test]
fn hub_lockstep_gait() {
    let (uri, mut stop, j) = hub();
    let dir = tmpdir("hub_gait");
    let (code, rep, truth) = run_pair(&uri, &dir, &[], &["--duration", "8"]);
    let _ = stop.write_all(b"x");
    let _ = j.join();
    eprintln!("{rep}");
    assert_eq!(code, 0, "{rep}");
    assert!(json_num(&rep, "cycles").unwrap() >= 8000.0);
    assert_eq!(json_num(&rep, "missed_cycles"), Some(0.0));
    // Lock-step over TCP tracks exactly like lock-step in memory: same plant, same controller.
    let fe = rep.split("\"max\": [").nth(1).unwrap();
    let max: Vec<f64> = fe
        .split(']')
        .next()
        .unwrap()
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect();
    assert!(max.iter().all(|e| *e < 1.0), "foot error max {max:?} mm");
    assert!(truth.lines().count() > 8000);
}

#[test]
fn hub_disconnect_is_detected_and_nothing_is_sent() {
    let (uri, mut stop, j) = hub();
    let dir = tmpdir("hub_disc");
    // Stop the hub during the cyclic phase: the runtime's own connection breaks.
    let tel = dir.join("telemetry.csv");
    let stopper = std::thread::spawn(move || {
        // Once the cyclic phase is well under way (telemetry rows written), whatever the load.
        let t_end = std::time::Instant::now() + std::time::Duration::from_secs(120);
        while std::time::Instant::now() < t_end {
            if std::fs::metadata(&tel)
                .map(|m| m.len() > 500_000)
                .unwrap_or(false)
            {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        let _ = stop.write_all(b"x");
    });
    let (code, rep, _truth) = run_pair(&uri, &dir, &[], &["--duration", "60"]);
    let _ = stopper.join();
    let _ = j.join();
    eprintln!("{rep}");
    assert_eq!(code, 3, "{rep}");
    assert!(rep.contains("\"kind\": \"disconnect\""), "{rep}");
    assert!(rep.contains("\"reaction\": \"none_reachable\""), "{rep}");
    // Latency from the last cycle with complete feedback (the hub stopped after it).
    let tel = std::fs::read_to_string(dir.join("telemetry.csv")).unwrap();
    let last_good = tel
        .lines()
        .skip(1)
        .filter(|l| l.ends_with(",0"))
        .map(|l| l.split(',').next().unwrap().parse::<u64>().unwrap())
        .max()
        .unwrap();
    let off = json_num(&rep, "sync_offset").unwrap() as u64;
    let detected = json_num(&rep, "detected_cycle").unwrap() as u64;
    let latency = detected - (last_good + off);
    eprintln!(
        "hub disconnect: detected {latency} cycles after the last good cycle (bound N + 3 = 6)"
    );
    assert!(latency <= 6, "latency {latency}");
}
