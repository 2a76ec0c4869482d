//! The master against simulated drives, lock-step over an in-memory exchange: NMT and boot-up,
//! the boot's SDO configuration and PDO remap byte by byte, the CiA 402 enable and fault-reset
//! sequences as controlwords on RPDO1, heartbeats, EMCY, timeouts and lost feedback.

mod common;

use common::Bench;
use uwml_can::Frame;
use uwml_canopen::cob::NodeId;
use uwml_canopen::drive402::Ds402Event;
use uwml_canopen::ds402::State402;
use uwml_canopen::master::{BootError, BootOptions, BootPhase, Event};
use uwml_canopen::nmt::NmtState;
use uwml_canopen::sdo::AbortCode;
use uwml_canopen::sdo_client::{AbortOrigin, SdoError};

fn n(k: u8) -> NodeId {
    NodeId::new(k).unwrap()
}

const NO_ENABLE: BootOptions = BootOptions {
    reset: true,
    enable: false,
    fault_reset: false,
};
const ENABLE: BootOptions = BootOptions {
    reset: true,
    enable: true,
    fault_reset: false,
};

fn boot(b: &mut Bench, opts: BootOptions) {
    b.master.start_boot(opts, b.now_us, &mut b.out);
    let ok = b.run_until(5000, |b| {
        matches!(b.master.boot_phase(), BootPhase::Done | BootPhase::Failed)
    });
    // SYNC and RPDOs run from NMT start on, as the runtime does.
    assert!(ok, "boot did not finish: {:?}", b.master.boot_phase());
}

fn boot_cyclic(b: &mut Bench, opts: BootOptions) {
    b.master.start_boot(opts, b.now_us, &mut b.out);
    for _ in 0..5000 {
        b.cyclic = matches!(
            b.master.boot_phase(),
            BootPhase::Starting | BootPhase::Enabling | BootPhase::Done
        );
        if matches!(b.master.boot_phase(), BootPhase::Done | BootPhase::Failed) {
            return;
        }
        b.step();
    }
    panic!("boot did not finish: {:?}", b.master.boot_phase());
}

fn rpdo_words(log: &[Frame], id: u32) -> Vec<(u16, i16)> {
    log.iter()
        .filter(|f| f.id == id)
        .map(|f| {
            (
                u16::from_le_bytes([f.data[0], f.data[1]]),
                i16::from_le_bytes([f.data[2], f.data[3]]),
            )
        })
        .collect()
}

fn dedup<T: PartialEq + Copy>(v: &[T]) -> Vec<T> {
    let mut o: Vec<T> = Vec::new();
    for x in v {
        if o.last() != Some(x) {
            o.push(*x);
        }
    }
    o
}

