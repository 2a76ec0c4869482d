//! Drive configuration from TOML (feature `config`): parsed with serde, then validated into the
//! plain [`MasterConfig`] with errors that name the key, its unit and the allowed range.
//!
//! ```toml
//! [master]
//! node = 127                  # the master's node id (its heartbeat 0x700 + node)
//! heartbeat_ms = 100          # master heartbeat producer [ms]
//! sync_period_us = 1000       # SYNC period, also written to 0x1006 [µs]
//! missed_cycle_tolerance = 3  # N: missed cycles held before "lost feedback" [cycles]
//! sdo_timeout_ms = 100        # default SDO response timeout [ms]
//! boot_timeout_ms = 3000      # per boot phase [ms]
//! reset = "node"              # NMT reset at boot: "node" or "communication"
//!
//! [defaults]                  # every key may be repeated in a [[drive]] to override it
//! heartbeat_producer_ms = 100         # 0x1017 [ms]
//! heartbeat_consumer_ms = 300         # master's timeout on the drive's heartbeat [ms]
//! master_heartbeat_consumer_ms = 300  # 0x1016: drive's timeout on the master's heartbeat [ms]
//! abort_connection_option = 3         # 0x6007 (3 = quick stop)
//! quick_stop_option = 2               # 0x605A
//! extrapolation_cycles = 3            # Elmo 0x2F75 (optional; check on Gold)
//! check_supported_modes = true        # require 0x6502 bit 9 (CST)
//! gear_ratio = 160
//! efficiency = 0.9
//! kt_nm_per_a = 0.1
//! rated_current_ma = 1000             # 0x6075
//! rated_torque_mnm = 1000             # 0x6076
//! torque_basis = "rated_current"      # or "rated_torque"
//! encoder_counts_per_rev = 4096       # [count per revolution of the shaft the encoder is on]
//! encoder_on = "motor"                # "motor" (× gear for the joint) or "joint"
//! velocity_counts_per_rev = 16384     # velocity 0x606C sensor, if not the position's [count/rev]
//! velocity_encoder_on = "motor"       # its shaft (default: encoder_on)
//! max_torque_permille = 1000          # 0x6072 and the command clamp [‰]
//!
//! [[drive]]
//! joint = "hip_yaw"
//! node = 1
//! direction = 1
//! offset_rad = 0.0
//!
//! [pdo.tpdo2]                 # the layout; omitted PDOs keep the default of docs/canopen.md
//! transmission_type = 255
//! inhibit_100us = 10
//! map = ["0x6041:00/16"]
//! ```

use crate::cob::NodeId;
use crate::drive::{
    DriveConfig, MasterConfig, PdoLayout, PdoSpec, Scaling, TorqueBasis, MAX_DRIVES,
};
use crate::ds402::objects as obj;
use crate::nmt::NmtCommand;
use crate::pdo::{MapEntry, PdoMapping};
use serde::Deserialize;

/// A configuration error: the dotted key and what is wrong with it (unit, allowed range).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConfigError {
    /// Dotted key (`drive[1].efficiency`); empty for a syntax error of the whole text.
    pub key: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.key, self.message)
        }
    }
}

impl core::error::Error for ConfigError {}

fn err(key: impl Into<String>, message: impl Into<String>) -> ConfigError {
    ConfigError {
        key: key.into(),
        message: message.into(),
    }
}

/// `[master]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MasterToml {
    /// Master node id, 1–127.
    pub node: Option<u32>,
    /// Master heartbeat [ms].
    pub heartbeat_ms: Option<u32>,
    /// SYNC period [µs].
    pub sync_period_us: Option<u32>,
    /// N [cycles].
    pub missed_cycle_tolerance: Option<u32>,
    /// SDO timeout [ms].
    pub sdo_timeout_ms: Option<u64>,
    /// Boot timeout [ms].
    pub boot_timeout_ms: Option<u64>,
    /// "node" or "communication".
    pub reset: Option<String>,
}

