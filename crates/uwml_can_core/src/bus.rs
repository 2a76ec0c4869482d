//! The `CanBus` trait every backend implements and its typed errors. The error kinds and the
//! counters are `no_std`; the trait and [`BusError`] (which carries text and `std::io::Error`)
//! need the `std` feature.

#[cfg(feature = "std")]
use std::time::{Duration, Instant};
#[cfg(feature = "std")]
use std::{fmt, string::String};

#[cfg(feature = "std")]
use crate::frame::{Frame, FrameError};

/// What went wrong, as a kind the caller can match on (compare embedded-can's `ErrorKind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BusErrorKind {
    /// The transmit queue stayed full (ENOBUFS) through the bounded retries.
    BufferFull,
    /// The controller went bus-off (TEC > 255); it no longer sends until restarted.
    BusOff,
    /// The controller is error-passive (TEC or REC ≥ 128); it still works.
    ErrorPassive,
    /// Another controller or protocol error reported by an error frame.
    ControllerError,
    /// The receive queue overflowed and frames were dropped.
    Overrun,
    /// The connection or interface is gone; the handle is unusable.
    Disconnected,
    /// A frame the caller gave was not valid.
    InvalidFrame,
    /// The backend cannot carry this frame (e.g. a remote frame over socketcand).
    Unsupported,
    /// The bus URI could not be understood.
    InvalidUri,
    /// The peer broke the protocol (socketcand handshake).
    Protocol,
    /// Any other operating-system error.
    Io,
}

#[cfg(feature = "std")]
/// An error of a [`CanBus`] operation.
///
/// `BusOff`, `ErrorPassive`, `ControllerError` and `Overrun` are state reports: the handle stays
/// usable and the next call may succeed. `Disconnected` is final (see [`BusError::is_fatal`]).
#[derive(Debug)]
pub enum BusError {
    /// The transmit queue stayed full after `retries` retries (ENOBUFS, or a full socket buffer).
    BufferFull {
        /// Retries made before giving up.
        retries: u32,
    },
    /// Bus-off reported by the controller.
    BusOff,
    /// Error-passive reported by the controller.
    ErrorPassive,
    /// Another error frame: the SocketCAN error class bits (`can_id & CAN_ERR_MASK`) and data.
    ControllerError {
        /// Error class bits.
        class: u32,
        /// Error frame payload (controller, protocol and transceiver detail).
        data: [u8; 8],
    },
    /// `dropped` received frames were lost because this handle's receive queue was full.
    Overrun {
        /// Frames dropped since the last report.
        dropped: u64,
    },
    /// The connection or interface is gone.
    Disconnected(String),
    /// The frame given is not a valid classical CAN frame.
    InvalidFrame(FrameError),
    /// The backend cannot carry this frame.
    Unsupported(String),
    /// The URI is not understood.
    InvalidUri(String),
    /// The peer broke the protocol.
    Protocol(String),
    /// Another I/O error.
    Io(std::io::Error),
}

#[cfg(feature = "std")]
impl BusError {
    /// The kind of this error.
    pub fn kind(&self) -> BusErrorKind {
        match self {
            BusError::BufferFull { .. } => BusErrorKind::BufferFull,
            BusError::BusOff => BusErrorKind::BusOff,
            BusError::ErrorPassive => BusErrorKind::ErrorPassive,
            BusError::ControllerError { .. } => BusErrorKind::ControllerError,
            BusError::Overrun { .. } => BusErrorKind::Overrun,
            BusError::Disconnected(_) => BusErrorKind::Disconnected,
            BusError::InvalidFrame(_) => BusErrorKind::InvalidFrame,
            BusError::Unsupported(_) => BusErrorKind::Unsupported,
            BusError::InvalidUri(_) => BusErrorKind::InvalidUri,
            BusError::Protocol(_) => BusErrorKind::Protocol,
            BusError::Io(_) => BusErrorKind::Io,
        }
    }

    /// True when the handle cannot be used any more (disconnected, broken protocol).
    pub fn is_fatal(&self) -> bool {
        matches!(
            self.kind(),
            BusErrorKind::Disconnected | BusErrorKind::Protocol
        )
    }
}

#[cfg(feature = "std")]
impl fmt::Display for BusError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BusError::BufferFull { retries } => {
                write!(
                    f,
                    "CAN transmit buffer full (ENOBUFS) after {retries} retries"
                )
            }
            BusError::BusOff => write!(f, "CAN controller is bus-off"),
            BusError::ErrorPassive => write!(f, "CAN controller is error-passive"),
            BusError::ControllerError { class, data } => {
                write!(f, "CAN error frame: class 0x{class:08X}, data {data:02X?}")
            }
            BusError::Overrun { dropped } => {
                write!(f, "CAN receive queue overflow: {dropped} frames dropped")
            }
            BusError::Disconnected(why) => write!(f, "CAN bus disconnected: {why}"),
            BusError::InvalidFrame(e) => write!(f, "invalid CAN frame: {e}"),
            BusError::Unsupported(why) => write!(f, "unsupported: {why}"),
            BusError::InvalidUri(why) => write!(f, "bus URI: {why}"),
            BusError::Protocol(why) => write!(f, "socketcand protocol: {why}"),
            BusError::Io(e) => write!(f, "CAN I/O error: {e}"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for BusError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            BusError::Io(e) => Some(e),
            BusError::InvalidFrame(e) => Some(e),
            _ => None,
        }
    }
}