#[test]
fn nmt_reset_boot_up_configuration_and_remap_byte_exact() {
    let mut b = Bench::new(&[1]);
    boot(&mut b, NO_ENABLE);
    assert_eq!(b.master.boot_phase(), BootPhase::Done);
    // NMT reset node 1 first, byte-exact; then the boot-up is detected.
    assert_eq!(
        (b.log[0].id, b.log[0].payload()),
        (0x000, &[0x81, 0x01][..])
    );
    assert!(b.events.contains(&Event::BootUp { node: n(1) }));
    let sdo = &b.drives[0].sdo_log;
    let w = |cmd: u8, index: u16, sub: u8, v: u32| {
        let i = index.to_le_bytes();
        let d = v.to_le_bytes();
        [cmd, i[0], i[1], sub, d[0], d[1], d[2], d[3]]
    };
    let config = [
        w(0x2B, 0x1017, 0, 100),             // heartbeat producer 100 ms
        w(0x23, 0x1016, 1, 127 << 16 | 300), // consume the master's heartbeat, 300 ms
        w(0x23, 0x1006, 0, 1000),            // SYNC period 1000 µs
        w(0x2B, 0x6007, 0, 3),               // abort connection: quick stop
        w(0x2B, 0x605A, 0, 2),               // quick stop option
        w(0x2F, 0x60C2, 1, 1),               // interpolation period {1, −3} = 1 ms
        w(0x2F, 0x60C2, 2, 0xFD),
        w(0x2B, 0x6072, 0, 1000), // max torque 1000 ‰
    ];
    assert_eq!(&sdo[..8], &config);
    // The remap of RPDO1 (controlword + target torque, type 1), the procedure of docs/canopen.md.
    let rpdo1 = [
        w(0x23, 0x1400, 1, 0x8000_0201), // invalidate
        w(0x2F, 0x1400, 2, 1),           // transmission type 1 (every SYNC)
        w(0x2F, 0x1600, 0, 0),           // count 0
        w(0x23, 0x1600, 1, 0x6040_0010), // controlword, 16 bit
        w(0x23, 0x1600, 2, 0x6071_0010), // target torque, 16 bit
        w(0x2F, 0x1600, 0, 2),           // count 2
        w(0x23, 0x1400, 1, 0x0000_0201), // validate
    ];
    assert_eq!(&sdo[8..15], &rpdo1);
    // RPDO2 (Elmo's binary interpreter by default) disabled: invalid COB-ID, no mapping.
    assert_eq!(
        &sdo[15..17],
        &[w(0x23, 0x1401, 1, 0x8000_0300), w(0x2F, 0x1601, 0, 0)]
    );
    // RPDO3, RPDO4 disabled, then TPDO1 = position + velocity, type 1.
    let tpdo1 = [
        w(0x23, 0x1800, 1, 0x8000_0181),
        w(0x2F, 0x1800, 2, 1),
        w(0x2F, 0x1A00, 0, 0),
        w(0x23, 0x1A00, 1, 0x6064_0020),
        w(0x23, 0x1A00, 2, 0x606C_0020),
        w(0x2F, 0x1A00, 0, 2),
        w(0x23, 0x1800, 1, 0x0000_0181),
    ];
    assert_eq!(&sdo[21..28], &tpdo1);
    // TPDO2 = statusword, event-driven (255) with inhibit 10 × 100 µs.
    let tpdo2 = [
        w(0x23, 0x1801, 1, 0x8000_0281),
        w(0x2F, 0x1801, 2, 255),
        w(0x2B, 0x1801, 3, 10),
        w(0x2F, 0x1A01, 0, 0),
        w(0x23, 0x1A01, 1, 0x6041_0010),
        w(0x2F, 0x1A01, 0, 1),
        w(0x23, 0x1801, 1, 0x0000_0281),
    ];
    assert_eq!(&sdo[28..35], &tpdo2);
    assert_eq!(
        &sdo[35..39],
        &[
            w(0x23, 0x1802, 1, 0x8000_0380),
            w(0x2F, 0x1A02, 0, 0),
            w(0x23, 0x1803, 1, 0x8000_0480),
            w(0x2F, 0x1A03, 0, 0)
        ]
    );
    // Read-back of every enabled mapping: count, entries, type, COB-ID.
    let r = |index: u16, sub: u8| w(0x40, index, sub, 0);
    assert_eq!(
        &sdo[39..44],
        &[
            r(0x1600, 0),
            r(0x1600, 1),
            r(0x1600, 2),
            r(0x1400, 2),
            r(0x1400, 1)
        ]
    );
    // Mode: 0x6502 bit 9 checked, CST written, 0x6061 read back, statusword read.
    let tail = &sdo[sdo.len() - 4..];
    assert_eq!(
        tail,
        &[
            r(0x6502, 0),
            w(0x2F, 0x6060, 0, 10),
            r(0x6061, 0),
            r(0x6041, 0)
        ]
    );
    // Then NMT start node 1, and the heartbeat reports operational.
    let start = b
        .log
        .iter()
        .position(|f| f.id == 0 && f.payload() == [0x01, 0x01])
        .unwrap();
    let last_sdo = b.log.iter().rposition(|f| f.id == 0x601).unwrap();
    assert!(start > last_sdo);
    assert!(b.events.contains(&Event::NmtState {
        node: n(1),
        state: NmtState::Operational
    }));
    assert_eq!(b.events.last(), Some(&Event::BootDone));
    assert_eq!(b.drives[0].od[&(0x6060, 0)], 10);
    assert_eq!(
        b.master.ds402(0).unwrap().state(),
        Some(State402::SwitchOnDisabled)
    );
}

#[test]
fn three_drives_boot_in_parallel_one_request_per_server() {
    let mut b = Bench::new(&[1, 2, 3]);
    boot(&mut b, NO_ENABLE);
    assert_eq!(b.master.boot_phase(), BootPhase::Done);
    // One outstanding request per server: between two requests to a node there is its response.
    for d in &b.drives {
        assert_eq!(d.sdo_log.len(), b.drives[0].sdo_log.len());
    }
    for k in 1..=3u8 {
        assert!(b.events.contains(&Event::BootUp { node: n(k) }));
    }
}

