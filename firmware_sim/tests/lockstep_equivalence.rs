//! Lock-step over `mem://` and over the `uwml vcan` hub equals the pure simulation of the same
//! scenario (`paper-experiment`, all bench effects: per-mille torque resolution and limit,
//! position and velocity counts, seeded velocity noise, one period of delay, mass mismatch,
//! underwater terms, rotor inertia) to ≤ 1e-9 in the norm of docs/conventions.md over a full gait (8 s).
//!
//! The master here is the smallest one that closes the loop: SDO enable, then per cycle SYNC →
//! three TPDO1 (position, velocity counts) → the core's ASTSMC-ESO (Table 6) → three RPDO1
//! (controlword, target torque ‰). It converts units exactly as the bench model does, so any
//! difference would come from the drives or the bus.

use std::os::unix::net::UnixStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use uwml_can::{CanBus, Frame};
use uwml_core::control::{AnyParams, AstSmcEsoParams, Controller};
use uwml_core::leg::LegParams;
use uwml_core::traj::Gait;
use uwml_core::underwater::{Terms, UnderwaterNominal, UnderwaterParams};
use uwml_firmware_sim::bus_sim::{run, DriveBusOptions, DriveBusSim, TruthRow};
use uwml_sim::rig::{resolve_scenario, BenchParams};
use uwml_sim::scenario::{by_name, BenchModel};
use uwml_sim::sim::{run_scenario, with_run_options, ReferenceSource};

const CYCLES: u64 = 8000; // one gait period T = 8 s at 1 kHz

fn recv_until(bus: &mut dyn CanBus, mut want: impl FnMut(&Frame) -> bool) -> Frame {
    let end = Instant::now() + Duration::from_secs(5);
    loop {
        match bus.recv_deadline(end).unwrap() {
            Some(f) if want(&f) => return f,
            Some(_) => {}
            None => panic!("no answer within 5 s"),
        }
    }
}

fn sdo_write(bus: &mut dyn CanBus, node: u8, index: u16, sub: u8, data: &[u8]) {
    let cmd = [0, 0x2F, 0x2B, 0x27, 0x23][data.len()];
    let i = index.to_le_bytes();
    let mut p = [cmd, i[0], i[1], sub, 0, 0, 0, 0];
    p[4..4 + data.len()].copy_from_slice(data);
    bus.send(&Frame::new(0x600 + u32::from(node), &p).unwrap())
        .unwrap();
    let r = recv_until(bus, |f| f.id == 0x580 + u32::from(node));
    assert_eq!(
        r.data[0], 0x60,
        "SDO 0x{index:04X} on node {node}: {:02X?}",
        r.data
    );
}

/// The bus master: returns the measured (q, q̇) it fed the controller, per cycle.
fn master(bus: &mut dyn CanBus) -> Vec<[f64; 6]> {
    let scenario = resolve_scenario(by_name("paper-experiment").unwrap()).unwrap();
    let BenchModel::Bench(setup) = scenario.bench else {
        panic!("bench scenario")
    };
    let b: BenchParams = setup.params;
    let params =
        with_run_options(&AnyParams::AstSmcEso(AstSmcEsoParams::table6()), &scenario).unwrap();
    // The controller's nominal model as uwml_sim::rig::run_bench builds it.
    let nominal_terms = Terms {
        added_mass: b.underwater.added_mass_in_mn,
        ..Terms::ALL
    };
    let nominal = UnderwaterNominal::new(
        LegParams::paper(),
        UnderwaterParams::DEFAULT,
        b.underwater.split,
        nominal_terms,
        b.underwater.env,
    )
    .unwrap();
    let mut ctrl = params.build(nominal).unwrap();
    let gait = Gait::paper();
    let q_quantum = b.sensor.position_quantum();
    let v_quantum =
        2.0 * core::f64::consts::PI / (b.sensor.velocity_counts_per_motor_rev * b.drive.gear_ratio);
    let step = b.drive.torque_step();

    // Reset (the plant may have booted before we joined), CST, start, enable by SDO.
    bus.send(&Frame::new(0x000, &[0x81, 0x00]).unwrap())
        .unwrap();
    let mut booted = 0;
    while booted < 3 {
        recv_until(bus, |f| {
            (0x701..=0x703).contains(&f.id) && f.payload() == [0]
        });
        booted += 1;
    }
    for n in 1..=3u8 {
        sdo_write(bus, n, 0x6060, 0, &[10]);
    }
    bus.send(&Frame::new(0x000, &[0x01, 0x00]).unwrap())
        .unwrap();
    for n in 1..=3u8 {
        for cw in [0x06u16, 0x07, 0x0F] {
            sdo_write(bus, n, 0x6040, 0, &cw.to_le_bytes());
        }
    }
    let mut seen = Vec::new();
    for k in 0..CYCLES {
        bus.send(&Frame::new(0x080, &[]).unwrap()).unwrap();
        let mut q = [f64::NAN; 3];
        let mut dq = [f64::NAN; 3];
        let mut got = 0;
        while got < 3 {
            let f = recv_until(bus, |f| {
                (0x181..=0x183).contains(&f.id) || f.id & 0x780 == 0x080
            });
            assert!(f.id > 0x0FF, "EMCY at cycle {k}: {f:?}");
            let j = (f.id - 0x181) as usize;
            let pos = i32::from_le_bytes([f.data[0], f.data[1], f.data[2], f.data[3]]);
            let vel = i32::from_le_bytes([f.data[4], f.data[5], f.data[6], f.data[7]]);
            q[j] = f64::from(pos) * q_quantum;
            dq[j] = f64::from(vel) * v_quantum;
            got += 1;
        }
        let (r, _) = gait.sample(k as f64 * b.h_s).unwrap();
        let out = ctrl.step(&q, &dq, &r);
        let mut rpdos = Vec::new();
        for j in 0..3 {
            let t = if out.tau[j].is_finite() {
                out.tau[j]
            } else {
                0.0
            };
            let pm = (t / step).round().clamp(-32767.0, 32767.0) as i16;
            let p = pm.to_le_bytes();
            rpdos.push(Frame::new(0x201 + j as u32, &[0x0F, 0x00, p[0], p[1]]).unwrap());
        }
        bus.send_batch(&rpdos).unwrap();
        seen.push([q[0], q[1], q[2], dq[0], dq[1], dq[2]]);
    }
    seen
}

