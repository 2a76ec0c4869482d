//! SDO protocol building blocks (CiA 301 §7.2.4): abort codes and the command-byte codecs of
//! both directions, for the client in [`crate::sdo_client`] and for SDO servers (simulated drives).
//!
//! Every SDO frame has 8 data bytes: byte 0 command specifier, bytes 1–2 index (LE), byte 3
//! sub-index, bytes 4–7 data; segments carry 7 data bytes after the command byte.
//! Block transfer (ccs 5/6) is not implemented: it decodes as [`SdoCodecError::UnsupportedCommand`]
//! and a server answers it with [`AbortCode::InvalidCommand`].

/// SDO abort code (CiA 301 table 22), the 32-bit value of an abort frame's bytes 4–7.
///
/// Total both ways: `AbortCode::from(u32)` maps unlisted values to [`AbortCode::Other`] so no code
/// received from a server is lost, and `u32::from(code)` gives the value back.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AbortCode {
    /// 0x0503_0000 toggle bit not alternated.
    ToggleBit,
    /// 0x0504_0000 SDO protocol timed out.
    Timeout,
    /// 0x0504_0001 client/server command specifier not valid or unknown.
    InvalidCommand,
    /// 0x0504_0002 invalid block size (block mode).
    InvalidBlockSize,
    /// 0x0504_0003 invalid sequence number (block mode).
    InvalidSequenceNumber,
    /// 0x0504_0004 CRC error (block mode).
    CrcError,
    /// 0x0504_0005 out of memory.
    OutOfMemory,
    /// 0x0601_0000 unsupported access to an object.
    UnsupportedAccess,
    /// 0x0601_0001 attempt to read a write-only object.
    WriteOnly,
    /// 0x0601_0002 attempt to write a read-only object.
    ReadOnly,
    /// 0x0602_0000 object does not exist in the object dictionary.
    NoObject,
    /// 0x0604_0041 object cannot be mapped to the PDO.
    NotMappable,
    /// 0x0604_0042 number and length of the mapped objects would exceed the PDO length.
    MappingTooLong,
    /// 0x0604_0043 general parameter incompatibility.
    ParameterIncompatibility,
    /// 0x0604_0047 general internal incompatibility in the device.
    InternalIncompatibility,
    /// 0x0606_0000 access failed due to a hardware error.
    HardwareError,
    /// 0x0607_0010 data type does not match, length of service parameter does not match.
    TypeLengthMismatch,
    /// 0x0607_0012 data type does not match, length of service parameter too high.
    LengthTooHigh,
    /// 0x0607_0013 data type does not match, length of service parameter too low.
    LengthTooLow,
    /// 0x0609_0011 sub-index does not exist.
    NoSubIndex,
    /// 0x0609_0030 value range of parameter exceeded (write access only).
    ValueRange,
    /// 0x0609_0031 value of parameter written too high.
    ValueTooHigh,
    /// 0x0609_0032 value of parameter written too low.
    ValueTooLow,
    /// 0x0609_0036 maximum value is less than minimum value.
    MaxLessThanMin,
    /// 0x060A_0023 resource not available: SDO connection.
    ResourceNotAvailable,
    /// 0x0800_0000 general error.
    General,
    /// 0x0800_0020 data cannot be transferred or stored to the application.
    CannotStore,
    /// 0x0800_0021 … because of local control.
    CannotStoreLocalControl,
    /// 0x0800_0022 … because of the present device state.
    CannotStoreDeviceState,
    /// 0x0800_0023 object dictionary dynamic generation failed or no object dictionary present.
    OdGenerationFailed,
    /// 0x0800_0024 no data available.
    NoData,
    /// A value not listed in CiA 301 (manufacturer-specific or malformed), kept verbatim.
    Other(u32),
}