#[test]
fn enable_sequence_in_cst_and_torque_zero_until_enabled() {
    let mut b = Bench::new(&[1]);
    boot_cyclic(&mut b, ENABLE);
    assert_eq!(
        b.master.boot_phase(),
        BootPhase::Done,
        "{:?}",
        b.events.last()
    );
    assert_eq!(b.drives[0].state, State402::OperationEnabled);
    let words = rpdo_words(&b.log, 0x201);
    // Controlwords: hold (0x00) until the enable, then 2: 0x06, 3: 0x07, 4: 0x0F.
    let cws: Vec<u16> = dedup(&words.iter().map(|w| w.0).collect::<Vec<_>>());
    assert_eq!(cws, vec![0x0000, 0x0006, 0x0007, 0x000F]);
    assert!(
        words.iter().all(|w| w.1 == 0),
        "torque 0 until operation enabled"
    );
    let reached: Vec<_> = b
        .events
        .iter()
        .filter_map(|e| match e {
            Event::Ds402 {
                event: Ds402Event::StateChanged { to, .. },
                ..
            } => *to,
            _ => None,
        })
        .collect();
    assert_eq!(
        reached,
        vec![
            State402::SwitchOnDisabled,
            State402::ReadyToSwitchOn,
            State402::SwitchedOn,
            State402::OperationEnabled
        ]
    );
    // Now torque flows: 10 N·m at the joint = 10 / (1 A × 0.1 N·m/A × 160 × 0.9) ‰ = 694 ‰.
    b.torque = vec![10.0];
    b.step();
    let last = *b.log.iter().rev().find(|f| f.id == 0x201).unwrap();
    assert_eq!(last.payload(), &[0x0F, 0x00, 0xB6, 0x02]);
    assert_eq!(b.master.ds402(0).unwrap().last_controlword(), (0x0F, None));
    b.step();
    assert_eq!(b.drives[0].applied_torque, 694);
    // Feedback decoded from TPDO1: counts and joint units.
    let fb = b.master.feedback(0).unwrap();
    assert_eq!((fb.position_counts, fb.velocity_counts_s), (1000, -20));
    assert!((fb.position_rad - 1000.0 * std::f64::consts::TAU / (4096.0 * 160.0)).abs() < 1e-12);
    assert!(b.master.feedback_complete());
}

#[test]
fn fault_reset_is_one_rising_edge_and_never_re_enables() {
    let mut b = Bench::new(&[1]);
    boot_cyclic(&mut b, ENABLE);
    b.torque = vec![5.0];
    b.step();
    let f = b.drives[0].fault();
    b.rx.extend(f);
    b.step();
    assert!(b
        .events
        .iter()
        .any(|e| matches!(e, Event::Emcy { node, emcy } if *node == n(1) && emcy.code == 0x2310)));
    assert_eq!(b.master.ds402(0).unwrap().state(), Some(State402::Fault));
    let mark = b.log.len();
    for _ in 0..20 {
        b.step();
    }
    // In Fault: hold word 0x00, torque 0; nothing reset on its own.
    let words = rpdo_words(&b.log[mark..], 0x201);
    assert!(words.iter().all(|&w| w == (0x0000, 0)), "{words:?}");
    assert_eq!(b.drives[0].state, State402::Fault);
    // Explicit reset: 0x00 (bit 7 low) then 0x80 (the edge) until it leaves Fault (15).
    let mark = b.log.len();
    assert!(b.master.fault_reset(0, 100_000, b.now_us));
    for _ in 0..20 {
        b.step();
    }
    let cws: Vec<u16> = dedup(
        &rpdo_words(&b.log[mark..], 0x201)
            .iter()
            .map(|w| w.0)
            .collect::<Vec<_>>(),
    );
    assert_eq!(cws, vec![0x0000, 0x0080, 0x0000]);
    assert_eq!(b.drives[0].state, State402::SwitchOnDisabled);
    assert!(b.events.iter().any(|e| matches!(
        e,
        Event::Ds402 {
            event: Ds402Event::FaultCleared,
            ..
        }
    )));
    // No fault reset when not in Fault.
    assert!(!b.master.fault_reset(0, 100_000, b.now_us));
}

