//! `socketcand://HOST:PORT/CHANNEL`: a client of a socketcand server (the real daemon or
//! `uwml vcan`), in raw mode.
//!
//! Over TCP (`socketcand://HOST:PORT/CHANNEL`) or a Unix-domain socket of `uwml vcan --unix`
//! (`socketcand:///PATH/CHANNEL`). TCP_NODELAY is set (Nagle would hold back small frames by tens of ms), a batch of frames goes
//! out in one `write`, and the socket is non-blocking so a full socket buffer never stalls the
//! caller: bytes that did not fit stay queued in whole and are written first on the next call,
//! so a message is never cut. When the queue cannot drain within the bounded retries, `send`
//! reports [`BusError::BufferFull`] without queueing the new frames.

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::os::fd::{AsRawFd, RawFd};
use std::os::unix::net::UnixStream;
use std::time::{Duration, Instant};

use crate::bus::{BusError, BusStats, CanBus};
use crate::frame::Frame;
use crate::socketcand::{self, Message, Parser};
use crate::sys::{self, PollFd, POLLHUPERR, POLLIN, POLLOUT};
use crate::timing::monotonic_us;

/// How long connect + handshake may take.
pub const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(5);
/// Retries, each waiting up to [`SEND_RETRY_WAIT`] for the socket to drain, before `BufferFull`.
pub const SEND_RETRIES: u32 = 5;
/// Wait per retry.
pub const SEND_RETRY_WAIT: Duration = Duration::from_millis(2);
/// Bytes queued unsent beyond which `send` refuses new frames (≈ 2000 frames).
pub const MAX_PENDING: usize = 64 * 1024;

/// The byte stream under the socketcand protocol: TCP (the protocol's own transport, what
/// python-can and the real daemon speak) or a Unix-domain stream socket (`uwml vcan --unix`, a
/// local-only transport whose write hands the bytes to the peer without a network stack).
#[derive(Debug)]
pub enum Stream {
    /// A TCP connection.
    Tcp(TcpStream),
    /// A Unix-domain stream socket.
    Unix(UnixStream),
}

impl Stream {
    /// Switch the socket to non-blocking (`true`) or blocking mode.
    pub fn set_nonblocking(&self, on: bool) -> io::Result<()> {
        match self {
            Stream::Tcp(s) => s.set_nonblocking(on),
            Stream::Unix(s) => s.set_nonblocking(on),
        }
    }
}

impl Read for Stream {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self {
            Stream::Tcp(s) => s.read(buf),
            Stream::Unix(s) => s.read(buf),
        }
    }
}

impl Write for Stream {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            Stream::Tcp(s) => s.write(buf),
            Stream::Unix(s) => s.write(buf),
        }
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl AsRawFd for Stream {
    fn as_raw_fd(&self) -> RawFd {
        match self {
            Stream::Tcp(s) => s.as_raw_fd(),
            Stream::Unix(s) => s.as_raw_fd(),
        }
    }
}

/// A socketcand raw-mode connection.
pub struct SocketcandBus {
    stream: Stream,
    parser: Parser,
    /// Parsed frames with the server's time stamp [µs].
    queue: VecDeque<(Frame, u64)>,
    pending: Vec<u8>,
    scratch: Vec<u8>,
    read_buf: Box<[u8; 16384]>,
    uri: String,
    channel: String,
    stats: BusStats,
    closed: Option<String>,
    /// The server's time stamp of the last frame returned [µs since the epoch, server clock].
    last_server_ts_us: u64,
    protocol_errors: u64,
    /// An error report parsed behind frames still queued; returned once they are taken.
    pending_error: Option<BusError>,
}

