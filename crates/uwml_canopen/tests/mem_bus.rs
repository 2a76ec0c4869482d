//! The master over the real `mem://` backend of uwml_can (virtual clock, wire model), against
//! three simulated drives on another handle: boot to operation enabled in CST, then 2000 SYNC
//! cycles with every TPDO1 in time, and the same SDO conversation as the direct harness.

mod common;

use common::{Bench, SimDrive};
use uwml_can::{CanBus, Frame, MemBus};
use uwml_canopen::master::{Actions, BootOptions, BootPhase, Master};

fn drain(bus: &mut MemBus) -> Vec<Frame> {
    let mut v = Vec::new();
    while let Ok(Some(f)) = bus.try_recv() {
        v.push(f);
    }
    v
}

#[test]
fn boot_and_cycle_over_mem_bus() {
    let mut a = MemBus::open("canopen-master-test");
    let mut b = MemBus::open("canopen-master-test");
    let mut master = Master::new(common::config(&[1, 2, 3]));
    let mut sims: Vec<SimDrive> = [1, 2, 3].iter().map(|&n| SimDrive::new(n)).collect();
    let mut out = Actions::new();
    let mut sent_by_master: Vec<Frame> = Vec::new();
    master.start_boot(BootOptions::default(), a.now_us(), &mut out);
    let mut cycles = 0u64;
    let mut complete = 0u64;
    let torque = [2.0, -1.0, 0.5];
    for _ms in 0..20_000 {
        let phase = master.boot_phase();
        assert_ne!(phase, BootPhase::Failed, "{:?}", out.events.as_slice());
        let cyclic = matches!(
            phase,
            BootPhase::Starting | BootPhase::Enabling | BootPhase::Done
        );
        let now = a.now_us();
        if cyclic {
            master.on_sync(now, &mut out);
        }
        for _ in 0..16 {
            sent_by_master.extend_from_slice(out.frames.as_slice());
            a.send_batch(out.frames.as_slice()).unwrap();
            out.clear();
            let mut replies = Vec::new();
            for f in drain(&mut b) {
                for s in &mut sims {
                    replies.extend(s.handle(&f, now));
                }
            }
            for s in &mut sims {
                replies.extend(s.tick(now));
            }
            b.send_batch(&replies).unwrap();
            let rx = drain(&mut a);
            master.poll(a.now_us(), &rx, &mut out);
            if out.frames.is_empty() {
                break;
            }
        }
        if cyclic {
            if master.boot_phase() == BootPhase::Done {
                cycles += 1;
                complete += u64::from(master.feedback_complete());
            }
            master.finish_cycle(&torque, &mut out);
        }
        a.advance_us(1000);
        if cycles == 2000 {
            break;
        }
    }
    assert_eq!(cycles, 2000);
    assert_eq!(
        complete, 2000,
        "every TPDO1 of SYNC k arrived before the cycle ended"
    );
    for (i, s) in sims.iter().enumerate() {
        assert_eq!(s.state, uwml_canopen::ds402::State402::OperationEnabled);
        assert_eq!(master.missed_cycles(i), 0);
        assert_eq!(s.applied_torque, master.torque_command(i).unwrap().permille);
    }
    // The SDO conversation with node 1 equals the direct lock-step harness's, byte for byte.
    let mut direct = Bench::new(&[1, 2, 3]);
    direct
        .master
        .start_boot(BootOptions::default(), 0, &mut direct.out);
    for _ in 0..5000 {
        direct.cyclic = matches!(
            direct.master.boot_phase(),
            BootPhase::Starting | BootPhase::Enabling | BootPhase::Done
        );
        if direct.master.boot_phase() == BootPhase::Done {
            break;
        }
        direct.step();
    }
    let sdo = |log: &[Frame]| {
        log.iter()
            .filter(|f| f.id == 0x601)
            .map(|f| f.data)
            .collect::<Vec<_>>()
    };
    assert_eq!(sdo(&sent_by_master), sdo(&direct.log));
    // 8 configuration writes + 31 remap writes (7 + 2 + 2 + 2 for RPDOs, 7 + 7 + 2 + 2 for TPDOs)
    // + 14 mapping reads + 0x6502, 0x6060, 0x6061, 0x6041.
    assert_eq!(sdo(&sent_by_master).len(), 57);
}