#[test]
fn faulted_drive_fails_the_boot_unless_reset_is_asked() {
    let mut b = Bench::new(&[1]);
    b.drives[0].state = State402::Fault;
    boot_cyclic(&mut b, ENABLE);
    assert!(matches!(
        b.events.last(),
        Some(Event::BootFailed(BootError::DriveFault { node, statusword: 0x0008 })) if *node == n(1)
    ));
    let mut b = Bench::new(&[1]);
    b.drives[0].state = State402::Fault;
    boot_cyclic(
        &mut b,
        BootOptions {
            fault_reset: true,
            ..ENABLE
        },
    );
    assert_eq!(b.master.boot_phase(), BootPhase::Done);
    let cws: Vec<u16> = dedup(
        &rpdo_words(&b.log, 0x201)
            .iter()
            .map(|w| w.0)
            .collect::<Vec<_>>(),
    );
    assert_eq!(cws, vec![0x0000, 0x0080, 0x0006, 0x0007, 0x000F]);
}

#[test]
fn quick_stop_is_transition_11_and_held() {
    let mut b = Bench::new(&[1]);
    boot_cyclic(&mut b, ENABLE);
    b.master.quick_stop(0);
    for _ in 0..5 {
        b.step();
    }
    assert_eq!(b.drives[0].state, State402::QuickStopActive);
    assert_eq!(b.master.ds402(0).unwrap().last_controlword().0, 0x0002);
}

#[test]
fn heartbeats_produced_consumed_lost_restored() {
    let mut b = Bench::new(&[1]);
    boot(&mut b, NO_ENABLE);
    let mark = b.log.len();
    b.drives[0].silent = true;
    for _ in 0..400 {
        b.step();
    }
    // The master's own heartbeat: 0x77F [0x05] every 100 ms.
    let hb: Vec<&Frame> = b.log[mark..].iter().filter(|f| f.id == 0x77F).collect();
    assert!((4..=5).contains(&hb.len()), "{}", hb.len());
    assert!(hb.iter().all(|f| f.payload() == [0x05]));
    let lost = b
        .events
        .iter()
        .position(|e| *e == Event::HeartbeatLost { node: n(1) });
    assert!(lost.is_some());
    assert!(b.master.heartbeat_lost(0));
    b.drives[0].silent = false;
    for _ in 0..150 {
        b.step();
    }
    assert!(b.events.contains(&Event::HeartbeatRestored { node: n(1) }));
    assert!(!b.master.heartbeat_lost(0));
}

#[test]
fn boot_failures_are_typed() {
    // No boot-up within the boot timeout.
    let mut b = Bench::new(&[1]);
    b.drives[0].silent = true;
    boot(&mut b, NO_ENABLE);
    assert_eq!(
        b.events.last(),
        Some(&Event::BootFailed(BootError::NoBootUp { node: n(1) }))
    );
    // CST not supported.
    let mut b = Bench::new(&[1]);
    b.drives[0].od.insert((0x6502, 0), 1 << 7);
    boot(&mut b, NO_ENABLE);
    assert_eq!(
        b.events.last(),
        Some(&Event::BootFailed(BootError::ModeNotSupported {
            node: n(1),
            supported: 1 << 7
        }))
    );
    // A drive that refuses a write: the SDO error with node, index, sub-index and code.
    let mut b = Bench::new(&[2]);
    // A user write of the mode display, which the drive rejects as read-only.
    b.master.start_boot(NO_ENABLE, 0, &mut b.out);
    b.run_until(5000, |b| b.master.boot_phase() == BootPhase::Done);
    b.master
        .sdo_write(0, 0x6061, 0, &[10], 100_000, b.now_us, &mut b.out)
        .unwrap();
    b.step();
    assert!(b.events.contains(&Event::SdoFailed(SdoError {
        node: n(2),
        index: 0x6061,
        sub: 0,
        code: AbortCode::ReadOnly,
        origin: AbortOrigin::Server
    })));
}

