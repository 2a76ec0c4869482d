//! Fault injection for `uwml plant`: from a TOML file (`--faults FILE`) or the command line
//! (`--fault kind=drop_tpdo,node=2,cycle=1500,duration=5`).
//!
//! ```toml
//! [[fault]]
//! kind = "drive_fault"   # drive_fault | drop_tpdo | delay_tpdo | stop_heartbeat | bus_off | disconnect
//! node = 2               # node id; omitted = every drive (disconnect: always the whole plant)
//! cycle = 1500           # plant cycle (SYNC period) at which it starts
//! duration = 20          # cycles it lasts (drop/delay/stop_heartbeat/bus_off); omitted = to the end
//! code = 0x2310          # drive_fault: EMCY error code (default 0xFF00, Elmo-specific)
//! elmo_code = 0x56       # drive_fault: Elmo code in EMCY byte 3 (default 0)
//! delay_us = 1500        # delay_tpdo: delay of every TPDO [µs]
//! ```

/// What is injected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultKind {
    /// A drive fault with its EMCY (code, Elmo code in byte 3) and the 0x605E reaction.
    DriveFault {
        /// EMCY error code.
        code: u16,
        /// Elmo error code (EMCY byte 3).
        elmo_code: u8,
    },
    /// The drive's TPDOs are not sent.
    DropTpdo,
    /// The drive's TPDOs are sent `delay_us` late.
    DelayTpdo {
        /// Delay [µs].
        delay_us: u64,
    },
    /// The drive's heartbeat producer stops.
    StopHeartbeat,
    /// The drive goes bus-off (no frames in or out), 0x6007 reaction; EMCY 0x8140 on recovery.
    BusOff,
    /// The plant's connection to the bus is cut; the drives go on on their own clock.
    Disconnect,
}

/// One scheduled fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fault {
    /// What.
    pub kind: FaultKind,
    /// Which node (`None` = every drive).
    pub node: Option<u8>,
    /// First plant cycle it is active.
    pub cycle: u64,
    /// Number of cycles it lasts (`None` = to the end of the run).
    pub duration: Option<u64>,
}

impl Fault {
    /// Kind name as in the file.
    pub fn kind_name(&self) -> &'static str {
        match self.kind {
            FaultKind::DriveFault { .. } => "drive_fault",
            FaultKind::DropTpdo => "drop_tpdo",
            FaultKind::DelayTpdo { .. } => "delay_tpdo",
            FaultKind::StopHeartbeat => "stop_heartbeat",
            FaultKind::BusOff => "bus_off",
            FaultKind::Disconnect => "disconnect",
        }
    }
}

/// A fault specification that cannot be used: where it came from (file and fault number, or
/// the `--fault` argument) and what is wrong, naming the field, its unit and range.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{origin}: {message}")]
pub struct FaultSpecError {
    /// The file and fault number, or `--fault "..."`.
    pub origin: String,
    /// What is wrong.
    pub message: String,
}

fn at(origin: &str, message: String) -> FaultSpecError {
    FaultSpecError {
        origin: origin.to_string(),
        message,
    }
}

/// A value of a fault field, from TOML or the command line.
#[derive(Clone, Debug)]
enum Val {
    Int(i64),
    Str(String),
}

fn build(fields: &[(String, Val)], origin: &str) -> Result<Fault, FaultSpecError> {
    let err = |key: &str, what: &str| at(origin, format!("fault field {key}: {what}"));
    let get = |key: &str| {
        fields
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
    };
    let int = |key: &str, lo: i64, hi: i64, unit: &str| -> Result<Option<i64>, FaultSpecError> {
        match get(key) {
            None => Ok(None),
            Some(Val::Int(v)) if (lo..=hi).contains(&v) => Ok(Some(v)),
            Some(Val::Int(v)) => Err(err(key, &format!("{v} {unit} is outside {lo}–{hi}"))),
            Some(Val::Str(s)) => Err(err(
                key,
                &format!("{s:?} is not an integer ({unit}, {lo}–{hi})"),
            )),
        }
    };
    for (k, _) in fields {
        if ![
            "kind",
            "node",
            "cycle",
            "duration",
            "code",
            "elmo_code",
            "delay_us",
        ]
        .contains(&k.as_str())
        {
            return Err(err(
                k,
                "unknown field; allowed kind, node, cycle, duration, code, elmo_code, delay_us",
            ));
        }
    }
    let kind_s = match get("kind") {
        Some(Val::Str(s)) => s,
        _ => return Err(err("kind", "missing; one of drive_fault, drop_tpdo, delay_tpdo, stop_heartbeat, bus_off, disconnect")),
    };
    let kind = match kind_s.as_str() {
        "drive_fault" => FaultKind::DriveFault {
            code: int("code", 1, 0xFFFF, "")?.unwrap_or(uwml_canopen::emcy::codes::ELMO.into()) as u16,
            elmo_code: int("elmo_code", 0, 255, "")?.unwrap_or(0) as u8,
        },
        "drop_tpdo" => FaultKind::DropTpdo,
        "delay_tpdo" => FaultKind::DelayTpdo {
            delay_us: int("delay_us", 1, 10_000_000, "µs")?
                .ok_or_else(|| err("delay_us", "required for delay_tpdo (µs, 1–10000000)"))? as u64,
        },
        "stop_heartbeat" => FaultKind::StopHeartbeat,
        "bus_off" => FaultKind::BusOff,
        "disconnect" => FaultKind::Disconnect,
        other => {
            return Err(err(
                "kind",
                &format!("{other:?}; allowed drive_fault, drop_tpdo, delay_tpdo, stop_heartbeat, bus_off, disconnect"),
            ))
        }
    };
    let cycle = int("cycle", 0, i64::MAX, "cycles")?
        .ok_or_else(|| err("cycle", "required (cycles, ≥ 0)"))? as u64;
    Ok(Fault {
        kind,
        node: int("node", 1, 127, "")?.map(|n| n as u8),
        cycle,
        duration: int("duration", 1, i64::MAX, "cycles")?.map(|d| d as u64),
    })
}

