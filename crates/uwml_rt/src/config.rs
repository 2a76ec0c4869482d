//! The runtime's TOML configuration, validated once before anything moves.
//!
//! Every error names the file, the key (with the joint index for per-joint arrays), the unit and
//! the allowed range, so an operator can fix the file without reading code. The drive section
//! (`[drives]`: nodes, PDO layout, scaling, heartbeats, missed-cycle tolerance N) is the CANopen
//! master's configuration and is validated by `uwml_canopen`; this module validates the rest.

use std::path::{Path, PathBuf};

use toml::{Table, Value};
use uwml_core::control::{AfsmcParams, AnyParams, AstSmcEsoParams, SmcEsoParams, SmcParams};

use crate::gains_file;

/// A configuration error: `FILE: key: message (unit, allowed range)`.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    /// The file.
    pub file: PathBuf,
    /// The key, dotted (`limits.tau_max_nm[2]`), or empty for a whole-file error.
    pub key: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl std::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}: {}", self.file.display(), self.message)
        } else {
            write!(f, "{}: {}: {}", self.file.display(), self.key, self.message)
        }
    }
}

impl std::error::Error for ConfigError {}

/// The controller run by the loop: the core's one table of controller names
/// ([`uwml_core::control::ControllerKind`]; `kind` is its [`ControllerKind::name`]).
pub use uwml_core::control::ControllerKind;

/// `[controller]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig {
    /// Which controller.
    pub kind: ControllerKind,
    /// The gains (`gains = "table6"` (default) | `"table3"` | `{ file = "PATH" }` | an inline
    /// `[controller.gains]` table, read by [`crate::gains_file`]); `h`, `delay_periods` and
    /// `tau_max` are set from this file when the controller is built.
    pub gains: AnyParams,
    /// Observer bandwidth ω0 [rad/s] (`None` = the parameter set's own).
    pub omega0: Option<f64>,
    /// Nominal model compensated: the underwater one (drag, buoyancy, seal, oil at the
    /// configured depth and temperature) or the rigid body alone.
    pub underwater_nominal: bool,
}

/// `[trajectory]`: approach and gait.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectoryConfig {
    /// Duration of the quintic approach from the measured pose to q_ref(0) [s].
    pub approach_s: f64,
    /// Rest at q_ref(0) after the approach, before the gait starts [s].
    pub settle_s: f64,
    /// Gait cycles to run (each T = 8 s) when no `--duration` is given.
    pub gait_cycles: f64,
}

/// `[limits]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimitsConfig {
    /// Symmetric joint torque limit [N·m] (the controller's `tau_max`; also what the RPDO can carry).
    pub tau_max_nm: [f64; 3],
    /// Lower joint position limits [rad].
    pub q_min_rad: [f64; 3],
    /// Upper joint position limits [rad].
    pub q_max_rad: [f64; 3],
    /// Joint speed limits [rad/s].
    pub dq_max_rad_s: [f64; 3],
}

/// `[environment]`: run-time inputs of the underwater nominal model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvironmentConfig {
    /// Water depth of the leg [m].
    pub depth_m: f64,
    /// Compensation-oil temperature [°C].
    pub oil_temperature_c: f64,
}

impl EnvironmentConfig {
    /// Ambient pressure at the depth [MPa]: atmosphere plus a seawater column
    /// (ρ = 1025 kg/m³, g = 9.81 m/s²), the input of the underwater models.
    pub fn pressure_mpa(&self) -> f64 {
        0.101_325 + 1025.0 * 9.81 * self.depth_m * 1e-6
    }
}

