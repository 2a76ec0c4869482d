//! PDO communication and mapping parameters (CiA 301 §7.4.8–7.4.9), pack/unpack of PDO data
//! from a mapping, and the standard remap procedure as a sequence of SDO writes.
//!
//! Objects: RPDO k communication 0x1400+k−1 / mapping 0x1600+k−1, TPDO k communication
//! 0x1800+k−1 / mapping 0x1A00+k−1. Communication sub 1 COB-ID (bit 31 = PDO not valid, bit 30
//! = no RTR allowed), sub 2 transmission type, sub 3 inhibit time (×100 µs), sub 5 event timer
//! (ms). A mapping entry is `index << 16 | sub << 8 | bits`; at most 8 entries and 64 bits.

use crate::cob::{self, NodeId};

/// COB-ID bit 31: the PDO does not exist / is not valid.
pub const COB_INVALID: u32 = 0x8000_0000;
/// COB-ID bit 30: no RTR allowed on this PDO.
pub const COB_NO_RTR: u32 = 0x4000_0000;
/// COB-ID bit 29: 29-bit identifier.
pub const COB_EXTENDED: u32 = 0x2000_0000;
/// At most 8 mapped objects per PDO (8 bytes of classical CAN).
pub const MAX_ENTRIES: usize = 8;

/// Direction of a PDO, seen from the drive (CiA naming).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PdoDir {
    /// Receive PDO: master → drive (setpoints).
    Rpdo,
    /// Transmit PDO: drive → master (measurements).
    Tpdo,
}

/// A PDO number outside 1–4, or a mapping that does not fit a PDO.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PdoError {
    /// PDO number; allowed 1–4 (the predefined connection set; higher numbers need custom
    /// COB-IDs and are not supported).
    BadNumber(u8),
    /// More than 8 entries; the count.
    TooManyEntries(usize),
    /// Entry length 0 or above 64 bits; the entry index in the mapping and its length.
    BadEntryLength {
        /// Position of the entry, 0-based.
        position: usize,
        /// Its length [bit].
        bits: u8,
    },
    /// Total length above 64 bits; the total.
    TooLong(u32),
    /// Pack/unpack: number of values given differs from the number of entries.
    ValueCount {
        /// Entries in the mapping.
        expected: usize,
        /// Values given / room for values.
        got: usize,
    },
    /// Unpack: the frame has fewer bytes than the mapping needs.
    ShortFrame {
        /// Bytes needed.
        needed: u8,
        /// Bytes received.
        got: u8,
    },
}

impl core::fmt::Display for PdoError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            PdoError::BadNumber(n) => write!(f, "PDO number {n}: allowed 1–4"),
            PdoError::TooManyEntries(n) => write!(f, "PDO mapping of {n} entries: allowed 0–8"),
            PdoError::BadEntryLength { position, bits } => {
                write!(
                    f,
                    "PDO mapping entry {position}: length {bits} bit, allowed 1–64 bit"
                )
            }
            PdoError::TooLong(b) => write!(f, "PDO mapping of {b} bit: allowed ≤ 64 bit"),
            PdoError::ValueCount { expected, got } => {
                write!(f, "PDO values: {got} given for {expected} mapped objects")
            }
            PdoError::ShortFrame { needed, got } => {
                write!(f, "PDO frame of {got} bytes: the mapping needs {needed}")
            }
        }
    }
}

impl core::error::Error for PdoError {}

/// Index of the communication parameter object of PDO `num` (1–4).
pub fn comm_index(dir: PdoDir, num: u8) -> Result<u16, PdoError> {
    check_num(num)?;
    Ok(match dir {
        PdoDir::Rpdo => 0x1400,
        PdoDir::Tpdo => 0x1800,
    } + u16::from(num - 1))
}

/// Index of the mapping parameter object of PDO `num` (1–4).
pub fn map_index(dir: PdoDir, num: u8) -> Result<u16, PdoError> {
    check_num(num)?;
    Ok(match dir {
        PdoDir::Rpdo => 0x1600,
        PdoDir::Tpdo => 0x1A00,
    } + u16::from(num - 1))
}

/// The default COB-ID of PDO `num` of a node (predefined connection set).
pub fn default_cob_id(dir: PdoDir, num: u8, node: NodeId) -> Result<u32, PdoError> {
    check_num(num)?;
    Ok(match dir {
        PdoDir::Rpdo => cob::rpdo(num, node),
        PdoDir::Tpdo => cob::tpdo(num, node),
    })
}