/// The largest fault file `uwml plant` reads [bytes]: a schedule is a few kB; the bound keeps
/// `--faults /dev/zero` from reading until memory runs out.
pub const MAX_FAULT_FILE_BYTES: u64 = 1 << 20;

/// Read a fault file of at most [`MAX_FAULT_FILE_BYTES`] as UTF-8 text; the error names the file.
pub fn read_fault_file(path: &str) -> Result<String, String> {
    use std::io::Read;
    let f = std::fs::File::open(path).map_err(|e| format!("--faults {path}: {e}"))?;
    let mut buf = Vec::new();
    f.take(MAX_FAULT_FILE_BYTES + 1)
        .read_to_end(&mut buf)
        .map_err(|e| format!("--faults {path}: {e}"))?;
    if buf.len() as u64 > MAX_FAULT_FILE_BYTES {
        return Err(format!(
            "--faults {path}: larger than {} MiB, the limit for a fault file",
            MAX_FAULT_FILE_BYTES >> 20
        ));
    }
    String::from_utf8(buf).map_err(|_| format!("--faults {path}: not UTF-8 text"))
}

/// Parse a fault file (`[[fault]]` tables).
pub fn parse_toml(text: &str, origin: &str) -> Result<Vec<Fault>, FaultSpecError> {
    let doc: toml::Table = text
        .parse()
        .map_err(|e| at(origin, format!("not valid TOML: {e}")))?;
    for k in doc.keys() {
        if k != "fault" {
            return Err(at(
                origin,
                format!("unknown top-level key {k:?}; only [[fault]] tables are allowed"),
            ));
        }
    }
    let Some(list) = doc.get("fault") else {
        return Ok(Vec::new());
    };
    let arr = list.as_array().ok_or_else(|| {
        at(
            origin,
            "`fault` must be an array of tables ([[fault]])".to_string(),
        )
    })?;
    let mut out = Vec::new();
    for (i, item) in arr.iter().enumerate() {
        let t = item
            .as_table()
            .ok_or_else(|| at(origin, format!("fault #{} is not a table", i + 1)))?;
        let mut fields = Vec::new();
        for (k, v) in t {
            let val = match v {
                toml::Value::Integer(n) => Val::Int(*n),
                toml::Value::String(s) => Val::Str(s.clone()),
                other => {
                    return Err(at(
                        origin,
                        format!(
                            "fault #{} field {k}: {other} is neither integer nor string",
                            i + 1
                        ),
                    ))
                }
            };
            fields.push((k.clone(), val));
        }
        out.push(build(&fields, &format!("{origin}, fault #{}", i + 1))?);
    }
    Ok(out)
}

/// Parse one `--fault key=value,...` argument (integers in decimal or 0x-hex).
pub fn parse_arg(arg: &str) -> Result<Fault, FaultSpecError> {
    let origin = format!("--fault {arg:?}");
    let mut fields = Vec::new();
    for part in arg.split(',').filter(|p| !p.trim().is_empty()) {
        let (k, v) = part
            .split_once('=')
            .ok_or_else(|| at(&origin, format!("{part:?} is not key=value")))?;
        let v = v.trim();
        let val = if let Some(h) = v.strip_prefix("0x") {
            i64::from_str_radix(h, 16)
                .map(Val::Int)
                .unwrap_or_else(|_| Val::Str(v.to_string()))
        } else {
            v.parse::<i64>()
                .map(Val::Int)
                .unwrap_or_else(|_| Val::Str(v.to_string()))
        };
        fields.push((k.trim().to_string(), val));
    }
    build(&fields, &origin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_and_argument_forms() {
        let f = parse_toml(
            "[[fault]]\nkind = \"drive_fault\"\nnode = 2\ncycle = 1500\ncode = 0x2310\n\n[[fault]]\nkind = \"delay_tpdo\"\ncycle = 10\nduration = 3\ndelay_us = 1500\n",
            "f.toml",
        )
        .unwrap();
        assert_eq!(
            f[0],
            Fault {
                kind: FaultKind::DriveFault {
                    code: 0x2310,
                    elmo_code: 0
                },
                node: Some(2),
                cycle: 1500,
                duration: None
            }
        );
        assert_eq!(f[1].kind, FaultKind::DelayTpdo { delay_us: 1500 });
        assert_eq!(f[1].duration, Some(3));
        let a = parse_arg("kind=bus_off,node=3,cycle=0x10,duration=5").unwrap();
        assert_eq!(
            a,
            Fault {
                kind: FaultKind::BusOff,
                node: Some(3),
                cycle: 16,
                duration: Some(5)
            }
        );
    }

    #[test]
    fn errors_name_the_field_and_range() {
        let e = parse_arg("kind=drop_tpdo,node=200,cycle=1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("node") && e.contains("1–127"), "{e}");
        let e = parse_arg("kind=delay_tpdo,cycle=1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("delay_us"), "{e}");
        let e = parse_arg("kind=melt,cycle=1").unwrap_err().to_string();
        assert!(e.contains("kind") && e.contains("drop_tpdo"), "{e}");
        let e = parse_toml("[[fault]]\nkind = \"bus_off\"\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml") && e.contains("cycle"), "{e}");
        let e = parse_toml(
            "[[fault]]\nkind = \"bus_off\"\ncycle = 1\nnodes = 3\n",
            "x.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("nodes"), "{e}");
    }
}