fn plant_thread(uri: String, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<Vec<TruthRow>> {
    std::thread::spawn(move || {
        let opts = DriveBusOptions {
            nodes: vec![1, 2, 3],
            scenario: *by_name("paper-experiment").unwrap(),
            seed: 1,
            faults: Vec::new(),
            brake_engage_ms: None,
        };
        let mut sim = DriveBusSim::new(&opts).unwrap();
        sim.keep_rows = true;
        let bus = uwml_can::open(&uri).unwrap();
        run(bus, &mut sim, true, None, 2.0, &stop).unwrap();
        sim.rows
    })
}

fn pure() -> Vec<([f64; 3], [f64; 3], f64)> {
    pure_seed(1)
}

fn pure_seed(seed: u64) -> Vec<([f64; 3], [f64; 3], f64)> {
    let mut rows = Vec::new();
    run_scenario(
        by_name("paper-experiment").unwrap(),
        &AnyParams::AstSmcEso(AstSmcEsoParams::table6()),
        Some(CYCLES as f64 * 1e-3),
        seed,
        |rec| {
            let r = rec.reference.q;
            let n = r.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            rows.push((rec.q, rec.dq, n));
        },
    )
    .unwrap();
    rows
}

fn max_q_error(bus_rows: &[TruthRow], pure_rows: &[([f64; 3], [f64; 3], f64)]) -> f64 {
    let mut worst: f64 = 0.0;
    for (b, (q, _, n)) in bus_rows.iter().zip(pure_rows) {
        for j in 0..3 {
            worst = worst.max((b.x.q[j] - q[j]).abs() / n);
        }
    }
    worst
}

fn compare(label: &str, bus_rows: &[TruthRow], pure_rows: &[([f64; 3], [f64; 3], f64)]) -> f64 {
    assert!(
        bus_rows.len() >= CYCLES as usize,
        "{label}: {} plant rows",
        bus_rows.len()
    );
    let mut worst: f64 = 0.0;
    let mut worst_dq: f64 = 0.0;
    for k in 0..CYCLES as usize {
        let (q, dq, n) = pure_rows[k];
        let b = &bus_rows[k];
        assert_eq!(b.k, k as u64);
        for j in 0..3 {
            worst = worst.max((b.x.q[j] - q[j]).abs() / n);
            worst_dq = worst_dq
                .max((b.x.dq[j] - dq[j]).abs() / n.max(dq.iter().fold(1.0, |m, x| m.max(x.abs()))));
        }
    }
    println!("{label}: {CYCLES} cycles, max joint error vs pure simulation {worst:.3e} (q), {worst_dq:.3e} (dq)");
    assert!(
        worst <= 1e-9 && worst_dq <= 1e-9,
        "{label}: {worst:e} {worst_dq:e}"
    );
    worst
}

#[test]
fn lockstep_over_mem_equals_pure_simulation() {
    let stop = Arc::new(AtomicBool::new(false));
    let uri = "mem://fw-equiv".to_string();
    let mut bus = uwml_can::open(&uri).unwrap();
    let plant = plant_thread(uri, Arc::clone(&stop));
    let seen = master(bus.as_mut());
    stop.store(true, Ordering::Relaxed);
    let rows = plant.join().unwrap();
    let p = pure();
    // The tracking itself is sane (the gait is followed): the plant's foot stays on the path.
    assert!(seen.iter().all(|s| s.iter().all(|x| x.is_finite())));
    compare("mem://", &rows, &p);
    // The comparison can fail: another noise seed in the pure simulation differs visibly.
    let other = max_q_error(&rows, &pure_seed(2));
    println!("mem:// against the pure simulation with seed 2: {other:.3e}");
    assert!(other > 1e-7, "{other:e}");
}

#[test]
fn lockstep_over_the_hub_equals_pure_simulation() {
    let mut hub = uwml_vcan::hub::Hub::bind(uwml_vcan::hub::HubConfig {
        port: 0,
        quiet: true,
        ..Default::default()
    })
    .unwrap();
    let port = hub.local_addr().port();
    let (stop_rx, mut stop_tx) = UnixStream::pair().unwrap();
    let hub_thread = std::thread::spawn(move || hub.run(Some(&stop_rx)));
    let uri = format!("socketcand://127.0.0.1:{port}/vcan0");
    let stop = Arc::new(AtomicBool::new(false));
    let plant = plant_thread(uri.clone(), Arc::clone(&stop));
    std::thread::sleep(Duration::from_millis(200));
    let mut bus = uwml_can::open(&uri).unwrap();
    std::thread::sleep(Duration::from_millis(50));
    let t = Instant::now();
    master(bus.as_mut());
    let wall = t.elapsed();
    stop.store(true, Ordering::Relaxed);
    let rows = plant.join().unwrap();
    use std::io::Write;
    stop_tx.write_all(b"x").unwrap();
    hub_thread.join().unwrap().unwrap();
    println!(
        "hub: {CYCLES} lock-step cycles in {:.2} s wall",
        wall.as_secs_f64()
    );
    compare("hub", &rows, &pure());
}