/// Per-drive settings (in `[defaults]` and each `[[drive]]`).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveToml {
    /// Joint name (for messages).
    pub joint: Option<String>,
    /// Node id, 1–127.
    pub node: Option<u32>,
    /// 0x1017 [ms].
    pub heartbeat_producer_ms: Option<u32>,
    /// Master's consumer time of the drive heartbeat [ms].
    pub heartbeat_consumer_ms: Option<u32>,
    /// 0x1016 sub 1 time [ms].
    pub master_heartbeat_consumer_ms: Option<u32>,
    /// 0x6007.
    pub abort_connection_option: Option<i64>,
    /// 0x605A.
    pub quick_stop_option: Option<i64>,
    /// Elmo 0x2F75.
    pub extrapolation_cycles: Option<u32>,
    /// Check 0x6502 bit 9.
    pub check_supported_modes: Option<bool>,
    /// Reducer ratio.
    pub gear_ratio: Option<f64>,
    /// Reducer efficiency.
    pub efficiency: Option<f64>,
    /// Kt [N·m/A].
    pub kt_nm_per_a: Option<f64>,
    /// 0x6075 [mA].
    pub rated_current_ma: Option<u32>,
    /// 0x6076 [mN·m].
    pub rated_torque_mnm: Option<u32>,
    /// "rated_current" or "rated_torque".
    pub torque_basis: Option<String>,
    /// Encoder counts per revolution.
    pub encoder_counts_per_rev: Option<f64>,
    /// "motor" or "joint".
    pub encoder_on: Option<String>,
    /// Counts per revolution of the velocity sensor (0x606C) when it is not the position's.
    pub velocity_counts_per_rev: Option<f64>,
    /// "motor" or "joint": the shaft of the velocity sensor (default: `encoder_on`).
    pub velocity_encoder_on: Option<String>,
    /// ±1.
    pub direction: Option<f64>,
    /// [rad].
    pub offset_rad: Option<f64>,
    /// [‰].
    pub max_torque_permille: Option<u32>,
}

/// One PDO of `[pdo.rpdoK]` / `[pdo.tpdoK]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdoToml {
    /// Default true.
    pub enabled: Option<bool>,
    /// COB-ID (default: predefined for the node).
    pub cob_id: Option<u32>,
    /// Transmission type.
    pub transmission_type: Option<u32>,
    /// Inhibit [×100 µs].
    pub inhibit_100us: Option<u32>,
    /// Event timer [ms].
    pub event_timer_ms: Option<u32>,
    /// Entries `"0xIIII:SS/BITS"`.
    pub map: Option<Vec<String>>,
}

/// `[pdo]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct LayoutToml {
    pub rpdo1: Option<PdoToml>,
    pub rpdo2: Option<PdoToml>,
    pub rpdo3: Option<PdoToml>,
    pub rpdo4: Option<PdoToml>,
    pub tpdo1: Option<PdoToml>,
    pub tpdo2: Option<PdoToml>,
    pub tpdo3: Option<PdoToml>,
    pub tpdo4: Option<PdoToml>,
}

/// The whole file (or a table of a larger file, e.g. the runtime's).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CanopenToml {
    /// `[master]`.
    #[serde(default)]
    pub master: MasterToml,
    /// `[defaults]`.
    #[serde(default)]
    pub defaults: DriveToml,
    /// `[[drive]]`.
    #[serde(default)]
    pub drive: Vec<DriveToml>,
    /// `[pdo]`.
    #[serde(default)]
    pub pdo: LayoutToml,
}

/// The validated configuration and the joint names.
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded {
    /// What the master takes.
    pub master: MasterConfig,
    /// Joint name per drive (`drive[i]` when not given).
    pub joints: Vec<String>,
}

/// Parse and validate TOML text.
pub fn parse_str(text: &str) -> Result<Loaded, ConfigError> {
    let raw: CanopenToml = toml::from_str(text).map_err(|e| err("", e.to_string()))?;
    raw.validate()
}

fn range_u(
    key: &str,
    v: Option<u32>,
    default: u32,
    lo: u32,
    hi: u32,
    unit: &str,
) -> Result<u32, ConfigError> {
    let v = v.unwrap_or(default);
    if v < lo || v > hi {
        return Err(err(key, format!("{v} {unit}: allowed {lo}–{hi} {unit}")));
    }
    Ok(v)
}