/// Every named abort code with its value, in CiA 301 order (for tables, tests and servers).
pub const ABORT_CODES: [(AbortCode, u32); 31] = [
    (AbortCode::ToggleBit, 0x0503_0000),
    (AbortCode::Timeout, 0x0504_0000),
    (AbortCode::InvalidCommand, 0x0504_0001),
    (AbortCode::InvalidBlockSize, 0x0504_0002),
    (AbortCode::InvalidSequenceNumber, 0x0504_0003),
    (AbortCode::CrcError, 0x0504_0004),
    (AbortCode::OutOfMemory, 0x0504_0005),
    (AbortCode::UnsupportedAccess, 0x0601_0000),
    (AbortCode::WriteOnly, 0x0601_0001),
    (AbortCode::ReadOnly, 0x0601_0002),
    (AbortCode::NoObject, 0x0602_0000),
    (AbortCode::NotMappable, 0x0604_0041),
    (AbortCode::MappingTooLong, 0x0604_0042),
    (AbortCode::ParameterIncompatibility, 0x0604_0043),
    (AbortCode::InternalIncompatibility, 0x0604_0047),
    (AbortCode::HardwareError, 0x0606_0000),
    (AbortCode::TypeLengthMismatch, 0x0607_0010),
    (AbortCode::LengthTooHigh, 0x0607_0012),
    (AbortCode::LengthTooLow, 0x0607_0013),
    (AbortCode::NoSubIndex, 0x0609_0011),
    (AbortCode::ValueRange, 0x0609_0030),
    (AbortCode::ValueTooHigh, 0x0609_0031),
    (AbortCode::ValueTooLow, 0x0609_0032),
    (AbortCode::MaxLessThanMin, 0x0609_0036),
    (AbortCode::ResourceNotAvailable, 0x060A_0023),
    (AbortCode::General, 0x0800_0000),
    (AbortCode::CannotStore, 0x0800_0020),
    (AbortCode::CannotStoreLocalControl, 0x0800_0021),
    (AbortCode::CannotStoreDeviceState, 0x0800_0022),
    (AbortCode::OdGenerationFailed, 0x0800_0023),
    (AbortCode::NoData, 0x0800_0024),
];

impl AbortCode {
    /// The 32-bit code.
    pub const fn code(self) -> u32 {
        match self {
            AbortCode::ToggleBit => 0x0503_0000,
            AbortCode::Timeout => 0x0504_0000,
            AbortCode::InvalidCommand => 0x0504_0001,
            AbortCode::InvalidBlockSize => 0x0504_0002,
            AbortCode::InvalidSequenceNumber => 0x0504_0003,
            AbortCode::CrcError => 0x0504_0004,
            AbortCode::OutOfMemory => 0x0504_0005,
            AbortCode::UnsupportedAccess => 0x0601_0000,
            AbortCode::WriteOnly => 0x0601_0001,
            AbortCode::ReadOnly => 0x0601_0002,
            AbortCode::NoObject => 0x0602_0000,
            AbortCode::NotMappable => 0x0604_0041,
            AbortCode::MappingTooLong => 0x0604_0042,
            AbortCode::ParameterIncompatibility => 0x0604_0043,
            AbortCode::InternalIncompatibility => 0x0604_0047,
            AbortCode::HardwareError => 0x0606_0000,
            AbortCode::TypeLengthMismatch => 0x0607_0010,
            AbortCode::LengthTooHigh => 0x0607_0012,
            AbortCode::LengthTooLow => 0x0607_0013,
            AbortCode::NoSubIndex => 0x0609_0011,
            AbortCode::ValueRange => 0x0609_0030,
            AbortCode::ValueTooHigh => 0x0609_0031,
            AbortCode::ValueTooLow => 0x0609_0032,
            AbortCode::MaxLessThanMin => 0x0609_0036,
            AbortCode::ResourceNotAvailable => 0x060A_0023,
            AbortCode::General => 0x0800_0000,
            AbortCode::CannotStore => 0x0800_0020,
            AbortCode::CannotStoreLocalControl => 0x0800_0021,
            AbortCode::CannotStoreDeviceState => 0x0800_0022,
            AbortCode::OdGenerationFailed => 0x0800_0023,
            AbortCode::NoData => 0x0800_0024,
            AbortCode::Other(c) => c,
        }
    }

    /// The code for a 32-bit value; unlisted values become [`AbortCode::Other`].
    pub fn from_code(code: u32) -> AbortCode {
        ABORT_CODES
            .iter()
            .find(|(_, c)| *c == code)
            .map_or(AbortCode::Other(code), |(a, _)| *a)
    }