#[test]
fn user_sdo_timeout_puts_abort_on_the_bus() {
    let mut b = Bench::new(&[1]);
    boot(&mut b, NO_ENABLE);
    b.drives[0].silent = true;
    let t0 = b.now_us;
    b.master
        .sdo_read(0, 0x6064, 0, 100_000, t0, &mut b.out)
        .unwrap();
    for _ in 0..101 {
        b.step();
    }
    let abort = b.log.iter().rev().find(|f| f.id == 0x601).unwrap();
    assert_eq!(
        abort.payload(),
        &[0x80, 0x64, 0x60, 0x00, 0x00, 0x00, 0x04, 0x05]
    );
    assert!(b.events.contains(&Event::SdoFailed(SdoError {
        node: n(1),
        index: 0x6064,
        sub: 0,
        code: AbortCode::Timeout,
        origin: AbortOrigin::Client
    })));
    // Server abort from a user read: typed, and nothing sent by us.
    b.drives[0].silent = false;
    let before = b.log.iter().filter(|f| f.id == 0x601).count();
    b.master
        .sdo_read(0, 0x1234, 0, 100_000, b.now_us, &mut b.out)
        .unwrap();
    b.step();
    assert_eq!(b.log.iter().filter(|f| f.id == 0x601).count(), before + 1);
    assert!(b.events.contains(&Event::SdoFailed(SdoError {
        node: n(1),
        index: 0x1234,
        sub: 0,
        code: AbortCode::NoObject,
        origin: AbortOrigin::Server
    })));
}

#[test]
fn lost_feedback_after_n_missed_cycles() {
    let mut b = Bench::new(&[1]);
    boot_cyclic(&mut b, ENABLE);
    for _ in 0..10 {
        b.step();
    }
    assert_eq!(b.master.missed_cycles(0), 0);
    b.drives[0].silent = true;
    for k in 1..=3 {
        b.step();
        assert_eq!(b.master.missed_cycles(0), k);
    }
    assert!(!b
        .events
        .iter()
        .any(|e| matches!(e, Event::LostFeedback { .. })));
    b.step();
    assert!(b.events.contains(&Event::LostFeedback {
        node: n(1),
        missed: 4
    }));
}

#[test]
fn emcy_and_unexpected_boot_up_reported() {
    let mut b = Bench::new(&[1]);
    boot(&mut b, NO_ENABLE);
    b.rx.push(Frame::new(0x081, &[0x00, 0xFF, 0x81, 0x56, 0x34, 0x12, 0x78, 0x56]).unwrap());
    b.rx.push(Frame::new(0x081, &[0x00, 0xFF]).unwrap());
    b.rx.push(Frame::new(0x701, &[0x00]).unwrap());
    b.step();
    let emcy = b.events.iter().find_map(|e| match e {
        Event::Emcy { emcy, .. } => Some(*emcy),
        _ => None,
    });
    let elmo = emcy.unwrap().elmo().unwrap();
    assert_eq!((elmo.code, elmo.data1, elmo.data2), (0x56, 0x1234, 0x5678));
    assert!(b.events.iter().any(|e| matches!(e, Event::BadEmcy { .. })));
    assert!(b.events.contains(&Event::UnexpectedBootUp { node: n(1) }));
}

#[test]
fn reset_silences_the_heartbeat_consumer_until_boot_up() {
    let mut b = Bench::new(&[1]);
    boot(&mut b, NO_ENABLE);
    b.drives[0].silent = true; // a real drive is quiet while it reboots
    b.master.nmt(
        uwml_canopen::nmt::NmtCommand::ResetNode,
        Some(0),
        &mut b.out,
    );
    for _ in 0..1500 {
        b.step();
    }
    assert!(!b
        .events
        .iter()
        .any(|e| matches!(e, Event::HeartbeatLost { .. })));
    assert_eq!(b.master.nmt_state(0), None);
    b.drives[0].silent = false;
    b.drives[0].nmt = NmtState::PreOperational; // it rebooted
    b.rx.push(Frame::new(0x701, &[0x00]).unwrap());
    b.step();
    assert!(b.events.contains(&Event::UnexpectedBootUp { node: n(1) }));
    assert_eq!(b.master.nmt_state(0), Some(NmtState::PreOperational));
}

#[test]
fn restarting_the_boot_aborts_its_outstanding_sdo() {
    let mut b = Bench::new(&[1]);
    b.master.start_boot(
        BootOptions {
            reset: false,
            ..NO_ENABLE
        },
        0,
        &mut b.out,
    );
    b.drives[0].silent = true;
    b.step(); // the first configuration request is out, unanswered
    b.master.start_boot(
        BootOptions {
            reset: false,
            ..NO_ENABLE
        },
        b.now_us,
        &mut b.out,
    );
    let abort = b.out.frames.as_slice()[0];
    assert_eq!(
        abort.payload(),
        &[0x80, 0x17, 0x10, 0x00, 0x00, 0x00, 0x00, 0x08]
    );
}