/// `[run]`: timing and host.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunConfig {
    /// Control period = SYNC period [µs].
    pub period_us: u32,
    /// Compute deadline after SYNC [µs]; `None` = derived from the PDO layout.
    pub deadline_us: Option<u32>,
    /// SCHED_FIFO priority requested (1–99).
    pub realtime_priority: i32,
    /// CPU the loop's thread is pinned to (an isolated core on the target); `None` = not pinned.
    pub cpu: Option<usize>,
    /// Seconds the loop keeps producing SYNC after the safe state or a requested stop [s], so
    /// the drives' state and the held leg stay observed (and lock-step plants keep stepping).
    pub post_stop_s: f64,
    /// Timeout of the boot (NMT, SDO configuration, enable) [s].
    pub boot_timeout_s: f64,
    /// CPU idle exit latency requested while running in real time [µs] (PM QoS,
    /// `/dev/cpu_dma_latency`; 0 = CPUs poll instead of halting); `None` = no request.
    pub cpu_latency_us: Option<u32>,
    /// Hybrid wake-up: sleep to each SYNC time minus this margin, then spin to it [µs]
    /// (0 = plain absolute sleep).
    pub wake_spin_us: u32,
}

/// `[safety]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyConfig {
    /// N: consecutive missed cycles held before "lost feedback" (`None` = the drive section's).
    pub missed_cycle_tolerance: Option<u32>,
}

/// The whole runtime configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct RtConfig {
    /// Where it came from (for messages and relative paths).
    pub file: PathBuf,
    /// `[run]`.
    pub run: RunConfig,
    /// `[controller]`.
    pub controller: ControllerConfig,
    /// `[trajectory]`.
    pub trajectory: TrajectoryConfig,
    /// `[limits]`.
    pub limits: LimitsConfig,
    /// `[environment]`.
    pub environment: EnvironmentConfig,
    /// `[safety]`.
    pub safety: SafetyConfig,
    /// `[drives]`, as given, for the CANopen master's own parser and validation.
    pub drives: Table,
}

struct Ctx<'a> {
    file: &'a Path,
}

impl Ctx<'_> {
    fn err(&self, key: &str, message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: self.file.to_path_buf(),
            key: key.to_string(),
            message: message.into(),
        }
    }

    fn table<'t>(
        &self,
        root: &'t Table,
        key: &str,
        required: bool,
    ) -> Result<Option<&'t Table>, ConfigError> {
        match root.get(key) {
            None if required => Err(self.err(key, "missing table")),
            None => Ok(None),
            Some(Value::Table(t)) => Ok(Some(t)),
            Some(_) => Err(self.err(key, "must be a table ([section])")),
        }
    }

    fn unknown_keys(&self, section: &str, t: &Table, known: &[&str]) -> Result<(), ConfigError> {
        for k in t.keys() {
            if !known.contains(&k.as_str()) {
                return Err(self.err(
                    &format!("{section}.{k}"),
                    format!("unknown key; allowed: {}", known.join(", ")),
                ));
            }
        }
        Ok(())
    }

    fn num(v: &Value) -> Option<f64> {
        match v {
            Value::Float(x) => Some(*x),
            Value::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }

    /// A float in [lo, hi] (or (lo, hi] with `open_lo`).
    #[allow(clippy::too_many_arguments)]
    fn float(
        &self,
        t: &Table,
        section: &str,
        key: &str,
        unit: &str,
        lo: f64,
        hi: f64,
        open_lo: bool,
        default: Option<f64>,
    ) -> Result<f64, ConfigError> {
        let full = format!("{section}.{key}");
        let range = || format!("{}{lo}, {hi}] {unit}", if open_lo { "(" } else { "[" });
        let v = match t.get(key) {
            None => {
                return default
                    .ok_or_else(|| self.err(&full, format!("missing; allowed {}", range())))
            }
            Some(v) => Self::num(v)
                .ok_or_else(|| self.err(&full, format!("must be a number in {}", range())))?,
        };
        if !v.is_finite() || v > hi || v < lo || (open_lo && v == lo) {
            return Err(self.err(
                &full,
                format!(
                    "{} {unit} is outside the allowed range {}",
                    short(v),
                    range()
                ),
            ));
        }
        Ok(v)
    }

    // The key, its unit and its range travel together so the error can name all of them.
    #[allow(clippy::too_many_arguments)]
    fn int(
        &self,
        t: &Table,
        section: &str,
        key: &str,
        unit: &str,
        lo: i64,
        hi: i64,
        default: Option<i64>,
    ) -> Result<i64, ConfigError> {
        let full = format!("{section}.{key}");
        let v = match t.get(key) {
            None => {
                return default.ok_or_else(|| {
                    self.err(&full, format!("missing; allowed integer {lo}–{hi} {unit}"))
                })
            }
            Some(Value::Integer(i)) => *i,
            Some(_) => return Err(self.err(&full, format!("must be an integer {lo}–{hi} {unit}"))),
        };
        if v < lo || v > hi {
            return Err(self.err(
                &full,
                format!("{v} {unit} is outside the allowed range {lo}–{hi} {unit}"),
            ));
        }
        Ok(v)
    }

    #[allow(clippy::too_many_arguments)]
    fn vec3(
        &self,
        t: &Table,
        section: &str,
        key: &str,
        unit: &str,
        lo: f64,
        hi: f64,
        open_lo: bool,
        default: Option<[f64; 3]>,
    ) -> Result<[f64; 3], ConfigError> {
        let full = format!("{section}.{key}");
        let range = format!("{}{lo}, {hi}] {unit}", if open_lo { "(" } else { "[" });
        let arr = match t.get(key) {
            None => {
                return default.ok_or_else(|| {
                    self.err(
                        &full,
                        format!("missing; expected 3 numbers (joints 1–3) in {range}"),
                    )
                })
            }
            Some(Value::Array(a)) => a,
            Some(_) => {
                return Err(self.err(
                    &full,
                    format!("must be an array of 3 numbers (joints 1–3) in {range}"),
                ))
            }
        };
        if arr.len() != 3 {
            return Err(self.err(
                &full,
                format!("has {} entries; expected 3 (joints 1–3)", arr.len()),
            ));
        }
        let mut out = [0.0; 3];
        for (j, v) in arr.iter().enumerate() {
            let key_j = format!("{full}[{j}]");
            let x = Self::num(v).ok_or_else(|| {
                self.err(
                    &key_j,
                    format!("joint {}: must be a number in {range}", j + 1),
                )
            })?;
            if !x.is_finite() || x > hi || x < lo || (open_lo && x == lo) {
                return Err(self.err(
                    &key_j,
                    format!(
                        "joint {}: {} {unit} is outside the allowed range {range}",
                        j + 1,
                        short(x)
                    ),
                ));
            }
            out[j] = x;
        }
        Ok(out)
    }
}

