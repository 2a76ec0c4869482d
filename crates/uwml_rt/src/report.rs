//! The run report: printed at exit and written to `--report` as the JSON of docs/api.md.

use std::fmt::Write as _;

use crate::stats::{BusLoadReport, Percentiles};
use crate::supervisor::{FaultKind, FaultRecord};

/// One fault as reported.
#[derive(Clone, Debug, PartialEq)]
pub struct FaultEntry {
    /// The record of the supervisor.
    pub record: FaultRecord,
    /// Injection cycle, when the runtime knows it (its own hooks, or `--expect-fault`).
    pub injected_cycle: Option<u64>,
    /// What was done: `"quick_stop"` or `"none_reachable"` (disconnect).
    pub reaction: &'static str,
    /// The bound of docs/canopen.md for this kind [cycles].
    pub bound_cycles: u32,
}

impl FaultEntry {
    /// Cycles from injection to the safe state (or to the reaction where the drives cannot be
    /// observed any more), when the injection cycle is known.
    pub fn latency_cycles(&self) -> Option<u64> {
        let end = self.record.safe_cycle.unwrap_or(self.record.detected_cycle);
        self.injected_cycle.map(|i| end.saturating_sub(i))
    }
}

/// Everything the report holds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// Gait cycles run under control (the tracking window).
    pub cycles: u64,
    /// All cycles of the cyclic phase (approach, settle, gait, stop).
    pub total_cycles: u64,
    /// Missed cycles (whole run).
    pub missed_cycles: u64,
    /// Longest run of consecutive missed cycles.
    pub max_consecutive_missed: u32,
    /// N.
    pub missed_cycle_tolerance: u32,
    /// Foot error from the measured joint positions [mm]: max, mean, std per axis.
    pub foot_error_mm: [[f64; 3]; 3],
    /// Whether the foot error is from the true plant state (`--truth` merged) or measured.
    pub foot_error_source: &'static str,
    /// Max joint error over the gait [rad].
    pub joint_error_rad_max: [f64; 3],
    /// SYNC → last TPDO1 [µs].
    pub sync_to_tpdo_us: Percentiles,
    /// |SYNC interval − period| [µs].
    pub period_error_us: Percentiles,
    /// Compute time TPDO → RPDO written [µs].
    pub compute_us: Percentiles,
    /// Bus load [%].
    pub bus_load_pct: BusLoadReport,
    /// Faults.
    pub faults: Vec<FaultEntry>,
    /// Lock-step or real time.
    pub lockstep: bool,
    /// Host conditions: scheduling, memory lock, kernel.
    pub host: String,
    /// Controller name.
    pub controller: String,
    /// Bus URI.
    pub bus: String,
    /// Times the loop woke more than half a period late and re-anchored its schedule.
    pub schedule_slips: u64,
    /// SYNCs of the boot: report cycles are the drives' count = cyclic-phase cycle + this.
    pub sync_offset: u64,
    /// Telemetry records that could not be written (0 in a healthy run).
    pub telemetry_dropped: u64,
    /// How the run ended: "completed", "stopped" (signal), "fault", "boot_failed".
    pub outcome: &'static str,
    /// Why the boot failed (node, phase, object index:sub, abort or timeout); in the JSON only
    /// when the boot failed.
    pub boot_failure: Option<String>,
    /// What produced the report, from what and when (the header of docs/api.md's report).
    pub provenance: Provenance,
}

/// Version of the report's layout (docs/api.md); raised when a field changes meaning or goes.
pub const REPORT_SCHEMA_VERSION: u32 = 2;

/// The report's header: what produced it, from which configuration, when.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Provenance {
    /// The configuration file as given to `--config`.
    pub config: String,
    /// FNV-1a (64 bit) of the configuration file's bytes, hex: which configuration ran.
    pub config_fnv1a64: String,
    /// When the report was written [s since 1970-01-01 UTC].
    pub timestamp_unix_s: f64,
}

impl Provenance {
    /// The provenance of a run of the configuration `path` with the text `bytes`, now.
    pub fn now(path: &str, bytes: &[u8]) -> Provenance {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(f64::NAN, |d| d.as_secs_f64());
        Provenance {
            config: path.to_string(),
            config_fnv1a64: format!("{:016x}", fnv1a64(bytes)),
            timestamp_unix_s: t,
        }
    }
}

