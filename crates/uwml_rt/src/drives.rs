//! The `[drives]` section: the CANopen master's configuration (nodes, PDO layout, scaling,
//! heartbeats, reactions, N) as `uwml_canopen`'s `MasterConfig`, with the runtime's own
//! velocity scale (the drives' velocity comes from the motor sensor through the gear, a different
//! count than the joint position sensor's; SPEC §8 bench file).
//!
//! The PDO layout is CANOPEN.md's default (`PdoLayout::default()`): RPDO1 = controlword +
//! target torque (type 1), TPDO1 = position + velocity actual (type 1), TPDO2 = statusword
//! (event, inhibit), everything else disabled.

use toml::{Table, Value};

use uwml_canopen::cob::NodeId;
use uwml_canopen::drive::{DriveConfig, MasterConfig, PdoLayout, Scaling, TorqueBasis, MAX_DRIVES};
use uwml_canopen::nmt::NmtCommand;

use crate::config::{ConfigError, RtConfig};

/// Per-joint conversions the runtime does itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocityScale {
    /// 0x606C counts/s per joint rad/s, per joint (counts per joint revolution / 2π × direction).
    pub counts_per_rad: [f64; 3],
}

const KEYS: &[&str] = &[
    "nodes",
    "master_node",
    "gear_ratio",
    "efficiency",
    "kt_nm_per_a",
    "rated_current_ma",
    "position_counts_per_joint_rev",
    "velocity_counts_per_joint_rev",
    "direction",
    "offset_rad",
    "max_torque_permille",
    "heartbeat_producer_ms",
    "heartbeat_consumer_ms",
    "master_heartbeat_ms",
    "master_heartbeat_consumer_ms",
    "abort_connection_option",
    "quick_stop_option",
    "missed_cycle_tolerance",
    "sdo_timeout_ms",
];

struct R<'a> {
    cfg: &'a RtConfig,
    t: &'a Table,
}

impl R<'_> {
    fn err(&self, key: &str, m: String) -> ConfigError {
        self.cfg.error(&format!("drives.{key}"), m)
    }
    fn num(
        &self,
        key: &str,
        unit: &str,
        lo: f64,
        hi: f64,
        default: f64,
    ) -> Result<f64, ConfigError> {
        let v = match self.t.get(key) {
            None => return Ok(default),
            Some(Value::Integer(i)) => *i as f64,
            Some(Value::Float(f)) => *f,
            Some(_) => {
                return Err(self.err(key, format!("must be a number in [{lo}, {hi}] {unit}")))
            }
        };
        if !(v.is_finite() && v >= lo && v <= hi) {
            return Err(self.err(
                key,
                format!("{v} {unit} is outside the allowed range [{lo}, {hi}] {unit}"),
            ));
        }
        Ok(v)
    }
    fn per_joint(
        &self,
        key: &str,
        unit: &str,
        lo: f64,
        hi: f64,
        default: f64,
    ) -> Result<[f64; 3], ConfigError> {
        match self.t.get(key) {
            Some(Value::Array(a)) => {
                if a.len() != 3 {
                    return Err(self.err(
                        key,
                        format!(
                            "has {} entries; expected 3 (joints 1–3) or one number",
                            a.len()
                        ),
                    ));
                }
                let mut out = [0.0; 3];
                for (j, v) in a.iter().enumerate() {
                    let x = match v {
                        Value::Integer(i) => *i as f64,
                        Value::Float(f) => *f,
                        _ => f64::NAN,
                    };
                    if !(x.is_finite() && x >= lo && x <= hi) {
                        return Err(self.err(&format!("{key}[{j}]"), format!("joint {}: {x} {unit} is outside the allowed range [{lo}, {hi}] {unit}", j + 1)));
                    }
                    out[j] = x;
                }
                Ok(out)
            }
            _ => Ok([self.num(key, unit, lo, hi, default)?; 3]),
        }
    }
}

/// The master configuration and the runtime's velocity scale from `cfg.drives`.
pub fn master_config(cfg: &RtConfig) -> Result<MasterConfig, ConfigError> {
    Ok(parse(cfg)?.0)
}