/// Keys of each section, for the unknown-key check (a typo must not silently fall back to a default).
const RUN_KEYS: &[&str] = &[
    "period_us",
    "deadline_us",
    "realtime_priority",
    "cpu",
    "post_stop_s",
    "boot_timeout_s",
    "cpu_latency_us",
    "wake_spin_us",
];
const CONTROLLER_KEYS: &[&str] = &["kind", "gains", "omega0", "delay_periods", "nominal"];
const TRAJ_KEYS: &[&str] = &["approach_s", "settle_s", "gait_cycles"];
const LIMIT_KEYS: &[&str] = &["tau_max_nm", "q_min_rad", "q_max_rad", "dq_max_rad_s"];
const ENV_KEYS: &[&str] = &["depth_m", "oil_temperature_c"];
const SAFETY_KEYS: &[&str] = &["missed_cycle_tolerance"];
const TOP_KEYS: &[&str] = &[
    "run",
    "controller",
    "trajectory",
    "limits",
    "environment",
    "safety",
    "drives",
];

/// Table 6 of `kind` (the runtime's default gains).
pub fn table6(kind: ControllerKind) -> AnyParams {
    match kind {
        ControllerKind::AstSmcEso => AnyParams::AstSmcEso(AstSmcEsoParams::table6()),
        ControllerKind::SmcEso => AnyParams::SmcEso(SmcEsoParams::table6()),
        ControllerKind::Smc => AnyParams::Smc(SmcParams::table6()),
        ControllerKind::Afsmc => AnyParams::Afsmc(AfsmcParams::table6()),
    }
}