/// Drives that powered on (boot-up on the bus at 0 ms) before the master read anything; the
/// master starts its boot at 5 ms; each drive answers the NMT reset 3 ms later. Returns the
/// master's events once the boot ended (or after 5 s of virtual time).
fn boot_after_power_on(stamped: bool) -> (Vec<uwml_canopen::master::Event>, Master) {
    let mut a = MemBus::open(if stamped {
        "canopen-power-on-stamped"
    } else {
        "canopen-power-on-plain"
    });
    let mut b = MemBus::open(if stamped {
        "canopen-power-on-stamped"
    } else {
        "canopen-power-on-plain"
    });
    let mut master = Master::new(common::config(&[1, 2, 3]));
    let mut sims: Vec<SimDrive> = [1, 2, 3].iter().map(|&n| SimDrive::new(n)).collect();
    let power_on: Vec<Frame> = (1..=3u32)
        .map(|n| Frame::new(0x700 + n, &[0x00]).unwrap())
        .collect();
    for s in &mut sims {
        s.nmt = uwml_canopen::nmt::NmtState::PreOperational;
    }
    b.send_batch(&power_on).unwrap();
    a.advance_us(5000);
    let mut out = Actions::new();
    let mut events = Vec::new();
    if stamped {
        master.start_boot_stamped(BootOptions::default(), a.now_us(), a.now_us(), &mut out);
    } else {
        master.start_boot(BootOptions::default(), a.now_us(), &mut out);
    }
    let mut held: Vec<(u64, Frame)> = Vec::new();
    for _ms in 0..5000 {
        let phase = master.boot_phase();
        if matches!(phase, BootPhase::Done | BootPhase::Failed) {
            break;
        }
        let now = a.now_us();
        let cyclic = matches!(phase, BootPhase::Starting | BootPhase::Enabling);
        if cyclic {
            master.on_sync(now, &mut out);
        }
        for _ in 0..16 {
            events.extend_from_slice(out.events.as_slice());
            a.send_batch(out.frames.as_slice()).unwrap();
            out.clear();
            let mut replies = Vec::new();
            for f in drain(&mut b) {
                for s in &mut sims {
                    for r in s.handle(&f, now) {
                        if f.id == 0x000 && r.id >= 0x701 {
                            held.push((now + 3000, r)); // resetting takes 3 ms
                        } else {
                            replies.push(r);
                        }
                    }
                }
            }
            held.retain(|(t, r)| {
                if *t <= now {
                    replies.push(*r);
                }
                *t > now
            });
            for s in &mut sims {
                if held.is_empty() {
                    replies.extend(s.tick(now));
                }
            }
            b.send_batch(&replies).unwrap();
            let rx = drain(&mut a);
            master.poll(a.now_us(), &rx, &mut out);
            if out.frames.is_empty() {
                break;
            }
        }
        if cyclic {
            master.finish_cycle(&[0.0; 3], &mut out);
        }
        a.advance_us(1000);
    }
    events.extend_from_slice(out.events.as_slice());
    (events, master)
}

#[test]
fn power_on_boot_ups_queued_before_the_reset_do_not_fail_the_boot() {
    use uwml_canopen::master::{BootError, Event};
    let (events, master) = boot_after_power_on(true);
    assert_eq!(master.boot_phase(), BootPhase::Done, "{events:?}");
    for i in 0..3 {
        assert_eq!(master.ignored_boot_ups(i), 1);
    }
    // Each drive's boot-up reported twice (power-on, answer), none taken as a reset.
    assert_eq!(
        events
            .iter()
            .filter(|e| matches!(e, Event::BootUp { .. }))
            .count(),
        6
    );
    assert!(!events
        .iter()
        .any(|e| matches!(e, Event::UnexpectedBootUp { .. } | Event::BootFailed(_))));
    // The same bus without the bus time: the race, as reported.
    let (events, master) = boot_after_power_on(false);
    assert_eq!(master.boot_phase(), BootPhase::Failed);
    assert!(events
        .iter()
        .any(|e| matches!(e, Event::BootFailed(BootError::UnexpectedReset { .. }))));
}

