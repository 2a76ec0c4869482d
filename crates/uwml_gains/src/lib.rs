//! # uwml_gains
//!
//! The gains file: one TOML format for a controller's gains, read and written here for both
//! the runtime (`uwml rt`, `[controller] gains = { file = "PATH" }` or an inline
//! `[controller.gains]` table) and the Python API (`AstSmcEsoParams.to_toml` / `from_toml`, ...),
//! so both accept the same files with the same messages (docs/tuning.md, "The gains file").
//! A crate of its own so the Python API has it on every platform, where the Linux runtime
//! (`uwml_rt`) is not built.
//!
//! ```toml
//! controller = "astsmc-eso"      # the runtime's `kind` names (ControllerKind::name)
//! [gains]                        # every gain of that controller, by its Python field name
//! omega0 = 60.0                  # scalars as numbers
//! lambda1 = [400.0, 600.0, 600.0]  # per-joint gains as 3 numbers (joints 1–3), or one number
//! ...
//! ```
//!
//! Gains only: the control period `h`, `observer_init`, `delay_periods` and `tau_max` describe
//! the loop the gains run in, so they come from the scenario (simulation) or the runtime
//! configuration (`[run] period_us`, `[limits] tau_max_nm`), and a file that carries them is
//! refused rather than silently overridden.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

use std::io::Read as _;
use std::path::Path;
use toml::{Table, Value};
use uwml_core::control::{AnyParams, ControllerKind};

/// A gains-file error: the dotted key (`gains.lambda1[2]`, empty for the whole file) and what is
/// wrong and allowed. Callers prefix the file name (or the config key it came from).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GainsError {
    /// The key, dotted, with the joint index for per-joint gains; empty for a whole-file error.
    pub key: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl std::fmt::Display for GainsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.key.is_empty() {
            f.write_str(&self.message)
        } else {
            write!(f, "{}: {}", self.key, self.message)
        }
    }
}

impl std::error::Error for GainsError {}

fn err(key: &str, message: impl Into<String>) -> GainsError {
    GainsError {
        key: key.to_string(),
        message: message.into(),
    }
}

/// One gain of a controller: its Python field name, its unit, and whether it is per joint (3
/// numbers) or a scalar.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GainField {
    /// Field name (as in Python and in the `[gains]` table).
    pub name: &'static str,
    /// Unit, as in the field's documentation.
    pub unit: &'static str,
    /// Per joint (3 numbers) or a scalar.
    pub per_joint: bool,
}

const fn s(name: &'static str, unit: &'static str) -> GainField {
    GainField {
        name,
        unit,
        per_joint: false,
    }
}

const fn j(name: &'static str, unit: &'static str) -> GainField {
    GainField {
        name,
        unit,
        per_joint: true,
    }
}

const ASTSMC_ESO: &[GainField] = &[
    s("omega0", "rad/s"),
    j("lambda1", "1/s"),
    j("k10", "1/s"),
    j("k20", "1/s²"),
    j("alpha0", "rad^½/s^3/2"),
    j("beta0", "rad/s³"),
    j("t_lp", "s"),
    j("a", "1"),
    j("l0", "1"),
    j("rho0", "1/s"),
    j("gamma", "1/s²"),
    j("delta0", "1"),
    j("epsilon", "1"),
];
const SMC_ESO: &[GainField] = &[
    s("omega0", "rad/s"),
    j("lambda1", "1/s"),
    j("lambda2", "1/s"),
    j("lambda_r", "rad/s²"),
    j("delta", "rad/s"),
];
const SMC: &[GainField] = &[
    j("lambda1", "1/s"),
    j("lambda2", "N·m·s/rad"),
    j("lambda_r", "N·m"),
    j("delta", "rad/s"),
];
const AFSMC: &[GainField] = &[
    j("lambda1", "1/s"),
    j("lambda2", "N·m·s/rad"),
    j("gamma", "N·m/rad"),
    j("widths", "rad/s"),
    j("theta_max", "N·m"),
];