/// `[controller] gains`: `"table6"` (default), `"table3"` (ASTSMC-ESO only), `{ file = "PATH" }`
/// (a gains file, relative to this configuration file, whose `controller` must be `kind`) or an
/// inline `[controller.gains]` table of the gains themselves.
fn controller_gains(
    c: &Ctx<'_>,
    kind: ControllerKind,
    v: Option<&Value>,
) -> Result<AnyParams, ConfigError> {
    const ALLOWED: &str = "allowed \"table6\" (the paper's experiment gains), \"table3\" (ASTSMC-ESO's simulation gains), { file = \"PATH\" } (a gains file) or a [controller.gains] table of gains";
    match v {
        None => Ok(table6(kind)),
        Some(Value::String(s)) if s == "table6" => Ok(table6(kind)),
        Some(Value::String(s)) if s == "table3" => match kind {
            ControllerKind::AstSmcEso => Ok(AnyParams::AstSmcEso(AstSmcEsoParams::table3())),
            _ => Err(c.err(
                "controller.gains",
                format!(
                    "\"table3\" exists only for \"astsmc-eso\", not {:?}; {ALLOWED}",
                    kind.name()
                ),
            )),
        },
        Some(Value::Table(t)) if t.contains_key("file") => {
            if t.len() != 1 {
                return Err(c.err(
                    "controller.gains",
                    "{ file = \"PATH\" } takes no other key (the gains are in the file)",
                ));
            }
            let rel = match t.get("file") {
                Some(Value::String(p)) => p,
                _ => return Err(c.err("controller.gains.file", "must be a string (a path)")),
            };
            let path = c.file.parent().unwrap_or(Path::new("")).join(rel);
            // Bounded like the configuration itself: `file = "/dev/zero"` must not read until
            // memory runs out.
            let text = read_input(&path).map_err(|e| {
                let why = e.strip_prefix("cannot read: ").unwrap_or(&e);
                c.err(
                    "controller.gains.file",
                    format!("cannot read {}: {why}", path.display()),
                )
            })?;
            gains_file::read_text(&text, Some(kind), table6)
                .map_err(|e| c.err("controller.gains.file", format!("{}: {e}", path.display())))
        }
        Some(Value::Table(t)) => gains_file::apply_gains(&table6(kind), t, "controller.gains")
            .map_err(|e| c.err(&e.key, e.message)),
        Some(_) => Err(c.err("controller.gains", ALLOWED)),
    }
}

impl RtConfig {
    /// Read and validate `path`.
    pub fn load(path: &Path) -> Result<RtConfig, ConfigError> {
        let text = read_input(path).map_err(|message| ConfigError {
            file: path.to_path_buf(),
            key: String::new(),
            message,
        })?;
        RtConfig::parse(&text, path)
    }

