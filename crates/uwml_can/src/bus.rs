//! The `CanBus` trait every backend implements, its typed errors, and `open(uri)`.

use std::fmt;
use std::time::{Duration, Instant};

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

impl std::error::Error for BusError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            BusError::Io(e) => Some(e),
            BusError::InvalidFrame(e) => Some(e),
            _ => None,
        }
    }
}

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

/// A parsed bus URI (SPEC §10).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BusUri {
    /// `socketcan://IFACE`: a Linux SocketCAN interface.
    SocketCan {
        /// Interface name, e.g. `can0`.
        iface: String,
    },
    /// `socketcand://HOST:PORT/CHANNEL`: a socketcand server (or `uwml vcan`).
    Socketcand {
        /// Host name or address (IPv6 in brackets).
        host: String,
        /// TCP port.
        port: u16,
        /// Channel (bus) name on the server, e.g. `vcan0`.
        channel: String,
    },
    /// `socketcand:///PATH/CHANNEL`: the socketcand protocol over the Unix-domain socket
    /// `/PATH` of a `uwml vcan --unix /PATH` hub (empty host, as in `file:///`).
    SocketcandUnix {
        /// Absolute path of the socket.
        path: String,
        /// Channel (bus) name on the server, e.g. `vcan0`.
        channel: String,
    },
    /// `mem://NAME`: the in-process bus `NAME`.
    Mem {
        /// Bus name, shared by all handles of the process opened with it.
        name: String,
    },
}

fn valid_name(s: &str) -> bool {
    // socketcand channel names travel inside `< open NAME >`: no spaces, no angle brackets.
    !s.is_empty()
        && s.len() <= 64
        && s.bytes()
            .all(|b| b.is_ascii_graphic() && b != b'<' && b != b'>')
}

impl BusUri {
    /// Parse `socketcan://IFACE`, `socketcand://HOST:PORT/CHANNEL` or `mem://NAME`.
    pub fn parse(uri: &str) -> Result<BusUri, BusError> {
        let bad = |why: String| BusError::InvalidUri(format!("{uri:?}: {why}"));
        let (scheme, rest) = uri.split_once("://").ok_or_else(|| {
            bad("expected socketcan://IFACE, socketcand://HOST:PORT/CHANNEL or mem://NAME".into())
        })?;
        match scheme {
            "socketcan" => {
                if rest.is_empty() || rest.len() > 15 || !valid_name(rest) || rest.contains('/') {
                    return Err(bad(
                        "interface name must be 1–15 printable characters without '/'".into(),
                    ));
                }
                Ok(BusUri::SocketCan {
                    iface: rest.to_string(),
                })
            }
            "mem" => {
                if !valid_name(rest) {
                    return Err(bad("bus name must be 1–64 printable characters".into()));
                }
                Ok(BusUri::Mem {
                    name: rest.to_string(),
                })
            }
            "socketcand" if rest.starts_with('/') => {
                let (path, channel) = rest
                    .rsplit_once('/')
                    .filter(|(p, _)| p.len() > 1)
                    .ok_or_else(|| {
                        bad("expected socketcand:///PATH/CHANNEL (socket path missing)".into())
                    })?;
                if !valid_name(channel) {
                    return Err(bad("channel must be 1–64 printable characters".into()));
                }
                // sun_path holds 108 bytes including the terminating NUL.
                if path.len() > 107 || path.contains('\0') {
                    return Err(bad(format!(
                        "socket path of {} bytes: allowed 2–107 bytes without NUL",
                        path.len()
                    )));
                }
                Ok(BusUri::SocketcandUnix {
                    path: path.to_string(),
                    channel: channel.to_string(),
                })
            }
            "socketcand" => {
                let (hostport, channel) = rest.split_once('/').ok_or_else(|| {
                    bad("expected socketcand://HOST:PORT/CHANNEL (channel missing)".into())
                })?;
                if !valid_name(channel) || channel.contains('/') {
                    return Err(bad(
                        "channel must be 1–64 printable characters without '/'".into()
                    ));
                }
                let (host, port) = if let Some(h) = hostport.strip_prefix('[') {
                    let (h, p) = h
                        .split_once("]:")
                        .ok_or_else(|| bad("expected [IPv6]:PORT".into()))?;
                    (h, p)
                } else {
                    hostport
                        .rsplit_once(':')
                        .ok_or_else(|| bad("expected HOST:PORT (port missing)".into()))?
                };
                if host.is_empty() {
                    return Err(bad("host missing".into()));
                }
                let port: u16 = port
                    .parse()
                    .ok()
                    .filter(|p| *p != 0)
                    .ok_or_else(|| bad(format!("port {port:?}: allowed 1–65535")))?;
                Ok(BusUri::Socketcand {
                    host: host.to_string(),
                    port,
                    channel: channel.to_string(),
                })
            }
            other => Err(bad(format!(
                "unknown scheme {other:?}; allowed socketcan, socketcand, mem"
            ))),
        }
    }
}