fn range_f(
    key: &str,
    v: Option<f64>,
    default: Option<f64>,
    lo: f64,
    hi: f64,
    lo_open: bool,
    unit: &str,
) -> Result<f64, ConfigError> {
    let Some(v) = v.or(default) else {
        return Err(err(
            key,
            format!(
                "missing: required, {unit}, {}{lo}, {hi}]",
                if lo_open { "(" } else { "[" }
            ),
        ));
    };
    let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
    if !ok {
        let b = if lo_open { "(" } else { "[" };
        // Exponent form for huge or tiny values: a message, not 300 digits.
        let v = if v == 0.0 || !v.is_finite() || (v.abs() >= 1e-4 && v.abs() < 1e7) {
            format!("{v}")
        } else {
            format!("{v:e}")
        };
        return Err(err(
            key,
            format!("{v} {unit}: allowed {b}{lo}, {hi}] {unit}"),
        ));
    }
    Ok(v)
}

impl CanopenToml {
    /// Validate into the master's configuration.
    pub fn validate(&self) -> Result<Loaded, ConfigError> {
        let m = &self.master;
        let master_node = node_id("master.node", m.node.unwrap_or(127))?;
        let master_heartbeat_ms =
            range_u("master.heartbeat_ms", m.heartbeat_ms, 100, 0, 65535, "ms")? as u16;
        let sync_period_us = range_u(
            "master.sync_period_us",
            m.sync_period_us,
            1000,
            250,
            100_000,
            "µs",
        )?;
        let missed = range_u(
            "master.missed_cycle_tolerance",
            m.missed_cycle_tolerance,
            3,
            0,
            1000,
            "cycles",
        )? as u16;
        let sdo_ms = m.sdo_timeout_ms.unwrap_or(100);
        if !(1..=600_000).contains(&sdo_ms) {
            return Err(err(
                "master.sdo_timeout_ms",
                format!("{sdo_ms} ms: allowed 1–600000 ms"),
            ));
        }
        let boot_ms = m.boot_timeout_ms.unwrap_or(3000);
        if !(10..=600_000).contains(&boot_ms) {
            return Err(err(
                "master.boot_timeout_ms",
                format!("{boot_ms} ms: allowed 10–600000 ms"),
            ));
        }
        let reset = match m.reset.as_deref().unwrap_or("node") {
            "node" => NmtCommand::ResetNode,
            "communication" => NmtCommand::ResetCommunication,
            other => {
                return Err(err(
                    "master.reset",
                    format!("\"{other}\": allowed \"node\", \"communication\""),
                ))
            }
        };
        let layout = self.pdo.validate()?;
        if self.drive.is_empty() || self.drive.len() > MAX_DRIVES {
            return Err(err(
                "drive",
                format!("{} drives: allowed 1–{MAX_DRIVES}", self.drive.len()),
            ));
        }
        let mut drives = [None; MAX_DRIVES];
        let mut joints = Vec::new();
        for (i, d) in self.drive.iter().enumerate() {
            let p = format!("drive[{i}]");
            let c = validate_drive(&p, d, &self.defaults, layout, master_heartbeat_ms)?;
            if c.node == master_node {
                return Err(err(
                    format!("{p}.node"),
                    format!("{}: equals master.node", c.node.get()),
                ));
            }
            if drives
                .iter()
                .flatten()
                .any(|o: &DriveConfig| o.node == c.node)
            {
                return Err(err(
                    format!("{p}.node"),
                    format!("{}: used by another drive", c.node.get()),
                ));
            }
            drives[i] = Some(c);
            joints.push(d.joint.clone().unwrap_or(p));
        }
        Ok(Loaded {
            master: MasterConfig {
                drives,
                master_node,
                master_heartbeat_ms,
                sync_period_us,
                missed_cycle_tolerance: missed,
                sdo_timeout_us: sdo_ms * 1000,
                boot_timeout_us: boot_ms * 1000,
                reset,
            },
            joints,
        })
    }
}

