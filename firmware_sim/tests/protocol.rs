//! Byte-exact CiA 301 / CiA 402 conversations between a scripted master and the simulated
//! drives over `mem://`, in lock-step.

mod common;
use common::{f, opts, Rig};
use uwml_firmware_sim::cia402::State402;

fn ids(frames: &[uwml_can::Frame]) -> Vec<(u32, Vec<u8>)> {
    frames
        .iter()
        .map(|g| (g.id, g.payload().to_vec()))
        .collect()
}

#[test]
fn boot_up_of_every_node() {
    let (_r, boot) = Rig::new("fw-boot", &opts(&[1, 2, 3], "paper-experiment"));
    assert_eq!(
        ids(&boot),
        vec![(0x701, vec![0]), (0x702, vec![0]), (0x703, vec![0])]
    );
}

#[test]
fn sdo_expedited_segmented_and_aborts() {
    let (mut r, _) = Rig::new("fw-sdo", &opts(&[1, 2, 3], "paper-experiment"));
    // Expedited upload of the device type (4 bytes → 0x43).
    assert_eq!(
        r.sdo_raw(2, [0x40, 0x00, 0x10, 0, 0, 0, 0, 0]),
        [0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00]
    );
    // 1 byte → 0x4F, 2 bytes → 0x4B (heartbeat 100 ms).
    assert_eq!(
        r.sdo_raw(2, [0x40, 0x17, 0x10, 0, 0, 0, 0, 0]),
        [0x4B, 0x17, 0x10, 0x00, 0x64, 0, 0, 0]
    );
    assert_eq!(
        r.sdo_raw(2, [0x40, 0x01, 0x10, 0, 0, 0, 0, 0]),
        [0x4F, 0x01, 0x10, 0x00, 0, 0, 0, 0]
    );
    // Expedited download without size indication (0x22) of a 2-byte object takes 2 bytes.
    assert_eq!(
        r.sdo_raw(2, [0x22, 0x17, 0x10, 0, 0xC8, 0x00, 0xAA, 0xBB]),
        [0x60, 0x17, 0x10, 0, 0, 0, 0, 0]
    );
    assert_eq!(r.sdo_read_u32(2, 0x1017, 0), 200);

    // Segmented upload of the device name (34 bytes: 4 full segments and one of 6).
    let name = b"Elmo Gold Twitter (uwml simulated)";
    assert_eq!(
        r.sdo_raw(1, [0x40, 0x08, 0x10, 0, 0, 0, 0, 0]),
        [0x41, 0x08, 0x10, 0x00, 34, 0, 0, 0]
    );
    let mut got = Vec::new();
    for seg in 0..5u8 {
        let t = seg & 1;
        let resp = r.sdo_raw(1, [0x60 | (t << 4), 0, 0, 0, 0, 0, 0, 0]);
        if seg < 4 {
            assert_eq!(resp[0], t << 4);
            got.extend_from_slice(&resp[1..8]);
        } else {
            assert_eq!(resp[0], 0x03, "last: toggle 0, n = 1 unused byte, c = 1");
            got.extend_from_slice(&resp[1..7]);
        }
    }
    assert_eq!(&got[..], &name[..]);

    // Segmented download of the drive label (9 bytes), then read back expedited? (> 4: segmented).
    assert_eq!(
        r.sdo_raw(3, [0x21, 0x01, 0x2F, 0x00, 9, 0, 0, 0]),
        [0x60, 0x01, 0x2F, 0x00, 0, 0, 0, 0]
    );
    assert_eq!(r.sdo_raw(3, *b"\x00left kn"), [0x20, 0, 0, 0, 0, 0, 0, 0]);
    assert_eq!(
        r.sdo_raw(3, [0x1B, b'e', b'e', 0, 0, 0, 0, 0]),
        [0x30, 0, 0, 0, 0, 0, 0, 0]
    );
    assert_eq!(
        r.sdo_raw(3, [0x40, 0x01, 0x2F, 0, 0, 0, 0, 0]),
        [0x41, 0x01, 0x2F, 0x00, 9, 0, 0, 0]
    );
    assert_eq!(r.sdo_raw(3, [0x60, 0, 0, 0, 0, 0, 0, 0]), *b"\x00left kn");
    assert_eq!(
        r.sdo_raw(3, [0x70, 0, 0, 0, 0, 0, 0, 0]),
        [0x1B, b'e', b'e', 0, 0, 0, 0, 0]
    );

    // Abort codes (CiA 301): [0x80, index, sub, code LE].
    // (Every response is also decoded by the master's SDO codec in `Rig::sdo_raw`.)
    let ab = |i: u16, s: u8, c: u32| {
        let i = i.to_le_bytes();
        let c = c.to_le_bytes();
        [0x80, i[0], i[1], s, c[0], c[1], c[2], c[3]]
    };
    assert_eq!(
        r.sdo_raw(1, [0x40, 0x00, 0x20, 0, 0, 0, 0, 0]),
        ab(0x2000, 0, 0x0602_0000),
        "no object"
    );
    assert_eq!(
        r.sdo_raw(1, [0x40, 0x18, 0x10, 7, 0, 0, 0, 0]),
        ab(0x1018, 7, 0x0609_0011),
        "no sub-index"
    );
    assert_eq!(
        r.sdo_write_raw(1, 0x6041, 0, &[0, 0]),
        ab(0x6041, 0, 0x0601_0002),
        "read-only"
    );
    assert_eq!(
        r.sdo_write_raw(1, 0x6040, 0, &[6, 0, 0, 0]),
        ab(0x6040, 0, 0x0607_0012),
        "length too high"
    );
    assert_eq!(
        r.sdo_write_raw(1, 0x6040, 0, &[6]),
        ab(0x6040, 0, 0x0607_0013),
        "length too low"
    );
    assert_eq!(
        r.sdo_write_raw(1, 0x6060, 0, &[8]),
        ab(0x6060, 0, 0x0609_0030),
        "CSP not supported"
    );
    assert_eq!(
        r.sdo_write_raw(1, 0x6007, 0, &[5, 0]),
        ab(0x6007, 0, 0x0609_0031),
        "above HighLimit"
    );
    assert_eq!(
        r.sdo_write_raw(1, 0x6007, 0, &[0xFF, 0xFF]),
        ab(0x6007, 0, 0x0609_0032),
        "below LowLimit"
    );
    assert_eq!(
        r.sdo_raw(1, [0xE0, 0x00, 0x10, 0, 0, 0, 0, 0]),
        ab(0x1000, 0, 0x0504_0001),
        "bad command"
    );
    assert_eq!(
        r.sdo_raw(1, [0x60, 0, 0, 0, 0, 0, 0, 0]),
        ab(0, 0, 0x0504_0001),
        "segment without transfer"
    );
    // Toggle error in a segmented upload.
    r.sdo_raw(1, [0x40, 0x08, 0x10, 0, 0, 0, 0, 0]);
    assert_eq!(
        r.sdo_raw(1, [0x70, 0, 0, 0, 0, 0, 0, 0]),
        ab(0x1008, 0, 0x0503_0000),
        "toggle"
    );
    // PDO mapping rules.
    assert_eq!(
        r.sdo_write_raw(1, 0x1A00, 0, &[1]),
        ab(0x1A00, 0, 0x0601_0000),
        "remap while valid"
    );
    r.sdo_write(1, 0x1801, 1, &0x8000_0281u32.to_le_bytes());
    r.sdo_write(1, 0x1A01, 0, &[0]);
    assert_eq!(
        r.sdo_write_raw(1, 0x1A01, 1, &0x1008_0020u32.to_le_bytes()),
        ab(0x1A01, 1, 0x0604_0041),
        "not mappable"
    );
    assert_eq!(
        r.sdo_write_raw(1, 0x1A01, 1, &0x6041_0020u32.to_le_bytes()),
        ab(0x1A01, 1, 0x0604_0043),
        "wrong length"
    );
    assert_eq!(
        r.sdo_write_raw(1, 0x1A01, 1, &0x7000_0010u32.to_le_bytes()),
        ab(0x1A01, 1, 0x0602_0000),
        "no object"
    );
    for s in 1..=3u8 {
        r.sdo_write(1, 0x1A01, s, &0x6064_0020u32.to_le_bytes());
    }
    assert_eq!(
        r.sdo_write_raw(1, 0x1A01, 0, &[3]),
        ab(0x1A01, 0, 0x0604_0042),
        "96 bits > 64"
    );
    // RPDO2 is invalid with no entries by default; a read-only object cannot be received.
    assert_eq!(
        r.sdo_write_raw(1, 0x1601, 1, &0x6041_0010u32.to_le_bytes()),
        ab(0x1601, 1, 0x0604_0041),
        "ro into RPDO"
    );
    r.sdo_write(1, 0x1601, 1, &0x6071_0010u32.to_le_bytes());
}