impl SocketcandBus {
    /// Connect to `host:port`, open `channel` and switch to raw mode.
    pub fn connect(
        host: &str,
        port: u16,
        channel: &str,
        uri: &str,
    ) -> Result<SocketcandBus, BusError> {
        let addrs: Vec<_> = (host, port)
            .to_socket_addrs()
            .map_err(|e| {
                BusError::InvalidUri(format!("{uri:?}: cannot resolve host {host:?}: {e}"))
            })?
            .collect();
        let mut last_err = None;
        let mut stream = None;
        for a in &addrs {
            match TcpStream::connect_timeout(a, HANDSHAKE_TIMEOUT) {
                Ok(s) => {
                    stream = Some(s);
                    break;
                }
                Err(e) => last_err = Some(e),
            }
        }
        let stream = stream.ok_or_else(|| {
            BusError::Disconnected(format!(
                "{uri}: cannot connect to {host}:{port}: {}",
                last_err.map_or("no address".to_string(), |e| e.to_string())
            ))
        })?;
        stream.set_nodelay(true).map_err(BusError::Io)?;
        SocketcandBus::handshake(Stream::Tcp(stream), channel, uri)
    }

    /// Connect to the Unix-domain socket `path` of a `uwml vcan --unix PATH` hub, open `channel`
    /// and switch to raw mode (the same protocol as over TCP).
    pub fn connect_unix(path: &str, channel: &str, uri: &str) -> Result<SocketcandBus, BusError> {
        let stream = UnixStream::connect(path)
            .map_err(|e| BusError::Disconnected(format!("{uri}: cannot connect to {path}: {e}")))?;
        SocketcandBus::handshake(Stream::Unix(stream), channel, uri)
    }

    fn handshake(stream: Stream, channel: &str, uri: &str) -> Result<SocketcandBus, BusError> {
        stream.set_nonblocking(true).map_err(BusError::Io)?;
        let mut bus = SocketcandBus {
            stream,
            parser: Parser::new(),
            queue: VecDeque::new(),
            pending: Vec::with_capacity(4096),
            scratch: Vec::with_capacity(4096),
            read_buf: Box::new([0u8; 16384]),
            uri: uri.to_string(),
            channel: channel.to_string(),
            stats: BusStats::default(),
            closed: None,
            last_server_ts_us: 0,
            protocol_errors: 0,
            pending_error: None,
        };
        let deadline = Instant::now() + HANDSHAKE_TIMEOUT;
        bus.expect(Message::Hi, deadline, "greeting < hi >")?;
        let mut open = Vec::new();
        socketcand::format_open(&mut open, channel);
        bus.write_now(&open, deadline)?;
        bus.expect(Message::Ok, deadline, "< ok > to < open >")?;
        bus.write_now(socketcand::RAWMODE, deadline)?;
        bus.expect(Message::Ok, deadline, "< ok > to < rawmode >")?;
        Ok(bus)
    }

    /// The channel (bus name on the server).
    pub fn channel(&self) -> &str {
        &self.channel
    }

    /// The server's time stamp of the last frame returned by a receive [µs, server clock].
    pub fn last_server_timestamp_us(&self) -> u64 {
        self.last_server_ts_us
    }

    /// Messages from the server that could not be parsed (they are skipped).
    pub fn protocol_errors(&self) -> u64 {
        self.protocol_errors
    }

    /// Send `< echo >` (the server answers `< echo >`, which this client skips).
    pub fn send_echo(&mut self) -> Result<(), BusError> {
        self.queue_and_flush(socketcand::ECHO)
    }

    fn expect(&mut self, want: Message, deadline: Instant, what: &str) -> Result<(), BusError> {
        loop {
            if let Some(m) = self.parser.next_message() {
                return match m {
                    Ok(m) if m == want => Ok(()),
                    Ok(Message::Error(e)) => Err(BusError::Protocol(format!(
                        "{}: server refused, waiting for {what}: {e}",
                        self.uri
                    ))),
                    Ok(other) => Err(BusError::Protocol(format!(
                        "{}: expected {what}, got {other:?}",
                        self.uri
                    ))),
                    Err(e) => Err(BusError::Protocol(format!(
                        "{}: expected {what}: {e}",
                        self.uri
                    ))),
                };
            }
            if !self.fill(deadline)? {
                return Err(BusError::Protocol(format!(
                    "{}: no {what} within {:?}",
                    self.uri, HANDSHAKE_TIMEOUT
                )));
            }
        }
    }

