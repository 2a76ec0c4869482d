//! The drive's object dictionary, built from the EDS file `firmware_sim/elmo_gold_twitter.eds`.
//!
//! The EDS is the single description of the simulated drive's objects: the same file that a
//! CANopen tool (python `canopen.import_od`) reads is parsed here, so the objects a master
//! sees over SDO and the objects the EDS advertises cannot drift apart. Values are kept as
//! little-endian bytes, as they travel on the bus.

use std::collections::BTreeMap;

/// The EDS text of the simulated Elmo Gold Twitter, compiled in.
pub const EDS_TEXT: &str = include_str!("../elmo_gold_twitter.eds");

/// CiA 301 data types used by the EDS.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DataType {
    /// BOOLEAN (0x0001), 1 byte.
    Boolean,
    /// INTEGER8 (0x0002).
    I8,
    /// INTEGER16 (0x0003).
    I16,
    /// INTEGER32 (0x0004).
    I32,
    /// UNSIGNED8 (0x0005).
    U8,
    /// UNSIGNED16 (0x0006).
    U16,
    /// UNSIGNED32 (0x0007).
    U32,
    /// VISIBLE_STRING (0x0009), variable length.
    VisibleString,
    /// OCTET_STRING (0x000A), variable length.
    OctetString,
}

impl DataType {
    fn from_code(code: u32) -> Option<DataType> {
        Some(match code {
            0x1 => DataType::Boolean,
            0x2 => DataType::I8,
            0x3 => DataType::I16,
            0x4 => DataType::I32,
            0x5 => DataType::U8,
            0x6 => DataType::U16,
            0x7 => DataType::U32,
            0x9 => DataType::VisibleString,
            0xA => DataType::OctetString,
            _ => return None,
        })
    }

    /// Size in bytes of a fixed-size type; `None` for strings.
    pub fn size(self) -> Option<usize> {
        match self {
            DataType::Boolean | DataType::I8 | DataType::U8 => Some(1),
            DataType::I16 | DataType::U16 => Some(2),
            DataType::I32 | DataType::U32 => Some(4),
            DataType::VisibleString | DataType::OctetString => None,
        }
    }

    /// Whether the type is signed.
    pub fn signed(self) -> bool {
        matches!(self, DataType::I8 | DataType::I16 | DataType::I32)
    }
}

/// SDO access of an entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// Read only (the drive may change it).
    Ro,
    /// Constant.
    Const,
    /// Read and write.
    Rw,
    /// Write only.
    Wo,
}

impl Access {
    /// Readable over SDO.
    pub fn readable(self) -> bool {
        !matches!(self, Access::Wo)
    }
    /// Writable over SDO.
    pub fn writable(self) -> bool {
        matches!(self, Access::Rw | Access::Wo)
    }
}

/// One entry (index, sub-index) of the dictionary.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// ParameterName of the EDS.
    pub name: String,
    /// Data type.
    pub data_type: DataType,
    /// SDO access.
    pub access: Access,
    /// May be mapped into a PDO.
    pub pdo_mappable: bool,
    /// Inclusive lower limit (EDS LowLimit), numeric types only.
    pub low: Option<i64>,
    /// Inclusive upper limit (EDS HighLimit), numeric types only.
    pub high: Option<i64>,
    /// Default value, little-endian bytes.
    pub default: Vec<u8>,
    /// Current value, little-endian bytes.
    pub value: Vec<u8>,
}

impl Entry {
    /// The value as an integer (sign-extended for signed types); 0 for strings.
    pub fn as_i64(&self) -> i64 {
        decode_int(self.data_type, &self.value)
    }
}

/// Decode little-endian bytes of a numeric type (sign-extended where signed).
pub fn decode_int(dt: DataType, bytes: &[u8]) -> i64 {
    let n = match dt.size() {
        Some(n) => n.min(bytes.len()),
        None => return 0,
    };
    let mut raw: u64 = 0;
    for (i, b) in bytes[..n].iter().enumerate() {
        raw |= u64::from(*b) << (8 * i);
    }
    if dt.signed() && n > 0 {
        let shift = 64 - 8 * n as u32;
        ((raw << shift) as i64) >> shift
    } else {
        raw as i64
    }
}

/// Encode an integer as the little-endian bytes of a numeric type (truncating).
pub fn encode_int(dt: DataType, v: i64) -> Vec<u8> {
    let n = dt.size().unwrap_or(0);
    (0..n).map(|i| (v >> (8 * i)) as u8).collect()
}

/// Error while parsing the EDS: the line, and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EdsError {
    /// Section name, e.g. `1A00sub1`.
    pub section: String,
    /// What is wrong.
    pub message: String,
}

impl std::fmt::Display for EdsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "EDS section [{}]: {}", self.section, self.message)
    }
}

