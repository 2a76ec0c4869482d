//! `canopen_probe`: the Rust master against one real CANopen node over a bus URI — test support
//! for tests/test_canopen_master.py (python `canopen` LocalNode over the `uwml vcan` hub).
//!
//! `canopen_probe --bus socketcand://127.0.0.1:PORT/vcan0 --node N [--timeout-ms MS]`
//!
//! Runs the master's boot (NMT reset → boot-up → SDO configuration → remap of every PDO with
//! read-back → mode CST with read-back → NMT start, no 402 enable), then: reads 0x1008
//! (segmented upload), writes and reads 0x2000 (segmented download), writes and reads 0x6072
//! (expedited), goes pre-operational, remaps TPDO3 to torque actual + mode display and reads the
//! mapping back, restarts, reads a missing object (expecting abort 0x06020000) and a slow one
//! (expecting its own timeout abort 0x05040000 on the bus). Prints one
//! JSON object per line (`{"event": …}`) and a final `{"summary": …}`; exit 0 when every check
//! holds.

use std::time::{Duration, Instant};
use uwml_can::{CanBus, Frame};
use uwml_canopen::cob::NodeId;
use uwml_canopen::drive::{DriveConfig, MasterConfig, Scaling};
use uwml_canopen::master::{Actions, BootOptions, BootPhase, Event, Master};
use uwml_canopen::nmt::{NmtCommand, NmtState};
use uwml_canopen::pdo::{MapEntry, PdoComm, PdoDir, PdoMapping, RemapSequence};
use uwml_canopen::sdo_client::SdoError;

struct Probe {
    bus: Box<dyn CanBus + Send>,
    master: Master,
    out: Actions,
    t0: Instant,
    failures: Vec<String>,
}

impl Probe {
    fn now_us(&self) -> u64 {
        self.t0.elapsed().as_micros() as u64
    }

    /// Send what the master produced, print its events, return them.
    fn flush(&mut self) -> Vec<Event> {
        if !self.out.frames.is_empty() {
            if let Err(e) = self.bus.send_batch(self.out.frames.as_slice()) {
                self.failures.push(format!("send: {e}"));
            }
        }
        let ev: Vec<Event> = self.out.events.as_slice().to_vec();
        self.out.clear();
        for e in &ev {
            println!("{{\"event\": \"{}\"}}", format!("{e:?}").replace('"', "'"));
        }
        ev
    }

    /// Run the master until `pred` accepts an event or `timeout` passes.
    fn run_until(
        &mut self,
        timeout: Duration,
        mut pred: impl FnMut(&Event, &Master) -> bool,
    ) -> Option<Event> {
        let end = Instant::now() + timeout;
        loop {
            for e in self.flush() {
                if pred(&e, &self.master) {
                    return Some(e);
                }
            }
            if Instant::now() >= end {
                return None;
            }
            let mut rx: Vec<Frame> = Vec::new();
            let deadline = (Instant::now() + Duration::from_millis(1)).min(end);
            match self.bus.recv_deadline(deadline) {
                Ok(Some(f)) => rx.push(f),
                Ok(None) => {}
                Err(e) => {
                    self.failures.push(format!("recv: {e}"));
                    return None;
                }
            }
            while rx.len() < 64 {
                match self.bus.try_recv() {
                    Ok(Some(f)) => rx.push(f),
                    _ => break,
                }
            }
            let now = self.now_us();
            self.master.poll(now, &rx, &mut self.out);
        }
    }

    fn read(&mut self, index: u16, sub: u8) -> Result<Vec<u8>, String> {
        self.read_with_timeout(index, sub, 500_000)
    }

    fn read_with_timeout(
        &mut self,
        index: u16,
        sub: u8,
        timeout_us: u64,
    ) -> Result<Vec<u8>, String> {
        let now = self.now_us();
        self.master
            .sdo_read(0, index, sub, timeout_us, now, &mut self.out)
            .map_err(|e| e.to_string())?;
        let e = self.run_until(Duration::from_secs(2), |e, _| {
            matches!(e, Event::SdoRead { index: i, sub: s, .. } | Event::SdoWritten { index: i, sub: s, .. } if *i == index && *s == sub)
                || matches!(e, Event::SdoFailed(SdoError { index: i, sub: s, .. }) if *i == index && *s == sub)
        });
        match e {
            Some(Event::SdoRead { .. }) => Ok(self.master.sdo_data(0).to_vec()),
            Some(Event::SdoFailed(err)) => Err(format!("0x{:08X} {err}", err.code.code())),
            _ => Err("no answer".into()),
        }
    }

