//! The Rust CANopen master (`uwml_canopen`) against three simulated drives over the `uwml vcan`
//! hub: boot (NMT reset, SDO configuration, remap, CST, enable) and 10^4 SYNC cycles with every
//! PDO exchanged; SYNC→last-TPDO latency reported (measured, not asserted: timing is noisy here).
//!
//! Lock-step (team rule: bus correctness runs lock-step): the plant's drives keep the SYNC time
//! and the master runs on the same virtual clock (1 ms per cycle), so a stall of this host does
//! not look like a lost master; the latency is measured on the wall clock.

use std::os::unix::net::UnixStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use uwml_can::CanBus;
use uwml_canopen::cob::NodeId;
use uwml_canopen::drive::{DriveConfig, MasterConfig, Scaling, TorqueBasis};
use uwml_canopen::ds402::State402;
use uwml_canopen::master::{Actions, BootOptions, BootPhase, Event, Master};
use uwml_firmware_sim::bus_sim::{run, DriveBusOptions, DriveBusSim};
use uwml_vcan::hub::{Hub, HubConfig};

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i]
}

#[test]
fn rust_master_ten_thousand_cycles_over_the_hub() {
    // Hub on a free loopback port.
    let mut hub = Hub::bind(HubConfig {
        port: 0,
        quiet: true,
        ..HubConfig::default()
    })
    .unwrap();
    let port = hub.local_addr().port();
    let (stop_rx, mut stop_tx) = UnixStream::pair().unwrap();
    let hub_thread = std::thread::spawn(move || hub.run(Some(&stop_rx)));
    let uri = format!("socketcand://127.0.0.1:{port}/vcan0");

    // The plant, lock-step (physics and drive clock advance one period per SYNC).
    let stop = Arc::new(AtomicBool::new(false));
    let plant_stop = Arc::clone(&stop);
    let plant_uri = uri.clone();
    let plant_thread = std::thread::spawn(move || {
        let opts = DriveBusOptions {
            nodes: vec![1, 2, 3],
            scenario: *uwml_sim::scenario::by_name("paper-experiment").unwrap(),
            seed: 1,
            faults: Vec::new(),
            brake_engage_ms: None,
        };
        let mut sim = DriveBusSim::new(&opts).unwrap();
        let bus = uwml_can::open(&plant_uri).unwrap();
        let end = run(bus, &mut sim, true, None, 2.0, &plant_stop);
        (end, sim.physics.k, sim.physics.x.q)
    });

    // Join after the plant has powered on: the master resets the drives itself (a boot-up seen
    // before start_boot would count as that reset's answer).
    std::thread::sleep(Duration::from_millis(300));
    let mut bus = uwml_can::open(&uri).unwrap();
    std::thread::sleep(Duration::from_millis(50));
    let scaling = Scaling {
        gear_ratio: 160.0,
        efficiency: 0.8,
        kt_nm_per_a: 0.1,
        rated_current_ma: 15_000,
        rated_torque_mnm: 1000,
        basis: TorqueBasis::RatedCurrent,
        counts_per_joint_rev: 65_536.0,
        direction: 1.0,
        offset_rad: 0.0,
        max_torque_permille: 2000,
    };
    let drives: Vec<DriveConfig> = (1..=3)
        .map(|n| DriveConfig::new(NodeId::new(n).unwrap(), scaling))
        .collect();
    let mut m = Master::new(MasterConfig::new(&drives));
    let t0 = Instant::now();
    // The master's virtual clock [µs]: one period per loop iteration / cycle.
    let mut vt: u64 = 0;
    let mut act = Actions::new();
    let mut events: Vec<String> = Vec::new();
    let flush = |bus: &mut Box<dyn CanBus + Send>, act: &mut Actions, events: &mut Vec<String>| {
        bus.send_batch(act.frames.as_slice()).unwrap();
        for e in act.events.as_slice() {
            events.push(format!("{e:?}"));
        }
        act.clear();
    };
    let vel = |c: i32| f64::from(c) * std::f64::consts::TAU / (16_384.0 * 160.0);
    // PD hold about the pose at enable (joint torque N·m).
    let mut q_hold: Option<[f64; 3]> = None;
    let hold = |m: &Master, q_hold: &mut Option<[f64; 3]>| -> [f64; 3] {
        let mut q = [0.0; 3];
        let mut dq = [0.0; 3];
        for j in 0..3 {
            let fb = m.feedback(j).unwrap();
            q[j] = fb.position_rad;
            dq[j] = vel(fb.velocity_counts_s);
        }
        let q0 = *q_hold.get_or_insert(q);
        let mut tau = [0.0; 3];
        for j in 0..3 {
            tau[j] = 4000.0 * (q0[j] - q[j]) - 200.0 * dq[j];
        }
        tau
    };

    // Boot, with SYNC cycles once the drives are started (the enable runs over RPDO/TPDO).
    m.start_boot(BootOptions::default(), vt, &mut act);
    flush(&mut bus, &mut act, &mut events);
    let boot_end = Instant::now() + Duration::from_secs(10);
    loop {
        match m.boot_phase() {
            BootPhase::Done => break,
            BootPhase::Failed => panic!("boot failed: {events:#?}"),
            _ => {}
        }
        assert!(
            Instant::now() < boot_end,
            "boot timed out in {:?}: {events:#?}",
            m.boot_phase()
        );
        vt += 1000;
        let cyclic = matches!(m.boot_phase(), BootPhase::Starting | BootPhase::Enabling);
        if cyclic {
            m.on_sync(vt, &mut act);
            flush(&mut bus, &mut act, &mut events);
        }
        // In the cyclic phases wait for the three TPDO1s (up to 100 ms: lock-step enough for a
        // loaded host, short enough for a SYNC the drives do not answer yet); else just poll.
        let wait = Duration::from_millis(if cyclic { 100 } else { 1 });
        let until = Instant::now() + wait;
        while let Ok(Some(f)) = bus.recv_deadline(until) {
            m.poll(vt, &[f], &mut act);
            if cyclic && m.feedback_complete() {
                break;
            }
        }
        m.poll(vt, &[], &mut act);
        if cyclic {
            let tau = hold(&m, &mut q_hold);
            m.finish_cycle(&tau, &mut act);
        }
        flush(&mut bus, &mut act, &mut events);
    }
    let boot_s = t0.elapsed().as_secs_f64();

    // 10^4 cycles: SYNC, wait for every TPDO1, PD hold torque in RPDO1.
    let n = 10_000;
    let mut lat_us = Vec::with_capacity(n);
    let mut incomplete = 0;
    for _ in 0..n {
        vt += 1000;
        let ts = Instant::now();
        m.on_sync(vt, &mut act);
        flush(&mut bus, &mut act, &mut events);
        // Lock-step: wait for the answer however loaded the host is (correctness, not timing).
        let deadline = ts + Duration::from_secs(5);
        let mut done = false;
        while let Ok(Some(f)) = bus.recv_deadline(deadline) {
            m.poll(vt, &[f], &mut act);
            if m.feedback_complete() {
                done = true;
                break;
            }
        }
        if done {
            lat_us.push(ts.elapsed().as_secs_f64() * 1e6);
        } else {
            incomplete += 1;
        }
        m.poll(vt, &[], &mut act);
        let tau = hold(&m, &mut q_hold);
        m.finish_cycle(&tau, &mut act);
        flush(&mut bus, &mut act, &mut events);
    }
    let states: Vec<Option<State402>> =
        (0..3).map(|i| m.ds402(i).and_then(|d| d.state())).collect();
    let q_end: Vec<f64> = (0..3)
        .map(|j| m.feedback(j).unwrap().position_rad)
        .collect();

    stop.store(true, Ordering::Relaxed);
    let (_end, plant_cycles, q_true) = plant_thread.join().unwrap();
    use std::io::Write;
    stop_tx.write_all(b"x").unwrap();
    let _ = hub_thread.join().unwrap();

    let mut s = lat_us.clone();
    s.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!(
        "master_hub: boot {boot_s:.2} s; {n} cycles, {incomplete} incomplete; SYNC→last TPDO1 \
         median {:.0} µs, p99 {:.0} µs, max {:.0} µs; plant cycles {plant_cycles}; q_true {q_true:?}",
        percentile(&s, 0.5),
        percentile(&s, 0.99),
        s[s.len() - 1]
    );
    assert_eq!(
        incomplete, 0,
        "every cycle's TPDO1 of all three drives arrived"
    );
    assert!(
        states
            .iter()
            .all(|s| *s == Some(State402::OperationEnabled)),
        "{states:?}"
    );
    assert!(
        plant_cycles >= n as u64,
        "the plant stepped once per SYNC: {plant_cycles}"
    );
    let q0 = q_hold.unwrap();
    for j in 0..3 {
        assert!(
            (q_end[j] - q0[j]).abs() < 0.05,
            "joint {} held by the PD: {q_end:?} vs {q0:?}",
            j + 1
        );
    }
    assert!(
        !events
            .iter()
            .any(|e| e.contains("Emcy") || e.contains("Lost")),
        "no EMCY or lost heartbeat: {:?}",
        events
            .iter()
            .filter(|e| e.contains("Emcy") || e.contains("Lost"))
            .collect::<Vec<_>>()
    );
    let _ = Event::BootUp {
        node: NodeId::new(1).unwrap(),
    };
}