    /// Validate the TOML `text` (named `file` in messages).
    pub fn parse(text: &str, file: &Path) -> Result<RtConfig, ConfigError> {
        let c = Ctx { file };
        let root: Table = text
            .parse()
            .map_err(|e: toml::de::Error| c.err("", format!("not valid TOML: {e}")))?;
        for k in root.keys() {
            if !TOP_KEYS.contains(&k.as_str()) {
                return Err(c.err(
                    k,
                    format!("unknown section; allowed: {}", TOP_KEYS.join(", ")),
                ));
            }
        }
        let empty = Table::new();

        let t = c.table(&root, "run", false)?.unwrap_or(&empty);
        c.unknown_keys("run", t, RUN_KEYS)?;
        let period_us = c.int(t, "run", "period_us", "µs", 250, 10_000, Some(1000))? as u32;
        let deadline = c.int(
            t,
            "run",
            "deadline_us",
            "µs",
            0,
            i64::from(period_us) - 1,
            Some(0),
        )? as u32;
        let run = RunConfig {
            period_us,
            deadline_us: (deadline > 0).then_some(deadline),
            realtime_priority: c.int(t, "run", "realtime_priority", "", 1, 99, Some(80))? as i32,
            cpu: match c.int(
                t,
                "run",
                "cpu",
                "(CPU index; -1 = not pinned)",
                -1,
                1023,
                Some(-1),
            )? {
                -1 => None,
                n => Some(n as usize),
            },
            post_stop_s: c.float(t, "run", "post_stop_s", "s", 0.0, 60.0, false, Some(2.0))?,
            boot_timeout_s: c.float(
                t,
                "run",
                "boot_timeout_s",
                "s",
                0.0,
                120.0,
                true,
                Some(10.0),
            )?,
            cpu_latency_us: match c.int(
                t,
                "run",
                "cpu_latency_us",
                "µs (-1 = no request)",
                -1,
                10_000,
                Some(-1),
            )? {
                -1 => None,
                n => Some(n as u32),
            },
            // At most half a period: the loop must still sleep most of the cycle.
            wake_spin_us: c.int(
                t,
                "run",
                "wake_spin_us",
                "µs",
                0,
                i64::from(period_us / 2),
                Some(0),
            )? as u32,
        };

        let t = c.table(&root, "controller", true)?.unwrap_or(&empty);
        c.unknown_keys("controller", t, CONTROLLER_KEYS)?;
        let kind = match t.get("kind") {
            // The configuration names exactly (lower case), as they always were accepted.
            Some(Value::String(s)) => match ControllerKind::ALL.into_iter().find(|k| k.name() == s)
            {
                Some(k) => k,
                None => {
                    let allowed: Vec<String> = ControllerKind::ALL
                        .iter()
                        .map(|k| format!("{:?}", k.name()))
                        .collect();
                    return Err(c.err(
                        "controller.kind",
                        format!("{s:?}: allowed {}", allowed.join(", ")),
                    ));
                }
            },
            None => {
                return Err(c.err(
                    "controller.kind",
                    "missing; allowed \"astsmc-eso\", \"smc-eso\", \"smc\", \"afsmc\"",
                ))
            }
            Some(_) => return Err(c.err("controller.kind", "must be a string")),
        };
        let gains = controller_gains(&c, kind, t.get("gains"))?;
        // The bus applies a setpoint at the next SYNC: a controller assuming no delay would
        // compensate the wrong torque in its observer (docs/discretisation.md).
        c.int(t, "controller", "delay_periods", "periods", 1, 1, Some(1))?;
        let omega0 = match t.get("omega0") {
            None => None,
            // A tuned ω0 must not be overridden silently by a key of the same file.
            Some(_) if matches!(t.get("gains"), Some(Value::Table(_))) => {
                return Err(c.err(
                    "controller.omega0",
                    "the gains file (or [controller.gains]) sets the gains: remove omega0 here",
                ))
            }
            Some(_) => {
                Some(c.float(t, "controller", "omega0", "rad/s", 0.0, 1000.0, true, None)?)
            }
        };
        let underwater_nominal = match t.get("nominal") {
            None => true,
            Some(Value::String(s)) if s == "underwater" => true,
            Some(Value::String(s)) if s == "rigid" => false,
            Some(_) => {
                return Err(c.err(
                    "controller.nominal",
                    "allowed \"underwater\" (default) or \"rigid\"",
                ))
            }
        };
        let controller = ControllerConfig {
            kind,
            gains,
            omega0,
            underwater_nominal,
        };

        let t = c.table(&root, "trajectory", false)?.unwrap_or(&empty);
        c.unknown_keys("trajectory", t, TRAJ_KEYS)?;
        let trajectory = TrajectoryConfig {
            approach_s: c.float(
                t,
                "trajectory",
                "approach_s",
                "s",
                0.1,
                120.0,
                false,
                Some(3.0),
            )?,
            settle_s: c.float(
                t,
                "trajectory",
                "settle_s",
                "s",
                0.0,
                60.0,
                false,
                Some(0.5),
            )?,
            gait_cycles: c.float(
                t,
                "trajectory",
                "gait_cycles",
                "cycles of 8 s",
                0.0,
                1e6,
                true,
                Some(1.0),
            )?,
        };

        let t = c.table(&root, "limits", true)?.unwrap_or(&empty);
        c.unknown_keys("limits", t, LIMIT_KEYS)?;
        let pi = std::f64::consts::PI;
        let limits = LimitsConfig {
            tau_max_nm: c.vec3(t, "limits", "tau_max_nm", "N·m", 0.0, 10_000.0, true, None)?,
            q_min_rad: c.vec3(t, "limits", "q_min_rad", "rad", -pi, pi, false, None)?,
            q_max_rad: c.vec3(t, "limits", "q_max_rad", "rad", -pi, pi, false, None)?,
            dq_max_rad_s: c.vec3(t, "limits", "dq_max_rad_s", "rad/s", 0.0, 50.0, true, None)?,
        };
        for j in 0..3 {
            if limits.q_min_rad[j] >= limits.q_max_rad[j] {
                return Err(c.err(
                    &format!("limits.q_min_rad[{j}]"),
                    format!(
                        "joint {}: q_min {} rad must be below q_max {} rad",
                        j + 1,
                        limits.q_min_rad[j],
                        limits.q_max_rad[j]
                    ),
                ));
            }
        }

        let t = c.table(&root, "environment", false)?.unwrap_or(&empty);
        c.unknown_keys("environment", t, ENV_KEYS)?;
        let environment = EnvironmentConfig {
            depth_m: c.float(
                t,
                "environment",
                "depth_m",
                "m",
                0.0,
                11_000.0,
                false,
                Some(0.0),
            )?,
            oil_temperature_c: c.float(
                t,
                "environment",
                "oil_temperature_c",
                "°C",
                -5.0,
                120.0,
                false,
                Some(20.0),
            )?,
        };

        let t = c.table(&root, "safety", false)?.unwrap_or(&empty);
        c.unknown_keys("safety", t, SAFETY_KEYS)?;
        let safety = SafetyConfig {
            missed_cycle_tolerance: match t.get("missed_cycle_tolerance") {
                None => None,
                Some(_) => Some(c.int(
                    t,
                    "safety",
                    "missed_cycle_tolerance",
                    "cycles",
                    0,
                    1000,
                    None,
                )? as u32),
            },
        };

        let drives = c
            .table(&root, "drives", false)?
            .cloned()
            .unwrap_or_default();
        Ok(RtConfig {
            file: file.to_path_buf(),
            run,
            controller,
            trajectory,
            limits,
            environment,
            safety,
            drives,
        })
    }