/// A drive that powered on just before the boot: its boot-up (received at 2 ms, unread) is
/// still queued when the boot sends its NMT reset at 10 ms; the drive's answer to the reset
/// comes 5 ms later (a real drive takes a while to reset). Returns the bench with the answer
/// held back and the answer itself.
fn queued_power_on_boot_up(stamped: bool) -> (Bench, Frame) {
    let mut b = Bench::new(&[1]);
    b.now_us = 10_000;
    b.drives[0].nmt = NmtState::PreOperational; // it booted at power-on
    let mut power_on = Frame::new(0x701, &[0x00]).unwrap();
    power_on.timestamp_us = 2_000;
    b.rx.push(power_on);
    if stamped {
        b.master
            .start_boot_stamped(NO_ENABLE, b.now_us, b.now_us, &mut b.out);
    } else {
        b.master.start_boot(NO_ENABLE, b.now_us, &mut b.out);
    }
    b.flush(); // the NMT reset reaches the drive, which answers with its boot-up at once ...
    let i = b.rx.iter().rposition(|f| f.id == 0x701).unwrap();
    let answer = b.rx.remove(i); // ... held back: it arrives later
    assert_eq!(answer.payload(), &[0x00]);
    let hb = b.drives[0].hb_next_us;
    b.drives[0].hb_next_us = u64::MAX; // and nothing else from it before that boot-up
    for _ in 0..5 {
        b.step();
    }
    b.drives[0].hb_next_us = hb.max(b.now_us);
    (b, answer)
}

#[test]
fn boot_up_received_before_the_boots_reset_is_not_its_answer() {
    let (mut b, mut answer) = queued_power_on_boot_up(true);
    // The queued power-on boot-up was seen and recorded, but not as the reset's answer: the
    // master still waits, and has sent nothing but the NMT reset (and its own heartbeat).
    assert_eq!(
        (b.log[0].id, b.log[0].payload()),
        (0x000, &[0x81, 0x01][..])
    );
    assert_eq!(b.master.boot_phase(), BootPhase::Resetting);
    assert_eq!(b.master.ignored_boot_ups(0), 1);
    assert!(b.events.contains(&Event::BootUp { node: n(1) }));
    assert_eq!(b.master.nmt_state(0), Some(NmtState::PreOperational));
    assert!(
        b.log.iter().all(|f| f.id == 0x000 || f.id == 0x77F),
        "{:?}",
        b.log
    );
    // The real answer (received after the reset was sent) starts the configuration.
    answer.timestamp_us = b.now_us;
    let sent_before = b.log.len();
    b.rx.push(answer);
    b.step();
    assert_eq!(b.master.boot_phase(), BootPhase::Configuring);
    b.step(); // the script's first request goes out on the next pass
    let first_sdo = b.log[sent_before..]
        .iter()
        .find(|f| f.id == 0x601)
        .unwrap_or_else(|| panic!("{:?} {:?}", &b.log[sent_before..], b.events));
    assert_eq!(
        first_sdo.payload(),
        &[0x2B, 0x17, 0x10, 0x00, 0x64, 0x00, 0x00, 0x00]
    );
    let ok = b.run_until(5000, |b| {
        matches!(b.master.boot_phase(), BootPhase::Done | BootPhase::Failed)
    });
    assert!(ok);
    assert_eq!(b.master.boot_phase(), BootPhase::Done, "{:?}", b.events);
    assert!(!b
        .events
        .iter()
        .any(|e| matches!(e, Event::BootFailed(_) | Event::UnexpectedBootUp { .. })));
    assert_eq!(b.master.ignored_boot_ups(0), 1);
    // Boot-ups received after the reset are answers (or, after the boot, unexpected resets).
    let mut again = Frame::new(0x701, &[0x00]).unwrap();
    again.timestamp_us = b.now_us;
    b.rx.push(again);
    b.step();
    assert!(b.events.contains(&Event::UnexpectedBootUp { node: n(1) }));
}

