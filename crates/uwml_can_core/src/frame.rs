//! The CAN frame shared by every backend, the CANopen master and the simulated drives (`no_std`).

/// A classical CAN 2.0 data frame (no CAN FD).
///
/// `timestamp_us` is the receive time in microseconds on the backend's clock (monotonic for
/// SocketCAN and socketcand, the virtual time for `mem://`); 0 on frames being sent.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Frame {
    /// Identifier: 11 bits (≤ 0x7FF) unless `extended`, then 29 bits (≤ 0x1FFF_FFFF).
    pub id: u32,
    /// 29-bit identifier.
    pub extended: bool,
    /// Remote transmission request (no data).
    pub rtr: bool,
    /// Data length code, 0–8.
    pub len: u8,
    /// Payload; bytes past `len` are zero.
    pub data: [u8; 8],
    /// Receive timestamp [µs].
    pub timestamp_us: u64,
}

/// A frame could not be built: the field, and the allowed range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// Standard identifier above 0x7FF.
    StandardIdTooLarge(u32),
    /// Extended identifier above 0x1FFF_FFFF.
    ExtendedIdTooLarge(u32),
    /// More than 8 data bytes.
    TooLong(usize),
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FrameError::StandardIdTooLarge(id) => {
                write!(f, "frame id 0x{id:X}: a standard id must be ≤ 0x7FF")
            }
            FrameError::ExtendedIdTooLarge(id) => {
                write!(f, "frame id 0x{id:X}: an extended id must be ≤ 0x1FFFFFFF")
            }
            FrameError::TooLong(n) => write!(f, "frame data: {n} bytes, allowed 0–8"),
        }
    }
}

impl core::error::Error for FrameError {}

impl Frame {
    /// A standard (11-bit) data frame.
    pub fn new(id: u32, data: &[u8]) -> Result<Frame, FrameError> {
        if id > 0x7FF {
            return Err(FrameError::StandardIdTooLarge(id));
        }
        Self::build(id, false, data)
    }

    /// An extended (29-bit) data frame.
    pub fn new_extended(id: u32, data: &[u8]) -> Result<Frame, FrameError> {
        if id > 0x1FFF_FFFF {
            return Err(FrameError::ExtendedIdTooLarge(id));
        }
        Self::build(id, true, data)
    }

    fn build(id: u32, extended: bool, data: &[u8]) -> Result<Frame, FrameError> {
        if data.len() > 8 {
            return Err(FrameError::TooLong(data.len()));
        }
        let mut d = [0u8; 8];
        d[..data.len()].copy_from_slice(data);
        Ok(Frame {
            id,
            extended,
            rtr: false,
            len: data.len() as u8,
            data: d,
            timestamp_us: 0,
        })
    }

    /// Check the fields of a frame built by hand: id in range for its format, `len` ≤ 8.
    pub fn validate(&self) -> Result<(), FrameError> {
        if self.extended {
            if self.id > 0x1FFF_FFFF {
                return Err(FrameError::ExtendedIdTooLarge(self.id));
            }
        } else if self.id > 0x7FF {
            return Err(FrameError::StandardIdTooLarge(self.id));
        }
        if self.len > 8 {
            return Err(FrameError::TooLong(usize::from(self.len)));
        }
        Ok(())
    }

    /// The payload, `len` bytes.
    pub fn payload(&self) -> &[u8] {
        &self.data[..usize::from(self.len.min(8))]
    }
}