#[test]
fn sdo_server_timeout_aborts() {
    let (mut r, _) = Rig::new("fw-sdo-to", &opts(&[1], "paper-experiment"));
    r.lockstep = false;
    assert_eq!(r.sdo_raw(1, [0x21, 0x01, 0x2F, 0x00, 20, 0, 0, 0])[0], 0x60);
    assert!(r.poll(999_000).iter().all(|g| g.id != 0x581));
    let got = r.poll(1_000_000);
    let resp: Vec<_> = got.iter().filter(|g| g.id == 0x581).collect();
    assert_eq!(resp.len(), 1);
    assert_eq!(
        resp[0].payload(),
        &[0x80, 0x01, 0x2F, 0x00, 0x00, 0x00, 0x04, 0x05]
    );
}

#[test]
fn remap_procedure_then_sync_tpdo_bytes() {
    let (mut r, _) = Rig::new("fw-remap", &opts(&[1], "paper-experiment"));
    // docs/canopen.md: invalidate COB-ID, set type, count 0, entries, count, validate COB-ID.
    let steps: [(u16, u8, Vec<u8>); 6] = [
        (0x1800, 1, 0x8000_0181u32.to_le_bytes().to_vec()),
        (0x1800, 2, vec![1]),
        (0x1A00, 0, vec![0]),
        (0x1A00, 1, 0x6041_0010u32.to_le_bytes().to_vec()),
        (0x1A00, 2, 0x6064_0020u32.to_le_bytes().to_vec()),
        (0x1A00, 0, vec![2]),
    ];
    for (i, s, d) in &steps {
        r.sdo_write(1, *i, *s, d);
    }
    let got = r.exchange(&[f(0x601, &[0x23, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x00])]);
    assert_eq!(
        ids(&got),
        vec![(0x581, vec![0x60, 0x00, 0x18, 0x01, 0, 0, 0, 0])]
    );
    assert_eq!(r.sdo_read_u32(1, 0x1A00, 2), 0x6064_0020);
    // Pre-operational: no PDO at SYNC.
    assert!(r.sync().is_empty());
    // Operational: the event TPDO2 (statusword) goes out at once, then TPDO1 at every SYNC.
    let got = r.exchange(&[f(0x000, &[0x01, 0x01])]);
    assert_eq!(
        ids(&got),
        vec![(0x281, vec![0x40, 0x02])],
        "switch on disabled + remote"
    );
    let q0 = r.sim.physics.x.q[0];
    let counts = r.sim.drives[0].position_counts(q0).to_le_bytes();
    let got = r.sync();
    assert_eq!(
        ids(&got),
        vec![(
            0x181,
            vec![0x40, 0x02, counts[0], counts[1], counts[2], counts[3]]
        )]
    );
    // NMT stop: silence; reset node: boot-up and the EDS mapping back.
    assert!(r.exchange(&[f(0x000, &[0x02, 0x00])]).is_empty());
    assert!(r.sync().is_empty());
    assert_eq!(
        ids(&r.exchange(&[f(0x000, &[0x81, 0x01])])),
        vec![(0x701, vec![0x00])]
    );
    assert_eq!(r.sdo_read_u32(1, 0x1A00, 1), 0x6064_0020);
}