/// FNV-1a, 64 bit: a dependency-free fingerprint of the configuration (not a security hash).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            c if (c as u32) < 0x20 => {
                let _ = write!(o, "\\u{:04x}", c as u32);
            }
            c => o.push(c),
        }
    }
    o
}

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        "null".into()
    }
}

fn v3(v: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", num(v[0]), num(v[1]), num(v[2]))
}

/// A float that stays a float in JSON (`109.0`, not `109`), or null.
fn flt(x: f64) -> String {
    if x.is_finite() && x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{x:.1}")
    } else {
        num(x)
    }
}

fn pct(p: &Percentiles) -> String {
    format!(
        "{{\"p50\": {}, \"p99\": {}, \"p999\": {}, \"max\": {}, \"mean\": {}, \"count\": {}}}",
        flt(p.p50),
        flt(p.p99),
        flt(p.p999),
        flt(p.max),
        flt(p.mean),
        p.count
    )
}

impl Report {
    /// The JSON of docs/api.md (plus the fields that make it self-explaining).
    pub fn to_json(&self) -> String {
        let mut s = String::new();
        s.push_str("{\n");
        let _ = writeln!(s, "  \"schema_version\": {REPORT_SCHEMA_VERSION},");
        let _ = writeln!(s, "  \"uwml_version\": \"{}\",", env!("CARGO_PKG_VERSION"));
        let _ = writeln!(s, "  \"config\": \"{}\",", esc(&self.provenance.config));
        let _ = writeln!(
            s,
            "  \"config_fnv1a64\": \"{}\",",
            esc(&self.provenance.config_fnv1a64)
        );
        let _ = writeln!(
            s,
            "  \"timestamp_unix_s\": {},",
            flt(self.provenance.timestamp_unix_s)
        );
        let _ = writeln!(s, "  \"cycles\": {},", self.cycles);
        let _ = writeln!(s, "  \"total_cycles\": {},", self.total_cycles);
        let _ = writeln!(s, "  \"missed_cycles\": {},", self.missed_cycles);
        let _ = writeln!(
            s,
            "  \"max_consecutive_missed\": {},",
            self.max_consecutive_missed
        );
        let _ = writeln!(
            s,
            "  \"missed_cycle_tolerance\": {},",
            self.missed_cycle_tolerance
        );
        let _ = writeln!(
            s,
            "  \"foot_error_mm\": {{\"max\": {}, \"mean\": {}, \"std\": {}, \"source\": \"{}\"}},",
            v3(&self.foot_error_mm[0]),
            v3(&self.foot_error_mm[1]),
            v3(&self.foot_error_mm[2]),
            self.foot_error_source
        );
        let _ = writeln!(
            s,
            "  \"joint_error_rad_max\": {},",
            v3(&self.joint_error_rad_max)
        );
        let _ = writeln!(s, "  \"sync_to_tpdo_us\": {},", pct(&self.sync_to_tpdo_us));
        // Lock-step waits for no wall clock: there is no period error to report (null, not 0).
        if self.lockstep || self.period_error_us.count == 0 {
            let _ = writeln!(s, "  \"period_error_us\": null,");
            let _ = writeln!(
                s,
                "  \"period_error_us_note\": \"{}\",",
                if self.lockstep {
                    "not measured in lock-step (no wall-clock period)"
                } else {
                    "no samples"
                }
            );
        } else {
            let _ = writeln!(s, "  \"period_error_us\": {},", pct(&self.period_error_us));
        }
        let _ = writeln!(s, "  \"compute_us\": {},", pct(&self.compute_us));
        let _ = writeln!(
            s,
            "  \"bus_load_pct\": {{\"cyclic_worst\": {}, \"window_worst\": {}, \"mean\": {}}},",
            num(self.bus_load_pct.cyclic_worst),
            num(self.bus_load_pct.window_worst),
            num(self.bus_load_pct.mean)
        );
        s.push_str("  \"faults\": [");
        for (i, f) in self.faults.iter().enumerate() {
            let opt = |v: Option<u64>| v.map_or("null".to_string(), |x| x.to_string());
            let _ = write!(
                s,
                "{}\n    {{\"kind\": \"{}\", \"node\": {}, \"injected_cycle\": {}, \"detected_cycle\": {}, \"safe_cycle\": {}, \"reaction\": \"{}\", \"latency_cycles\": {}, \"bound_cycles\": {}, \"detail\": {}}}",
                if i > 0 { "," } else { "" },
                f.record.kind.as_str(),
                f.record.node.map_or("null".to_string(), |n| n.to_string()),
                opt(f.injected_cycle),
                f.record.detected_cycle,
                opt(f.record.safe_cycle),
                f.reaction,
                opt(f.latency_cycles()),
                f.bound_cycles,
                f.record.detail
            );
        }
        s.push_str(if self.faults.is_empty() {
            "],\n"
        } else {
            "\n  ],\n"
        });
        let _ = writeln!(s, "  \"lockstep\": {},", self.lockstep);
        let _ = writeln!(s, "  \"controller\": \"{}\",", esc(&self.controller));
        let _ = writeln!(s, "  \"bus\": \"{}\",", esc(&self.bus));
        let _ = writeln!(s, "  \"host\": \"{}\",", esc(&self.host));
        let _ = writeln!(s, "  \"sync_offset\": {},", self.sync_offset);
        let _ = writeln!(s, "  \"schedule_slips\": {},", self.schedule_slips);
        let _ = writeln!(s, "  \"telemetry_dropped\": {},", self.telemetry_dropped);
        if let Some(b) = &self.boot_failure {
            let _ = writeln!(s, "  \"boot_failure\": \"{}\",", esc(b));
        }
        let _ = writeln!(s, "  \"outcome\": \"{}\"", self.outcome);
        s.push_str("}\n");
        s
    }