fn node_id(key: &str, v: u32) -> Result<NodeId, ConfigError> {
    u8::try_from(v)
        .ok()
        .and_then(|n| NodeId::new(n).ok())
        .ok_or_else(|| err(key, format!("{v}: a node id, allowed 1–127")))
}

fn validate_drive(
    p: &str,
    d: &DriveToml,
    def: &DriveToml,
    layout: PdoLayout,
    master_hb_ms: u16,
) -> Result<DriveConfig, ConfigError> {
    let k = |s: &str| format!("{p}.{s}");
    let node = node_id(
        &k("node"),
        d.node
            .ok_or_else(|| err(k("node"), "missing: required, 1–127"))?,
    )?;
    let hb_p = range_u(
        &k("heartbeat_producer_ms"),
        d.heartbeat_producer_ms.or(def.heartbeat_producer_ms),
        100,
        1,
        65535,
        "ms",
    )?;
    let hb_c = range_u(
        &k("heartbeat_consumer_ms"),
        d.heartbeat_consumer_ms.or(def.heartbeat_consumer_ms),
        3 * hb_p.min(20000),
        1,
        65535,
        "ms",
    )?;
    if hb_c <= hb_p {
        return Err(err(
            k("heartbeat_consumer_ms"),
            format!("{hb_c} ms: must exceed heartbeat_producer_ms = {hb_p} ms"),
        ));
    }
    let mhb_c = range_u(
        &k("master_heartbeat_consumer_ms"),
        d.master_heartbeat_consumer_ms
            .or(def.master_heartbeat_consumer_ms),
        300,
        0,
        65535,
        "ms",
    )?;
    if mhb_c > 0 && u32::from(master_hb_ms) >= mhb_c {
        return Err(err(
            k("master_heartbeat_consumer_ms"),
            format!("{mhb_c} ms: must exceed master.heartbeat_ms = {master_hb_ms} ms (and master.heartbeat_ms must be > 0)"),
        ));
    }
    if mhb_c > 0 && master_hb_ms == 0 {
        return Err(err(
            "master.heartbeat_ms",
            "0 ms while drives consume the master's heartbeat: allowed 1–65535 ms",
        ));
    }
    let aco = d
        .abort_connection_option
        .or(def.abort_connection_option)
        .unwrap_or(3);
    if !(0..=3).contains(&aco) {
        return Err(err(
            k("abort_connection_option"),
            format!(
                "{aco}: 0x6007, allowed 0–3 (0 none, 1 fault, 2 disable voltage, 3 quick stop)"
            ),
        ));
    }
    let qso = d.quick_stop_option.or(def.quick_stop_option).unwrap_or(2);
    if !(0..=8).contains(&qso) {
        return Err(err(
            k("quick_stop_option"),
            format!("{qso}: 0x605A, allowed 0–8"),
        ));
    }
    let extrapolation = match d.extrapolation_cycles.or(def.extrapolation_cycles) {
        None => None,
        Some(v) => {
            Some(range_u(&k("extrapolation_cycles"), Some(v), 0, 0, 65535, "cycles")? as u16)
        }
    };
    let gear = range_f(
        &k("gear_ratio"),
        d.gear_ratio,
        def.gear_ratio.or(Some(160.0)),
        0.0,
        10_000.0,
        true,
        "(ratio)",
    )?;
    let eff = range_f(
        &k("efficiency"),
        d.efficiency,
        def.efficiency,
        0.0,
        1.0,
        true,
        "(fraction)",
    )?;
    let kt = range_f(
        &k("kt_nm_per_a"),
        d.kt_nm_per_a,
        def.kt_nm_per_a,
        0.0,
        100.0,
        true,
        "N·m/A",
    )?;
    let rated_i = range_u(
        &k("rated_current_ma"),
        d.rated_current_ma.or(def.rated_current_ma),
        1000,
        1,
        1_000_000,
        "mA",
    )?;
    let rated_t = range_u(
        &k("rated_torque_mnm"),
        d.rated_torque_mnm.or(def.rated_torque_mnm),
        1000,
        1,
        10_000_000,
        "mN·m",
    )?;
    let basis = match d
        .torque_basis
        .as_deref()
        .or(def.torque_basis.as_deref())
        .unwrap_or("rated_current")
    {
        "rated_current" => TorqueBasis::RatedCurrent,
        "rated_torque" => TorqueBasis::RatedTorque,
        o => {
            return Err(err(
                k("torque_basis"),
                format!("\"{o}\": allowed \"rated_current\", \"rated_torque\""),
            ))
        }
    };
    let counts = range_f(
        &k("encoder_counts_per_rev"),
        d.encoder_counts_per_rev,
        def.encoder_counts_per_rev,
        0.0,
        2_147_483_647.0,
        true,
        "count/rev",
    )?;
    let on = d
        .encoder_on
        .as_deref()
        .or(def.encoder_on.as_deref())
        .unwrap_or("motor");
    let to_joint = |key: &str, on: &str, counts: f64| match on {
        "motor" => Ok(counts * gear),
        "joint" => Ok(counts),
        o => Err(err(
            k(key),
            format!("\"{o}\": allowed \"motor\", \"joint\""),
        )),
    };
    let counts_joint = to_joint("encoder_on", on, counts)?;
    // A separate velocity sensor (the bench: motor resolver for 0x606C, joint resolver for
    // 0x6064); each key defaults to the position sensor's, and none given = the same sensor.
    let v_counts = d.velocity_counts_per_rev.or(def.velocity_counts_per_rev);
    let v_on = d
        .velocity_encoder_on
        .as_deref()
        .or(def.velocity_encoder_on.as_deref());
    let velocity_counts_joint = if v_counts.is_none() && v_on.is_none() {
        None
    } else {
        let c = range_f(
            &k("velocity_counts_per_rev"),
            v_counts,
            Some(counts),
            0.0,
            2_147_483_647.0,
            true,
            "count/rev",
        )?;
        let vc = to_joint("velocity_encoder_on", v_on.unwrap_or(on), c)?;
        if vc > crate::drive::MAX_COUNTS_PER_REV {
            return Err(err(
                k("velocity_counts_per_rev"),
                format!(
                    "{vc} count per joint revolution: allowed (0, {}] count/rev",
                    crate::drive::MAX_COUNTS_PER_REV
                ),
            ));
        }
        Some(vc)
    };
    let direction = d.direction.or(def.direction).unwrap_or(1.0);
    if direction != 1.0 && direction != -1.0 {
        return Err(err(k("direction"), format!("{direction}: allowed 1 or -1")));
    }
    let offset = range_f(
        &k("offset_rad"),
        d.offset_rad,
        def.offset_rad.or(Some(0.0)),
        -100.0,
        100.0,
        false,
        "rad",
    )?;
    let max_t = range_u(
        &k("max_torque_permille"),
        d.max_torque_permille.or(def.max_torque_permille),
        1000,
        1,
        32767,
        "‰",
    )? as u16;
    Ok(DriveConfig {
        node,
        layout,
        scaling: Scaling {
            gear_ratio: gear,
            efficiency: eff,
            kt_nm_per_a: kt,
            rated_current_ma: rated_i,
            rated_torque_mnm: rated_t,
            basis,
            counts_per_joint_rev: counts_joint,
            direction,
            offset_rad: offset,
            max_torque_permille: max_t,
        },
        velocity_counts_per_joint_rev: velocity_counts_joint,
        heartbeat_producer_ms: hb_p as u16,
        heartbeat_consumer_ms: hb_c as u16,
        master_heartbeat_consumer_ms: mhb_c as u16,
        abort_connection_option: aco as i16,
        quick_stop_option: qso as i16,
        extrapolation_cycles: extrapolation,
        check_supported_modes: d
            .check_supported_modes
            .or(def.check_supported_modes)
            .unwrap_or(true),
    })
}