    /// Read what is available, waiting until `deadline`. Ok(false) on timeout.
    fn fill(&mut self, deadline: Instant) -> Result<bool, BusError> {
        if let Some(why) = &self.closed {
            return Err(BusError::Disconnected(why.clone()));
        }
        loop {
            match self.stream.read(&mut self.read_buf[..]) {
                Ok(0) => {
                    let why = format!("{}: server closed the connection", self.uri);
                    self.closed = Some(why.clone());
                    return Err(BusError::Disconnected(why));
                }
                Ok(n) => {
                    self.parser.push(&self.read_buf[..n]);
                    return Ok(true);
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
                Err(e) => return Err(self.fail(e)),
            }
            // Nothing to read: flush what we owe the server while we wait for it (and also on a
            // pure poll, so a caller that only polls still gets its queued frames out).
            let now = Instant::now();
            if now >= deadline {
                if !self.pending.is_empty() {
                    self.flush_pending()?;
                }
                return Ok(false);
            }
            let events = if self.pending.is_empty() {
                POLLIN
            } else {
                POLLIN | POLLOUT
            };
            let mut fds = [PollFd::new(self.stream.as_raw_fd(), events)];
            sys::poll(&mut fds, Some(deadline - now)).map_err(BusError::Io)?;
            if fds[0].revents() & POLLOUT != 0 {
                self.flush_pending()?;
            }
            // POLLIN or a hang-up: the next read tells which.
            let _ = POLLHUPERR;
        }
    }

    fn fail(&mut self, e: io::Error) -> BusError {
        let why = format!("{}: {e}", self.uri);
        self.closed = Some(why.clone());
        BusError::Disconnected(why)
    }

    /// Write as much of `pending` as the socket takes now.
    fn flush_pending(&mut self) -> Result<(), BusError> {
        while !self.pending.is_empty() {
            match self.stream.write(&self.pending) {
                Ok(0) => return Err(self.fail(io::Error::from(io::ErrorKind::WriteZero))),
                Ok(n) => {
                    self.stats.tx_writes += 1;
                    self.pending.drain(..n);
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return Ok(()),
                Err(e) => return Err(self.fail(e)),
            }
        }
        Ok(())
    }

    /// Bounded wait for the pending bytes to drain below `limit`.
    fn drain_below(&mut self, limit: usize) -> Result<bool, BusError> {
        self.flush_pending()?;
        let mut tries = 0;
        while self.pending.len() > limit {
            if tries == SEND_RETRIES {
                return Ok(false);
            }
            tries += 1;
            self.stats.tx_retries += 1;
            let mut fds = [PollFd::new(self.stream.as_raw_fd(), POLLOUT)];
            sys::poll(&mut fds, Some(SEND_RETRY_WAIT)).map_err(BusError::Io)?;
            self.flush_pending()?;
        }
        Ok(true)
    }

    fn queue_and_flush(&mut self, bytes: &[u8]) -> Result<(), BusError> {
        if let Some(why) = &self.closed {
            return Err(BusError::Disconnected(why.clone()));
        }
        if !self.drain_below(MAX_PENDING)? {
            self.stats.tx_buffer_full += 1;
            return Err(BusError::BufferFull {
                retries: SEND_RETRIES,
            });
        }
        self.pending.extend_from_slice(bytes);
        self.flush_pending()
    }

    /// Handshake writes: everything must go before the deadline.
    fn write_now(&mut self, bytes: &[u8], deadline: Instant) -> Result<(), BusError> {
        self.pending.extend_from_slice(bytes);
        while !self.pending.is_empty() {
            self.flush_pending()?;
            let now = Instant::now();
            if now >= deadline {
                return Err(BusError::Protocol(format!(
                    "{}: handshake write timed out",
                    self.uri
                )));
            }
            if !self.pending.is_empty() {
                let mut fds = [PollFd::new(self.stream.as_raw_fd(), POLLOUT)];
                sys::poll(&mut fds, Some(deadline - now)).map_err(BusError::Io)?;
            }
        }
        Ok(())
    }
}

impl CanBus for SocketcandBus {
    fn send_batch(&mut self, frames: &[Frame]) -> Result<(), BusError> {
        for f in frames {
            f.validate()?;
            if f.rtr {
                return Err(BusError::Unsupported(format!(
                    "{}: remote frames (id 0x{:X}) cannot be sent over socketcand raw mode",
                    self.uri, f.id
                )));
            }
        }
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        for f in frames {
            socketcand::format_send(&mut buf, f);
        }
        let r = self.queue_and_flush(&buf);
        self.scratch = buf;
        r?;
        self.stats.tx_frames += frames.len() as u64;
        Ok(())
    }

    fn recv_deadline(&mut self, deadline: Instant) -> Result<Option<Frame>, BusError> {
        loop {
            if let Some((f, server_ts)) = self.queue.pop_front() {
                self.stats.rx_frames += 1;
                self.last_server_ts_us = server_ts;
                return Ok(Some(f));
            }
            if let Some(e) = self.pending_error.take() {
                return Err(e);
            }
            while let Some(m) = self.parser.next_message() {
                match m {
                    Ok(Message::Frame(mut f)) => {
                        let server_ts = f.timestamp_us;
                        f.timestamp_us = monotonic_us();
                        self.queue.push_back((f, server_ts));
                    }
                    Ok(Message::Error(text)) => match error_frame_class(&text) {
                        Some(class) => {
                            // Report it in stream order: after the frames parsed before it.
                            self.stats.error_frames += 1;
                            self.pending_error =
                                Some(crate::socketcan_bus::classify_error(class, [0; 8]));
                            break;
                        }
                        // A complaint about something we sent: nothing to deliver.
                        None => self.protocol_errors += 1,
                    },
                    // Echo replies and stray acknowledgements carry no frame.
                    Ok(Message::Echo) | Ok(Message::Ok) => {}
                    Ok(other) => {
                        self.protocol_errors += 1;
                        let _ = other;
                    }
                    Err(_) => self.protocol_errors += 1,
                }
            }
            if let Some((f, server_ts)) = self.queue.pop_front() {
                self.stats.rx_frames += 1;
                self.last_server_ts_us = server_ts;
                return Ok(Some(f));
            }
            if self.pending_error.is_some() {
                continue;
            }
            if !self.fill(deadline)? {
                return Ok(None);
            }
        }
    }

    fn flush(&mut self, timeout: Duration) -> Result<bool, BusError> {
        let deadline = Instant::now() + timeout;
        loop {
            self.flush_pending()?;
            if self.pending.is_empty() {
                return Ok(true);
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(false);
            }
            let mut fds = [PollFd::new(self.stream.as_raw_fd(), POLLOUT)];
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

impl Drop for SocketcandBus {
    fn drop(&mut self) {
        // Frames the caller sent must not vanish with the handle: give them a bounded time.
        if self.closed.is_none() && !self.pending.is_empty() {
            let _ = self.flush(Duration::from_millis(200));
        }
    }
}

/// The error class bits of `< error ID SEC.USEC >`, the form in which socketcand forwards a
/// SocketCAN error frame (ID = 8 hex digits of `can_id`), or None for another error text.
fn error_frame_class(text: &str) -> Option<u32> {
    let words: Vec<&str> = text.split(' ').collect();
    match words.as_slice() {
        [id, ts] if id.len() == 8 && ts.contains('.') => u32::from_str_radix(id, 16)
            .ok()
            .map(|c| c & crate::socketcan_bus::CAN_ERR_MASK),
        _ => None,
    }
}