/// The fields a parameter set has that are not gains, with where they come from instead.
pub const NOT_GAINS: &[(&str, &str)] = &[
    (
        "h",
        "the control period comes from the scenario or the runtime configuration ([run] period_us)",
    ),
    (
        "observer_init",
        "the observer initialisation comes from the scenario or the runtime",
    ),
    (
        "delay_periods",
        "the actuation delay comes from the scenario or the runtime (1 period over the bus)",
    ),
    (
        "tau_max",
        "the torque limit comes from the scenario or the runtime configuration ([limits] tau_max_nm)",
    ),
];

/// The gains of `kind`, in the order a gains file lists them.
pub fn gain_fields(kind: ControllerKind) -> &'static [GainField] {
    match kind {
        ControllerKind::AstSmcEso => ASTSMC_ESO,
        ControllerKind::SmcEso => SMC_ESO,
        ControllerKind::Smc => SMC,
        ControllerKind::Afsmc => AFSMC,
    }
}

/// A gain's value: a scalar or one per joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GainValue {
    /// A scalar gain.
    Scalar(f64),
    /// A per-joint gain (joints 1–3).
    Joints([f64; 3]),
}

macro_rules! access {
    ($p:expr, $name:expr, $val:ident, { $($s:ident),* }, { $($jf:ident),* }) => {
        match $name {
            $(stringify!($s) => $val!(scalar $p.$s),)*
            $(stringify!($jf) => $val!(joints $p.$jf),)*
            _ => unreachable!("gain_fields lists only fields of the parameter set"),
        }
    };
}

/// The value of gain `name` (one of [`gain_fields`]) of `p`.
pub fn get_gain(p: &AnyParams, name: &str) -> GainValue {
    macro_rules! get {
        (scalar $e:expr) => {
            GainValue::Scalar($e)
        };
        (joints $e:expr) => {
            GainValue::Joints($e)
        };
    }
    match p {
        AnyParams::AstSmcEso(p) => access!(p, name, get, { omega0 }, {
            lambda1, k10, k20, alpha0, beta0, t_lp, a, l0, rho0, gamma, delta0, epsilon
        }),
        AnyParams::SmcEso(p) => {
            access!(p, name, get, { omega0 }, { lambda1, lambda2, lambda_r, delta })
        }
        AnyParams::Smc(p) => access!(p, name, get, {}, { lambda1, lambda2, lambda_r, delta }),
        AnyParams::Afsmc(p) => {
            access!(p, name, get, {}, { lambda1, lambda2, gamma, widths, theta_max })
        }
    }
}

fn set_gain(p: &mut AnyParams, name: &str, v: GainValue) {
    let scalar = |v: GainValue| match v {
        GainValue::Scalar(x) => x,
        GainValue::Joints(a) => a[0],
    };
    let joints = |v: GainValue| match v {
        GainValue::Scalar(x) => [x; 3],
        GainValue::Joints(a) => a,
    };
    macro_rules! set {
        (scalar $e:expr) => {
            $e = scalar(v)
        };
        (joints $e:expr) => {
            $e = joints(v)
        };
    }
    match p {
        AnyParams::AstSmcEso(p) => access!(p, name, set, { omega0 }, {
            lambda1, k10, k20, alpha0, beta0, t_lp, a, l0, rho0, gamma, delta0, epsilon
        }),
        AnyParams::SmcEso(p) => {
            access!(p, name, set, { omega0 }, { lambda1, lambda2, lambda_r, delta })
        }
        AnyParams::Smc(p) => access!(p, name, set, {}, { lambda1, lambda2, lambda_r, delta }),
        AnyParams::Afsmc(p) => {
            access!(p, name, set, {}, { lambda1, lambda2, gamma, widths, theta_max })
        }
    }
}

fn names(kind: ControllerKind) -> String {
    gain_fields(kind)
        .iter()
        .map(|f| f.name)
        .collect::<Vec<_>>()
        .join(", ")
}