/// Bits of the objects the master encodes or decodes (a mapping must use these lengths).
const KNOWN_BITS: [(u16, u8); 7] = [
    (obj::CONTROLWORD, 16),
    (obj::TARGET_TORQUE, 16),
    (obj::STATUSWORD, 16),
    (obj::POSITION_ACTUAL, 32),
    (obj::VELOCITY_ACTUAL, 32),
    (obj::TORQUE_ACTUAL, 16),
    (obj::MODES_OF_OPERATION_DISPLAY, 8),
];

/// Parse a mapping entry `"0x6041:00/16"` (index hex, sub-index hex, length decimal bits).
pub fn parse_entry(s: &str) -> Option<MapEntry> {
    let (obj_part, bits) = s.trim().split_once('/')?;
    let (index, sub) = obj_part.split_once(':')?;
    let index = u16::from_str_radix(
        index
            .trim()
            .trim_start_matches("0x")
            .trim_start_matches("0X"),
        16,
    )
    .ok()?;
    let sub = u8::from_str_radix(sub.trim().trim_start_matches("0x"), 16).ok()?;
    let bits: u8 = bits.trim().parse().ok()?;
    Some(MapEntry::new(index, sub, bits))
}

impl LayoutToml {
    fn validate(&self) -> Result<PdoLayout, ConfigError> {
        let mut layout = PdoLayout::default();
        let r = [&self.rpdo1, &self.rpdo2, &self.rpdo3, &self.rpdo4];
        let t = [&self.tpdo1, &self.tpdo2, &self.tpdo3, &self.tpdo4];
        for (k, p) in r.iter().enumerate() {
            if let Some(p) = p {
                layout.rpdo[k] = pdo_spec(&format!("pdo.rpdo{}", k + 1), p, layout.rpdo[k], true)?;
            }
        }
        for (k, p) in t.iter().enumerate() {
            if let Some(p) = p {
                layout.tpdo[k] = pdo_spec(&format!("pdo.tpdo{}", k + 1), p, layout.tpdo[k], false)?;
            }
        }
        // What the cycle needs: controlword and target torque in a type-1 RPDO; position and
        // velocity in a synchronous TPDO; the statusword in some TPDO.
        let has = |specs: &[PdoSpec; 4], index: u16, sync: bool| {
            specs.iter().any(|s| {
                s.enabled
                    && (!sync || (1..=240).contains(&s.transmission_type))
                    && s.mapping.entries().iter().any(|e| e.index == index)
            })
        };
        for (index, what) in [
            (obj::CONTROLWORD, "controlword 0x6040"),
            (obj::TARGET_TORQUE, "target torque 0x6071"),
        ] {
            if !has(&layout.rpdo, index, true) {
                return Err(err("pdo", format!("no synchronous RPDO maps the {what}")));
            }
        }
        for (index, what) in [
            (obj::POSITION_ACTUAL, "position actual 0x6064"),
            (obj::VELOCITY_ACTUAL, "velocity actual 0x606C"),
        ] {
            if !has(&layout.tpdo, index, true) {
                return Err(err("pdo", format!("no synchronous TPDO maps the {what}")));
            }
        }
        if !has(&layout.tpdo, obj::STATUSWORD, false) {
            return Err(err("pdo", "no TPDO maps the statusword 0x6041"));
        }
        Ok(layout)
    }
}

