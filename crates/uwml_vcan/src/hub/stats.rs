//! What a hub run reports: [`HubStats`] (printed, and as one JSON line) and the candump log format.

use std::io::Write;

use uwml_can::Frame;

use crate::load::LoadReport;

/// Totals of a hub run, printed at the end.
#[derive(Clone, Debug, Default)]
pub struct HubStats {
    /// Clients accepted.
    pub clients_total: u64,
    /// Clients refused (over `max_clients`).
    pub clients_refused: u64,
    /// Clients dropped because they stopped reading (backlog over [`crate::hub::MAX_CLIENT_BACKLOG`]).
    pub clients_dropped_slow: u64,
    /// Frames received from clients.
    pub frames_in: u64,
    /// Frame copies delivered (queued) to clients.
    pub frames_out: u64,
    /// Messages that did not parse.
    pub parse_errors: u64,
    /// Write calls.
    pub writes: u64,
    /// Per channel: name and load figures.
    pub channels: Vec<(String, LoadReport)>,
    /// Run time [s].
    pub run_s: f64,
    /// Frames of memory held by the channels' bus-load windows at the end (capacity): a closed
    /// channel's window is released once it has passed, so this stays bounded run after run.
    pub window_frames_held: usize,
}

impl HubStats {
    /// One-line JSON of the stats (the last line the hub prints).
    pub fn to_json(&self) -> String {
        let ch: Vec<String> = self
            .channels
            .iter()
            .map(|(n, r)| {
                format!(
                    "{{\"name\":\"{}\",\"frames\":{},\"cycles\":{},\"cyclic_worst\":{:.6},\"window_worst\":{:.6},\"mean\":{:.6},\"overloaded_cycles\":{}}}",
                    n.replace('\\', "\\\\").replace('"', "\\\""),
                    r.frames,
                    r.cycles,
                    r.cyclic_worst,
                    r.window_worst,
                    r.mean,
                    r.overloaded_cycles
                )
            })
            .collect();
        format!(
            "{{\"clients_total\":{},\"clients_refused\":{},\"clients_dropped_slow\":{},\"frames_in\":{},\"frames_out\":{},\"parse_errors\":{},\"writes\":{},\"run_s\":{:.3},\"channels\":[{}]}}",
            self.clients_total,
            self.clients_refused,
            self.clients_dropped_slow,
            self.frames_in,
            self.frames_out,
            self.parse_errors,
            self.writes,
            self.run_s,
            ch.join(",")
        )
    }
}

/// Append a candump log line: `(1700000000.123456) vcan0 123#DEADBEEF` (3-digit standard id,
/// 8-digit extended, `#R` for a remote frame), as `candump -l` writes and python-can's
/// `CanutilsLogReader` reads.
pub fn format_candump(out: &mut Vec<u8>, channel: &str, frame: &Frame, wall_us: u64) {
    let _ = write!(
        out,
        "({}.{:06}) {} ",
        wall_us / 1_000_000,
        wall_us % 1_000_000,
        channel
    );
    if frame.extended {
        let _ = write!(out, "{:08X}#", frame.id & 0x1FFF_FFFF);
    } else {
        let _ = write!(out, "{:03X}#", frame.id & 0x7FF);
    }
    if frame.rtr {
        out.push(b'R');
    } else {
        for b in frame.payload() {
            let _ = write!(out, "{b:02X}");
        }
    }
    out.push(b'\n');
}

pub(super) fn print_stats(s: &HubStats) {
    println!(
        "uwml vcan: stopped after {:.1} s: {} clients ({} refused, {} dropped as slow), {} frames in, {} delivered, {} parse errors, {} writes",
        s.run_s, s.clients_total, s.clients_refused, s.clients_dropped_slow, s.frames_in, s.frames_out, s.parse_errors, s.writes
    );
    for (name, r) in &s.channels {
        println!(
            "uwml vcan: {name}: {} frames, bus load (worst-case stuffing): cyclic_worst {:.1} %, window_worst {:.1} %, mean {:.1} %, {} overloaded cycles of {}",
            r.frames,
            r.cyclic_worst * 100.0,
            r.window_worst * 100.0,
            r.mean * 100.0,
            r.overloaded_cycles,
            r.cycles
        );
        if r.cyclic_worst > 1.0 || r.mean > 1.0 {
            // The hub relays as fast as its clients send; a real 1 Mbit/s bus cannot carry
            // more than 100 %. Over it, the clients were not paced by a bus (a lock-step run,
            // whose SYNCs follow each other as fast as the runtime computes): the figures are
            // then frames per wall-clock time, not a load any bus would see.
            println!(
                "uwml vcan: {name}: above 100 %: the clients sent faster than a real bus carries frames \
                 (lock-step or unpaced clients), so these figures are not a physical bus load; \
                 the runtime's report gives the load per SYNC cycle"
            );
        }
    }
    println!("uwml vcan stats: {}", s.to_json());
}