impl std::error::Error for EdsError {}

/// The object dictionary of one node: entries keyed by (index, sub-index).
#[derive(Clone, Debug)]
pub struct ObjectDictionary {
    entries: BTreeMap<(u16, u8), Entry>,
}

fn parse_ini(text: &str) -> Vec<(String, Vec<(String, String)>)> {
    let mut sections: Vec<(String, Vec<(String, String)>)> = Vec::new();
    for raw in text.lines() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with(';') || line.starts_with('#') {
            continue;
        }
        if let Some(rest) = line.strip_prefix('[') {
            let name = rest.trim_end_matches(']').trim().to_string();
            sections.push((name, Vec::new()));
        } else if let Some((k, v)) = line.split_once('=') {
            if let Some(last) = sections.last_mut() {
                last.1.push((k.trim().to_string(), v.trim().to_string()));
            }
        }
    }
    sections
}

fn parse_number(s: &str) -> Option<i64> {
    let s = s.trim();
    let (neg, body) = match s.strip_prefix('-') {
        Some(b) => (true, b),
        None => (false, s),
    };
    let v = if let Some(h) = body.strip_prefix("0x").or_else(|| body.strip_prefix("0X")) {
        i64::from_str_radix(h, 16).ok()?
    } else {
        body.parse::<i64>().ok()?
    };
    Some(if neg { -v } else { v })
}

/// Evaluate an EDS value with an optional `$NODEID+` term.
fn eval_value(s: &str, node_id: u8) -> Option<i64> {
    if s.contains("$NODEID") {
        let rest = s.replace("$NODEID", "");
        let rest = rest
            .trim()
            .trim_start_matches('+')
            .trim_end_matches('+')
            .trim();
        let v = if rest.is_empty() {
            0
        } else {
            parse_number(rest)?
        };
        Some(v + i64::from(node_id))
    } else {
        parse_number(s)
    }
}

impl ObjectDictionary {
    /// The simulated Elmo drive's dictionary for node `node_id` (1–127), from [`EDS_TEXT`].
    pub fn elmo(node_id: u8) -> ObjectDictionary {
        // The compiled-in EDS is checked by the unit tests, so this cannot fail at run time.
        ObjectDictionary::from_eds(EDS_TEXT, node_id).expect("the compiled-in EDS parses")
    }

    /// Parse an EDS (DS 306) text for node `node_id`.
    pub fn from_eds(text: &str, node_id: u8) -> Result<ObjectDictionary, EdsError> {
        let sections = parse_ini(text);
        let get = |kv: &Vec<(String, String)>, key: &str| -> Option<String> {
            kv.iter()
                .find(|(k, _)| k.eq_ignore_ascii_case(key))
                .map(|(_, v)| v.clone())
        };
        let mut entries = BTreeMap::new();
        for (name, kv) in &sections {
            // Object sections are "XXXX" or "XXXXsubN".
            let (idx_s, sub_s) = match name.to_ascii_lowercase().split_once("sub") {
                Some((a, b)) => (a.to_string(), Some(b.to_string())),
                None => (name.clone(), None),
            };
            if idx_s.len() != 4 {
                continue;
            }
            let Ok(index) = u16::from_str_radix(&idx_s, 16) else {
                continue;
            };
            let err = |m: &str| EdsError {
                section: name.clone(),
                message: m.to_string(),
            };
            let object_type = match get(kv, "ObjectType") {
                Some(s) => parse_number(&s).ok_or_else(|| err("ObjectType is not a number"))?,
                None => 7,
            };
            let sub: u8 = match &sub_s {
                Some(s) => u8::from_str_radix(s, 16).map_err(|_| err("bad sub-index"))?,
                None => {
                    if object_type != 7 {
                        continue; // ARRAY/RECORD header: its sub-sections carry the entries
                    }
                    0
                }
            };
            let dt_code = get(kv, "DataType").ok_or_else(|| err("no DataType"))?;
            let dt_code = parse_number(&dt_code).ok_or_else(|| err("DataType is not a number"))?;
            let data_type = DataType::from_code(dt_code as u32)
                .ok_or_else(|| err(&format!("unsupported DataType 0x{dt_code:04X}")))?;
            let access = match get(kv, "AccessType")
                .unwrap_or_default()
                .to_ascii_lowercase()
                .as_str()
            {
                "ro" => Access::Ro,
                "const" => Access::Const,
                "rw" | "rww" | "rwr" => Access::Rw,
                "wo" => Access::Wo,
                other => return Err(err(&format!("unknown AccessType {other:?}"))),
            };
            let pdo_mappable = get(kv, "PDOMapping")
                .map(|s| s.trim() == "1")
                .unwrap_or(false);
            let raw_default = get(kv, "DefaultValue").unwrap_or_default();
            let default = match data_type.size() {
                Some(_) => {
                    let v = if raw_default.is_empty() {
                        0
                    } else {
                        eval_value(&raw_default, node_id)
                            .ok_or_else(|| err("DefaultValue is not a number"))?
                    };
                    encode_int(data_type, v)
                }
                None => raw_default.into_bytes(),
            };
            let lim = |key: &str| -> Result<Option<i64>, EdsError> {
                match get(kv, key) {
                    Some(s) if !s.is_empty() => eval_value(&s, node_id)
                        .map(Some)
                        .ok_or_else(|| err(&format!("{key} is not a number"))),
                    _ => Ok(None),
                }
            };
            let entry = Entry {
                name: get(kv, "ParameterName").unwrap_or_default(),
                data_type,
                access,
                pdo_mappable,
                low: lim("LowLimit")?,
                high: lim("HighLimit")?,
                value: default.clone(),
                default,
            };
            entries.insert((index, sub), entry);
        }
        Ok(ObjectDictionary { entries })
    }

