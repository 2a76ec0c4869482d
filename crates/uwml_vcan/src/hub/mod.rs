//! `uwml vcan`: a userspace CAN bus — a socketcand-protocol server on loopback that relays every
//! frame to every other raw-mode client on the same channel (no echo), in one total order.
//!
//! One thread, one poll(2) loop: frames are relayed in the order the hub reads them, which is the
//! bus order every client sees. The pitfalls of docs/can.md (a virtual bus without kernel CAN) are
//! handled here:
//! - `< hi >` is written alone, right after accept; each `< ok >` is written alone too;
//! - frames for a client that just entered raw mode are held for `join_delay` (20 ms) after its
//!   `< ok >`, so no frame shares a TCP segment with the handshake (python-can compares the whole
//!   `recv` with `< ok >`); they are queued, not dropped;
//! - TCP_NODELAY on every socket; all frames read from one client in one `read` (and from every
//!   client in one poll round) reach each receiver in one `write`;
//! - standard ids as 3 hex digits, extended as 8; an empty frame as `< frame 080 T  >`.
//!
//! Bus time is accounted per channel with worst-case stuffing ([`crate::load::BusLoad`]): per
//! 1 ms cycle (bounded by SYNC 0x080, or wall-clock ms without SYNC) and per 100 ms window;
//! overloaded cycles are reported on stderr as they happen and counted in the final stats. A
//! candump-format log of all traffic (`(sec.usec) CHANNEL 123#DEADBEEF`) is written on request.
//! SIGINT/SIGTERM stop the loop cleanly (self-pipe), after which the stats are printed.
//!
//! This module is the event loop ([`Hub`]); the settings are in `config`, the per-client and
//! per-channel state in `client`, the run's figures and the log format in `stats`, the program
//! in `cli` (all public items re-exported here, so their paths are unchanged).

use std::fs::File;
use std::io::{self, Read, Write};
use std::net::{IpAddr, SocketAddr, TcpListener, ToSocketAddrs};
use std::os::fd::AsRawFd;
use std::os::unix::net::{UnixListener, UnixStream};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use uwml_can::socketcand::{self, Message, Parser};
use uwml_can::socketcand_client::Stream;
use uwml_can::sys::{self, PollFd, POLLHUPERR, POLLIN, POLLOUT};
use uwml_can::Frame;

use crate::load::{BusLoad, LoadReport};

/// The default TCP port of `uwml vcan` (socketcand's own default is 29536 as well).
pub const DEFAULT_PORT: u16 = 29536;
/// Bytes a client may have queued unsent before the hub drops it (it stopped reading).
pub const MAX_CLIENT_BACKLOG: usize = 4 << 20;
/// Channels the hub keeps at once (open ones, and closed ones whose traffic the stats report):
/// a client opening ever new names cannot grow the hub without bound. At the limit a new name
/// takes the place of the oldest closed channel, whose figures are folded into one entry of the
/// stats ([`FOLDED_CHANNELS`]); only when every kept channel is open is a new name refused.
pub const MAX_CHANNELS: usize = 1024;
/// Name of the stats entry that sums the closed channels folded away at [`MAX_CHANNELS`]: frames,
/// cycles and overloaded cycles summed; `cyclic_worst`, `window_worst` and `mean` the worst of them.
pub const FOLDED_CHANNELS: &str = "(closed channels folded)";
/// Error replies to one client's malformed messages (then they are only counted): a client
/// that sends junk without reading cannot make the hub queue replies without bound.
pub const MAX_ERROR_REPLIES: u32 = 16;
/// The log is written at least this often while traffic flows (so it can be read live).
pub const LOG_FLUSH: Duration = Duration::from_millis(50);

mod cli;
mod client;
mod config;
mod stats;

pub use cli::cli_main;
pub use config::{HubConfig, VcanArgs};
pub use stats::{format_candump, HubStats};

use client::{flush_client, Channel, Client, Mode};