fn check_num(num: u8) -> Result<(), PdoError> {
    if (1..=4).contains(&num) {
        Ok(())
    } else {
        Err(PdoError::BadNumber(num))
    }
}

/// One mapped object: `index << 16 | sub << 8 | bits`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct MapEntry {
    /// Object index.
    pub index: u16,
    /// Sub-index.
    pub sub: u8,
    /// Length [bit], 1–64.
    pub bits: u8,
}

impl MapEntry {
    /// An entry.
    pub const fn new(index: u16, sub: u8, bits: u8) -> MapEntry {
        MapEntry { index, sub, bits }
    }
    /// The 32-bit value written to a mapping sub-index.
    pub const fn to_u32(self) -> u32 {
        (self.index as u32) << 16 | (self.sub as u32) << 8 | self.bits as u32
    }
    /// Parse a mapping sub-index value.
    pub const fn from_u32(v: u32) -> MapEntry {
        MapEntry {
            index: (v >> 16) as u16,
            sub: (v >> 8) as u8,
            bits: v as u8,
        }
    }
}

/// A validated PDO mapping: ≤ 8 entries, each 1–64 bit, ≤ 64 bit in total.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct PdoMapping {
    entries: [MapEntry; MAX_ENTRIES],
    count: u8,
}

impl PdoMapping {
    /// The empty mapping (a PDO with no data).
    pub const EMPTY: PdoMapping = PdoMapping {
        entries: [MapEntry::new(0, 0, 0); 8],
        count: 0,
    };

    /// Validate a list of entries.
    pub fn new(entries: &[MapEntry]) -> Result<PdoMapping, PdoError> {
        if entries.len() > MAX_ENTRIES {
            return Err(PdoError::TooManyEntries(entries.len()));
        }
        let mut total = 0u32;
        for (position, e) in entries.iter().enumerate() {
            if e.bits == 0 || e.bits > 64 {
                return Err(PdoError::BadEntryLength {
                    position,
                    bits: e.bits,
                });
            }
            total += u32::from(e.bits);
        }
        if total > 64 {
            return Err(PdoError::TooLong(total));
        }
        let mut m = PdoMapping::EMPTY;
        m.entries[..entries.len()].copy_from_slice(entries);
        m.count = entries.len() as u8;
        Ok(m)
    }

    /// The entries.
    pub fn entries(&self) -> &[MapEntry] {
        &self.entries[..usize::from(self.count)]
    }

    /// Total length [bit].
    pub fn bits(&self) -> u32 {
        self.entries().iter().map(|e| u32::from(e.bits)).sum()
    }

    /// Frame length [byte] = ⌈bits / 8⌉.
    pub fn len_bytes(&self) -> u8 {
        self.bits().div_ceil(8) as u8
    }

    /// Bit offset and length of the entry for `index:sub`, if mapped.
    pub fn locate(&self, index: u16, sub: u8) -> Option<(u32, u8)> {
        let mut off = 0u32;
        for e in self.entries() {
            if e.index == index && e.sub == sub {
                return Some((off, e.bits));
            }
            off += u32::from(e.bits);
        }
        None
    }

    /// Pack one raw value per entry (the low `bits` bits of each are used, LSB first, entries
    /// consecutive — CiA 301's little-endian bit order). Returns the data and its length.
    pub fn pack(&self, values: &[u64]) -> Result<([u8; 8], u8), PdoError> {
        if values.len() != usize::from(self.count) {
            return Err(PdoError::ValueCount {
                expected: usize::from(self.count),
                got: values.len(),
            });
        }
        let mut acc: u64 = 0;
        let mut off = 0u32;
        for (e, v) in self.entries().iter().zip(values) {
            acc |= (v & mask(e.bits)) << off;
            off += u32::from(e.bits);
        }
        Ok((acc.to_le_bytes(), self.len_bytes()))
    }