    /// CiA 301's description.
    pub const fn description(self) -> &'static str {
        match self {
            AbortCode::ToggleBit => "toggle bit not alternated",
            AbortCode::Timeout => "SDO protocol timed out",
            AbortCode::InvalidCommand => "command specifier not valid or unknown",
            AbortCode::InvalidBlockSize => "invalid block size",
            AbortCode::InvalidSequenceNumber => "invalid sequence number",
            AbortCode::CrcError => "CRC error",
            AbortCode::OutOfMemory => "out of memory",
            AbortCode::UnsupportedAccess => "unsupported access to an object",
            AbortCode::WriteOnly => "attempt to read a write-only object",
            AbortCode::ReadOnly => "attempt to write a read-only object",
            AbortCode::NoObject => "object does not exist in the object dictionary",
            AbortCode::NotMappable => "object cannot be mapped to the PDO",
            AbortCode::MappingTooLong => "mapped objects would exceed the PDO length",
            AbortCode::ParameterIncompatibility => "general parameter incompatibility",
            AbortCode::InternalIncompatibility => "general internal incompatibility in the device",
            AbortCode::HardwareError => "access failed due to a hardware error",
            AbortCode::TypeLengthMismatch => "data type / length does not match",
            AbortCode::LengthTooHigh => "length of service parameter too high",
            AbortCode::LengthTooLow => "length of service parameter too low",
            AbortCode::NoSubIndex => "sub-index does not exist",
            AbortCode::ValueRange => "value range of parameter exceeded",
            AbortCode::ValueTooHigh => "value of parameter written too high",
            AbortCode::ValueTooLow => "value of parameter written too low",
            AbortCode::MaxLessThanMin => "maximum value is less than minimum value",
            AbortCode::ResourceNotAvailable => "resource not available: SDO connection",
            AbortCode::General => "general error",
            AbortCode::CannotStore => "data cannot be transferred or stored to the application",
            AbortCode::CannotStoreLocalControl => {
                "data cannot be transferred or stored because of local control"
            }
            AbortCode::CannotStoreDeviceState => {
                "data cannot be transferred or stored because of the present device state"
            }
            AbortCode::OdGenerationFailed => "object dictionary generation failed or not present",
            AbortCode::NoData => "no data available",
            AbortCode::Other(_) => "abort code not listed in CiA 301",
        }
    }
}

impl From<u32> for AbortCode {
    fn from(code: u32) -> Self {
        AbortCode::from_code(code)
    }
}

impl From<AbortCode> for u32 {
    fn from(code: AbortCode) -> Self {
        code.code()
    }
}

impl core::fmt::Display for AbortCode {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "0x{:08X} ({})", self.code(), self.description())
    }
}

/// An SDO frame's payload could not be decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdoCodecError {
    /// SDO frames have exactly 8 data bytes; the length received.
    BadLength(u8),
    /// Remote frame or extended identifier.
    NotADataFrame,
    /// Command specifier not defined for this direction, or block transfer (not implemented).
    UnsupportedCommand(u8),
}

impl core::fmt::Display for SdoCodecError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SdoCodecError::BadLength(n) => write!(f, "SDO frame of {n} bytes: must be 8"),
            SdoCodecError::NotADataFrame => write!(f, "SDO frame is a remote or extended frame"),
            SdoCodecError::UnsupportedCommand(c) => {
                write!(f, "SDO command byte 0x{c:02X} not supported")
            }
        }
    }
}

impl core::error::Error for SdoCodecError {}

/// Data of an initiate frame: expedited (≤ 4 bytes inline) or segmented (size announced).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initiate {
    /// Expedited (e = 1): `len` bytes of `data` (1–4) are valid; `size_indicated` = s bit (when
    /// false the size is unspecified and all 4 bytes are delivered).
    Expedited {
        /// The 4 data bytes (unused ones are zero on send, ignored on receive).
        data: [u8; 4],
        /// Valid bytes, 1–4.
        len: u8,
        /// The s bit.
        size_indicated: bool,
    },
    /// Segmented (e = 0): `size` = bytes 4–7 when the s bit is set.
    Segmented {
        /// Total size in bytes, if indicated.
        size: Option<u32>,
    },
}