#[test]
fn late_tpdo1_over_mem_bus_counts_for_its_own_sync() {
    // The runtime's pattern: SYNC with the bus time, wait for TPDO1s until the deadline, RPDOs;
    // nothing is read between the deadline and the next SYNC, so a late TPDO1 is still queued
    // when SYNC k+1 goes out. Its mem:// time stamp dates it before that SYNC.
    let mut a = MemBus::open("canopen-late-tpdo");
    let mut b = MemBus::open("canopen-late-tpdo");
    let mut master = Master::new(common::config(&[1, 2, 3]));
    let mut sims: Vec<SimDrive> = [1, 2, 3].iter().map(|&n| SimDrive::new(n)).collect();
    let mut out = Actions::new();
    master.start_boot_stamped(BootOptions::default(), a.now_us(), a.now_us(), &mut out);
    let mut done_cycles = 0u64;
    let mut held: Option<Frame> = None;
    let mut k_late = 0;
    let mut seen = Vec::new();
    for _ms in 0..10_000 {
        let phase = master.boot_phase();
        assert_ne!(phase, BootPhase::Failed, "{:?}", out.events.as_slice());
        let cyclic = matches!(
            phase,
            BootPhase::Starting | BootPhase::Enabling | BootPhase::Done
        );
        let now = a.now_us();
        if phase == BootPhase::Done {
            done_cycles += 1;
        }
        // Cycle 20 after the boot: drive 1's TPDO1 is late; cycle 21: drive 1 misses SYNC.
        let hold_tpdo = done_cycles == 20;
        sims[0].silent = done_cycles == 21;
        if cyclic {
            // The SYNC's bus time: when it goes on the wire — after the boot's SDO burst, the
            // modelled wire is still busy well past the virtual clock.
            let bus_us = a.now_us().max(a.wire_free_us());
            let k = master.on_sync_stamped(now, bus_us, &mut out);
            if hold_tpdo {
                k_late = k;
            }
        }
        for _ in 0..16 {
            a.send_batch(out.frames.as_slice()).unwrap();
            out.clear();
            let mut replies = Vec::new();
            for f in drain(&mut b) {
                for s in &mut sims {
                    for r in s.handle(&f, now) {
                        if hold_tpdo && r.id == 0x181 {
                            held = Some(r);
                        } else {
                            replies.push(r);
                        }
                    }
                }
            }
            for s in &mut sims {
                replies.extend(s.tick(now));
            }
            b.send_batch(&replies).unwrap();
            let rx = drain(&mut a);
            master.poll(a.now_us(), &rx, &mut out);
            if out.frames.is_empty() {
                break;
            }
        }
        if cyclic {
            if phase == BootPhase::Done {
                seen.push((
                    done_cycles,
                    master.feedback_complete(),
                    master.feedback(0).unwrap().sync_cycle,
                ));
            }
            master.finish_cycle(&[0.0; 3], &mut out);
            if phase == BootPhase::Done {
                seen.last_mut().unwrap().2 = master.missed_cycles(0).into();
            }
        }
        // The late TPDO1 goes out after the RPDOs, ≈ 0.5 ms after SYNC k, before SYNC k+1.
        if let Some(f) = held.take() {
            a.send_batch(out.frames.as_slice()).unwrap();
            out.clear();
            b.send_batch(&[f]).unwrap();
        }
        a.advance_us(1000);
        if done_cycles == 30 {
            break;
        }
    }
    assert!(k_late > 0);
    // (cycle, feedback complete, missed count after finish_cycle) for cycles 19–23.
    let w: Vec<(u64, bool, u64)> = seen[18..23].to_vec();
    assert_eq!(
        w,
        vec![
            (19, true, 0),
            (20, false, 1),
            (21, false, 2), // the late frame of cycle 20 arrived here: not taken
            (22, true, 0),
            (23, true, 0),
        ]
    );
    assert_eq!(master.late_tpdos(0), 1);
    assert_eq!((master.late_tpdos(1), master.late_tpdos(2)), (0, 0));
}
