//! Gravity safety of the simulated drives: the holding brake, and the drives' own reaction
//! when the master disappears (real-time semantics, with the drives' clock driven by the test so
//! the run is deterministic).

mod common;
use common::{f, opts, Rig};
use uwml_can::Frame;
use uwml_firmware_sim::cia402::State402;
use uwml_firmware_sim::DriveEvent;

const PERIOD_US: u64 = 1000;

/// PD hold about `q0` from the TPDO1 feedback of one SYNC; returns the RPDO1s (cw 0x0F).
fn hold_rpdos(r: &Rig, got: &[Frame], q0: &[f64; 3]) -> Vec<Frame> {
    let b = &r.sim.physics.bench;
    let qq = b.sensor.position_quantum();
    let vq = std::f64::consts::TAU / (b.sensor.velocity_counts_per_motor_rev * b.drive.gear_ratio);
    let step = b.drive.torque_step();
    let mut out = Vec::new();
    for g in got.iter().filter(|g| (0x181..=0x183).contains(&g.id)) {
        let j = (g.id - 0x181) as usize;
        let q = f64::from(i32::from_le_bytes([
            g.data[0], g.data[1], g.data[2], g.data[3],
        ])) * qq;
        let dq = f64::from(i32::from_le_bytes([
            g.data[4], g.data[5], g.data[6], g.data[7],
        ])) * vq;
        let tau = 3000.0 * (q0[j] - q) - 150.0 * dq;
        let p = ((tau / step).round() as i16).to_le_bytes();
        out.push(f(0x201 + j as u32, &[0x0F, 0, p[0], p[1]]));
    }
    out
}

/// Enable, hold for 1 s, then `disable` at that cycle; return the largest excursion of each
/// joint from its position at the disable over the next 2 s, and the rig.
fn disable_under_gravity(
    name: &str,
    setup: impl Fn(&mut Rig),
    disable: impl Fn(&mut Rig),
) -> ([f64; 3], Rig) {
    let (mut r, _) = Rig::new(name, &opts(&[1, 2, 3], "paper-experiment"));
    setup(&mut r);
    r.enable_all_via_sdo();
    let q0 = r.sim.physics.x.q;
    let mut got = r.sync();
    for _ in 0..1000 {
        let rp = hold_rpdos(&r, &got, &q0);
        r.exchange(&rp);
        got = r.sync();
    }
    disable(&mut r);
    let q_stop = r.sim.physics.x.q;
    let mut worst = [0.0f64; 3];
    for _ in 0..2000 {
        let rp = hold_rpdos(&r, &got, &q0);
        // A disabled drive ignores the setpoints (no enable command is sent to it again).
        let rp: Vec<Frame> = rp
            .into_iter()
            .filter(|g| r.sim.drives[(g.id - 0x201) as usize].state() == State402::OperationEnabled)
            .collect();
        r.exchange(&rp);
        got = r.sync();
        for j in 0..3 {
            worst[j] = worst[j].max((r.sim.physics.x.q[j] - q_stop[j]).abs());
        }
    }
    (worst, r)
}

fn disable_all(r: &mut Rig) {
    for n in 1..=3u8 {
        r.sdo_write(n, 0x6040, 0, &0x00u16.to_le_bytes());
    }
}

#[test]
fn brake_holds_the_leg_after_disable_voltage() {
    let (worst, r) = disable_under_gravity("fw-brake", |_| {}, disable_all);
    println!("disable voltage, brake 20 ms: max excursion over 2 s {worst:?} rad");
    assert!(worst.iter().all(|w| *w <= 0.01), "{worst:?}");
    assert!(r
        .sim
        .drives
        .iter()
        .all(|d| d.brake_locked() && d.state() == State402::SwitchOnDisabled));
}

#[test]
fn brake_holds_after_a_fault_that_cuts_the_power_at_once() {
    // 0x605E = 0: the power stage is off at the fault; the leg falls until the brake locks.
    let setup = |r: &mut Rig| {
        for n in 1..=3u8 {
            r.sdo_write(n, 0x605E, 0, &0i16.to_le_bytes());
        }
    };
    let fault = |r: &mut Rig| {
        let t = r.sim.lockstep_now_us;
        for d in r.sim.drives.iter_mut() {
            d.inject_fault(t, 0x2310, 0);
        }
    };
    let (worst, r) = disable_under_gravity("fw-brake-fault", setup, fault);
    println!("fault with immediate disable, brake 20 ms: max excursion over 2 s {worst:?} rad");
    assert!(worst.iter().all(|w| *w <= 0.01), "{worst:?}");
    assert!(r
        .sim
        .drives
        .iter()
        .all(|d| d.brake_locked() && d.state() == State402::Fault));
    // The same without a brake that engages within the 2 s: the leg falls (the check can fail).
    let setup_nobrake = |r: &mut Rig| {
        setup(r);
        for n in 1..=3u8 {
            r.sdo_write(n, 0x2F90, 0, &60_000u16.to_le_bytes());
        }
    };
    let (worst, _) = disable_under_gravity("fw-brake-none", setup_nobrake, fault);
    println!("same without brake: max excursion {worst:?} rad");
    assert!(worst[1] > 0.1, "{worst:?}");
}