    /// An error about this file's `key`.
    pub fn error(&self, key: &str, message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: self.file.clone(),
            key: key.to_string(),
            message: message.into(),
        }
    }
}

/// A number for a message: plain when short, else in exponent form (`1e300`, not 301 digits).
pub fn short(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (x.abs() >= 1e-4 && x.abs() < 1e7) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

pub use uwml_gains::MAX_INPUT_BYTES;

/// Read a text input file of at most [`MAX_INPUT_BYTES`] (`uwml_gains::read_input`); the error
/// says why (without the path, which the caller's message names).
pub fn read_input(path: &Path) -> Result<String, String> {
    uwml_gains::read_input(path).map_err(|e| format!("cannot read: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) const MINIMAL: &str = r#"
[controller]
kind = "astsmc-eso"
[limits]
tau_max_nm = [200, 400, 300]
q_min_rad = [-1, -0.5, -1.5]
q_max_rad = [1, 1.5, 0.5]
dq_max_rad_s = [3, 3, 3]
"#;

    fn parse(s: &str) -> Result<RtConfig, ConfigError> {
        RtConfig::parse(s, Path::new("x.toml"))
    }

    #[test]
    fn huge_and_tiny_numbers_print_short_in_messages() {
        let e = RtConfig::parse("[run]\npost_stop_s = 1e300\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("1e300 s"), "{e}");
        assert!(e.len() < 200, "{e}");
        assert_eq!(short(0.5), "0.5");
        assert_eq!(short(1e-300), "1e-300");
    }

    #[test]
    fn minimal_config_has_defaults() {
        let c = parse(MINIMAL).unwrap();
        assert_eq!(c.run.period_us, 1000);
        assert_eq!(c.run.deadline_us, None);
        assert_eq!((c.run.cpu_latency_us, c.run.wake_spin_us), (None, 0));
        let c = parse(&format!(
            "[run]\ncpu_latency_us = 0\nwake_spin_us = 150\n{MINIMAL}"
        ))
        .unwrap();
        assert_eq!((c.run.cpu_latency_us, c.run.wake_spin_us), (Some(0), 150));
        assert_eq!(c.controller.kind, ControllerKind::AstSmcEso);
        assert_eq!(c.limits.tau_max_nm, [200.0, 400.0, 300.0]);
        assert_eq!(c.environment.depth_m, 0.0);
        assert!(c.drives.is_empty());
    }

    fn expect_err(s: &str, key: &str, needle: &str) {
        let e = parse(s).unwrap_err();
        let msg = e.to_string();
        assert_eq!(e.key, key, "{msg}");
        assert!(msg.starts_with("x.toml: "), "{msg}");
        assert!(msg.contains(needle), "{msg} should contain {needle:?}");
    }

    #[test]
    fn errors_name_file_key_unit_and_range() {
        expect_err(
            &MINIMAL.replace("[200, 400, 300]", "[200, -1, 300]"),
            "limits.tau_max_nm[1]",
            "N·m is outside the allowed range (0, 10000] N·m",
        );
        expect_err(
            &MINIMAL.replace("[200, 400, 300]", "[200, 400]"),
            "limits.tau_max_nm",
            "expected 3",
        );
        expect_err(
            &MINIMAL.replace("[200, 400, 300]", "\"big\""),
            "limits.tau_max_nm",
            "array of 3 numbers",
        );
        expect_err(
            &MINIMAL.replace("[3, 3, 3]", "[3, nan, 3]"),
            "limits.dq_max_rad_s[1]",
            "rad/s",
        );
        expect_err(
            &MINIMAL.replace("q_max_rad = [1,", "q_max_rad = [-2,"),
            "limits.q_min_rad[0]",
            "must be below q_max",
        );
        expect_err(
            &MINIMAL.replace("astsmc-eso", "pid"),
            "controller.kind",
            "allowed",
        );
        expect_err(
            &format!("[run]\nperiod_us = 50\n{MINIMAL}"),
            "run.period_us",
            "250–10000 µs",
        );
        expect_err(
            &format!("[run]\nperiod_us = 1000\ndeadline_us = 1000\n{MINIMAL}"),
            "run.deadline_us",
            "0–999 µs",
        );
        expect_err(
            &format!("[run]\ncpu_latency_us = -2\n{MINIMAL}"),
            "run.cpu_latency_us",
            "-1–10000 µs",
        );
        expect_err(
            &format!("[run]\ncpu_latency_us = 1.5\n{MINIMAL}"),
            "run.cpu_latency_us",
            "must be an integer",
        );
        expect_err(
            &format!("[run]\nwake_spin_us = 501\n{MINIMAL}"),
            "run.wake_spin_us",
            "0–500 µs",
        );
        expect_err(
            &format!("[run]\nperiod_us = 2000\nwake_spin_us = 1001\n{MINIMAL}"),
            "run.wake_spin_us",
            "0–1000 µs",
        );
        expect_err(
            &format!("[run]\nperiodus = 1000\n{MINIMAL}"),
            "run.periodus",
            "unknown key",
        );
        expect_err(
            &format!("{MINIMAL}\n[environment]\ndepth_m = -3\n"),
            "environment.depth_m",
            "m is outside",
        );
        expect_err(
            &format!("{MINIMAL}\n[safety]\nmissed_cycle_tolerance = -1\n"),
            "safety.missed_cycle_tolerance",
            "0–1000 cycles",
        );
        expect_err(
            &MINIMAL.replace(
                "kind = \"astsmc-eso\"",
                "kind = \"astsmc-eso\"\ndelay_periods = 0",
            ),
            "controller.delay_periods",
            "1–1 periods",
        );
        expect_err(&format!("{MINIMAL}\n[bogus]\n"), "bogus", "unknown section");
        expect_err("[controller\n", "", "not valid TOML");
        expect_err("[limits]\n", "controller", "missing table");
    }

    #[test]
    fn missing_file_is_an_error_naming_it() {
        let e = RtConfig::load(Path::new("/nonexistent/rt.toml")).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("/nonexistent/rt.toml: cannot read"),
            "{e}"
        );
    }

    #[test]
    fn controller_gains_choices() {
        use uwml_core::control::AstSmcEsoParams;
        let with = |g: &str| {
            MINIMAL.replace(
                "kind = \"astsmc-eso\"",
                &format!("kind = \"astsmc-eso\"\n{g}"),
            )
        };
        let c = parse(MINIMAL).unwrap();
        assert_eq!(
            c.controller.gains,
            AnyParams::AstSmcEso(AstSmcEsoParams::table6())
        );
        let c = parse(&with("gains = \"table3\"")).unwrap();
        assert_eq!(
            c.controller.gains,
            AnyParams::AstSmcEso(AstSmcEsoParams::table3())
        );
        expect_err(
            &with("gains = \"table3\"").replace("astsmc-eso", "smc"),
            "controller.gains",
            "exists only for \"astsmc-eso\"",
        );
        expect_err(
            &with("gains = \"table9\""),
            "controller.gains",
            "allowed \"table6\"",
        );

        // A gains file, relative to the configuration file.
        let dir = std::env::temp_dir().join(format!("uwml-rt-gains-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut tuned = AstSmcEsoParams::table6();
        tuned.k10 = [11.0, 21.0, 9.5];
        tuned.omega0 = 70.0;
        let text = gains_file::to_text(&AnyParams::AstSmcEso(tuned), "test");
        std::fs::write(dir.join("g.toml"), &text).unwrap();
        let cfg_path = dir.join("rt.toml");
        let cfg = with("gains = { file = \"g.toml\" }");
        let c = RtConfig::parse(&cfg, &cfg_path).unwrap();
        assert_eq!(c.controller.gains, AnyParams::AstSmcEso(tuned));
        // the file's controller must be `kind`
        let e = RtConfig::parse(&cfg.replace("astsmc-eso", "smc-eso"), &cfg_path).unwrap_err();
        assert_eq!(e.key, "controller.gains.file", "{e}");
        assert!(
            e.to_string().contains("the gains are for \"astsmc-eso\""),
            "{e}"
        );
        // a file carrying a loop field is refused
        std::fs::write(
            dir.join("g.toml"),
            text.replace("[gains]\n", "[gains]\ntau_max = 5\n"),
        )
        .unwrap();
        let e = RtConfig::parse(&cfg, &cfg_path).unwrap_err();
        assert!(e.to_string().contains("gains.tau_max: not a gain"), "{e}");
        let e = RtConfig::parse(&with("gains = { file = \"nope.toml\" }"), &cfg_path).unwrap_err();
        assert!(e.to_string().contains("cannot read"), "{e}");
        // A gains file is bounded like the configuration (before: read whole, so `/dev/zero`
        // read until memory ran out): a valid file padded past the limit is refused by size.
        let pad = format!("# {}\n", "x".repeat(MAX_INPUT_BYTES as usize));
        std::fs::write(dir.join("g.toml"), format!("{pad}{text}")).unwrap();
        let e = RtConfig::parse(&cfg, &cfg_path).unwrap_err();
        assert_eq!(e.key, "controller.gains.file", "{e}");
        assert!(e.to_string().contains("larger than 1 MiB"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();

        // An inline table: the same rules.
        let body = text.split("[gains]\n").nth(1).unwrap();
        let inline = format!("{MINIMAL}\n[controller.gains]\n{body}");
        let c = parse(&inline).unwrap();
        assert_eq!(c.controller.gains, AnyParams::AstSmcEso(tuned));
        expect_err(
            &inline.replace("k10 = [11.0, 21.0, 9.5]", "k10 = [11.0, -1.0, 9.5]"),
            "controller.gains",
            "k10[joint 2]",
        );
        expect_err(
            &format!("{inline}h = 0.002\n"),
            "controller.gains.h",
            "not a gain",
        );
        expect_err(
            &inline.replace(
                "kind = \"astsmc-eso\"",
                "kind = \"astsmc-eso\"\nomega0 = 50",
            ),
            "controller.omega0",
            "remove omega0",
        );
    }
}
