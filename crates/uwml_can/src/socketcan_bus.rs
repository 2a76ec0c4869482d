//! `socketcan://IFACE`: a Linux SocketCAN raw socket (the `socketcan` crate), error frames on.
//!
//! The socket is non-blocking: a receive waits with poll(2) until its deadline, and a send that
//! meets a full transmit queue (ENOBUFS: the interface's txqueuelen is exhausted, which poll does
//! not signal) sleeps [`ENOBUFS_RETRY_WAIT`] and retries at most [`ENOBUFS_RETRIES`] times,
//! counting every retry in `BusStats::tx_retries`, then fails with `BufferFull`.
//!
//! Only kernels with CAN support can open one; elsewhere `open` fails with a clear error and the
//! tests that need an interface skip, saying why. The frame conversions are pure and always tested.

use std::io;
use std::os::fd::AsRawFd;
use std::time::{Duration, Instant};

use socketcan::{
    CanDataFrame, CanErrorFrame, CanFrame, CanRemoteFrame, CanSocket, EmbeddedFrame, ExtendedId,
    Id, Socket, SocketOptions, StandardId,
};

use crate::bus::{BusError, BusStats, CanBus};
use crate::frame::Frame;
use crate::sys::{self, PollFd, POLLIN};
use crate::timing::monotonic_us;

/// Error class mask of an error frame's `can_id` (linux/can.h `CAN_ERR_MASK`).
pub const CAN_ERR_MASK: u32 = 0x1FFF_FFFF;
/// Error class: controller problem, details in data[1] (linux/can/error.h).
pub const CAN_ERR_CRTL: u32 = 0x0000_0004;
/// Error class: bus-off.
pub const CAN_ERR_BUSOFF: u32 = 0x0000_0040;
/// Error class: controller restarted (left bus-off).
pub const CAN_ERR_RESTARTED: u32 = 0x0000_0100;
/// data[1] with `CAN_ERR_CRTL`: receive error counter reached the error-passive level.
pub const CAN_ERR_CRTL_RX_PASSIVE: u8 = 0x10;
/// data[1] with `CAN_ERR_CRTL`: transmit error counter reached the error-passive level.
pub const CAN_ERR_CRTL_TX_PASSIVE: u8 = 0x20;

/// Retries after ENOBUFS before `BufferFull`.
pub const ENOBUFS_RETRIES: u32 = 10;
/// Wait before each retry (ten retries bound a send to about 1 ms, the cycle period).
pub const ENOBUFS_RETRY_WAIT: Duration = Duration::from_micros(100);

/// The typed error of a SocketCAN error frame with class bits `class` and payload `data`:
/// bus-off first (the worst), then error-passive, else a general controller error.
pub fn classify_error(class: u32, data: [u8; 8]) -> BusError {
    if class & CAN_ERR_BUSOFF != 0 {
        BusError::BusOff
    } else if class & CAN_ERR_CRTL != 0
        && data[1] & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE) != 0
    {
        BusError::ErrorPassive
    } else {
        BusError::ControllerError { class, data }
    }
}

/// Convert a frame to the `socketcan` crate's type (validating it first).
pub fn to_socketcan(frame: &Frame) -> Result<CanFrame, BusError> {
    frame.validate()?;
    let id: Id = if frame.extended {
        Id::Extended(
            ExtendedId::new(frame.id).ok_or(crate::FrameError::ExtendedIdTooLarge(frame.id))?,
        )
    } else {
        let raw =
            u16::try_from(frame.id).map_err(|_| crate::FrameError::StandardIdTooLarge(frame.id))?;
        Id::Standard(StandardId::new(raw).ok_or(crate::FrameError::StandardIdTooLarge(frame.id))?)
    };
    let f = if frame.rtr {
        CanRemoteFrame::new_remote(id, usize::from(frame.len)).map(CanFrame::Remote)
    } else {
        CanDataFrame::new(id, frame.payload()).map(CanFrame::Data)
    };
    f.ok_or_else(|| BusError::InvalidFrame(crate::FrameError::TooLong(usize::from(frame.len))))
}