    /// Unpack raw values (zero-extended; see [`sign_extend`]) into `out`, one per entry;
    /// returns the count. Extra bytes in `data` are ignored (CiA 301 allows longer PDOs).
    pub fn unpack(&self, data: &[u8], out: &mut [u64]) -> Result<usize, PdoError> {
        let n = usize::from(self.count);
        if out.len() < n {
            return Err(PdoError::ValueCount {
                expected: n,
                got: out.len(),
            });
        }
        let need = self.len_bytes();
        if data.len() < usize::from(need) {
            return Err(PdoError::ShortFrame {
                needed: need,
                got: data.len().min(255) as u8,
            });
        }
        let mut b = [0u8; 8];
        let k = data.len().min(8);
        b[..k].copy_from_slice(&data[..k]);
        let acc = u64::from_le_bytes(b);
        let mut off = 0u32;
        for (e, o) in self.entries().iter().zip(out.iter_mut()) {
            *o = (acc.checked_shr(off).unwrap_or(0)) & mask(e.bits);
            off += u32::from(e.bits);
        }
        Ok(n)
    }
}

fn mask(bits: u8) -> u64 {
    if bits >= 64 {
        u64::MAX
    } else {
        (1u64 << bits) - 1
    }
}

/// Interpret the low `bits` bits of `v` as two's complement.
pub fn sign_extend(v: u64, bits: u8) -> i64 {
    if bits == 0 || bits >= 64 {
        return v as i64;
    }
    let shift = 64 - u32::from(bits);
    ((v << shift) as i64) >> shift
}

/// PDO communication parameters (the sub-indices the remap writes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PdoComm {
    /// COB-ID without the valid bit (bit 30 "no RTR" may be set).
    pub cob_id: u32,
    /// Transmission type (sub 2): 0 acyclic synchronous, 1–240 every n-th SYNC, 254/255 event.
    pub transmission_type: u8,
    /// Inhibit time (sub 3) [×100 µs]; TPDO only, written when `Some`.
    pub inhibit_100us: Option<u16>,
    /// Event timer (sub 5) [ms]; written when `Some`.
    pub event_timer_ms: Option<u16>,
}

/// One SDO expedited write of the remap procedure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SdoWrite {
    /// Object index.
    pub index: u16,
    /// Sub-index.
    pub sub: u8,
    /// Value (the low `size` bytes are sent, LE).
    pub value: u32,
    /// Size [byte], 1, 2 or 4.
    pub size: u8,
}

impl SdoWrite {
    /// The data bytes to download.
    pub fn bytes(&self) -> ([u8; 4], usize) {
        (self.value.to_le_bytes(), usize::from(self.size.clamp(1, 4)))
    }
}

/// The remap procedure of one PDO as at most 14 SDO writes, in order (CiA 301 §7.4.8 / the
/// "remap in pre-operational" recipe of docs/canopen.md):
/// 1. invalidate: comm sub 1 = COB-ID | bit 31;
/// 2. comm sub 2 = transmission type; sub 3 = inhibit, sub 5 = event timer when given;
/// 3. mapping sub 0 = 0 (deactivate the mapping so entries may be written);
/// 4. mapping sub 1..n = entries;
/// 5. mapping sub 0 = n;
/// 6. validate: comm sub 1 = COB-ID.
///
/// `None` for `comm` disables the PDO: only step 1 (and the mapping count 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RemapSequence {
    writes: [SdoWrite; 14],
    len: u8,
}

impl RemapSequence {
    /// Build the sequence for PDO `num` (1–4).
    pub fn new(
        dir: PdoDir,
        num: u8,
        comm: Option<&PdoComm>,
        mapping: &PdoMapping,
    ) -> Result<RemapSequence, PdoError> {
        let ci = comm_index(dir, num)?;
        let mi = map_index(dir, num)?;
        let mut s = RemapSequence {
            writes: [SdoWrite {
                index: 0,
                sub: 0,
                value: 0,
                size: 1,
            }; 14],
            len: 0,
        };
        let Some(c) = comm else {
            // A disabled PDO: invalid COB-ID; we cannot know its COB-ID, so write the default
            // base with bit 31 — servers keep the identifier bits only as information.
            s.push(SdoWrite {
                index: ci,
                sub: 1,
                value: COB_INVALID | default_base(dir, num),
                size: 4,
            });
            s.push(SdoWrite {
                index: mi,
                sub: 0,
                value: 0,
                size: 1,
            });
            return Ok(s);
        };
        let cob = c.cob_id & !COB_INVALID;
        s.push(SdoWrite {
            index: ci,
            sub: 1,
            value: cob | COB_INVALID,
            size: 4,
        });
        s.push(SdoWrite {
            index: ci,
            sub: 2,
            value: u32::from(c.transmission_type),
            size: 1,
        });
        if let Some(t) = c.inhibit_100us {
            s.push(SdoWrite {
                index: ci,
                sub: 3,
                value: u32::from(t),
                size: 2,
            });
        }
        if let Some(t) = c.event_timer_ms {
            s.push(SdoWrite {
                index: ci,
                sub: 5,
                value: u32::from(t),
                size: 2,
            });
        }
        s.push(SdoWrite {
            index: mi,
            sub: 0,
            value: 0,
            size: 1,
        });
        for (k, e) in mapping.entries().iter().enumerate() {
            s.push(SdoWrite {
                index: mi,
                sub: k as u8 + 1,
                value: e.to_u32(),
                size: 4,
            });
        }
        s.push(SdoWrite {
            index: mi,
            sub: 0,
            value: u32::from(mapping.count),
            size: 1,
        });
        s.push(SdoWrite {
            index: ci,
            sub: 1,
            value: cob,
            size: 4,
        });
        Ok(s)
    }

