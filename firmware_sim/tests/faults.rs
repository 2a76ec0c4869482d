//! Fault injection of the plant, each kind at its cycle, in lock-step over `mem://`.

mod common;
use common::{f, opts, Rig};
use uwml_firmware_sim::cia402::State402;
use uwml_firmware_sim::faults::{parse_arg, parse_toml};

fn rig_with(name: &str, faults: &str) -> Rig {
    let mut o = opts(&[1, 2, 3], "paper-experiment");
    o.faults = parse_toml(faults, "test.toml").unwrap();
    let (mut r, _) = Rig::new(name, &o);
    // This master sends no setpoints: switch the missed-setpoint check (0x2F75) off.
    for n in 1..=3u8 {
        r.sdo_write(n, 0x2F75, 0, &0u16.to_le_bytes());
    }
    r.enable_all_via_sdo();
    r
}

fn tpdo1_nodes(got: &[uwml_can::Frame]) -> Vec<u32> {
    got.iter()
        .filter(|g| (0x181..=0x183).contains(&g.id))
        .map(|g| g.id - 0x180)
        .collect()
}

#[test]
fn drive_fault_with_emcy_at_its_cycle() {
    let mut r = rig_with("fw-f-drive", "[[fault]]\nkind = \"drive_fault\"\nnode = 2\ncycle = 100\ncode = 0x4310\nelmo_code = 0x21\n");
    for k in 0..100 {
        let got = r.sync();
        assert!(
            got.iter().all(|g| g.id & 0x780 != 0x080 || g.id == 0x080),
            "no EMCY before: cycle {k}"
        );
    }
    let got = r.sync();
    let e: Vec<_> = got.iter().filter(|g| g.id == 0x082).collect();
    assert_eq!(e.len(), 1, "{got:?}");
    assert_eq!(
        e[0].payload(),
        &[0x10, 0x43, 0x09, 0x00, 0x21, 0, 0, 0],
        "over-temperature: generic|temperature"
    );
    assert_eq!(r.sim.drives[1].state(), State402::FaultReactionActive);
    for _ in 0..25 {
        r.sync();
    }
    assert_eq!(r.sim.drives[1].state(), State402::Fault);
    assert!(r.sim.drives[1].brake_locked());
    assert_eq!(
        r.sim.drives[0].state(),
        State402::OperationEnabled,
        "the other drives go on"
    );
}

#[test]
fn dropped_and_delayed_tpdos() {
    let mut r = rig_with(
        "fw-f-tpdo",
        "[[fault]]\nkind = \"drop_tpdo\"\nnode = 1\ncycle = 50\nduration = 3\n\n\
         [[fault]]\nkind = \"delay_tpdo\"\nnode = 3\ncycle = 10\nduration = 2\ndelay_us = 1500\n",
    );
    let mut seen = Vec::new();
    for _ in 0..60 {
        seen.push(tpdo1_nodes(&r.sync()));
    }
    assert_eq!(seen[9], vec![1, 2, 3]);
    assert_eq!(
        seen[10],
        vec![1, 2],
        "node 3's TPDO of SYNC 10 is held 1.5 ms"
    );
    assert_eq!(seen[11], vec![1, 2]);
    assert_eq!(
        seen[12],
        vec![1, 2, 3, 3],
        "SYNC 10's (late) then SYNC 12's"
    );
    assert_eq!(
        seen[13],
        vec![1, 2, 3, 3],
        "SYNC 11's (late) then SYNC 13's"
    );
    assert_eq!(seen[14], vec![1, 2, 3]);
    for k in 50..53 {
        assert_eq!(seen[k], vec![2, 3], "cycle {k}: node 1 dropped");
    }
    assert_eq!(seen[53], vec![1, 2, 3]);
}

#[test]
fn stopped_heartbeat_and_bus_off() {
    let mut r = rig_with(
        "fw-f-hb",
        "[[fault]]\nkind = \"stop_heartbeat\"\nnode = 2\ncycle = 150\n\n\
         [[fault]]\nkind = \"bus_off\"\nnode = 3\ncycle = 20\nduration = 10\n",
    );
    let mut hb = Vec::new();
    let mut from3 = Vec::new();
    for k in 0..320u64 {
        for g in r.sync() {
            if (0x701..=0x703).contains(&g.id) {
                hb.push((k, g.id));
            }
            if g.id & 0x7F == 3 && g.id != 0x080 {
                from3.push((k, g.id, g.payload().to_vec()));
            }
        }
    }
    assert_eq!(
        hb.iter()
            .filter(|(_, id)| *id == 0x702)
            .map(|(k, _)| *k)
            .collect::<Vec<_>>(),
        vec![100]
    );
    assert_eq!(hb.iter().filter(|(_, id)| *id == 0x701).count(), 3);
    // Bus-off: nothing from node 3 in cycles 20–29; the 0x6007 reaction (quick stop) was taken
    // meanwhile, and EMCY 0x8140 reports the recovery at cycle 30.
    assert!(
        from3.iter().all(|(k, _, _)| !(20..30).contains(k)),
        "{:?}",
        &from3[..5]
    );
    let e: Vec<_> = from3.iter().filter(|(_, id, _)| *id == 0x083).collect();
    assert_eq!(e[0].0, 30);
    assert_eq!(&e[0].2[..3], &[0x40, 0x81, 0x11]);
    assert_eq!(r.sim.drives[2].state(), State402::QuickStopActive);
}

#[test]
fn disconnect_silences_the_plant_and_the_drives_hold_the_leg() {
    let mut r = rig_with(
        "fw-f-disc",
        "[[fault]]\nkind = \"disconnect\"\ncycle = 30\n",
    );
    for _ in 0..30 {
        assert_eq!(tpdo1_nodes(&r.sync()).len(), 3);
    }
    assert!(r.sync().is_empty());
    assert!(r.sim.disconnected);
    // The hold on the drives' own (virtual) clock: SYNC timeout → quick stop → brake.
    let q = r.sim.physics.x.q;
    let t0 = r.sim.lockstep_now_us;
    for i in 1..=2000 {
        r.poll(t0 + i * 1000);
    }
    assert!(r
        .sim
        .drives
        .iter()
        .all(|d| d.state() == State402::QuickStopActive && d.brake_locked()));
    let moved = (0..3)
        .map(|j| (r.sim.physics.x.q[j] - q[j]).abs())
        .fold(0.0, f64::max);
    assert!(moved < 0.01, "{moved}");
    let _ = f(0x80, &[]);
}

#[test]
fn command_line_fault_form() {
    let a = parse_arg("kind=drive_fault,node=1,cycle=5,code=0x2310").unwrap();
    let mut o = opts(&[1], "paper-experiment");
    o.faults = vec![a];
    let (mut r, _) = Rig::new("fw-f-cli", &o);
    r.exchange(&[f(0x000, &[0x01, 0x00])]);
    let mut at = None;
    for k in 0..10 {
        if r.sync()
            .iter()
            .any(|g| g.id == 0x081 && g.payload()[..2] == [0x10, 0x23])
        {
            at = at.or(Some(k));
        }
    }
    assert_eq!(at, Some(5));
}