impl Initiate {
    /// An expedited transfer of 1–4 bytes with size indicated; `None` when `bytes` is empty or
    /// longer than 4.
    pub fn expedited(bytes: &[u8]) -> Option<Initiate> {
        if bytes.is_empty() || bytes.len() > 4 {
            return None;
        }
        let mut data = [0u8; 4];
        data[..bytes.len()].copy_from_slice(bytes);
        Some(Initiate::Expedited {
            data,
            len: bytes.len() as u8,
            size_indicated: true,
        })
    }

    // Bits 3–0 of an initiate command byte: n (2 bits), e, s.
    fn flags(&self) -> u8 {
        match *self {
            Initiate::Expedited {
                len,
                size_indicated: true,
                ..
            } => ((4 - len.clamp(1, 4)) << 2) | 0b11,
            Initiate::Expedited {
                size_indicated: false,
                ..
            } => 0b10,
            Initiate::Segmented { size: Some(_) } => 0b01,
            Initiate::Segmented { size: None } => 0b00,
        }
    }

    fn data_bytes(&self) -> [u8; 4] {
        match *self {
            Initiate::Expedited { data, .. } => data,
            Initiate::Segmented { size } => size.unwrap_or(0).to_le_bytes(),
        }
    }

    fn decode(cmd: u8, d: &[u8; 4]) -> Initiate {
        let e = cmd & 0b10 != 0;
        let s = cmd & 0b01 != 0;
        let n = (cmd >> 2) & 0b11;
        if e {
            let len = if s { 4 - n } else { 4 };
            let mut data = *d;
            for b in data.iter_mut().skip(len as usize) {
                *b = 0;
            }
            Initiate::Expedited {
                data,
                len,
                size_indicated: s,
            }
        } else {
            Initiate::Segmented {
                size: s.then(|| u32::from_le_bytes(*d)),
            }
        }
    }
}

/// One segment: up to 7 data bytes, the toggle bit and the last-segment flag (c bit).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Segment {
    /// Toggle bit t; the first segment has t = 0, then it alternates.
    pub toggle: bool,
    /// The 7 data bytes (unused ones zero).
    pub data: [u8; 7],
    /// Valid bytes, 0–7 (CiA 301 requires ≥ 1; 0 is accepted on receive for a final segment).
    pub len: u8,
    /// c bit: no more segments.
    pub last: bool,
}

impl Segment {
    /// A segment of `bytes` (≤ 7; longer input is cut at 7).
    pub fn new(toggle: bool, bytes: &[u8], last: bool) -> Segment {
        let n = bytes.len().min(7);
        let mut data = [0u8; 7];
        data[..n].copy_from_slice(&bytes[..n]);
        Segment {
            toggle,
            data,
            len: n as u8,
            last,
        }
    }

    /// The valid bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.data[..usize::from(self.len.min(7))]
    }

    fn command(&self) -> u8 {
        (u8::from(self.toggle) << 4) | ((7 - self.len.min(7)) << 1) | u8::from(self.last)
    }

    fn decode(b: &[u8; 8]) -> Segment {
        let len = 7 - ((b[0] >> 1) & 0b111);
        let mut data = [0u8; 7];
        data[..usize::from(len)].copy_from_slice(&b[1..1 + usize::from(len)]);
        Segment {
            toggle: b[0] & 0x10 != 0,
            data,
            len,
            last: b[0] & 1 != 0,
        }
    }
}

/// A client → server SDO request (sent on 0x600 + node).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdoRequest {
    /// ccs 1: initiate download (write).
    InitiateDownload {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Expedited data or the announced size.
        init: Initiate,
    },
    /// ccs 0: download segment.
    DownloadSegment(Segment),
    /// ccs 2: initiate upload (read), command byte 0x40.
    InitiateUpload {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// ccs 3: upload segment request, `0x60 | t << 4`.
    UploadSegment {
        /// Toggle bit.
        toggle: bool,
    },
    /// ccs 4: abort, 0x80.
    Abort {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Reason.
        code: AbortCode,
    },
}

