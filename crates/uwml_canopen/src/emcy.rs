//! EMCY (emergency) codec, CiA 301 §7.2.7: 8 bytes = error code (u16 LE), error register
//! (object 0x1001), 5 manufacturer-specific bytes. Elmo drives send code 0xFF00 with their own
//! error code in byte 3 (the first manufacturer byte) and data in bytes 4–7.

use crate::cob::{self, NodeId};
use crate::frame_of;
use uwml_can_core::Frame;

/// Error class, from the high byte(s) of the error code (CiA 301 table 21).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EmcyClass {
    /// 0x00xx: error reset or no error.
    Reset,
    /// 0x10xx: generic error.
    Generic,
    /// 0x2xxx: current.
    Current,
    /// 0x3xxx: voltage.
    Voltage,
    /// 0x4xxx: temperature.
    Temperature,
    /// 0x50xx: device hardware.
    Hardware,
    /// 0x6xxx: device software.
    Software,
    /// 0x70xx: additional modules.
    AdditionalModules,
    /// 0x8xxx: monitoring (communication, protocol).
    Monitoring,
    /// 0x90xx: external error.
    External,
    /// 0xF0xx: additional functions.
    AdditionalFunctions,
    /// 0xFFxx: device specific (Elmo: 0xFF00 with the Elmo code in byte 3).
    DeviceSpecific,
    /// A code in none of CiA 301's ranges.
    Unknown,
}

impl EmcyClass {
    /// The class of an error code.
    pub const fn of(code: u16) -> EmcyClass {
        match code >> 8 {
            0x00 => EmcyClass::Reset,
            0x10 => EmcyClass::Generic,
            0x20..=0x2F => EmcyClass::Current,
            0x30..=0x3F => EmcyClass::Voltage,
            0x40..=0x4F => EmcyClass::Temperature,
            0x50 => EmcyClass::Hardware,
            0x60..=0x6F => EmcyClass::Software,
            0x70 => EmcyClass::AdditionalModules,
            0x80..=0x8F => EmcyClass::Monitoring,
            0x90 => EmcyClass::External,
            0xF0 => EmcyClass::AdditionalFunctions,
            0xFF => EmcyClass::DeviceSpecific,
            _ => EmcyClass::Unknown,
        }
    }
}

/// The error codes the master, the runtime and the simulated drives name (CiA 301 table 21,
/// docs/canopen.md): one table for the three.
pub mod codes {
    /// Error reset / no error.
    pub const RESET: u16 = 0x0000;
    /// Generic communication error (the drive's SYNC watchdog: SYNC lost).
    pub const COMMUNICATION: u16 = 0x8100;
    /// CAN overrun (objects lost).
    pub const CAN_OVERRUN: u16 = 0x8110;
    /// CAN in error passive mode.
    pub const ERROR_PASSIVE: u16 = 0x8120;
    /// Life guard or heartbeat error.
    pub const HEARTBEAT: u16 = 0x8130;
    /// Recovered from bus off.
    pub const BUS_OFF_RECOVERED: u16 = 0x8140;
    /// PDO not processed because of a length error.
    pub const PDO_LENGTH: u16 = 0x8210;
    /// RPDO timeout (missed setpoints beyond 0x2F75, or the RPDO event timer).
    pub const RPDO_TIMEOUT: u16 = 0x8250;
    /// Elmo-specific error; the Elmo code is in byte 3.
    pub const ELMO: u16 = 0xFF00;
}

/// Error register 0x1001 bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct ErrorRegister(pub u8);

impl ErrorRegister {
    /// Bit 0: generic error (set whenever any error is active).
    pub const fn generic(self) -> bool {
        self.0 & 0x01 != 0
    }
    /// Bit 1: current.
    pub const fn current(self) -> bool {
        self.0 & 0x02 != 0
    }
    /// Bit 2: voltage.
    pub const fn voltage(self) -> bool {
        self.0 & 0x04 != 0
    }
    /// Bit 3: temperature.
    pub const fn temperature(self) -> bool {
        self.0 & 0x08 != 0
    }
    /// Bit 4: communication error (overrun, error state).
    pub const fn communication(self) -> bool {
        self.0 & 0x10 != 0
    }
    /// Bit 5: device profile specific.
    pub const fn profile(self) -> bool {
        self.0 & 0x20 != 0
    }
    /// Bit 7: manufacturer specific.
    pub const fn manufacturer(self) -> bool {
        self.0 & 0x80 != 0
    }
}

/// A decoded emergency message.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Emcy {
    /// Emergency error code (bytes 0–1, LE); 0x0000 = error reset.
    pub code: u16,
    /// Error register 0x1001 (byte 2).
    pub register: ErrorRegister,
    /// Manufacturer-specific bytes 3–7.
    pub manufacturer: [u8; 5],
}