/// Convert a received `socketcan` frame: data and remote frames to [`Frame`] (stamped
/// `timestamp_us`), error frames to their typed error.
pub fn from_socketcan(frame: &CanFrame, timestamp_us: u64) -> Result<Frame, BusError> {
    let (id, extended) = match EmbeddedFrame::id(frame) {
        Id::Standard(s) => (u32::from(s.as_raw()), false),
        Id::Extended(e) => (e.as_raw(), true),
    };
    match frame {
        CanFrame::Error(e) => Err(error_of(e)),
        CanFrame::Remote(r) => Ok(Frame {
            id,
            extended,
            rtr: true,
            len: r.dlc().min(8) as u8,
            data: [0; 8],
            timestamp_us,
        }),
        CanFrame::Data(d) => {
            let payload = d.data();
            let n = payload.len().min(8);
            let mut data = [0u8; 8];
            data[..n].copy_from_slice(&payload[..n]);
            Ok(Frame {
                id,
                extended,
                rtr: false,
                len: n as u8,
                data,
                timestamp_us,
            })
        }
    }
}

fn error_of(e: &CanErrorFrame) -> BusError {
    let mut data = [0u8; 8];
    let p = e.data();
    let n = p.len().min(8);
    data[..n].copy_from_slice(&p[..n]);
    classify_error(e.error_bits(), data)
}

/// An open SocketCAN interface.
pub struct SocketCanBus {
    sock: CanSocket,
    uri: String,
    stats: BusStats,
}

impl SocketCanBus {
    /// Open `iface` (e.g. `can0`) with all error frames enabled.
    pub fn open(iface: &str, uri: &str) -> Result<SocketCanBus, BusError> {
        if let Err(e) = crate::sys::af_can_socket_probe() {
            return Err(BusError::Io(io::Error::new(
                e.kind(),
                format!("{uri}: this kernel has no SocketCAN: socket(AF_CAN, SOCK_RAW, CAN_RAW) failed: {e}; use socketcand:// with `uwml vcan` or mem:// instead"),
            )));
        }
        let ctx = |e: io::Error| {
            BusError::Io(io::Error::new(
                e.kind(),
                format!("{uri}: cannot open SocketCAN interface {iface:?}: {e} (does this kernel have CAN, and is the interface up?)"),
            ))
        };
        let sock = CanSocket::open(iface).map_err(ctx)?;
        sock.set_error_filter_accept_all().map_err(ctx)?;
        sock.set_nonblocking(true).map_err(ctx)?;
        Ok(SocketCanBus {
            sock,
            uri: uri.to_string(),
            stats: BusStats::default(),
        })
    }

    fn write_one(&mut self, f: &CanFrame) -> Result<(), BusError> {
        let sock = &self.sock;
        write_with_retry(
            || sock.write_frame(f),
            &mut self.stats,
            &self.uri,
            ENOBUFS_RETRIES,
            ENOBUFS_RETRY_WAIT,
        )
    }
}

/// One write with the bounded ENOBUFS retry: `write` is retried after `wait` at most `retries`
/// times while it fails with ENOBUFS (or EAGAIN); each retry counts in `stats.tx_retries`, a
/// final failure in `stats.tx_buffer_full`. Separate from the socket so the policy is tested
/// without kernel CAN.
pub fn write_with_retry<W: FnMut() -> io::Result<()>>(
    mut write: W,
    stats: &mut BusStats,
    uri: &str,
    retries: u32,
    wait: Duration,
) -> Result<(), BusError> {
    let mut done = 0;
    loop {
        match write() {
            Ok(()) => {
                stats.tx_writes += 1;
                return Ok(());
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e)
                if e.raw_os_error() == Some(libc::ENOBUFS)
                    || e.kind() == io::ErrorKind::WouldBlock =>
            {
                if done == retries {
                    stats.tx_buffer_full += 1;
                    return Err(BusError::BufferFull { retries: done });
                }
                done += 1;
                stats.tx_retries += 1;
                std::thread::sleep(wait);
            }
            Err(e) => return Err(io_error(uri, e)),
        }
    }
}