#[test]
fn master_disappears_in_real_time_every_drive_quick_stops_and_brakes() {
    let (mut r, _) = Rig::new("fw-rt-loss", &opts(&[1, 2, 3], "paper-experiment"));
    r.lockstep = false;
    for n in 1..=3u8 {
        r.sdo_write(n, 0x1016, 1, &((0x7Fu32 << 16) | 100).to_le_bytes());
        r.sdo_write(n, 0x1006, 0, &(PERIOD_US as u32).to_le_bytes());
    }
    r.enable_all_via_sdo();
    let q0 = r.sim.physics.x.q;
    // 450 cycles of a live master: SYNC, heartbeat every 100 ms, RPDOs, on the drives' clock.
    let mut t = 0;
    let mut got = r.exchange_at(t, &[f(0x80, &[])]);
    for k in 1..450u64 {
        let mut fr = hold_rpdos(&r, &got, &q0);
        if k % 100 == 0 {
            fr.push(f(0x77F, &[0x05]));
        }
        r.exchange_at(t + 300, &fr);
        t = k * PERIOD_US;
        got = r.exchange_at(t, &[f(0x80, &[])]);
    }
    let t_last_sync = t;
    for d in r.sim.drives.iter_mut() {
        d.take_events();
    }
    // The master is gone: only the drives' own clock runs, 1 ms at a time, for 2 s.
    let q_gone = r.sim.physics.x.q;
    let mut worst = [0.0f64; 3];
    let mut emcy = Vec::new();
    let mut t_qs = [None; 3];
    let mut t_lock = [None; 3];
    for i in 1..=2000u64 {
        let now = t_last_sync + i * PERIOD_US;
        for g in r.poll(now) {
            if (0x81..=0x83).contains(&g.id) {
                emcy.push((now, g.id, g.payload().to_vec()));
            }
        }
        for (j, d) in r.sim.drives.iter_mut().enumerate() {
            for e in d.take_events() {
                match e {
                    DriveEvent::Transition {
                        t_us, number: 11, ..
                    } => t_qs[j] = t_qs[j].or(Some(t_us)),
                    DriveEvent::BrakeLocked { t_us } => t_lock[j] = t_lock[j].or(Some(t_us)),
                    _ => {}
                }
            }
            worst[j] = worst[j].max((r.sim.physics.x.q[j] - q_gone[j]).abs());
        }
    }
    let sync_timeout = 3 * PERIOD_US;
    for j in 0..3 {
        let qs = t_qs[j].expect("quick stop") - t_last_sync;
        let lock = t_lock[j].expect("brake locked") - t_last_sync;
        println!(
            "node {}: quick stop {:.1} ms after the last SYNC (SYNC timeout 3 ms), brake locked {:.1} ms after it",
            j + 1,
            qs as f64 / 1000.0,
            lock as f64 / 1000.0
        );
        assert!(
            qs <= sync_timeout + 3 * PERIOD_US,
            "node {}: {qs} µs",
            j + 1
        );
        assert!(
            lock <= sync_timeout + 3 * PERIOD_US + 20_000,
            "node {}: {lock} µs",
            j + 1
        );
        assert_eq!(r.sim.drives[j].state(), State402::QuickStopActive);
        assert!(r.sim.drives[j].brake_locked());
    }
    // EMCY 0x8100 (SYNC lost) first, then 0x8130 (master heartbeat lost) from every drive.
    let codes: Vec<u16> = emcy
        .iter()
        .map(|e| u16::from_le_bytes([e.2[0], e.2[1]]))
        .collect();
    assert_eq!(
        codes.iter().filter(|c| **c == 0x8100).count(),
        3,
        "{emcy:?}"
    );
    assert_eq!(
        codes.iter().filter(|c| **c == 0x8130).count(),
        3,
        "{emcy:?}"
    );
    println!("master gone: max joint excursion over 2 s of the drives' clock {worst:?} rad");
    assert!(worst.iter().all(|w| *w <= 0.01), "{worst:?}");
    assert!(
        r.sim.physics.k >= 2400,
        "the physics went on on the drives' clock: {}",
        r.sim.physics.k
    );
}

#[test]
fn missed_setpoints_beyond_0x2f75_quick_stop() {
    let (mut r, _) = Rig::new("fw-2f75", &opts(&[1], "paper-experiment"));
    r.enable_all_via_sdo();
    // Three missed setpoints are tolerated (0x2F75 = 3); the fourth triggers EMCY 0x8250.
    for k in 0..3 {
        let got = r.sync();
        assert!(got.iter().all(|g| g.id != 0x81), "cycle {k}");
        assert_eq!(r.sim.drives[0].state(), State402::OperationEnabled);
    }
    let got = r.sync();
    let e: Vec<_> = got.iter().filter(|g| g.id == 0x81).collect();
    assert_eq!(e.len(), 1);
    assert_eq!(e[0].payload(), &[0x50, 0x82, 0x11, 0, 0, 0, 0, 0]);
    assert_eq!(r.sim.drives[0].state(), State402::QuickStopActive);
}

#[test]
fn cost_of_one_plant_cycle_is_reported() {
    // Informational (no timing assert): wall time of one SYNC through three drives and the
    // physics (RK4, 10 sub-steps, underwater terms), the plant's share of the 1 ms budget.
    let (mut r, _) = Rig::new("fw-cost", &opts(&[1, 2, 3], "paper-experiment"));
    r.enable_all_via_sdo();
    let n = 2000;
    let t = std::time::Instant::now();
    for _ in 0..n {
        r.sync();
    }
    let per = t.elapsed().as_secs_f64() / n as f64 * 1e6;
    println!("plant cycle (3 drives + physics + mem:// round trip): {per:.1} µs per SYNC");
}