/// An EMCY frame that could not be decoded (the frame is kept by the caller).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EmcyError {
    /// EMCY has 8 data bytes; the length received.
    BadLength(u8),
    /// Remote or extended frame, or not on an EMCY COB-ID.
    NotEmcy,
}

impl core::fmt::Display for EmcyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            EmcyError::BadLength(n) => write!(f, "EMCY frame of {n} bytes: must be 8"),
            EmcyError::NotEmcy => write!(f, "not an EMCY frame (id 0x081–0x0FF, data frame)"),
        }
    }
}

impl core::error::Error for EmcyError {}

impl Emcy {
    /// Decode 8 data bytes. Never panics.
    pub fn decode(data: &[u8]) -> Result<Emcy, EmcyError> {
        let b: &[u8; 8] = data
            .try_into()
            .map_err(|_| EmcyError::BadLength(data.len().min(255) as u8))?;
        Ok(Emcy {
            code: u16::from_le_bytes([b[0], b[1]]),
            register: ErrorRegister(b[2]),
            manufacturer: [b[3], b[4], b[5], b[6], b[7]],
        })
    }

    /// Decode a received frame: the producing node and the message.
    pub fn decode_frame(frame: &Frame) -> Result<(NodeId, Emcy), EmcyError> {
        if frame.rtr || frame.extended {
            return Err(EmcyError::NotEmcy);
        }
        match cob::classify(frame.id, false) {
            cob::Cob::Emcy(node) => Ok((node, Emcy::decode(frame.payload())?)),
            _ => Err(EmcyError::NotEmcy),
        }
    }

    /// The 8 data bytes.
    pub fn encode(&self) -> [u8; 8] {
        let c = self.code.to_le_bytes();
        let m = self.manufacturer;
        [c[0], c[1], self.register.0, m[0], m[1], m[2], m[3], m[4]]
    }

    /// The frame a node sends.
    pub fn frame(&self, node: NodeId) -> Frame {
        frame_of(cob::emcy(node), &self.encode())
    }

    /// The error class.
    pub const fn class(&self) -> EmcyClass {
        EmcyClass::of(self.code)
    }

    /// Error reset (code 0x0000): the producer has no active error any more.
    pub const fn is_reset(&self) -> bool {
        self.code == codes::RESET
    }

    /// Elmo's own error code (byte 3) and data bytes 4–7, for code 0xFF00; `None` otherwise.
    pub const fn elmo(&self) -> Option<ElmoError> {
        if self.code != codes::ELMO {
            return None;
        }
        let m = self.manufacturer;
        Some(ElmoError {
            code: m[0],
            data1: u16::from_le_bytes([m[1], m[2]]),
            data2: u16::from_le_bytes([m[3], m[4]]),
        })
    }
}

/// The Elmo-specific part of an 0xFF00 emergency: Elmo's error code and its two data fields
/// (their meaning depends on the code; see the drive's command reference).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ElmoError {
    /// Elmo error code (EMCY byte 3).
    pub code: u8,
    /// Data field 1 (bytes 4–5, LE).
    pub data1: u16,
    /// Data field 2 (bytes 6–7, LE).
    pub data2: u16,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decode_elmo_and_classes() {
        let e = Emcy::decode(&[0x00, 0xFF, 0x81, 0x56, 0x34, 0x12, 0x78, 0x56]).unwrap();
        assert_eq!(e.code, 0xFF00);
        assert_eq!(e.class(), EmcyClass::DeviceSpecific);
        assert!(e.register.generic() && e.register.manufacturer());
        assert_eq!(
            e.elmo(),
            Some(ElmoError {
                code: 0x56,
                data1: 0x1234,
                data2: 0x5678
            })
        );
        assert_eq!(Emcy::decode(&e.encode()).unwrap(), e);
        let f = e.frame(NodeId::new(3).unwrap());
        assert_eq!(f.id, 0x83);
        assert_eq!(Emcy::decode_frame(&f).unwrap().0.get(), 3);
        assert_eq!(EmcyClass::of(0x2310), EmcyClass::Current);
        assert_eq!(EmcyClass::of(0x8130), EmcyClass::Monitoring);
        assert_eq!(EmcyClass::of(0x0000), EmcyClass::Reset);
        assert_eq!(Emcy::decode(&[0; 4]), Err(EmcyError::BadLength(4)));
        assert_eq!(
            Emcy::decode_frame(&frame_of(0x80, &[0; 8])),
            Err(EmcyError::NotEmcy)
        );
    }
}