#[cfg(feature = "std")]
impl From<FrameError> for BusError {
    fn from(e: FrameError) -> Self {
        BusError::InvalidFrame(e)
    }
}

/// Counters every backend keeps (per handle).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BusStats {
    /// Frames sent.
    pub tx_frames: u64,
    /// Frames received (error frames not included).
    pub rx_frames: u64,
    /// Write calls made (a batch is one write where the backend allows it).
    pub tx_writes: u64,
    /// Retries after a full transmit buffer (ENOBUFS).
    pub tx_retries: u64,
    /// Sends that failed with `BufferFull` after the retries.
    pub tx_buffer_full: u64,
    /// Received frames dropped (receive queue overflow).
    pub rx_dropped: u64,
    /// Error frames / error reports received.
    pub error_frames: u64,
}

#[cfg(feature = "std")]
/// A CAN bus handle: send frames, receive with a deadline.
///
/// Received frames carry `timestamp_us` on the backend's clock ([`CanBus::now_us`]): the
/// process's monotonic clock ([`crate::timing::monotonic_us`]) for `socketcan://` and
/// `socketcand://`, the bus's virtual clock for `mem://`. A handle never receives its own frames.
pub trait CanBus {
    /// Send one frame.
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        self.send_batch(std::slice::from_ref(frame))
    }

    /// Send `frames` in order, in one write where the backend allows it (one cycle's frames:
    /// socketcand sends them in one TCP segment). On error, the frames before the failing one may
    /// have been sent; nothing after it is.
    fn send_batch(&mut self, frames: &[Frame]) -> Result<(), BusError>;

    /// Receive the next frame, waiting until `deadline`; `Ok(None)` when it passes first.
    /// A deadline in the past polls once without waiting.
    fn recv_deadline(&mut self, deadline: Instant) -> Result<Option<Frame>, BusError>;

    /// Receive the next frame, waiting at most `timeout`; `Ok(None)` on timeout.
    fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<Frame>, BusError> {
        let now = Instant::now();
        // A timeout too large to add is "forever"; a year is as good.
        let deadline = now
            .checked_add(timeout)
            .unwrap_or_else(|| now + Duration::from_secs(365 * 24 * 3600));
        self.recv_deadline(deadline)
    }

    /// Receive a frame already queued, without waiting.
    fn try_recv(&mut self) -> Result<Option<Frame>, BusError> {
        self.recv_deadline(Instant::now())
    }

    /// Wait up to `timeout` until every frame sent so far has left this handle (handed to the
    /// kernel or the in-process bus). Ok(true) when done, Ok(false) on timeout. Backends that
    /// never queue return Ok(true) at once.
    fn flush(&mut self, timeout: Duration) -> Result<bool, BusError> {
        let _ = timeout;
        Ok(true)
    }

    /// The backend's clock [µs], the one `timestamp_us` of received frames is on.
    fn now_us(&self) -> u64 {
        crate::timing::monotonic_us()
    }

    /// This handle's counters.
    fn stats(&self) -> BusStats;

    /// The URI this handle was opened with.
    fn uri(&self) -> &str;
}

#[cfg(feature = "std")]
/// A boxed bus is a bus, so generic code (`fn run<B: CanBus>(bus: B)`) takes what [`open`]
/// returns. Every method forwards, so the backend's own overrides are kept.
impl<B: CanBus + ?Sized> CanBus for Box<B> {
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        (**self).send(frame)
    }
    fn send_batch(&mut self, frames: &[Frame]) -> Result<(), BusError> {
        (**self).send_batch(frames)
    }
    fn recv_deadline(&mut self, deadline: Instant) -> Result<Option<Frame>, BusError> {
        (**self).recv_deadline(deadline)
    }
    fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<Frame>, BusError> {
        (**self).recv_timeout(timeout)
    }
    fn try_recv(&mut self) -> Result<Option<Frame>, BusError> {
        (**self).try_recv()
    }
    fn flush(&mut self, timeout: Duration) -> Result<bool, BusError> {
        (**self).flush(timeout)
    }
    fn now_us(&self) -> u64 {
        (**self).now_us()
    }
    fn stats(&self) -> BusStats {
        (**self).stats()
    }
    fn uri(&self) -> &str {
        (**self).uri()
    }
}