    /// The entry at (index, sub-index).
    pub fn get(&self, index: u16, sub: u8) -> Option<&Entry> {
        self.entries.get(&(index, sub))
    }

    /// Whether any sub-index of `index` exists.
    pub fn has_index(&self, index: u16) -> bool {
        self.entries
            .range((index, 0)..=(index, 255))
            .next()
            .is_some()
    }

    /// The integer value at (index, sub-index); 0 if absent.
    pub fn int(&self, index: u16, sub: u8) -> i64 {
        self.get(index, sub).map(|e| e.as_i64()).unwrap_or(0)
    }

    /// Set a numeric value without access checks (the drive's own updates).
    pub fn set_int(&mut self, index: u16, sub: u8, v: i64) {
        if let Some(e) = self.entries.get_mut(&(index, sub)) {
            e.value = encode_int(e.data_type, v);
        }
    }

    /// Replace the default (and current value) of a numeric entry: commissioning.
    pub fn set_default_int(&mut self, index: u16, sub: u8, v: i64) {
        if let Some(e) = self.entries.get_mut(&(index, sub)) {
            e.default = encode_int(e.data_type, v);
            e.value = e.default.clone();
        }
    }

    /// Set raw bytes without access checks.
    pub fn set_bytes(&mut self, index: u16, sub: u8, bytes: &[u8]) {
        if let Some(e) = self.entries.get_mut(&(index, sub)) {
            e.value = bytes.to_vec();
        }
    }

    /// Restore the defaults of every entry with `lo <= index <= hi` (NMT resets).
    pub fn restore_defaults(&mut self, lo: u16, hi: u16) {
        for ((i, _), e) in self.entries.iter_mut() {
            if *i >= lo && *i <= hi {
                e.value = e.default.clone();
            }
        }
    }

    /// All (index, sub-index) keys, ascending.
    pub fn keys(&self) -> impl Iterator<Item = (u16, u8)> + '_ {
        self.entries.keys().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compiled_eds_parses_with_node_id_offsets() {
        let od = ObjectDictionary::elmo(3);
        assert_eq!(od.int(0x1000, 0), 0x0002_0192);
        assert_eq!(od.int(0x1014, 0), 0x83);
        assert_eq!(od.int(0x1400, 1), 0x203);
        assert_eq!(od.int(0x1401, 1), 0x8000_0303);
        assert_eq!(od.int(0x1A00, 1), 0x6064_0020);
        assert_eq!(od.int(0x60C2, 2), -3);
        assert_eq!(od.get(0x6041, 0).unwrap().access, Access::Ro);
        assert!(od.get(0x6071, 0).unwrap().pdo_mappable);
        assert_eq!(
            od.get(0x1008, 0).unwrap().value,
            b"Elmo Gold Twitter (uwml simulated)".to_vec()
        );
        assert_eq!(od.get(0x6007, 0).unwrap().high, Some(3));
        assert!(od.has_index(0x1018) && !od.has_index(0x1019));
    }

    #[test]
    fn int_codec_sign_extends() {
        assert_eq!(decode_int(DataType::I8, &[0xFD]), -3);
        assert_eq!(decode_int(DataType::U8, &[0xFD]), 253);
        assert_eq!(
            decode_int(DataType::I16, &encode_int(DataType::I16, -1234)),
            -1234
        );
        assert_eq!(decode_int(DataType::U32, &[0, 0, 0, 0x80]), 0x8000_0000);
    }

    #[test]
    fn bad_eds_names_the_section() {
        let e = ObjectDictionary::from_eds(
            "[2000]\nObjectType=0x7\nDataType=0x0099\nAccessType=rw\n",
            1,
        )
        .unwrap_err();
        assert_eq!(e.section, "2000");
        assert!(e.to_string().contains("DataType"));
    }
}