/// Open the bus named by `uri` (SPEC §10): `socketcan://IFACE`, `socketcand://HOST:PORT/CHANNEL`
/// or `mem://NAME`; also `socketcand:///PATH/CHANNEL` (a `uwml vcan --unix PATH` hub).
pub fn open(uri: &str) -> Result<Box<dyn CanBus + Send>, BusError> {
    match BusUri::parse(uri)? {
        BusUri::Mem { name } => Ok(Box::new(crate::mem::MemBus::open(&name))),
        BusUri::Socketcand {
            host,
            port,
            channel,
        } => Ok(Box::new(crate::socketcand_client::SocketcandBus::connect(
            &host, port, &channel, uri,
        )?)),
        BusUri::SocketcandUnix { path, channel } => Ok(Box::new(
            crate::socketcand_client::SocketcandBus::connect_unix(&path, &channel, uri)?,
        )),
        BusUri::SocketCan { iface } => Ok(Box::new(crate::socketcan_bus::SocketCanBus::open(
            &iface, uri,
        )?)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_selects_the_backend_and_boxes_are_buses() {
        fn generic<B: CanBus>(mut b: B) -> String {
            b.send(&Frame::new(0x100, &[1]).unwrap()).unwrap();
            b.uri().to_string()
        }
        let mut rx = open("mem://bus-open-test").unwrap();
        let tx = open("mem://bus-open-test").unwrap();
        assert_eq!(generic(tx), "mem://bus-open-test");
        assert_eq!(rx.try_recv().unwrap().unwrap().payload(), &[1]);
        assert_eq!(
            rx.now_us(),
            0,
            "mem:// keeps its virtual clock through the box"
        );
        let e = open("socketcan://nonexistent0").err().unwrap();
        assert_eq!(e.kind(), BusErrorKind::Io, "{e}");
        assert!(e.to_string().contains("socketcan://nonexistent0"), "{e}");
    }

    #[test]
    fn uri_parsing() {
        assert_eq!(
            BusUri::parse("mem://leg").unwrap(),
            BusUri::Mem { name: "leg".into() }
        );
        assert_eq!(
            BusUri::parse("socketcan://can0").unwrap(),
            BusUri::SocketCan {
                iface: "can0".into()
            }
        );
        assert_eq!(
            BusUri::parse("socketcand://127.0.0.1:29536/vcan0").unwrap(),
            BusUri::Socketcand {
                host: "127.0.0.1".into(),
                port: 29536,
                channel: "vcan0".into()
            }
        );
        assert_eq!(
            BusUri::parse("socketcand://[::1]:29536/can0").unwrap(),
            BusUri::Socketcand {
                host: "::1".into(),
                port: 29536,
                channel: "can0".into()
            }
        );
        assert_eq!(
            BusUri::parse("socketcand:///tmp/uwml-vcan.sock/vcan0").unwrap(),
            BusUri::SocketcandUnix {
                path: "/tmp/uwml-vcan.sock".into(),
                channel: "vcan0".into()
            }
        );
        let long = format!("socketcand:///{}/vcan0", "x".repeat(107));
        for bad in [
            "socketcand:///vcan0",
            "socketcand:///tmp/s.sock/",
            "socketcand:///tmp/s.sock/a b",
            long.as_str(),
            "",
            "mem://",
            "mem://a b",
            "tcp://x",
            "socketcand://127.0.0.1/vcan0",
            "socketcand://127.0.0.1:0/vcan0",
            "socketcand://127.0.0.1:70000/vcan0",
            "socketcand://127.0.0.1:1234",
            "socketcand://:1234/x",
            "socketcan://",
            "socketcan://a/b",
            "socketcan://waytoolonginterfacename",
        ] {
            let e = BusUri::parse(bad).unwrap_err();
            assert_eq!(e.kind(), BusErrorKind::InvalidUri, "{bad}");
            assert!(e.to_string().contains("bus URI"), "{e}");
        }
    }
}