/// True when every address `host` resolves to is loopback.
fn is_loopback(addrs: &[SocketAddr]) -> bool {
    !addrs.is_empty()
        && addrs.iter().all(|a| match a.ip() {
            IpAddr::V4(v4) => v4.is_loopback(),
            IpAddr::V6(v6) => v6.is_loopback(),
        })
}

/// A bound hub, ready to [`Hub::run`].
pub struct Hub {
    cfg: HubConfig,
    listener: TcpListener,
    local: SocketAddr,
    unix: Option<UnixListener>,
    clients: Vec<Client>,
    channels: Vec<Channel>,
    /// The figures of closed channels folded away at [`MAX_CHANNELS`], if any.
    folded: Option<LoadReport>,
    stats: HubStats,
    log: Option<File>,
    /// Log lines not yet written; written at most every [`LOG_FLUSH`] (or when large).
    log_buf: Vec<u8>,
    log_written_at: Instant,
    scratch: Vec<u8>,
    read_buf: Box<[u8; 65536]>,
    mono0: Instant,
    wall0_us: u64,
}

impl Hub {
    /// Bind the listening socket (refusing a non-loopback address unless allowed) and open the log.
    pub fn bind(cfg: HubConfig) -> Result<Hub, String> {
        let addrs: Vec<SocketAddr> = (cfg.host.as_str(), cfg.port)
            .to_socket_addrs()
            .map_err(|e| format!("--host {:?}: cannot resolve: {e}", cfg.host))?
            .collect();
        if !cfg.allow_non_loopback && !is_loopback(&addrs) {
            return Err(format!(
                "--host {}: not a loopback address (127.0.0.0/8 or ::1); the virtual bus carries \
                 drive commands, so exposing it needs --allow-non-loopback",
                cfg.host
            ));
        }
        let listener = TcpListener::bind(&addrs[..])
            .map_err(|e| format!("cannot listen on {}:{}: {e}", cfg.host, cfg.port))?;
        listener
            .set_nonblocking(true)
            .map_err(|e| format!("listener: {e}"))?;
        let local = listener
            .local_addr()
            .map_err(|e| format!("listener: {e}"))?;
        let unix = match &cfg.unix {
            None => None,
            Some(p) => {
                // A socket file left by an earlier hub that died refuses the bind: remove it —
                // but not a live hub's (one that still accepts), and nothing that is not a socket.
                use std::os::unix::fs::FileTypeExt;
                if let Ok(m) = std::fs::symlink_metadata(p) {
                    if m.file_type().is_socket() {
                        if UnixStream::connect(p).is_ok() {
                            return Err(format!(
                                "--unix {}: another hub is listening there",
                                p.display()
                            ));
                        }
                        let _ = std::fs::remove_file(p);
                    }
                }
                let l = UnixListener::bind(p)
                    .map_err(|e| format!("--unix {}: cannot listen: {e}", p.display()))?;
                l.set_nonblocking(true)
                    .map_err(|e| format!("--unix {}: {e}", p.display()))?;
                Some(l)
            }
        };
        let log = match &cfg.log {
            Some(p) => Some(
                File::create(p)
                    .map_err(|e| format!("--log {}: cannot create: {e}", p.display()))?,
            ),
            None => None,
        };
        let wall0_us = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_micros() as u64);
        Ok(Hub {
            cfg,
            listener,
            local,
            unix,
            clients: Vec::new(),
            channels: Vec::new(),
            folded: None,
            stats: HubStats::default(),
            log,
            log_buf: Vec::with_capacity(1 << 16),
            log_written_at: Instant::now(),
            scratch: Vec::with_capacity(1 << 16),
            read_buf: Box::new([0u8; 65536]),
            mono0: Instant::now(),
            wall0_us,
        })
    }

    /// The address the hub listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// Wall-clock time [µs since 1970] of a monotonic instant: the start's wall clock plus
    /// monotonic time since, so stamps never go back even if the system clock is stepped.
    fn wall_us(&self, t: Instant) -> u64 {
        self.wall0_us + (t - self.mono0).as_micros() as u64
    }

    fn channel_index(&mut self, name: &str) -> Option<usize> {
        if let Some(i) = self.channels.iter().position(|c| c.name == name) {
            return Some(i);
        }
        if self.channels.len() >= MAX_CHANNELS {
            // A long-lived hub serving run after run on new names (the fault soak) must not end
            // up refusing every new channel: the oldest closed one makes room.
            let i = (0..self.channels.len())
                .find(|&i| !self.clients.iter().any(|c| c.channel == Some(i)))?;
            let r = self.channels[i].load.report();
            self.folded = Some(match self.folded {
                None => r,
                Some(f) => LoadReport {
                    frames: f.frames + r.frames,
                    cycles: f.cycles + r.cycles,
                    cyclic_worst: f.cyclic_worst.max(r.cyclic_worst),
                    window_worst: f.window_worst.max(r.window_worst),
                    mean: f.mean.max(r.mean),
                    overloaded_cycles: f.overloaded_cycles + r.overloaded_cycles,
                },
            });
            self.remove_channel(i);
        }
        self.channels.push(Channel {
            name: name.to_string(),
            load: BusLoad::new(
                self.cfg.bitrate,
                self.cfg.cycle_us,
                self.cfg.window_us,
                self.cfg.clock,
            ),
            frames: 0,
            overload_warnings: 0,
        });
        Some(self.channels.len() - 1)
    }

    /// Free the channels no client has open and that carried no frame (nothing for the stats
    /// to report); channels with traffic keep their load figures for the final stats.
    fn free_channels(&mut self) {
        let t_us = (Instant::now() - self.mono0).as_micros() as u64;
        let mut i = self.channels.len();
        while i > 0 {
            i -= 1;
            let unused = !self.clients.iter().any(|c| c.channel == Some(i));
            if unused {
                // A closed channel keeps its figures, not its last window's frames (found by
                // the fault soak: ~90 kB per closed lock-step channel, docs/soak.md).
                self.channels[i].load.expire(t_us);
            }
            if self.channels[i].frames == 0 && unused {
                self.remove_channel(i);
            }
        }
    }

    /// Remove channel `i` (no client has it open) and renumber the clients' channels above it.
    fn remove_channel(&mut self, i: usize) {
        self.channels.remove(i);
        for c in &mut self.clients {
            if let Some(ch) = c.channel.as_mut() {
                if *ch > i {
                    *ch -= 1;
                }
            }
        }
    }

    /// Channels the hub holds now (open, or closed with traffic for the stats).
    pub fn channel_count(&self) -> usize {
        self.channels.len()
    }

    /// Frames held in the bus-load windows of all channels (memory the hub keeps per frame of
    /// the last window; a closed channel's is released once its window has passed).
    pub fn window_frames_held(&self) -> usize {
        self.channels.iter().map(|c| c.load.window_held().1).sum()
    }

    /// Serve until `stop` becomes readable (a signal was delivered to the self-pipe), the
    /// configured duration passes, or an unrecoverable error.
    pub fn run(&mut self, stop: Option<&UnixStream>) -> Result<HubStats, String> {
        let end = self.cfg.duration.map(|d| Instant::now() + d);
        let mut fds: Vec<PollFd> = Vec::new();
        loop {
            let now = Instant::now();
            if end.is_some_and(|e| now >= e) {
                break;
            }
            // Release held clients whose join delay is over.
            let mut next_wake: Option<Instant> = end;
            for c in &mut self.clients {
                if let Some(h) = c.hold_until {
                    if now >= h {
                        c.hold_until = None;
                    } else {
                        next_wake = Some(next_wake.map_or(h, |w| w.min(h)));
                    }
                }
            }
            self.flush_all();
            self.reap();
            if !self.log_buf.is_empty() {
                let w = self.log_written_at + LOG_FLUSH;
                next_wake = Some(next_wake.map_or(w, |n| n.min(w)));
            }

            fds.clear();
            fds.push(PollFd::new(self.listener.as_raw_fd(), POLLIN));
            fds.push(PollFd::new(stop.map_or(-1, |s| s.as_raw_fd()), POLLIN));
            fds.push(PollFd::new(
                self.unix.as_ref().map_or(-1, |u| u.as_raw_fd()),
                POLLIN,
            ));
            for c in &self.clients {
                let want_out = !c.out.is_empty() && c.hold_until.is_none();
                fds.push(PollFd::new(
                    c.stream.as_raw_fd(),
                    if want_out { POLLIN | POLLOUT } else { POLLIN },
                ));
            }
            let timeout = next_wake.map(|w| w.saturating_duration_since(Instant::now()));
            sys::poll(&mut fds, timeout).map_err(|e| format!("poll: {e}"))?;
            if fds[1].revents() & (POLLIN | POLLHUPERR) != 0 {
                break;
            }
            // Read every readable client first, in index order, then write once per client:
            // the frames of one round reach each receiver in one write.
            let ready: Vec<(usize, i16)> = fds[3..]
                .iter()
                .enumerate()
                .map(|(i, f)| (i, f.revents()))
                .collect();
            for (i, rev) in ready {
                if rev & (POLLIN | POLLHUPERR) != 0 {
                    self.read_client(i);
                }
            }
            if fds[0].revents() & POLLIN != 0 {
                self.accept_all();
            }
            if fds[2].revents() & POLLIN != 0 {
                self.accept_all_unix();
            }
            self.flush_log(false);
        }
        self.flush_all();
        self.flush_log(true);
        if let Some(l) = self.log.as_mut() {
            // A FIFO or a terminal cannot be synced (EINVAL); that is not a lost log.
            match l.sync_data() {
                Err(e) if e.kind() != io::ErrorKind::InvalidInput => {
                    return Err(format!("--log: {e}"))
                }
                _ => {}
            }
        }
        let mut s = self.stats.clone();
        s.run_s = self.mono0.elapsed().as_secs_f64();
        s.channels = self
            .channels
            .iter()
            .map(|c| (c.name.clone(), c.load.report()))
            .collect();
        if let Some(f) = self.folded {
            s.channels.push((FOLDED_CHANNELS.to_string(), f));
        }
        s.window_frames_held = self.window_frames_held();
        Ok(s)
    }

    fn accept_all_unix(&mut self) {
        loop {
            let Some(l) = self.unix.as_ref() else { return };
            match l.accept() {
                Ok((stream, _)) => {
                    let peer = format!("unix#{}", self.stats.clients_total + 1);
                    self.admit(Stream::Unix(stream), peer);
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    if !self.cfg.quiet {
                        tracing::warn!("accept (unix): {e}");
                    }
                    return;
                }
            }
        }
    }

    /// Greet a new client of either listener (or refuse it over `max_clients`) and count it.
    fn admit(&mut self, stream: Stream, peer: String) {
        let mut stream = stream;
        if self.clients.len() >= self.cfg.max_clients {
            self.stats.clients_refused += 1;
            let _ = stream.write_all(b"< error too many clients >");
            return;
        }
        if stream.set_nonblocking(true).is_err() {
            return;
        }
        self.stats.clients_total += 1;
        let mut c = Client {
            stream,
            peer,
            parser: Parser::new(),
            mode: Mode::New,
            channel: None,
            out: Vec::with_capacity(4096),
            hold_until: None,
            rx_frames: 0,
            tx_frames: 0,
            error_replies: 0,
            dead: None,
        };
        // `< hi >` alone in its own segment, before anything else can be queued.
        c.out.extend_from_slice(socketcand::HI);
        flush_client(&mut c, &mut self.stats.writes);
        if !self.cfg.quiet {
            tracing::info!("client {} connected", c.peer);
        }
        self.clients.push(c);
    }

    fn accept_all(&mut self) {
        loop {
            match self.listener.accept() {
                Ok((stream, peer)) => {
                    if stream.set_nodelay(true).is_err() {
                        continue;
                    }
                    self.admit(Stream::Tcp(stream), peer.to_string());
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    // ECONNABORTED and friends: the peer gave up before we accepted.
                    if !self.cfg.quiet {
                        tracing::warn!("accept: {e}");
                    }
                    return;
                }
            }
        }
    }

    fn read_client(&mut self, i: usize) {
        let now = Instant::now();
        let n = {
            let c = &mut self.clients[i];
            if c.dead.is_some() {
                return;
            }
            match c.stream.read(&mut self.read_buf[..]) {
                Ok(0) => {
                    c.dead = Some("closed the connection".into());
                    return;
                }
                Ok(n) => n,
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
                    ) =>
                {
                    return
                }
                Err(e) => {
                    c.dead = Some(e.to_string());
                    return;
                }
            }
        };
        self.clients[i].parser.push(&self.read_buf[..n]);
        let mut frames: Vec<Frame> = Vec::new();
        while let Some(msg) = self.clients[i].parser.next_message() {
            match msg {
                Ok(Message::Send(f)) => {
                    if self.clients[i].channel.is_some() {
                        frames.push(f);
                    } else {
                        self.reply(i, b"< error send before open >");
                    }
                }
                Ok(Message::Open(name)) => {
                    if self.clients[i].mode != Mode::New {
                        self.reply(i, b"< error channel already open >");
                        continue;
                    }
                    let Some(ch) = self.channel_index(&name) else {
                        let mut m = Vec::new();
                        socketcand::format_error(
                            &mut m,
                            &format!("too many channels (the hub keeps at most {MAX_CHANNELS})"),
                        );
                        self.reply(i, &m);
                        continue;
                    };
                    let c = &mut self.clients[i];
                    c.channel = Some(ch);
                    c.mode = Mode::Bcm;
                    if !self.cfg.quiet {
                        tracing::info!("client {} opened {name}", c.peer);
                    }
                    self.reply_alone(i, socketcand::OK, None);
                }
                Ok(Message::Rawmode) => {
                    if self.clients[i].mode == Mode::New {
                        self.reply(i, b"< error open a channel first >");
                        continue;
                    }
                    self.clients[i].mode = Mode::Raw;
                    let hold = now + self.cfg.join_delay;
                    self.reply_alone(i, socketcand::OK, Some(hold));
                }
                Ok(Message::Bcmmode) => {
                    if self.clients[i].mode == Mode::New {
                        self.reply(i, b"< error open a channel first >");
                        continue;
                    }
                    self.clients[i].mode = Mode::Bcm;
                    self.reply_alone(i, socketcand::OK, None);
                }
                Ok(Message::Echo) => self.reply(i, socketcand::ECHO),
                Ok(Message::Unknown(cmd)) => {
                    let mut m = Vec::new();
                    socketcand::format_error(
                        &mut m,
                        &format!("unsupported command {cmd} (raw mode only)"),
                    );
                    self.reply(i, &m);
                }
                Ok(other) => {
                    // Server-side messages (hi, ok, frame, error) from a client: ignore, count.
                    let _ = other;
                    self.stats.parse_errors += 1;
                }
                Err(e) => {
                    self.stats.parse_errors += 1;
                    if !self.cfg.quiet && self.stats.parse_errors <= 10 {
                        tracing::warn!("client {}: {e}", self.clients[i].peer);
                    }
                    // Say why (a client waiting for `< ok >` to an `open` it got wrong would
                    // otherwise wait forever), a bounded number of times per client.
                    if self.clients[i].error_replies < MAX_ERROR_REPLIES {
                        self.clients[i].error_replies += 1;
                        let mut m = Vec::new();
                        socketcand::format_error(&mut m, &e.to_string());
                        self.reply(i, &m);
                    }
                }
            }
        }
        if !frames.is_empty() {
            self.relay(i, &frames, now);
        }
    }

    /// Queue a reply behind whatever the client already has queued.
    fn reply(&mut self, i: usize, bytes: &[u8]) {
        self.clients[i].out.extend_from_slice(bytes);
    }

    /// Write a handshake reply in a write of its own: flush what is queued first, then the reply,
    /// then hold further output until `hold` (if given).
    fn reply_alone(&mut self, i: usize, bytes: &[u8], hold: Option<Instant>) {
        let writes = &mut self.stats.writes;
        let c = &mut self.clients[i];
        flush_client(c, writes);
        if !c.out.is_empty() {
            // The socket is full (a client that floods without reading): keep the order, and let
            // the hold at least keep frames out of the segment that carries the reply.
            c.out.extend_from_slice(bytes);
        } else {
            c.out.extend_from_slice(bytes);
            flush_client(c, writes);
        }
        if hold.is_some() {
            c.hold_until = hold;
        }
    }

    fn relay(&mut self, from: usize, frames: &[Frame], t: Instant) {
        let Some(ch) = self.clients[from].channel else {
            return;
        };
        let wall = self.wall_us(t);
        let t_us = (t - self.mono0).as_micros() as u64;
        self.clients[from].rx_frames += frames.len() as u64;
        self.stats.frames_in += frames.len() as u64;
        // Account and log, in bus order.
        {
            let chan = &mut self.channels[ch];
            for f in frames {
                chan.frames += 1;
                if let Some(busy_ns) = chan.load.on_frame(t_us, f) {
                    chan.overload_warnings += 1;
                    let n = chan.overload_warnings;
                    if !self.cfg.quiet && (n <= 10 || n.is_power_of_two()) {
                        tracing::warn!(
                            "overload on {}: a cycle carried {:.1} µs of frames (worst-case stuffing) in a {} µs cycle ({} overloaded so far)",
                            chan.name,
                            busy_ns as f64 / 1000.0,
                            chan.load.cycle_us(),
                            n
                        );
                    }
                }
            }
            if self.log.is_some() {
                for f in frames {
                    format_candump(&mut self.log_buf, &chan.name, f, wall);
                }
            }
        }
        // Format once, append to every other raw client of the channel.
        self.scratch.clear();
        for f in frames {
            socketcand::format_frame(&mut self.scratch, f, wall);
        }
        for (j, c) in self.clients.iter_mut().enumerate() {
            if j == from || c.mode != Mode::Raw || c.channel != Some(ch) || c.dead.is_some() {
                continue;
            }
            if c.out.len() + self.scratch.len() > MAX_CLIENT_BACKLOG {
                c.dead = Some(format!("stopped reading ({} bytes queued)", c.out.len()));
                self.stats.clients_dropped_slow += 1;
                continue;
            }
            c.out.extend_from_slice(&self.scratch);
            c.tx_frames += frames.len() as u64;
            self.stats.frames_out += frames.len() as u64;
        }
    }

    fn flush_all(&mut self) {
        for c in &mut self.clients {
            if c.hold_until.is_none() && c.dead.is_none() {
                flush_client(c, &mut self.stats.writes);
            }
        }
    }

    fn flush_log(&mut self, force: bool) {
        if self.log_buf.is_empty()
            || !(force
                || self.log_buf.len() >= 1 << 16
                || self.log_written_at.elapsed() >= LOG_FLUSH)
        {
            return;
        }
        self.log_written_at = Instant::now();
        if let Some(l) = self.log.as_mut() {
            {
                if let Err(e) = l.write_all(&self.log_buf) {
                    tracing::error!("--log: {e}; logging stopped");
                    self.log = None;
                }
                self.log_buf.clear();
            }
        }
    }

    fn reap(&mut self) {
        if self.clients.iter().all(|c| c.dead.is_none()) {
            return;
        }
        let quiet = self.cfg.quiet;
        self.clients.retain(|c| match &c.dead {
            Some(why) => {
                if !quiet {
                    tracing::info!(
                        "client {} left ({why}); it sent {} frames, was sent {}",
                        c.peer,
                        c.rx_frames,
                        c.tx_frames
                    );
                }
                false
            }
            None => true,
        });
        self.free_channels();
    }
}

impl Drop for Hub {
    fn drop(&mut self) {
        // The socket file of `--unix` goes with the hub that made it.
        if let (Some(_), Some(p)) = (self.unix.take(), &self.cfg.unix) {
            let _ = std::fs::remove_file(p);
        }
    }
}