fn allowed_kinds() -> String {
    ControllerKind::ALL
        .iter()
        .map(|k| format!("{:?}", k.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Float(x) => Some(*x),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The controller a gains file names (`controller = "astsmc-eso"`): the runtime's `kind` names.
pub fn parse_kind(key: &str, v: Option<&Value>) -> Result<ControllerKind, GainsError> {
    match v {
        None => Err(err(key, format!("missing; allowed {}", allowed_kinds()))),
        Some(Value::String(s)) => ControllerKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| err(key, format!("{s:?}: allowed {}", allowed_kinds()))),
        Some(_) => Err(err(
            key,
            format!("must be a string, one of {}", allowed_kinds()),
        )),
    }
}

/// `base` with every gain replaced by the `[gains]` table `gains` (keys named `prefix.KEY` in
/// errors), validated: every gain of `base`'s controller must be present (a file is a complete
/// set, never a silent mix with defaults), no other key is allowed (the loop's own fields are
/// refused with where they come from instead), each value is a finite number (per-joint gains: 3
/// numbers or one for all joints), and the result passes the core's parameter validation.
pub fn apply_gains(base: &AnyParams, gains: &Table, prefix: &str) -> Result<AnyParams, GainsError> {
    let kind = base.kind();
    let fields = gain_fields(kind);
    for k in gains.keys() {
        let key = format!("{prefix}.{k}");
        if let Some((_, why)) = NOT_GAINS.iter().find(|(n, _)| n == k) {
            return Err(err(
                &key,
                format!("not a gain ({why}); a gains file carries gains only"),
            ));
        }
        if !fields.iter().any(|f| f.name == k) {
            return Err(err(
                &key,
                format!("unknown gain of {}; gains: {}", kind.name(), names(kind)),
            ));
        }
    }
    let mut p = *base;
    for f in fields {
        let key = format!("{prefix}.{}", f.name);
        let v = gains.get(f.name).ok_or_else(|| {
            err(
                &key,
                format!(
                    "missing [{}]; a gains file lists every gain of {}: {}",
                    f.unit,
                    kind.name(),
                    names(kind)
                ),
            )
        })?;
        let value = if f.per_joint {
            match v {
                Value::Array(a) => {
                    if a.len() != 3 {
                        return Err(err(
                            &key,
                            format!(
                                "has {} entries; expected 3 (joints 1–3) [{}]",
                                a.len(),
                                f.unit
                            ),
                        ));
                    }
                    let mut out = [0.0; 3];
                    for (i, x) in a.iter().enumerate() {
                        out[i] = number(x).filter(|x| x.is_finite()).ok_or_else(|| {
                            err(
                                &format!("{key}[{i}]"),
                                format!("joint {}: must be a finite number [{}]", i + 1, f.unit),
                            )
                        })?;
                    }
                    GainValue::Joints(out)
                }
                other => match number(other).filter(|x| x.is_finite()) {
                    Some(x) => GainValue::Joints([x; 3]),
                    None => {
                        return Err(err(
                            &key,
                            format!(
                                "must be 3 finite numbers (joints 1–3) or one for all joints [{}]",
                                f.unit
                            ),
                        ))
                    }
                },
            }
        } else {
            match number(v).filter(|x| x.is_finite()) {
                Some(x) => GainValue::Scalar(x),
                None => return Err(err(&key, format!("must be a finite number [{}]", f.unit))),
            }
        };
        set_gain(&mut p, f.name, value);
    }
    validate(&p).map_err(|e| err(prefix, e.to_string()))?;
    Ok(p)
}

fn validate(p: &AnyParams) -> Result<(), uwml_core::control::ParamError> {
    match p {
        AnyParams::AstSmcEso(p) => p.validate(),
        AnyParams::SmcEso(p) => p.validate(),
        AnyParams::Smc(p) => p.validate(),
        AnyParams::Afsmc(p) => p.validate(),
    }
}

/// Read the text of a gains file: the controller it names and its `[gains]` table. `expected`
/// (e.g. the runtime's `kind`) must match when given.
pub fn parse_text(
    text: &str,
    expected: Option<ControllerKind>,
) -> Result<(ControllerKind, Table), GainsError> {
    let root: Table = text
        .parse()
        .map_err(|e: toml::de::Error| err("", format!("not valid TOML: {e}")))?;
    for k in root.keys() {
        if let Some((_, why)) = NOT_GAINS.iter().find(|(n, _)| n == k) {
            return Err(err(
                k,
                format!("not a gain ({why}); a gains file carries gains only"),
            ));
        }
        if k != "controller" && k != "gains" {
            return Err(err(
                k,
                "unknown key; a gains file has `controller = \"...\"` and a [gains] table",
            ));
        }
    }
    let kind = parse_kind("controller", root.get("controller"))?;
    if let Some(e) = expected {
        if e != kind {
            return Err(err(
                "controller",
                format!(
                    "{:?}: the gains are for {:?} but the controller is {:?}",
                    kind.name(),
                    kind.name(),
                    e.name()
                ),
            ));
        }
    }
    let gains = match root.get("gains") {
        Some(Value::Table(t)) => t.clone(),
        Some(_) => return Err(err("gains", "must be a table ([gains])")),
        None => return Err(err("gains", "missing table [gains]")),
    };
    Ok((kind, gains))
}

/// Read a gains file's text onto `base_for(kind)` (which supplies the fields that are not gains:
/// `h`, `observer_init`, `delay_periods`, `tau_max`).
pub fn read_text(
    text: &str,
    expected: Option<ControllerKind>,
    base_for: impl FnOnce(ControllerKind) -> AnyParams,
) -> Result<AnyParams, GainsError> {
    let (kind, gains) = parse_text(text, expected)?;
    apply_gains(&base_for(kind), &gains, "gains")
}

fn float_text(x: f64) -> String {
    // toml's own rendering: shortest round-trip decimal, always a TOML float.
    Value::Float(x).to_string()
}

/// The gains file of `p` (gains only), preceded by `header` as `#` comment lines (may be empty).
/// Numbers are written in the shortest form that reads back to the same f64, so
/// [`read_text`] of this text gives back `p`'s gains bit for bit.
pub fn to_text(p: &AnyParams, header: &str) -> String {
    let mut out = String::new();
    for line in header.lines() {
        if line.is_empty() {
            out.push_str("#\n");
        } else {
            out.push_str("# ");
            out.push_str(line);
            out.push('\n');
        }
    }
    out.push_str(&format!("controller = {:?}\n\n[gains]\n", p.kind().name()));
    for f in gain_fields(p.kind()) {
        let v = match get_gain(p, f.name) {
            GainValue::Scalar(x) => float_text(x),
            GainValue::Joints(a) => format!(
                "[{}, {}, {}]",
                float_text(a[0]),
                float_text(a[1]),
                float_text(a[2])
            ),
        };
        out.push_str(&format!("{} = {v}  # [{}]\n", f.name, f.unit));
    }
    out
}

/// The largest input file uwml reads \[bytes\]: configurations, gains, scenario, bench and twin
/// files are a few kB; the bound keeps `--config /dev/zero` (or a wrong path to a large file)
/// from reading until memory runs out. Every reader of such a file goes through [`read_input`].
pub const MAX_INPUT_BYTES: u64 = 1 << 20;

/// Read a UTF-8 text input file of at most [`MAX_INPUT_BYTES`]. A larger file or one that is not
/// UTF-8 is an [`std::io::ErrorKind::InvalidData`] error whose message says why (the caller's
/// message names the path). Lives here, in the one std crate that the runtime, the simulation
/// and the Python API all link, so the bound is one definition.
pub fn read_input(path: &Path) -> std::io::Result<String> {
    let f = std::fs::File::open(path)?;
    let mut buf = Vec::new();
    f.take(MAX_INPUT_BYTES + 1).read_to_end(&mut buf)?;
    if buf.len() as u64 > MAX_INPUT_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "larger than {} MiB, the limit for an input file",
                MAX_INPUT_BYTES >> 20
            ),
        ));
    }
    String::from_utf8(buf).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use uwml_core::control::{AfsmcParams, AstSmcEsoParams, SmcEsoParams, SmcParams};

    fn all() -> [AnyParams; 5] {
        [
            AnyParams::AstSmcEso(AstSmcEsoParams::table6()),
            AnyParams::AstSmcEso(AstSmcEsoParams::table3()),
            AnyParams::SmcEso(SmcEsoParams::table6()),
            AnyParams::Smc(SmcParams::table6()),
            AnyParams::Afsmc(AfsmcParams::table6()),
        ]
    }

    fn base(k: ControllerKind) -> AnyParams {
        match k {
            ControllerKind::AstSmcEso => AnyParams::AstSmcEso(AstSmcEsoParams::table6()),
            ControllerKind::SmcEso => AnyParams::SmcEso(SmcEsoParams::table6()),
            ControllerKind::Smc => AnyParams::Smc(SmcParams::table6()),
            ControllerKind::Afsmc => AnyParams::Afsmc(AfsmcParams::table6()),
        }
    }

    #[test]
    fn round_trip_is_exact() {
        for p in all() {
            let text = to_text(&p, "made by a test\n\nsecond line");
            assert!(text.starts_with("# made by a test\n#\n# second line\n"));
            let back = read_text(&text, Some(p.kind()), base).unwrap();
            assert_eq!(back, p, "{text}");
        }
        // awkward values survive too
        let mut q = AstSmcEsoParams::table6();
        q.lambda1 = [0.1 + 0.2, 1e-300, 123_456_789.123_456_79];
        q.omega0 = 1.0 / 3.0;
        let p = AnyParams::AstSmcEso(q);
        assert_eq!(read_text(&to_text(&p, ""), None, base).unwrap(), p);
    }

    fn e(text: &str) -> GainsError {
        read_text(text, Some(ControllerKind::AstSmcEso), base).unwrap_err()
    }

    #[test]
    fn refusals_name_the_key() {
        let good = to_text(&AnyParams::AstSmcEso(AstSmcEsoParams::table6()), "");
        let r = e(&good.replace("[gains]\n", "[gains]\nh = 0.001\n"));
        assert_eq!(r.key, "gains.h");
        assert!(r.message.contains("gains only"), "{r}");
        let r = e(&good.replace("[gains]\n", "tau_max = [1, 2, 3]\n[gains]\n"));
        assert_eq!(r.key, "tau_max");
        for k in ["observer_init = \"zero\"", "delay_periods = 1"] {
            let r = e(&good.replace("[gains]\n", &format!("[gains]\n{k}\n")));
            assert!(r.message.contains("not a gain"), "{r}");
        }
        let r = e(&good.replace("[gains]\n", "[gains]\nlambda9 = 1\n"));
        assert_eq!(r.key, "gains.lambda9");
        assert!(r.message.contains("lambda1, k10"), "{r}");
        let r = e(&good.replace("controller = \"astsmc-eso\"", "controller = \"smc\""));
        assert_eq!(r.key, "controller");
        assert!(r.message.contains("\"astsmc-eso\""), "{r}");
        let r = e(&good.replace("controller = \"astsmc-eso\"", "controller = \"pid\""));
        assert!(r.message.contains("allowed \"astsmc-eso\""), "{r}");
        let r = e(&good.replace("k10 = [10.0, 20.0, 8.0]", "k10 = [10.0, 20.0]"));
        assert_eq!(r.key, "gains.k10");
        let r = e(&good.replace("k10 = [10.0, 20.0, 8.0]", "k10 = [10.0, \"x\", 8.0]"));
        assert_eq!(r.key, "gains.k10[1]");
        assert!(r.message.starts_with("joint 2"), "{r}");
        let r = e(&good.replace("k10 = [10.0, 20.0, 8.0]", "k10 = [10.0, -20.0, 8.0]"));
        assert_eq!(r.key, "gains");
        assert!(r.message.contains("k10[joint 2]"), "{r}");
        let r = e(&good.replace("k10 = [10.0, 20.0, 8.0]  # [1/s]\n", ""));
        assert_eq!(r.key, "gains.k10");
        assert!(r.message.starts_with("missing [1/s]"), "{r}");
        let r = e("controller = \"astsmc-eso\"\n");
        assert_eq!(r.key, "gains");
        assert!(e("[gains\n").message.contains("not valid TOML"));
        // a scalar applies to every joint
        let p = read_text(
            &good.replace("k10 = [10.0, 20.0, 8.0]", "k10 = 7"),
            None,
            base,
        )
        .unwrap();
        match p {
            AnyParams::AstSmcEso(p) => assert_eq!(p.k10, [7.0; 3]),
            _ => unreachable!(),
        }
    }
}