#[test]
fn without_the_bus_time_a_queued_boot_up_is_taken_for_the_answer() {
    // The race start_boot_stamped closes: with start_boot the stale boot-up counts, the
    // configuration starts against a resetting drive, and the real answer fails the boot.
    let (mut b, answer) = queued_power_on_boot_up(false);
    assert_eq!(b.master.boot_phase(), BootPhase::Configuring);
    assert_eq!(b.master.ignored_boot_ups(0), 0);
    b.rx.push(answer);
    b.step();
    assert!(b
        .events
        .contains(&Event::BootFailed(BootError::UnexpectedReset {
            node: n(1)
        })));
}

/// SYNC k with drive 1's TPDO1 held back past the cycle's deadline: returns the held frame
/// (byte-checked) and the cycle number k.
fn cycle_with_late_tpdo1(b: &mut Bench) -> (Frame, u64) {
    let sent = b.log.len();
    let k = b.master.on_sync_stamped(b.now_us, b.now_us, &mut b.out);
    b.flush();
    assert_eq!(
        (b.log[sent].id, b.log[sent].payload()),
        (0x080, &[][..]),
        "SYNC"
    );
    let i = b.rx.iter().position(|f| f.id == 0x181).unwrap();
    let late = b.rx.remove(i);
    // position actual 1000, velocity actual −20 [counts, counts/s], little-endian.
    assert_eq!(
        late.payload(),
        &[0xE8, 0x03, 0x00, 0x00, 0xEC, 0xFF, 0xFF, 0xFF]
    );
    let rx = std::mem::take(&mut b.rx);
    b.master.poll(b.now_us, &rx, &mut b.out);
    assert!(!b.master.feedback_complete());
    b.master.finish_cycle(&[0.0], &mut b.out);
    let rpdo = b.out.frames.as_slice().last().copied().unwrap();
    assert_eq!(
        (rpdo.id, rpdo.payload()),
        (0x201, &[0x0F, 0x00, 0x00, 0x00][..])
    );
    b.flush();
    assert_eq!(b.master.missed_cycles(0), 1);
    (late, k)
}

#[test]
fn late_tpdo1_counts_for_its_own_sync_never_for_the_next() {
    let mut b = Bench::new(&[1]);
    boot_cyclic(&mut b, ENABLE);
    assert_eq!(b.master.boot_phase(), BootPhase::Done);
    b.cyclic = true;
    for _ in 0..10 {
        b.step();
    }
    assert_eq!((b.master.missed_cycles(0), b.master.late_tpdos(0)), (0, 0));

    // (a) The late frame was received 800 µs after SYNC k (past the deadline), before SYNC
    // k+1 was sent, and is polled only after it (still queued): it belongs to k.
    let (mut late, k) = cycle_with_late_tpdo1(&mut b);
    b.drives[0].position = 2000; // what the drive samples from SYNC k+1 on
    late.timestamp_us = b.now_us + 800;
    b.now_us += 1000;
    b.drives[0].silent = true; // and the drive misses SYNC k+1 too
    assert_eq!(
        b.master.on_sync_stamped(b.now_us, b.now_us, &mut b.out),
        k + 1
    );
    b.flush();
    b.master.poll(b.now_us, &[late], &mut b.out);
    assert!(
        !b.master.feedback_complete(),
        "a TPDO of SYNC k is no feedback of k+1"
    );
    let fb = *b.master.feedback(0).unwrap();
    assert_eq!((fb.position_counts, fb.sync_cycle), (1000, k));
    assert_eq!(fb.sync_tpdos_this_cycle, 0);
    assert_eq!(b.master.late_tpdos(0), 1);
    b.master.finish_cycle(&[0.0], &mut b.out);
    b.flush();
    assert_eq!(b.master.missed_cycles(0), 2, "k and k+1 both missed");
    // SYNC k+2 answered in time: fresh feedback, the counter restarts.
    b.drives[0].silent = false;
    b.now_us += 1000;
    b.step();
    let fb = *b.master.feedback(0).unwrap();
    assert_eq!((fb.position_counts, fb.sync_cycle), (2000, k + 2));
    assert_eq!((b.master.missed_cycles(0), b.master.late_tpdos(0)), (0, 1));

    // (b) Polled between the deadline of k and SYNC k+1 (no time stamp needed): late for k.
    b.drives[0].position = 1000;
    let (late, k) = cycle_with_late_tpdo1(&mut b);
    b.drives[0].position = 2000;
    b.master.poll(b.now_us + 900, &[late], &mut b.out);
    assert_eq!(b.master.late_tpdos(0), 2);
    assert_eq!(b.master.feedback(0).unwrap().sync_cycle, k);
    b.now_us += 1000;
    b.drives[0].silent = true;
    b.master.on_sync_stamped(b.now_us, b.now_us, &mut b.out);
    b.flush();
    b.master.poll(b.now_us, &[], &mut b.out);
    b.master.finish_cycle(&[0.0], &mut b.out);
    b.flush();
    assert_eq!(b.master.missed_cycles(0), 2);

    // (c) Frames received after SYNC k+1 was sent are its feedback.
    b.drives[0].silent = false;
    b.now_us += 1000;
    let k2 = b.master.on_sync_stamped(b.now_us, b.now_us, &mut b.out);
    b.flush();
    let mut rx = std::mem::take(&mut b.rx);
    for f in &mut rx {
        f.timestamp_us = b.now_us + 300;
    }
    b.master.poll(b.now_us + 300, &rx, &mut b.out);
    assert!(b.master.feedback_complete());
    assert_eq!(b.master.feedback(0).unwrap().sync_cycle, k2);
    b.master.finish_cycle(&[0.0], &mut b.out);
    assert_eq!(b.master.missed_cycles(0), 0);
}