    fn write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), String> {
        let now = self.now_us();
        self.master
            .sdo_write(0, index, sub, data, 500_000, now, &mut self.out)
            .map_err(|e| e.to_string())?;
        let e = self.run_until(Duration::from_secs(2), |e, _| {
            matches!(e, Event::SdoWritten { index: i, sub: s, .. } if *i == index && *s == sub)
                || matches!(e, Event::SdoFailed(SdoError { index: i, sub: s, .. }) if *i == index && *s == sub)
        });
        match e {
            Some(Event::SdoWritten { .. }) => Ok(()),
            Some(Event::SdoFailed(err)) => Err(format!("0x{:08X} {err}", err.code.code())),
            _ => Err("no answer".into()),
        }
    }

    fn check(&mut self, what: &str, ok: bool, detail: String) {
        println!(
            "{{\"check\": \"{what}\", \"ok\": {ok}, \"detail\": \"{}\"}}",
            detail.replace('"', "'")
        );
        if !ok {
            self.failures.push(format!("{what}: {detail}"));
        }
    }

    fn wait_nmt(&mut self, state: NmtState) -> bool {
        if self.master.nmt_state(0) == Some(state) {
            return true;
        }
        self.run_until(
            Duration::from_secs(2),
            |e, _| matches!(e, Event::NmtState { state: s, .. } if *s == state),
        )
        .is_some()
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let get = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let (Some(uri), Some(node)) = (get("--bus"), get("--node")) else {
        eprintln!("usage: canopen_probe --bus URI --node N [--timeout-ms MS]");
        std::process::exit(2);
    };
    let node = match node.parse::<u8>().ok().and_then(|n| NodeId::new(n).ok()) {
        Some(n) => n,
        None => {
            eprintln!("--node {node}: allowed 1–127");
            std::process::exit(2);
        }
    };
    let timeout_ms: u64 = get("--timeout-ms")
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000);
    let bus = match uwml_can::open(&uri) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("{uri}: {e}");
            std::process::exit(1);
        }
    };
    let mut cfg =
        MasterConfig::new(&[DriveConfig::new(node, Scaling::leg_joint(0.1, 4096.0, 0.9))]);
    // Python threads and a shared 2-core machine: generous, explicit timeouts.
    cfg.sdo_timeout_us = 500_000;
    cfg.boot_timeout_us = timeout_ms * 1000;
    let mut p = Probe {
        bus,
        master: Master::new(cfg),
        out: Actions::new(),
        t0: Instant::now(),
        failures: Vec::new(),
    };

    // 1. Boot.
    let now = p.now_us();
    // With the bus clock: a boot-up the node sent before our reset (still queued) is not taken
    // as the reset's answer.
    let bus_now = p.bus.now_us();
    p.master.start_boot_stamped(
        BootOptions {
            reset: true,
            enable: false,
            fault_reset: false,
        },
        now,
        bus_now,
        &mut p.out,
    );
    let mut boot_up = false;
    let done = p.run_until(Duration::from_millis(timeout_ms + 1000), |e, _| {
        if matches!(e, Event::BootUp { .. }) {
            boot_up = true;
        }
        matches!(e, Event::BootDone | Event::BootFailed(_))
    });
    p.check("boot_up_detected", boot_up, String::new());
    let ok = matches!(done, Some(Event::BootDone)) && p.master.boot_phase() == BootPhase::Done;
    p.check("boot_done", ok, format!("{done:?}"));
    if !ok {
        finish(p);
    }
    p.check(
        "operational",
        p.master.nmt_state(0) == Some(NmtState::Operational),
        format!("{:?}", p.master.nmt_state(0)),
    );

    // 2. Segmented upload.
    let r = p.read(0x1008, 0);
    p.check(
        "read_0x1008_segmented",
        r.as_ref().is_ok_and(|v| v.len() > 4),
        format!(
            "{:?}",
            r.as_ref().map(|v| String::from_utf8_lossy(v).to_string())
        ),
    );
    // 3. Segmented download and read-back.
    let text = b"uwml segmented download test";
    let w = p.write(0x2000, 0, text);
    let r = p.read(0x2000, 0);
    p.check(
        "write_read_0x2000_segmented",
        w.is_ok() && r.as_deref() == Ok(&text[..]),
        format!("{w:?} {r:?}"),
    );
    // 4. Expedited write and read-back.
    let w = p.write(0x6072, 0, &1234u16.to_le_bytes());
    let r = p.read(0x6072, 0);
    p.check(
        "write_read_0x6072_expedited",
        w.is_ok() && r.as_deref() == Ok(&1234u16.to_le_bytes()[..]),
        format!("{w:?} {r:?}"),
    );

    // 5. Remap TPDO3 in pre-operational and read the mapping back.
    p.master
        .nmt(NmtCommand::EnterPreOperational, Some(0), &mut p.out);
    let pre = p.wait_nmt(NmtState::PreOperational);
    p.check("pre_operational", pre, String::new());
    let mapping =
        PdoMapping::new(&[MapEntry::new(0x6077, 0, 16), MapEntry::new(0x6061, 0, 8)]).unwrap();
    let comm = PdoComm {
        cob_id: 0x380 + u32::from(node.get()),
        transmission_type: 1,
        inhibit_100us: None,
        event_timer_ms: None,
    };
    let seq = RemapSequence::new(PdoDir::Tpdo, 3, Some(&comm), &mapping).unwrap();
    let mut remap_ok = true;
    for w in seq.writes() {
        let (b, n) = w.bytes();
        if let Err(e) = p.write(w.index, w.sub, &b[..n]) {
            remap_ok = false;
            p.check(
                "remap_write",
                false,
                format!("0x{:04X}:{:02X} {e}", w.index, w.sub),
            );
        }
    }
    let mut read_back = Vec::new();
    for (index, sub) in [
        (0x1A02u16, 0u8),
        (0x1A02, 1),
        (0x1A02, 2),
        (0x1802, 1),
        (0x1802, 2),
    ] {
        match p.read(index, sub) {
            Ok(v) => {
                let mut b = [0u8; 4];
                b[..v.len().min(4)].copy_from_slice(&v[..v.len().min(4)]);
                read_back.push(u32::from_le_bytes(b));
            }
            Err(e) => {
                remap_ok = false;
                p.check("remap_read", false, format!("0x{index:04X}:{sub:02X} {e}"));
            }
        }
    }
    let want = vec![
        2,
        0x6077_0010,
        0x6061_0008,
        0x380 + u32::from(node.get()),
        1,
    ];
    p.check(
        "tpdo3_remapped_and_read_back",
        remap_ok && read_back == want,
        format!("read {:X?} want {:X?}", read_back, want),
    );
    p.master.nmt(NmtCommand::Start, Some(0), &mut p.out);
    let op = p.wait_nmt(NmtState::Operational);
    p.check("operational_again", op, String::new());

    // 6. A missing object: the server's abort, typed.
    let r = p.read(0x5FFF, 0);
    p.check(
        "abort_no_object",
        r.as_ref().is_err_and(|e| e.starts_with("0x06020000")),
        format!("{r:?}"),
    );
    // 7. A server too slow for the object's timeout (the test's LocalNode sleeps on 0x2001):
    // the master aborts with 0x05040000 on the bus and reports the typed timeout.
    let r = p.read_with_timeout(0x2001, 0, 200_000);
    p.check(
        "timeout_abort",
        r.as_ref().is_err_and(|e| e.starts_with("0x05040000")),
        format!("{r:?}"),
    );
    // The late answer is ignored and the next transfer works.
    std::thread::sleep(Duration::from_millis(800));
    let _ = p.run_until(Duration::from_millis(100), |_, _| false);
    let r = p.read(0x6072, 0);
    p.check(
        "after_timeout",
        r.as_deref() == Ok(&1234u16.to_le_bytes()[..]),
        format!("{r:?}"),
    );
    finish(p);
}

fn finish(p: Probe) -> ! {
    let ok = p.failures.is_empty();
    println!(
        "{{\"summary\": {{\"ok\": {ok}, \"failures\": [{}]}}}}",
        p.failures
            .iter()
            .map(|f| format!("\"{}\"", f.replace('"', "'")))
            .collect::<Vec<_>>()
            .join(", ")
    );
    std::process::exit(if ok { 0 } else { 1 });
}