/// A server → client SDO response (sent on 0x580 + node).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdoResponse {
    /// scs 3: initiate download response, 0x60.
    InitiateDownload {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// scs 1: download segment response, `0x20 | t << 4`.
    DownloadSegment {
        /// Toggle bit of the segment acknowledged.
        toggle: bool,
    },
    /// scs 2: initiate upload response (expedited data or the size of a segmented upload).
    InitiateUpload {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Expedited data or the announced size.
        init: Initiate,
    },
    /// scs 0: upload segment.
    UploadSegment(Segment),
    /// scs 4: abort, 0x80.
    Abort {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Reason.
        code: AbortCode,
    },
}

fn multiplexed(cmd: u8, index: u16, sub: u8, data: [u8; 4]) -> [u8; 8] {
    let i = index.to_le_bytes();
    [cmd, i[0], i[1], sub, data[0], data[1], data[2], data[3]]
}

fn check_len(data: &[u8]) -> Result<&[u8; 8], SdoCodecError> {
    data.try_into()
        .map_err(|_| SdoCodecError::BadLength(data.len().min(255) as u8))
}

fn mux(b: &[u8; 8]) -> (u16, u8, [u8; 4]) {
    (
        u16::from_le_bytes([b[1], b[2]]),
        b[3],
        [b[4], b[5], b[6], b[7]],
    )
}

impl SdoRequest {
    /// The 8 data bytes.
    pub fn encode(&self) -> [u8; 8] {
        match *self {
            SdoRequest::InitiateDownload { index, sub, init } => {
                multiplexed(0x20 | init.flags(), index, sub, init.data_bytes())
            }
            SdoRequest::DownloadSegment(seg) => segment_bytes(seg.command(), &seg),
            SdoRequest::InitiateUpload { index, sub } => multiplexed(0x40, index, sub, [0; 4]),
            SdoRequest::UploadSegment { toggle } => {
                [0x60 | (u8::from(toggle) << 4), 0, 0, 0, 0, 0, 0, 0]
            }
            SdoRequest::Abort { index, sub, code } => {
                multiplexed(0x80, index, sub, code.code().to_le_bytes())
            }
        }
    }

    /// Decode the payload of a frame on 0x600 + node. Never panics.
    pub fn decode(data: &[u8]) -> Result<SdoRequest, SdoCodecError> {
        let b = check_len(data)?;
        let (index, sub, d) = mux(b);
        Ok(match b[0] >> 5 {
            0 => SdoRequest::DownloadSegment(Segment::decode(b)),
            1 => SdoRequest::InitiateDownload {
                index,
                sub,
                init: Initiate::decode(b[0], &d),
            },
            2 => SdoRequest::InitiateUpload { index, sub },
            3 => SdoRequest::UploadSegment {
                toggle: b[0] & 0x10 != 0,
            },
            4 => SdoRequest::Abort {
                index,
                sub,
                code: AbortCode::from(u32::from_le_bytes(d)),
            },
            _ => return Err(SdoCodecError::UnsupportedCommand(b[0])),
        })
    }
}

fn segment_bytes(cmd: u8, seg: &Segment) -> [u8; 8] {
    let mut out = [0u8; 8];
    out[0] = cmd;
    out[1..].copy_from_slice(&seg.data);
    for b in out.iter_mut().skip(1 + usize::from(seg.len.min(7))) {
        *b = 0;
    }
    out
}

impl SdoResponse {
    /// The 8 data bytes.
    pub fn encode(&self) -> [u8; 8] {
        match *self {
            SdoResponse::InitiateDownload { index, sub } => multiplexed(0x60, index, sub, [0; 4]),
            SdoResponse::DownloadSegment { toggle } => {
                [0x20 | (u8::from(toggle) << 4), 0, 0, 0, 0, 0, 0, 0]
            }
            SdoResponse::InitiateUpload { index, sub, init } => {
                multiplexed(0x40 | init.flags(), index, sub, init.data_bytes())
            }
            SdoResponse::UploadSegment(seg) => segment_bytes(seg.command(), &seg),
            SdoResponse::Abort { index, sub, code } => {
                multiplexed(0x80, index, sub, code.code().to_le_bytes())
            }
        }
    }