#[test]
fn cia402_enable_in_cst_through_rpdo_at_sync() {
    let (mut r, _) = Rig::new("fw-402", &opts(&[1], "paper-experiment"));
    r.sdo_write(1, 0x6060, 0, &[10]);
    assert_eq!(
        r.sdo_raw(1, [0x40, 0x61, 0x60, 0, 0, 0, 0, 0]),
        [0x4F, 0x61, 0x60, 0x00, 10, 0, 0, 0]
    );
    assert_eq!(
        r.sdo_raw(1, [0x40, 0x02, 0x65, 0, 0, 0, 0, 0]),
        [0x43, 0x02, 0x65, 0x00, 0x00, 0x02, 0, 0]
    );
    r.exchange(&[f(0x000, &[0x01, 0x00])]);
    // TPDO2 went out at t = 0 on entering operational; SYNC 0 (t = 0) keeps its 1 ms inhibit.
    r.sync();
    let x = r.sim.physics.x;
    let pos = r.sim.drives[0].position_counts(x.q[0]).to_le_bytes();
    assert_eq!(x.dq, [0.0; 3], "braked joints are held still");
    // Each RPDO1 (controlword, target torque 0) acts at the next SYNC; TPDO1 then TPDO2.
    for (cw, sw) in [(0x06u16, 0x0231u16), (0x07, 0x0233), (0x0F, 0x1237)] {
        let c = cw.to_le_bytes();
        assert!(
            r.exchange(&[f(0x201, &[c[0], c[1], 0, 0])]).is_empty(),
            "latched, not applied"
        );
        let got = r.sync();
        // Velocity: the sampled (noisy, quantised) measurement of this SYNC.
        let vel = (r.sim.drives[0].od().int(0x606C, 0) as i32).to_le_bytes();
        let tpdo1 = (
            0x181,
            vec![
                pos[0], pos[1], pos[2], pos[3], vel[0], vel[1], vel[2], vel[3],
            ],
        );
        let s = sw.to_le_bytes();
        assert_eq!(
            ids(&got),
            vec![tpdo1, (0x281, vec![s[0], s[1]])],
            "cw 0x{cw:02X}"
        );
    }
    assert_eq!(r.sim.drives[0].state(), State402::OperationEnabled);
    assert!(
        !r.sim.drives[0].brake_locked(),
        "release delay 0: free at once"
    );
    // A newer RPDO replaces the latched one; it acts only at the SYNC.
    r.exchange(&[
        f(0x201, &[0x0F, 0, 100, 0]),
        f(0x201, &[0x0F, 0, 0x2C, 0x01]),
    ]);
    assert_eq!(r.sim.drives[0].torque_permille(), 0.0);
    r.sync();
    assert_eq!(r.sim.drives[0].torque_permille(), 300.0);
    let per = r.sim.drives[0].nm_per_permille();
    assert!(
        (per - 160.0 * 0.8 * 0.1 * 15.0 / 1000.0).abs() < 1e-15,
        "{per}"
    );
    // Limits: 0x6072 = 500 clips 1000 and sets statusword bit 11 (internal limit active).
    r.sdo_write(1, 0x6072, 0, &500u16.to_le_bytes());
    r.exchange(&[f(0x201, &[0x0F, 0, 0xE8, 0x03])]);
    let got = r.sync();
    assert_eq!(r.sim.drives[0].torque_permille(), 500.0);
    assert_eq!(got.last().unwrap().payload(), &0x1A37u16.to_le_bytes());
    // Mode change while enabled is refused (device state).
    assert_eq!(
        r.sdo_write_raw(1, 0x6060, 0, &[0]),
        [0x80, 0x60, 0x60, 0x00, 0x22, 0x00, 0x00, 0x08]
    );
}