fn pdo_spec(p: &str, t: &PdoToml, base: PdoSpec, rpdo: bool) -> Result<PdoSpec, ConfigError> {
    let k = |s: &str| format!("{p}.{s}");
    let enabled = t.enabled.unwrap_or(true);
    if !enabled {
        return Ok(PdoSpec::DISABLED);
    }
    let tt = t
        .transmission_type
        .map_or(Ok(base.transmission_type), |v| {
            let ok = if rpdo {
                matches!(v, 1 | 254 | 255)
            } else {
                (1..=240).contains(&v) || v == 254 || v == 255
            };
            if ok {
                Ok(v as u8)
            } else if rpdo {
                Err(err(
                    k("transmission_type"),
                    format!("{v}: allowed 1, 254, 255 (Elmo RPDOs)"),
                ))
            } else {
                Err(err(
                    k("transmission_type"),
                    format!("{v}: allowed 1–240, 254, 255"),
                ))
            }
        })?;
    let cob_id = match t.cob_id {
        None => base.cob_id,
        Some(c) if (0x001..=0x7FF).contains(&c) => Some(c),
        Some(c) => {
            return Err(err(
                k("cob_id"),
                format!("0x{c:X}: an 11-bit COB-ID, allowed 0x001–0x7FF"),
            ))
        }
    };
    let inhibit = match t.inhibit_100us {
        None => base.inhibit_100us,
        Some(v) => Some(range_u(&k("inhibit_100us"), Some(v), 0, 0, 65535, "×100 µs")? as u16),
    };
    let event = match t.event_timer_ms {
        None => base.event_timer_ms,
        Some(v) => Some(range_u(&k("event_timer_ms"), Some(v), 0, 0, 65535, "ms")? as u16),
    };
    let mapping = match &t.map {
        None if base.enabled => base.mapping,
        None => {
            return Err(err(
                k("map"),
                "missing: a PDO that is enabled needs its mapping",
            ))
        }
        Some(list) => {
            let mut entries = Vec::new();
            for (i, s) in list.iter().enumerate() {
                let e = parse_entry(s).ok_or_else(|| {
                    err(
                        format!("{p}.map[{i}]"),
                        format!("\"{s}\": expected \"0xIIII:SS/BITS\", bits 1–64"),
                    )
                })?;
                if let Some((_, b)) = KNOWN_BITS.iter().find(|(ix, _)| *ix == e.index) {
                    if e.bits != *b {
                        return Err(err(
                            format!("{p}.map[{i}]"),
                            format!("0x{:04X} is {b} bit, not {}", e.index, e.bits),
                        ));
                    }
                }
                if rpdo && e.index != obj::CONTROLWORD && e.index != obj::TARGET_TORQUE {
                    return Err(err(
                        format!("{p}.map[{i}]"),
                        format!("0x{:04X}: an RPDO may map only 0x6040 and 0x6071 (what the master sends)", e.index),
                    ));
                }
                entries.push(e);
            }
            PdoMapping::new(&entries).map_err(|e| err(k("map"), e.to_string()))?
        }
    };
    Ok(PdoSpec {
        enabled,
        cob_id,
        transmission_type: tt,
        inhibit_100us: inhibit,
        event_timer_ms: event,
        mapping,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
[defaults]
kt_nm_per_a = 0.1
efficiency = 0.9
encoder_counts_per_rev = 4096
[[drive]]
joint = "hip_yaw"
node = 1
[[drive]]
node = 2
direction = -1
[[drive]]
node = 3
"#;

    #[test]
    fn defaults_give_canopen_md_layout() {
        let l = parse_str(BASE).unwrap();
        assert_eq!(l.master.n_drives(), 3);
        assert_eq!(l.joints, vec!["hip_yaw", "drive[1]", "drive[2]"]);
        let d = l.master.drives[1].unwrap();
        assert_eq!(d.layout, PdoLayout::default());
        assert_eq!(d.scaling.direction, -1.0);
        assert_eq!(d.scaling.counts_per_joint_rev, 4096.0 * 160.0);
        assert_eq!(d.velocity_counts_per_joint_rev, None);
        assert_eq!(d.velocity_counts_per_rev(), 4096.0 * 160.0);
        assert_eq!(l.master.missed_cycle_tolerance, 3);
        assert_eq!(l.master.sync_period_us, 1000);
    }

    #[test]
    fn separate_velocity_sensor_of_the_bench() {
        // scenarios/paper-experiment.bench.toml: 0x6064 from a 16-bit joint resolver, 0x606C
        // from a 14-bit motor resolver through the 160:1 gear.
        let text = BASE.replace(
            "encoder_counts_per_rev = 4096",
            "encoder_counts_per_rev = 65536\nencoder_on = \"joint\"\nvelocity_counts_per_rev = 16384\nvelocity_encoder_on = \"motor\"",
        );
        let l = parse_str(&text).unwrap();
        for d in l.master.drives() {
            assert_eq!(d.scaling.counts_per_joint_rev, 65_536.0);
            assert_eq!(d.velocity_counts_per_joint_rev, Some(16_384.0 * 160.0));
        }
        let d = l.master.drives[1].unwrap(); // direction −1
        let tau = core::f64::consts::TAU;
        assert!((d.velocity_rad_s(16_384 * 160) + tau).abs() < 1e-12);
        assert!((d.scaling.position_rad(65_536) + tau).abs() < 1e-12);
        // The shaft defaults to encoder_on; a drive overrides the count alone.
        let text = format!("{BASE}\n[[drive]]\nnode = 4\nvelocity_counts_per_rev = 1024");
        let l = parse_str(&text).unwrap();
        assert_eq!(
            l.master.drives[3].unwrap().velocity_counts_per_joint_rev,
            Some(1024.0 * 160.0)
        );
        assert_eq!(
            l.master.drives[0].unwrap().velocity_counts_per_joint_rev,
            None
        );
        for (extra, key, text) in [
            (
                "velocity_counts_per_rev = 0",
                "drive[3].velocity_counts_per_rev",
                "(0, 2147483647] count/rev",
            ),
            (
                "velocity_counts_per_rev = -5.0",
                "drive[3].velocity_counts_per_rev",
                "count/rev",
            ),
            (
                "velocity_encoder_on = \"wheel\"",
                "drive[3].velocity_encoder_on",
                "\"motor\", \"joint\"",
            ),
            (
                "velocity_counts_per_rev = 2e9\nvelocity_encoder_on = \"motor\"",
                "drive[3].velocity_counts_per_rev",
                "per joint revolution",
            ),
        ] {
            let e = parse_str(&format!("{BASE}\n[[drive]]\nnode = 4\n{extra}")).unwrap_err();
            assert_eq!(e.key, key, "{extra}: {e}");
            assert!(e.to_string().contains(text), "{extra}: {e}");
        }
    }

    #[test]
    fn errors_name_key_unit_range() {
        let cases = [
            (
                "[[drive]]\nnode = 4\nefficiency = 1.2",
                "drive[3].efficiency",
                "(0, 1]",
            ),
            ("[[drive]]\nnode = 0", "drive[3].node", "1–127"),
            ("[[drive]]\nnode = 1", "drive[3].node", "another drive"),
            (
                "[master]\nsync_period_us = 10",
                "master.sync_period_us",
                "250–100000 µs",
            ),
            (
                "[master]\nmissed_cycle_tolerance = 5000",
                "master.missed_cycle_tolerance",
                "cycles",
            ),
            (
                "[pdo.rpdo1]\ntransmission_type = 5",
                "pdo.rpdo1.transmission_type",
                "1, 254, 255",
            ),
            (
                "[pdo.tpdo1]\nmap = [\"0x6064:00/16\", \"0x606C:00/32\"]",
                "pdo.tpdo1.map[0]",
                "32 bit",
            ),
            (
                "[pdo.tpdo1]\nmap = [\"0x6064:00/32\"]",
                "pdo",
                "velocity actual",
            ),
            (
                "[pdo.rpdo1]\nmap = [\"0x6040:00/16\", \"0x6060:00/8\"]",
                "pdo.rpdo1.map[1]",
                "only 0x6040 and 0x6071",
            ),
            (
                "[pdo.tpdo2]\nmap = [\"6041/16\"]",
                "pdo.tpdo2.map[0]",
                "0xIIII:SS/BITS",
            ),
        ];
        for (extra, key, text) in cases {
            let e = parse_str(&format!("{BASE}\n{extra}")).unwrap_err();
            assert!(e.key.ends_with(key) || e.key == key, "{extra}: {e}");
            assert!(e.to_string().contains(text), "{extra}: {e}");
        }
        let e = parse_str("[[drive]]\nnode = 1\n").unwrap_err();
        assert!(
            e.to_string().contains("efficiency") && e.to_string().contains("required"),
            "{e}"
        );
        let e = parse_str(&format!("{BASE}\n[master]\nbogus = 1")).unwrap_err();
        assert!(e.to_string().contains("bogus"), "{e}");
    }
}