    /// The exit summary for the operator.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "uwml rt: {} ({}), {} cycles ({} gait), missed {} (max {} consecutive, N = {}), schedule slips {}",
            self.outcome,
            if self.lockstep {
                "lock-step"
            } else {
                "real time"
            },
            self.total_cycles,
            self.cycles,
            self.missed_cycles,
            self.max_consecutive_missed,
            self.missed_cycle_tolerance,
            self.schedule_slips
        );
        let p = |name: &str, x: &Percentiles| {
            format!(
                "  {name:<16} p50 {:>7.1}  p99 {:>7.1}  p99.9 {:>7.1}  max {:>8.1} µs\n",
                x.p50, x.p99, x.p999, x.max
            )
        };
        s.push_str(&p("SYNC→TPDO", &self.sync_to_tpdo_us));
        if self.lockstep {
            s.push_str("  period error     not measured in lock-step (no wall-clock period)\n");
        } else {
            s.push_str(&p("period error", &self.period_error_us));
        }
        s.push_str(&p("compute", &self.compute_us));
        let _ = writeln!(
            s,
            "  bus load         cyclic_worst {:.1} %  window_worst {:.1} %  mean {:.1} %",
            self.bus_load_pct.cyclic_worst, self.bus_load_pct.window_worst, self.bus_load_pct.mean
        );
        let _ = writeln!(
            s,
            "  foot error ({})  max {:.4} {:.4} {:.4} mm  mean {:.4} {:.4} {:.4} mm",
            self.foot_error_source,
            self.foot_error_mm[0][0],
            self.foot_error_mm[0][1],
            self.foot_error_mm[0][2],
            self.foot_error_mm[1][0],
            self.foot_error_mm[1][1],
            self.foot_error_mm[1][2]
        );
        for f in &self.faults {
            let r = &f.record;
            let _ = write!(s, "  fault {}", r.kind.as_str());
            if let Some(n) = r.node {
                let _ = write!(s, " on node {n}");
            }
            // The detail is an EMCY code for drive-side faults (hex, as CiA 301 lists them), the
            // joint for a limit or non-finite measurement.
            match r.kind {
                FaultKind::DriveFault | FaultKind::LostMasterHeartbeat if r.detail != 0 => {
                    let _ = write!(s, " (EMCY {:#06X})", r.detail);
                }
                FaultKind::Limit | FaultKind::NonFinite if r.detail != 0 => {
                    let _ = write!(s, " (joint {})", r.detail);
                }
                _ => {}
            }
            let _ = write!(s, ": detected at cycle {}", r.detected_cycle);
            match r.safe_cycle {
                Some(c) => {
                    let _ = write!(s, ", safe at cycle {c}");
                }
                None => s.push_str(", safe state not observed"),
            }
            match f.latency_cycles() {
                Some(l) => {
                    let _ = writeln!(s, ", latency {l} cycles (bound {})", f.bound_cycles);
                }
                None => {
                    let _ = writeln!(s, " (not injected: no latency; bound {})", f.bound_cycles);
                }
            }
        }
        let _ = writeln!(s, "  host: {}", self.host);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_carries_provenance_floats_and_null_where_unmeasured() {
        let stats = Percentiles {
            p50: 109.0,
            p99: 2258.0,
            p999: 5131.0,
            max: 9554.5,
            mean: 158.9,
            count: 13702,
        };
        let mut r = Report {
            lockstep: true,
            sync_to_tpdo_us: stats,
            period_error_us: Percentiles {
                count: 13702,
                ..stats
            },
            provenance: Provenance::now("configs/demo.toml", b"[run]\n"),
            ..Report::default()
        };
        let j = r.to_json();
        for key in [
            "\"schema_version\": 2,",
            concat!("\"uwml_version\": \"", env!("CARGO_PKG_VERSION"), "\""),
            "\"config\": \"configs/demo.toml\"",
            "\"config_fnv1a64\": \"",
            "\"timestamp_unix_s\": ",
            // Percentiles are floats, counts integers.
            "\"sync_to_tpdo_us\": {\"p50\": 109.0, \"p99\": 2258.0, \"p999\": 5131.0, \"max\": 9554.5",
            "\"count\": 13702",
            // Lock-step has no period error: null with the reason, not zeros.
            "\"period_error_us\": null,",
            "\"period_error_us_note\": \"not measured in lock-step",
        ] {
            assert!(j.contains(key), "{key} missing in {j}");
        }
        assert!(r
            .summary()
            .contains("period error     not measured in lock-step"));
        r.lockstep = false;
        assert!(r.to_json().contains("\"period_error_us\": {\"p50\": 109.0"));
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn json_has_the_spec_fields() {
        let mut r = Report {
            cycles: 8000,
            outcome: "completed",
            foot_error_source: "measured",
            ..Report::default()
        };
        r.faults.push(FaultEntry {
            record: FaultRecord {
                kind: FaultKind::NonFinite,
                node: None,
                detected_cycle: 10,
                safe_cycle: Some(11),
                detail: 2,
            },
            injected_cycle: Some(10),
            reaction: "quick_stop",
            bound_cycles: 1,
        });
        r.foot_error_mm[0] = [f64::NAN, 1.0, 2.0];
        let j = r.to_json();
        for key in [
            "\"cycles\": 8000",
            "\"missed_cycles\"",
            "\"foot_error_mm\": {\"max\": [null, 1, 2]",
            "\"joint_error_rad_max\"",
            "\"sync_to_tpdo_us\": {\"p50\"",
            "\"p999\"",
            "\"period_error_us\"",
            "\"bus_load_pct\": {\"cyclic_worst\"",
            "\"window_worst\"",
            "\"kind\": \"non_finite\"",
            "\"injected_cycle\": 10",
            "\"latency_cycles\": 1",
            "\"reaction\": \"quick_stop\"",
        ] {
            assert!(j.contains(key), "{key} missing in {j}");
        }
        assert!(r.summary().contains(
            "fault non_finite (joint 2): detected at cycle 10, safe at cycle 11, latency 1 cycles (bound 1)"
        ));
        // A drive that stopped itself after a SYNC loss: the node and its EMCY in hex.
        r.faults[0] = FaultEntry {
            record: FaultRecord {
                kind: FaultKind::LostMasterHeartbeat,
                node: Some(1),
                detected_cycle: 7155,
                safe_cycle: None,
                detail: 0x8100,
            },
            injected_cycle: None,
            reaction: "quick_stop",
            bound_cycles: 301,
        };
        let sum = r.summary();
        assert!(
            sum.contains("fault lost_master_heartbeat on node 1 (EMCY 0x8100): detected at cycle 7155, safe state not observed (not injected: no latency; bound 301)"),
            "{sum}"
        );
        assert!(
            !sum.contains("Some("),
            "no Rust debug formatting in the summary: {sum}"
        );
    }
}