#[test]
fn event_tpdo_inhibit_time_and_emcy_fault_reset() {
    let (mut r, _) = Rig::new("fw-emcy", &opts(&[1], "paper-experiment"));
    r.sdo_write(1, 0x6060, 0, &[10]);
    r.exchange(&[f(0x000, &[0x01, 0x01])]);
    r.sync();
    r.sync();
    // Two statusword changes at one instant: the second waits for the 1 ms inhibit time.
    let got = r.exchange(&[f(0x601, &[0x2B, 0x40, 0x60, 0x00, 0x06, 0x00, 0, 0])]);
    assert_eq!(
        ids(&got),
        vec![
            (0x581, vec![0x60, 0x40, 0x60, 0, 0, 0, 0, 0]),
            (0x281, vec![0x31, 0x02])
        ]
    );
    let got = r.exchange(&[f(0x601, &[0x2B, 0x40, 0x60, 0x00, 0x07, 0x00, 0, 0])]);
    assert_eq!(
        ids(&got),
        vec![(0x581, vec![0x60, 0x40, 0x60, 0, 0, 0, 0, 0])],
        "inhibited"
    );
    let got = r.sync();
    assert_eq!(
        got.last().map(|g| (g.id, g.payload().to_vec())),
        Some((0x281, vec![0x33, 0x02]))
    );
    r.sdo_write(1, 0x6040, 0, &0x0Fu16.to_le_bytes());
    r.sync();
    // Injected over-current: EMCY [code, register (generic|current), 0, Elmo code, 0, 0, 0].
    let now = r.sim.lockstep_now_us;
    r.sim.drives[0].inject_fault(now, 0x2310, 0x56);
    let got = r.poll(now);
    assert_eq!(
        ids(&got)[0],
        (0x081, vec![0x10, 0x23, 0x03, 0x00, 0x56, 0x00, 0x00, 0x00])
    );
    assert_eq!(r.sim.drives[0].state(), State402::FaultReactionActive);
    // The reaction ramps the torque while the brake engages (20 ms), then Fault.
    for _ in 0..19 {
        r.sync();
    }
    assert_eq!(r.sim.drives[0].state(), State402::FaultReactionActive);
    let got = r.sync();
    assert_eq!(r.sim.drives[0].state(), State402::Fault);
    assert!(r.sim.drives[0].brake_locked());
    assert_eq!(got.last().unwrap().payload(), &[0x08, 0x02]);
    assert_eq!(r.sdo_read_u32(1, 0x603F, 0), 0x2310);
    assert_eq!(r.sdo_read_u32(1, 0x1003, 1), 0x2310);
    r.sync();
    // Fault reset: rising edge of bit 7 → switch on disabled and the EMCY reset frame.
    r.sdo_write(1, 0x6040, 0, &0x00u16.to_le_bytes());
    let got = r.exchange(&[f(0x601, &[0x2B, 0x40, 0x60, 0x00, 0x80, 0x00, 0, 0])]);
    assert_eq!(
        ids(&got),
        vec![
            (0x581, vec![0x60, 0x40, 0x60, 0, 0, 0, 0, 0]),
            (0x081, vec![0; 8]),
            (0x281, vec![0x40, 0x02])
        ]
    );
    assert_eq!(r.sim.drives[0].state(), State402::SwitchOnDisabled);
}