    /// Decode the payload of a frame on 0x580 + node. Never panics.
    pub fn decode(data: &[u8]) -> Result<SdoResponse, SdoCodecError> {
        let b = check_len(data)?;
        let (index, sub, d) = mux(b);
        Ok(match b[0] >> 5 {
            0 => SdoResponse::UploadSegment(Segment::decode(b)),
            1 => SdoResponse::DownloadSegment {
                toggle: b[0] & 0x10 != 0,
            },
            2 => SdoResponse::InitiateUpload {
                index,
                sub,
                init: Initiate::decode(b[0], &d),
            },
            3 => SdoResponse::InitiateDownload { index, sub },
            4 => SdoResponse::Abort {
                index,
                sub,
                code: AbortCode::from(u32::from_le_bytes(d)),
            },
            _ => return Err(SdoCodecError::UnsupportedCommand(b[0])),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn abort_codes_round_trip() {
        for (a, c) in ABORT_CODES {
            assert_eq!(a.code(), c);
            assert_eq!(AbortCode::from(c), a);
            assert_eq!(u32::from(a), c);
        }
        assert_eq!(AbortCode::from(0x1234_5678), AbortCode::Other(0x1234_5678));
        assert_eq!(u32::from(AbortCode::Other(0x1234_5678)), 0x1234_5678);
    }

    #[test]
    fn command_bytes_of_canopen_md() {
        let e = |b: &[u8]| {
            SdoRequest::InitiateDownload {
                index: 0x6060,
                sub: 0,
                init: Initiate::expedited(b).unwrap(),
            }
            .encode()[0]
        };
        assert_eq!(
            [e(&[1]), e(&[1, 2]), e(&[1, 2, 3]), e(&[1, 2, 3, 4])],
            [0x2F, 0x2B, 0x27, 0x23]
        );
        let r = |b: &[u8]| {
            SdoResponse::InitiateUpload {
                index: 0x6061,
                sub: 0,
                init: Initiate::expedited(b).unwrap(),
            }
            .encode()[0]
        };
        assert_eq!(
            [r(&[1]), r(&[1, 2]), r(&[1, 2, 3]), r(&[1, 2, 3, 4])],
            [0x4F, 0x4B, 0x47, 0x43]
        );
        let up = SdoRequest::InitiateUpload {
            index: 0x1018,
            sub: 1,
        }
        .encode();
        assert_eq!(up, [0x40, 0x18, 0x10, 0x01, 0, 0, 0, 0]);
        let seg_up = SdoResponse::InitiateUpload {
            index: 0x1008,
            sub: 0,
            init: Initiate::Segmented { size: Some(10) },
        };
        assert_eq!(seg_up.encode(), [0x41, 0x08, 0x10, 0, 10, 0, 0, 0]);
        let seg_dn = SdoRequest::InitiateDownload {
            index: 0x1008,
            sub: 0,
            init: Initiate::Segmented { size: Some(10) },
        };
        assert_eq!(seg_dn.encode()[0], 0x21);
        assert_eq!(SdoRequest::UploadSegment { toggle: true }.encode()[0], 0x70);
        assert_eq!(
            SdoResponse::DownloadSegment { toggle: true }.encode()[0],
            0x30
        );
        // 3 bytes in the last segment: n = 4, c = 1 → 0b000_1_100_1 with t = 1.
        let s = Segment::new(true, b"abc", true);
        assert_eq!(
            SdoResponse::UploadSegment(s).encode(),
            [0x19, b'a', b'b', b'c', 0, 0, 0, 0]
        );
        assert_eq!(
            SdoResponse::decode(&SdoResponse::UploadSegment(s).encode()).unwrap(),
            SdoResponse::UploadSegment(s)
        );
        let a = SdoRequest::Abort {
            index: 0x1010,
            sub: 1,
            code: AbortCode::Timeout,
        };
        assert_eq!(a.encode(), [0x80, 0x10, 0x10, 0x01, 0x00, 0x00, 0x04, 0x05]);
        assert_eq!(SdoRequest::decode(&a.encode()).unwrap(), a);
        assert_eq!(
            SdoRequest::decode(&[0x40; 7]),
            Err(SdoCodecError::BadLength(7))
        );
        assert_eq!(
            SdoRequest::decode(&[0xC0, 0, 0, 0, 0, 0, 0, 0]),
            Err(SdoCodecError::UnsupportedCommand(0xC0))
        );
    }
}