#[test]
fn without_the_bus_time_a_queued_late_tpdo_passes_for_the_next_cycles() {
    // What on_sync_stamped closes: with on_sync the stale frame completes cycle k+1.
    let mut b = Bench::new(&[1]);
    boot_cyclic(&mut b, ENABLE);
    b.cyclic = true;
    for _ in 0..10 {
        b.step();
    }
    let (mut late, _) = cycle_with_late_tpdo1(&mut b);
    late.timestamp_us = b.now_us + 800;
    b.now_us += 1000;
    b.master.on_sync(b.now_us, &mut b.out);
    b.master.poll(b.now_us, &[late], &mut b.out);
    assert!(b.master.feedback_complete());
}

#[test]
fn finish_cycle_twice_counts_one_missed_cycle() {
    let mut b = Bench::new(&[1]);
    boot_cyclic(&mut b, ENABLE);
    b.cyclic = true;
    b.step();
    b.drives[0].silent = true;
    b.step();
    assert_eq!(b.master.missed_cycles(0), 1);
    b.master.finish_cycle(&[0.0], &mut b.out); // e.g. a shutdown's last RPDO, no new SYNC
    assert_eq!(b.master.missed_cycles(0), 1);
}

#[test]
fn velocity_uses_its_own_sensor_scaling() {
    use uwml_canopen::drive::{DriveConfig, MasterConfig};
    use uwml_canopen::master::Master;
    let tau = std::f64::consts::TAU;
    // Position counts as the common scaling (4096 × 160 per joint revolution), velocity from a
    // sensor with 16384 × 160; a drive without a separate one keeps the position's count.
    let d1 = DriveConfig::new(n(1), common::scaling())
        .with_velocity_counts_per_joint_rev(16_384.0 * 160.0)
        .unwrap();
    let d2 = DriveConfig::new(n(2), common::scaling());
    let mut b = Bench::new(&[1, 2]);
    b.master = Master::new(MasterConfig::new(&[d1, d2]));
    boot_cyclic(&mut b, ENABLE);
    assert_eq!(b.master.boot_phase(), BootPhase::Done);
    b.cyclic = true;
    b.step();
    let f1 = *b.master.feedback(0).unwrap();
    let f2 = *b.master.feedback(1).unwrap();
    assert_eq!((f1.position_counts, f1.velocity_counts_s), (1000, -20));
    assert_eq!(f1.position_rad, 1000.0 * tau / (4096.0 * 160.0));
    assert_eq!(f1.velocity_rad_s, -20.0 * tau / (16_384.0 * 160.0));
    assert_eq!(f2.position_rad, f1.position_rad);
    assert_eq!(f2.velocity_rad_s, -20.0 * tau / (4096.0 * 160.0));
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 3e9] {
        let e = DriveConfig::new(n(1), common::scaling())
            .with_velocity_counts_per_joint_rev(bad)
            .unwrap_err();
        assert!(
            e.to_string().starts_with("velocity_counts_per_joint_rev: ")
                && e.to_string().contains("allowed (0, 2147483647] count/rev"),
            "{e}"
        );
    }
}