#[test]
fn heartbeat_producer_and_consumer_in_lockstep_time() {
    let (mut r, _) = Rig::new("fw-hb", &opts(&[1], "paper-experiment"));
    r.sdo_write(1, 0x1016, 1, &((0x7Fu32 << 16) | 50).to_le_bytes());
    r.exchange(&[f(0x000, &[0x01, 0x01])]);
    let mut hb = Vec::new();
    for k in 0..250u64 {
        if k < 100 && k % 10 == 0 {
            r.exchange(&[f(0x77F, &[0x05])]);
        }
        for g in r.sync() {
            if g.id == 0x701 || g.id == 0x081 {
                hb.push((k, g.id, g.payload().to_vec()));
            }
        }
    }
    // Producer: every 100 ms of SYNC time. Consumer: the master's last heartbeat,
    // sent before SYNC 90 and so stamped with SYNC 89's time (89 ms), timeout 50 ms → EMCY 0x8130
    // (register generic|communication) at the first instant more than 50 ms later: 140 ms.
    assert_eq!(
        hb,
        vec![
            (100, 0x701, vec![0x05]),
            (140, 0x081, vec![0x30, 0x81, 0x11, 0, 0, 0, 0, 0]),
            (200, 0x701, vec![0x05]),
        ]
    );
}