fn io_error(uri: &str, e: io::Error) -> BusError {
    match e.raw_os_error() {
        Some(libc::ENETDOWN) | Some(libc::ENODEV) | Some(libc::ENXIO) => {
            BusError::Disconnected(format!("{uri}: {e}"))
        }
        _ => BusError::Io(e),
    }
}

impl CanBus for SocketCanBus {
    fn send_batch(&mut self, frames: &[Frame]) -> Result<(), BusError> {
        // Convert (and so validate) the whole batch before the first write.
        let converted: Vec<CanFrame> = frames.iter().map(to_socketcan).collect::<Result<_, _>>()?;
        // A raw CAN socket takes one frame per write; the kernel queues them in order.
        for f in &converted {
            self.write_one(f)?;
            self.stats.tx_frames += 1;
        }
        Ok(())
    }

    fn recv_deadline(&mut self, deadline: Instant) -> Result<Option<Frame>, BusError> {
        loop {
            match self.sock.read_frame() {
                Ok(f) => {
                    return match from_socketcan(&f, monotonic_us()) {
                        Ok(fr) => {
                            self.stats.rx_frames += 1;
                            Ok(Some(fr))
                        }
                        Err(e) => {
                            self.stats.error_frames += 1;
                            Err(e)
                        }
                    };
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
                Err(e) => return Err(io_error(&self.uri, e)),
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let mut fds = [PollFd::new(self.sock.as_raw_fd(), POLLIN)];
            sys::poll(&mut fds, Some(deadline - now)).map_err(BusError::Io)?;
        }
    }

    fn stats(&self) -> BusStats {
        self.stats
    }

    fn uri(&self) -> &str {
        &self.uri
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BusErrorKind;

    #[test]
    fn enobufs_is_retried_a_bounded_number_of_times_and_counted() {
        let enobufs = || io::Error::from_raw_os_error(libc::ENOBUFS);
        // Two ENOBUFS, then success.
        let mut stats = BusStats::default();
        let mut n = 0;
        let r = write_with_retry(
            || {
                n += 1;
                if n <= 2 {
                    Err(enobufs())
                } else {
                    Ok(())
                }
            },
            &mut stats,
            "socketcan://t",
            10,
            Duration::ZERO,
        );
        assert!(r.is_ok());
        assert_eq!(
            (stats.tx_retries, stats.tx_buffer_full, stats.tx_writes),
            (2, 0, 1)
        );
        // Always ENOBUFS: 1 try + 10 retries, then BufferFull.
        let mut stats = BusStats::default();
        let mut calls = 0;
        let e = write_with_retry(
            || {
                calls += 1;
                Err(enobufs())
            },
            &mut stats,
            "socketcan://t",
            10,
            Duration::ZERO,
        )
        .unwrap_err();
        assert!(matches!(e, BusError::BufferFull { retries: 10 }), "{e}");
        assert_eq!(calls, 11);
        assert_eq!((stats.tx_retries, stats.tx_buffer_full), (10, 1));
        // Interface gone: Disconnected at once, no retry.
        let mut stats = BusStats::default();
        let e = write_with_retry(
            || Err(io::Error::from_raw_os_error(libc::ENETDOWN)),
            &mut stats,
            "socketcan://t",
            10,
            Duration::ZERO,
        )
        .unwrap_err();
        assert_eq!(e.kind(), BusErrorKind::Disconnected);
        assert_eq!(stats.tx_retries, 0);
    }

    #[test]
    fn data_and_remote_frames_round_trip() {
        let cases = [
            Frame::new(0x000, &[]).unwrap(),
            Frame::new(0x7FF, &[1, 2, 3, 4, 5, 6, 7, 8]).unwrap(),
            Frame::new_extended(0x1FFF_FFFF, &[0xAA]).unwrap(),
            Frame::new_extended(0x0, &[]).unwrap(),
            Frame {
                rtr: true,
                len: 4,
                ..Frame::new(0x701, &[]).unwrap()
            },
        ];
        for f in cases {
            let s = to_socketcan(&f).unwrap();
            assert_eq!(EmbeddedFrame::is_extended(&s), f.extended);
            assert_eq!(EmbeddedFrame::is_remote_frame(&s), f.rtr);
            let back = from_socketcan(&s, 42).unwrap();
            assert_eq!(
                back,
                Frame {
                    timestamp_us: 42,
                    ..f
                }
            );
        }
    }

    #[test]
    fn invalid_frames_are_refused() {
        let mut f = Frame::new(0x100, &[]).unwrap();
        f.id = 0x800;
        assert_eq!(
            to_socketcan(&f).unwrap_err().kind(),
            BusErrorKind::InvalidFrame
        );
        let mut f = Frame::new(0x100, &[]).unwrap();
        f.len = 9;
        assert_eq!(
            to_socketcan(&f).unwrap_err().kind(),
            BusErrorKind::InvalidFrame
        );
    }

    #[test]
    fn error_frames_map_to_typed_errors() {
        let bus_off = CanErrorFrame::new_error(CAN_ERR_BUSOFF, &[]).unwrap();
        assert_eq!(
            from_socketcan(&CanFrame::Error(bus_off), 0)
                .unwrap_err()
                .kind(),
            BusErrorKind::BusOff
        );
        let passive =
            CanErrorFrame::new_error(CAN_ERR_CRTL, &[0, CAN_ERR_CRTL_TX_PASSIVE]).unwrap();
        assert_eq!(
            from_socketcan(&CanFrame::Error(passive), 0)
                .unwrap_err()
                .kind(),
            BusErrorKind::ErrorPassive
        );
        let passive =
            CanErrorFrame::new_error(CAN_ERR_CRTL, &[0, CAN_ERR_CRTL_RX_PASSIVE]).unwrap();
        assert_eq!(
            classify_error(passive.error_bits(), [0, 0x10, 0, 0, 0, 0, 0, 0]).kind(),
            BusErrorKind::ErrorPassive
        );
        // A warning-level controller problem (0x04 = RX warning) is neither.
        let warn = CanErrorFrame::new_error(CAN_ERR_CRTL, &[0, 0x04]).unwrap();
        match from_socketcan(&CanFrame::Error(warn), 0).unwrap_err() {
            BusError::ControllerError { class, data } => {
                assert_eq!(class, CAN_ERR_CRTL);
                assert_eq!(data[1], 0x04);
            }
            e => panic!("expected a controller error, got {e:?}"),
        }
        assert_eq!(
            classify_error(CAN_ERR_BUSOFF | CAN_ERR_CRTL, [0, 0x20, 0, 0, 0, 0, 0, 0]).kind(),
            BusErrorKind::BusOff
        );
    }

    /// Opens a real interface when the kernel has CAN: `UWML_SOCKETCAN_IFACE=vcan0` (with
    /// `ip link add vcan0 type vcan && ip link set vcan0 up`). Skipped, saying why, elsewhere.
    #[test]
    fn socketcan_interface_exchange_or_skip() {
        let iface = std::env::var("UWML_SOCKETCAN_IFACE").unwrap_or_else(|_| "vcan0".into());
        let uri = format!("socketcan://{iface}");
        let mut a = match SocketCanBus::open(&iface, &uri) {
            Ok(b) => b,
            Err(e) => {
                // Written to the real stderr, not through eprintln!, so the reason shows even
                // when the test harness captures the output of passing tests.
                use std::io::Write;
                let msg =
                    format!("\nSKIPPED socketcan_interface_exchange (no kernel CAN here): {e}\n");
                let _ = std::io::stderr().write_all(msg.as_bytes());
                return;
            }
        };
        let mut b = SocketCanBus::open(&iface, &uri)
            .expect("second socket on an interface that opened once");
        let sent: Vec<Frame> = (0..16u32)
            .map(|i| Frame::new(0x100 + i, &[i as u8; 3]).unwrap())
            .collect();
        a.send_batch(&sent).unwrap();
        let deadline = Instant::now() + Duration::from_secs(2);
        for want in &sent {
            let got = b
                .recv_deadline(deadline)
                .unwrap()
                .expect("frame within 2 s");
            assert_eq!((got.id, got.payload()), (want.id, want.payload()));
        }
        // No echo to the sender (CAN_RAW_RECV_OWN_MSGS is off).
        assert_eq!(a.recv_timeout(Duration::from_millis(50)).unwrap(), None);
    }
}