    fn push(&mut self, w: SdoWrite) {
        // Capacity 14 = 1 + 3 + 1 + 8 + 1: enough for every valid input.
        if let Some(slot) = self.writes.get_mut(usize::from(self.len)) {
            *slot = w;
            self.len += 1;
        }
    }

    /// The writes, in order.
    pub fn writes(&self) -> &[SdoWrite] {
        &self.writes[..usize::from(self.len)]
    }
}

fn default_base(dir: PdoDir, num: u8) -> u32 {
    let k = usize::from(num.clamp(1, 4) - 1);
    match dir {
        PdoDir::Rpdo => cob::RPDO_BASE[k],
        PdoDir::Tpdo => cob::TPDO_BASE[k],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pack_unpack_cst_layout() {
        // RPDO1 = controlword (0x6040, 16 bit) + target torque (0x6071, 16 bit).
        let m =
            PdoMapping::new(&[MapEntry::new(0x6040, 0, 16), MapEntry::new(0x6071, 0, 16)]).unwrap();
        assert_eq!(MapEntry::new(0x6071, 0, 16).to_u32(), 0x6071_0010);
        let (d, n) = m.pack(&[0x000F, (-100i16) as u16 as u64]).unwrap();
        assert_eq!(&d[..usize::from(n)], &[0x0F, 0x00, 0x9C, 0xFF]);
        let mut out = [0u64; 8];
        assert_eq!(m.unpack(&d[..4], &mut out).unwrap(), 2);
        assert_eq!(sign_extend(out[1], 16), -100);
        // Bit-level entries.
        let b =
            PdoMapping::new(&[MapEntry::new(0x2000, 1, 3), MapEntry::new(0x2000, 2, 5)]).unwrap();
        let (d, n) = b.pack(&[0b101, 0b10011]).unwrap();
        assert_eq!((n, d[0]), (1, 0b1001_1101));
        assert_eq!(
            m.unpack(&[1, 2, 3], &mut out),
            Err(PdoError::ShortFrame { needed: 4, got: 3 })
        );
        assert!(PdoMapping::new(&[MapEntry::new(0x6064, 0, 32); 3]).is_err());
    }

    #[test]
    fn remap_order() {
        let node = NodeId::new(1).unwrap();
        let m =
            PdoMapping::new(&[MapEntry::new(0x6064, 0, 32), MapEntry::new(0x606C, 0, 32)]).unwrap();
        let c = PdoComm {
            cob_id: default_cob_id(PdoDir::Tpdo, 1, node).unwrap(),
            transmission_type: 1,
            inhibit_100us: None,
            event_timer_ms: None,
        };
        let s = RemapSequence::new(PdoDir::Tpdo, 1, Some(&c), &m).unwrap();
        let w: Vec<(u16, u8, u32)> = s
            .writes()
            .iter()
            .map(|w| (w.index, w.sub, w.value))
            .collect();
        assert_eq!(
            w,
            vec![
                (0x1800, 1, 0x8000_0181),
                (0x1800, 2, 1),
                (0x1A00, 0, 0),
                (0x1A00, 1, 0x6064_0020),
                (0x1A00, 2, 0x606C_0020),
                (0x1A00, 0, 2),
                (0x1800, 1, 0x181),
            ]
        );
    }
}