/// Both parts.
pub fn parse(cfg: &RtConfig) -> Result<(MasterConfig, VelocityScale), ConfigError> {
    let r = R {
        cfg,
        t: &cfg.drives,
    };
    for k in cfg.drives.keys() {
        if !KEYS.contains(&k.as_str()) {
            return Err(r.err(k, format!("unknown key; allowed: {}", KEYS.join(", "))));
        }
    }
    let nodes: Vec<u8> = match cfg.drives.get("nodes") {
        None => vec![1, 2, 3],
        Some(Value::Array(a)) => {
            let mut v = Vec::new();
            for (i, x) in a.iter().enumerate() {
                match x {
                    Value::Integer(n) if (1..=127).contains(n) => v.push(*n as u8),
                    _ => {
                        return Err(r.err(
                            &format!("nodes[{i}]"),
                            "node id: allowed integer 1–127".into(),
                        ))
                    }
                }
            }
            v
        }
        Some(_) => {
            return Err(r.err(
                "nodes",
                "must be an array of 3 node ids (1–127), joint order".into(),
            ))
        }
    };
    if nodes.len() != 3 {
        return Err(r.err(
            "nodes",
            format!(
                "{} node ids; the leg has 3 joints (allowed exactly 3)",
                nodes.len()
            ),
        ));
    }
    for i in 0..3 {
        if nodes[..i].contains(&nodes[i]) {
            return Err(r.err(
                &format!("nodes[{i}]"),
                format!("node id {} appears twice", nodes[i]),
            ));
        }
    }
    let master_node = r.num("master_node", "", 1.0, 127.0, 127.0)? as u8;
    if nodes.contains(&master_node) {
        return Err(r.err(
            "master_node",
            format!("{master_node} is also a drive's node id"),
        ));
    }
    let gear = r.num("gear_ratio", "", 1.0, 10_000.0, 160.0)?;
    let eff = r.num("efficiency", "", 0.01, 1.0, 0.8)?;
    let kt = r.num("kt_nm_per_a", "N·m/A", 1e-4, 100.0, 0.10)?;
    let rated_ma = r.num("rated_current_ma", "mA", 1.0, 1e6, 15_000.0)? as u32;
    let pos_counts = r.per_joint(
        "position_counts_per_joint_rev",
        "counts/rev",
        1.0,
        1e12,
        65_536.0,
    )?;
    let vel_counts = r.per_joint(
        "velocity_counts_per_joint_rev",
        "counts/rev",
        1.0,
        1e12,
        16_384.0 * 160.0,
    )?;
    let direction = r.per_joint("direction", "", -1.0, 1.0, 1.0)?;
    for (j, d) in direction.iter().enumerate() {
        if *d != 1.0 && *d != -1.0 {
            return Err(r.err(
                &format!("direction[{j}]"),
                format!("joint {}: {d}: allowed +1 or -1", j + 1),
            ));
        }
    }
    let offset = r.per_joint(
        "offset_rad",
        "rad",
        -std::f64::consts::PI,
        std::f64::consts::PI,
        0.0,
    )?;
    let max_pm = r.num("max_torque_permille", "‰", 1.0, 32_767.0, 2000.0)? as u16;
    let hb_prod = r.num("heartbeat_producer_ms", "ms", 0.0, 65_535.0, 100.0)? as u16;
    let hb_cons = r.num("heartbeat_consumer_ms", "ms", 0.0, 65_535.0, 300.0)? as u16;
    let m_hb = r.num("master_heartbeat_ms", "ms", 0.0, 65_535.0, 100.0)? as u16;
    let m_hb_cons = r.num("master_heartbeat_consumer_ms", "ms", 0.0, 65_535.0, 300.0)? as u16;
    if hb_prod > 0 && hb_cons > 0 && hb_cons <= hb_prod {
        return Err(r.err(
            "heartbeat_consumer_ms",
            format!("{hb_cons} ms must exceed heartbeat_producer_ms = {hb_prod} ms"),
        ));
    }
    if m_hb > 0 && m_hb_cons > 0 && m_hb_cons <= m_hb {
        return Err(r.err(
            "master_heartbeat_consumer_ms",
            format!("{m_hb_cons} ms must exceed master_heartbeat_ms = {m_hb} ms"),
        ));
    }
    let abort = r.num("abort_connection_option", "", -32768.0, 32767.0, 3.0)? as i16;
    let qs = r.num("quick_stop_option", "", -32768.0, 32767.0, 2.0)? as i16;
    let n_tol = r.num("missed_cycle_tolerance", "cycles", 0.0, 1000.0, 3.0)? as u16;
    let sdo_ms = r.num("sdo_timeout_ms", "ms", 1.0, 60_000.0, 100.0)?;

    let mut drives = [None; MAX_DRIVES];
    for j in 0..3 {
        let node =
            NodeId::new(nodes[j]).map_err(|e| r.err(&format!("nodes[{j}]"), e.to_string()))?;
        let scaling = Scaling {
            gear_ratio: gear,
            efficiency: eff,
            kt_nm_per_a: kt,
            rated_current_ma: rated_ma,
            rated_torque_mnm: 1000,
            basis: TorqueBasis::RatedCurrent,
            counts_per_joint_rev: pos_counts[j],
            direction: direction[j],
            offset_rad: offset[j],
            max_torque_permille: max_pm,
        };
        drives[j] = Some(DriveConfig {
            node,
            layout: PdoLayout::default(),
            scaling,
            heartbeat_producer_ms: hb_prod,
            heartbeat_consumer_ms: hb_cons,
            master_heartbeat_consumer_ms: m_hb_cons,
            abort_connection_option: abort,
            quick_stop_option: qs,
            extrapolation_cycles: None,
            check_supported_modes: true,
        });
    }
    let mnode = NodeId::new(master_node).map_err(|e| r.err("master_node", e.to_string()))?;
    let mc = MasterConfig {
        drives,
        master_node: mnode,
        master_heartbeat_ms: m_hb,
        sync_period_us: cfg.run.period_us,
        missed_cycle_tolerance: n_tol,
        sdo_timeout_us: (sdo_ms * 1000.0) as u64,
        boot_timeout_us: (cfg.run.boot_timeout_s * 1e6) as u64,
        reset: NmtCommand::ResetNode,
    };
    // The configured torque limit must be representable in the RPDO.
    let per_pm = mc.drives[0].map_or(1.0, |d| d.scaling.nm_per_permille().abs());
    for j in 0..3 {
        if cfg.limits.tau_max_nm[j] > f64::from(max_pm) * per_pm * (1.0 + 1e-9) {
            return Err(cfg.error(
                &format!("limits.tau_max_nm[{j}]"),
                format!(
                    "joint {}: {} N·m exceeds what drives.max_torque_permille = {max_pm} ‰ can command ({:.1} N·m at {:.4} N·m/‰)",
                    j + 1,
                    cfg.limits.tau_max_nm[j],
                    f64::from(max_pm) * per_pm,
                    per_pm
                ),
            ));
        }
    }
    let mut cpr = [0.0; 3];
    for j in 0..3 {
        cpr[j] = direction[j] * vel_counts[j] / std::f64::consts::TAU;
    }
    Ok((
        mc,
        VelocityScale {
            counts_per_rad: cpr,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn cfg(drives: &str) -> RtConfig {
        let text = format!(
            "[controller]\nkind = \"astsmc-eso\"\n[limits]\ntau_max_nm = [384, 384, 384]\nq_min_rad = [-1, -1, -1]\nq_max_rad = [1, 1, 1]\ndq_max_rad_s = [3, 3, 3]\n[drives]\n{drives}"
        );
        RtConfig::parse(&text, Path::new("d.toml")).unwrap()
    }

    #[test]
    fn defaults_match_the_bench() {
        let (m, v) = parse(&cfg("")).unwrap();
        assert_eq!(m.n_drives(), 3);
        let s = m.drives[1].unwrap().scaling;
        // 15 A × 0.1 N·m/A × 160 × 0.8 per 1000 ‰ = 0.192 N·m/‰.
        assert!((s.nm_per_permille() - 0.192).abs() < 1e-12);
        assert!((v.counts_per_rad[0] - 16_384.0 * 160.0 / std::f64::consts::TAU).abs() < 1e-6);
        assert_eq!(m.missed_cycle_tolerance, 3);
        assert_eq!(m.master_node.get(), 127);
    }

    #[test]
    fn errors_name_the_key() {
        for (body, key, needle) in [
            ("nodes = [1, 2]", "drives.nodes", "exactly 3"),
            ("nodes = [1, 2, 2]", "drives.nodes[2]", "twice"),
            ("nodes = [1, 2, 300]", "drives.nodes[2]", "1–127"),
            ("efficiency = 1.5", "drives.efficiency", "[0.01, 1]"),
            (
                "heartbeat_consumer_ms = 50",
                "drives.heartbeat_consumer_ms",
                "must exceed",
            ),
            ("direction = [1, 0, 1]", "drives.direction[1]", "+1 or -1"),
            (
                "max_torque_permille = 1000",
                "limits.tau_max_nm[0]",
                "exceeds",
            ),
            ("bogus = 1", "drives.bogus", "unknown key"),
            ("master_node = 2", "drives.master_node", "also a drive"),
        ] {
            let e = parse(&cfg(body)).unwrap_err();
            assert_eq!(e.key, key, "{e}");
            assert!(e.to_string().contains(needle), "{e}");
            assert!(e.to_string().starts_with("d.toml: "), "{e}");
        }
    }
}
