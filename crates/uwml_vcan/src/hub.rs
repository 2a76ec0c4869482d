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

use std::fs::File;
use std::io::{self, Read, Write};
use std::net::{IpAddr, SocketAddr, TcpListener, ToSocketAddrs};
use std::os::fd::AsRawFd;
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use uwml_can::socketcand::{self, Message, Parser};
use uwml_can::socketcand_client::Stream;
use uwml_can::sys::{self, PollFd, POLLHUPERR, POLLIN, POLLOUT};
use uwml_can::timing::DEFAULT_BITRATE;
use uwml_can::{exit, Frame};

use crate::load::{BusLoad, CycleClock, LoadReport};

/// The default TCP port of `uwml vcan` (socketcand's own default is 29536 as well).
pub const DEFAULT_PORT: u16 = 29536;
/// Bytes a client may have queued unsent before the hub drops it (it stopped reading).
pub const MAX_CLIENT_BACKLOG: usize = 4 << 20;
/// The log is written at least this often while traffic flows (so it can be read live).
pub const LOG_FLUSH: Duration = Duration::from_millis(50);

/// Settings of the hub (validated by [`HubConfig::from_args`]).
#[derive(Clone, Debug)]
pub struct HubConfig {
    /// Address to bind (default 127.0.0.1).
    pub host: String,
    /// TCP port; 0 = any free port (the chosen one is printed).
    pub port: u16,
    /// Also listen on this Unix-domain socket (clients: `socketcand:///PATH/CHANNEL`), beside
    /// TCP. Local only by construction; its writes skip the network stack.
    pub unix: Option<PathBuf>,
    /// candump-format log of all traffic.
    pub log: Option<PathBuf>,
    /// Allow binding to a non-loopback address.
    pub allow_non_loopback: bool,
    /// Bit rate for the bus-time accounting [bit/s].
    pub bitrate: u32,
    /// Cycle period for `cyclic_worst` [µs].
    pub cycle_us: u64,
    /// Window for `window_worst` [µs].
    pub window_us: u64,
    /// Cycle boundaries: SYNC frames (default) or the wall clock.
    pub clock: CycleClock,
    /// Hold frames for a new raw-mode client this long after its `< ok >`.
    pub join_delay: Duration,
    /// Most clients at once.
    pub max_clients: usize,
    /// Stop after this long (None: until SIGINT/SIGTERM).
    pub duration: Option<Duration>,
    /// Print only the final stats.
    pub quiet: bool,
}

impl Default for HubConfig {
    fn default() -> Self {
        HubConfig {
            host: "127.0.0.1".into(),
            port: DEFAULT_PORT,
            unix: None,
            log: None,
            allow_non_loopback: false,
            bitrate: DEFAULT_BITRATE,
            cycle_us: 1000,
            window_us: 100_000,
            clock: CycleClock::Sync,
            join_delay: Duration::from_millis(20),
            max_clients: 64,
            duration: None,
            quiet: false,
        }
    }
}

/// `uwml vcan --help`.
pub const USAGE: &str = "\
usage: uwml vcan [--host 127.0.0.1] [--port 29536] [--unix PATH] [--log FILE] [--allow-non-loopback]
                 [--bitrate 1000000] [--cycle-us 1000] [--window-ms 100] [--cycle-clock sync|wall]
                 [--join-delay-ms 20] [--max-clients 64] [--duration S] [--quiet]

A userspace CAN bus: a socketcand-protocol server relaying every frame to every other client on the
same channel (no echo), in one order. Join with python-can
  can.Bus(interface=\"socketcand\", host=\"127.0.0.1\", port=29536, channel=\"vcan0\", tcp_tune=True)
or the bus URI socketcand://127.0.0.1:29536/vcan0. Stop with Ctrl-C (SIGINT) or SIGTERM; the stats
(frames, clients, bus load with worst-case stuffing: cyclic_worst, window_worst, mean) are printed.

  --host H              address to bind (default 127.0.0.1; non-loopback needs --allow-non-loopback)
  --port P              TCP port, 0 = any free port (default 29536)
  --unix PATH           also listen on the Unix-domain socket PATH (absolute, ≤ 107 bytes); Rust
                        clients join with socketcand:///PATH/vcan0 (same protocol, no TCP stack)
  --log FILE            write all traffic in candump log format: (sec.usec) CHANNEL ID#DATA
  --allow-non-loopback  allow binding to an address other than 127.0.0.0/8 or ::1
  --bitrate BPS         bit rate for the bus-time accounting, 1..1000000 (default 1000000)
  --cycle-us US         cycle period for cyclic_worst, 1..1000000 µs (default 1000)
  --window-ms MS        window for window_worst, 1..60000 ms (default 100)
  --cycle-clock C       cycle boundaries at SYNC 0x080 frames (sync, default) or wall-clock slots (wall)
  --join-delay-ms MS    hold frames for a new client this long after its < ok >, 0..1000 (default 20)
  --max-clients N       most clients at once, 1..1024 (default 64)
  --duration S          stop after S seconds, 0 < S ≤ 1e6 (default: run until a signal)
  --quiet               print only the final stats
";

fn parse_num<T: std::str::FromStr + PartialOrd + std::fmt::Display + Copy>(
    flag: &str,
    v: Option<&String>,
    lo: T,
    hi: T,
    unit: &str,
) -> Result<T, String> {
    let v = v.ok_or_else(|| format!("{flag}: missing value ({unit}, allowed {lo}..{hi})"))?;
    let x: T = v
        .parse()
        .map_err(|_| format!("{flag} {v:?}: not a number ({unit}, allowed {lo}..{hi})"))?;
    if x < lo || x > hi {
        return Err(format!(
            "{flag} {v}: out of range ({unit}, allowed {lo}..{hi})"
        ));
    }
    Ok(x)
}

impl HubConfig {
    /// Parse command-line arguments (without the program name). `Ok(None)` for `--help`.
    pub fn from_args(args: &[String]) -> Result<Option<HubConfig>, String> {
        let mut c = HubConfig::default();
        // `--opt=value` as well as `--opt value`.
        let args = uwml_can::args::split_equals(args);
        let mut it = args.iter();
        while let Some(a) = it.next() {
            match a.as_str() {
                "-h" | "--help" => return Ok(None),
                "--host" => c.host = it.next().ok_or("--host: missing address")?.clone(),
                "--port" => c.port = parse_num("--port", it.next(), 0u16, 65535, "TCP port")?,
                "--unix" => {
                    let p = it.next().ok_or("--unix: missing socket path")?;
                    if !p.starts_with('/') || p.len() < 2 || p.len() > 107 {
                        return Err(format!(
                            "--unix {p:?}: an absolute socket path of 2–107 bytes"
                        ));
                    }
                    c.unix = Some(PathBuf::from(p));
                }
                "--log" => {
                    c.log = Some(PathBuf::from(it.next().ok_or("--log: missing file name")?))
                }
                "--allow-non-loopback" => c.allow_non_loopback = true,
                "--bitrate" => {
                    c.bitrate = parse_num("--bitrate", it.next(), 1u32, 1_000_000, "bit/s")?
                }
                "--cycle-us" => {
                    c.cycle_us = parse_num("--cycle-us", it.next(), 1u64, 1_000_000, "µs")?
                }
                "--window-ms" => {
                    c.window_us = parse_num("--window-ms", it.next(), 1u64, 60_000, "ms")? * 1000
                }
                "--cycle-clock" => {
                    c.clock = match it.next().map(String::as_str) {
                        Some("sync") => CycleClock::Sync,
                        Some("wall") => CycleClock::WallClock,
                        other => {
                            return Err(format!("--cycle-clock {other:?}: allowed sync or wall"))
                        }
                    }
                }
                "--join-delay-ms" => {
                    c.join_delay = Duration::from_millis(parse_num(
                        "--join-delay-ms",
                        it.next(),
                        0u64,
                        1000,
                        "ms",
                    )?)
                }
                "--max-clients" => {
                    c.max_clients = parse_num("--max-clients", it.next(), 1usize, 1024, "clients")?
                }
                "--duration" => {
                    let s: f64 = parse_num("--duration", it.next(), 0.0f64, 1e6, "s")?;
                    if s <= 0.0 {
                        return Err(
                            "--duration 0: must be > 0 s (omit it to run until a signal)".into(),
                        );
                    }
                    c.duration = Some(Duration::from_secs_f64(s));
                }
                "--quiet" | "-q" => c.quiet = true,
                other => return Err(format!("unknown argument {other:?} (see --help)")),
            }
        }
        Ok(Some(c))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// Greeted, waiting for `< open >`.
    New,
    /// Channel open, broadcast-manager mode: no frames delivered.
    Bcm,
    /// Raw mode: every frame of the channel is delivered.
    Raw,
}

struct Client {
    stream: Stream,
    peer: String,
    parser: Parser,
    mode: Mode,
    channel: Option<usize>,
    /// Unsent bytes (complete messages only, so a partial write never cuts one for good).
    out: Vec<u8>,
    /// No write before this instant (the join delay after `< ok >` to `< rawmode >`).
    hold_until: Option<Instant>,
    rx_frames: u64,
    tx_frames: u64,
    dead: Option<String>,
}

struct Channel {
    name: String,
    load: BusLoad,
    frames: u64,
    overload_warnings: u64,
}

/// Totals of a hub run, printed at the end.
#[derive(Clone, Debug, Default)]
pub struct HubStats {
    /// Clients accepted.
    pub clients_total: u64,
    /// Clients refused (over `max_clients`).
    pub clients_refused: u64,
    /// Clients dropped because they stopped reading (backlog over [`MAX_CLIENT_BACKLOG`]).
    pub clients_dropped_slow: u64,
    /// Frames received from clients.
    pub frames_in: u64,
    /// Frame copies delivered (queued) to clients.
    pub frames_out: u64,
    /// Messages that did not parse.
    pub parse_errors: u64,
    /// Write calls.
    pub writes: u64,
    /// Per channel: name and load figures.
    pub channels: Vec<(String, LoadReport)>,
    /// Run time [s].
    pub run_s: f64,
}

impl HubStats {
    /// One-line JSON of the stats (the last line the hub prints).
    pub fn to_json(&self) -> String {
        let ch: Vec<String> = self
            .channels
            .iter()
            .map(|(n, r)| {
                format!(
                    "{{\"name\":\"{}\",\"frames\":{},\"cycles\":{},\"cyclic_worst\":{:.6},\"window_worst\":{:.6},\"mean\":{:.6},\"overloaded_cycles\":{}}}",
                    n.replace('\\', "\\\\").replace('"', "\\\""),
                    r.frames,
                    r.cycles,
                    r.cyclic_worst,
                    r.window_worst,
                    r.mean,
                    r.overloaded_cycles
                )
            })
            .collect();
        format!(
            "{{\"clients_total\":{},\"clients_refused\":{},\"clients_dropped_slow\":{},\"frames_in\":{},\"frames_out\":{},\"parse_errors\":{},\"writes\":{},\"run_s\":{:.3},\"channels\":[{}]}}",
            self.clients_total,
            self.clients_refused,
            self.clients_dropped_slow,
            self.frames_in,
            self.frames_out,
            self.parse_errors,
            self.writes,
            self.run_s,
            ch.join(",")
        )
    }
}

/// Append a candump log line: `(1700000000.123456) vcan0 123#DEADBEEF` (3-digit standard id,
/// 8-digit extended, `#R` for a remote frame), as `candump -l` writes and python-can's
/// `CanutilsLogReader` reads.
pub fn format_candump(out: &mut Vec<u8>, channel: &str, frame: &Frame, wall_us: u64) {
    let _ = write!(
        out,
        "({}.{:06}) {} ",
        wall_us / 1_000_000,
        wall_us % 1_000_000,
        channel
    );
    if frame.extended {
        let _ = write!(out, "{:08X}#", frame.id & 0x1FFF_FFFF);
    } else {
        let _ = write!(out, "{:03X}#", frame.id & 0x7FF);
    }
    if frame.rtr {
        out.push(b'R');
    } else {
        for b in frame.payload() {
            let _ = write!(out, "{b:02X}");
        }
    }
    out.push(b'\n');
}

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

    fn channel_index(&mut self, name: &str) -> usize {
        if let Some(i) = self.channels.iter().position(|c| c.name == name) {
            return i;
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
        self.channels.len() - 1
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
            l.sync_data().map_err(|e| format!("--log: {e}"))?;
        }
        let mut s = self.stats.clone();
        s.run_s = self.mono0.elapsed().as_secs_f64();
        s.channels = self
            .channels
            .iter()
            .map(|c| (c.name.clone(), c.load.report()))
            .collect();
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
                        eprintln!("uwml vcan: accept (unix): {e}");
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
            dead: None,
        };
        // `< hi >` alone in its own segment, before anything else can be queued.
        c.out.extend_from_slice(socketcand::HI);
        flush_client(&mut c, &mut self.stats.writes);
        if !self.cfg.quiet {
            println!("uwml vcan: client {} connected", c.peer);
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
                        eprintln!("uwml vcan: accept: {e}");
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
                    let ch = self.channel_index(&name);
                    let c = &mut self.clients[i];
                    c.channel = Some(ch);
                    c.mode = Mode::Bcm;
                    if !self.cfg.quiet {
                        println!("uwml vcan: client {} opened {name}", c.peer);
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
                        eprintln!("uwml vcan: client {}: {e}", self.clients[i].peer);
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
                        eprintln!(
                            "uwml vcan: overload on {}: a cycle carried {:.1} µs of frames (worst-case stuffing) in a {} µs cycle ({} overloaded so far)",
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
                    eprintln!("uwml vcan: --log: {e}; logging stopped");
                    self.log = None;
                }
                self.log_buf.clear();
            }
        }
    }

    fn reap(&mut self) {
        let quiet = self.cfg.quiet;
        self.clients.retain(|c| match &c.dead {
            Some(why) => {
                if !quiet {
                    println!(
                        "uwml vcan: client {} left ({why}); it sent {} frames, was sent {}",
                        c.peer, c.rx_frames, c.tx_frames
                    );
                }
                false
            }
            None => true,
        });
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

/// Write as much of the client's queue as the socket takes now (one write call normally).
fn flush_client(c: &mut Client, writes: &mut u64) {
    while !c.out.is_empty() && c.dead.is_none() {
        match c.stream.write(&c.out) {
            Ok(0) => c.dead = Some("write returned 0".into()),
            Ok(n) => {
                *writes += 1;
                c.out.drain(..n);
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => return,
            Err(e) => c.dead = Some(e.to_string()),
        }
    }
}

fn print_stats(s: &HubStats) {
    println!(
        "uwml vcan: stopped after {:.1} s: {} clients ({} refused, {} dropped as slow), {} frames in, {} delivered, {} parse errors, {} writes",
        s.run_s, s.clients_total, s.clients_refused, s.clients_dropped_slow, s.frames_in, s.frames_out, s.parse_errors, s.writes
    );
    for (name, r) in &s.channels {
        println!(
            "uwml vcan: {name}: {} frames, bus load (worst-case stuffing): cyclic_worst {:.1} %, window_worst {:.1} %, mean {:.1} %, {} overloaded cycles of {}",
            r.frames,
            r.cyclic_worst * 100.0,
            r.window_worst * 100.0,
            r.mean * 100.0,
            r.overloaded_cycles,
            r.cycles
        );
        if r.cyclic_worst > 1.0 || r.mean > 1.0 {
            // The hub relays as fast as its clients send; a real 1 Mbit/s bus cannot carry
            // more than 100 %. Over it, the clients were not paced by a bus (a lock-step run,
            // whose SYNCs follow each other as fast as the runtime computes): the figures are
            // then frames per wall-clock time, not a load any bus would see.
            println!(
                "uwml vcan: {name}: above 100 %: the clients sent faster than a real bus carries frames \
                 (lock-step or unpaced clients), so these figures are not a physical bus load; \
                 the runtime's report gives the load per SYNC cycle"
            );
        }
    }
    println!("uwml vcan stats: {}", s.to_json());
}

/// `uwml vcan` / `uwml-vcan`: run the hub with `args` (without the program name); exit code
/// ([`uwml_can::exit`]) 0 on a clean stop, 2 on bad arguments, 1 when it cannot listen.
pub fn cli_main(args: &[String]) -> i32 {
    let cfg = match HubConfig::from_args(args) {
        Ok(Some(c)) => c,
        Ok(None) => {
            print!("{USAGE}");
            return exit::OK;
        }
        Err(e) => {
            eprintln!("uwml vcan: {e}");
            return exit::USAGE;
        }
    };
    let quiet = cfg.quiet;
    let mut hub = match Hub::bind(cfg) {
        Ok(h) => h,
        Err(e) => {
            eprintln!("uwml vcan: {e}");
            return exit::RUN_ERROR;
        }
    };
    // SIGINT/SIGTERM write to a self-pipe the loop polls; unregistered on the way out, so the
    // Python process that may host us gets its handlers' behaviour back.
    let (stop_rx, stop_tx) = match UnixStream::pair() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("uwml vcan: self-pipe: {e}");
            return exit::RUN_ERROR;
        }
    };
    let mut ids = Vec::new();
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let tx = match stop_tx.try_clone() {
            Ok(t) => t,
            Err(e) => {
                eprintln!("uwml vcan: self-pipe: {e}");
                return exit::RUN_ERROR;
            }
        };
        match signal_hook::low_level::pipe::register(sig, tx) {
            Ok(id) => ids.push(id),
            Err(e) => {
                eprintln!("uwml vcan: cannot handle signal {sig}: {e}");
                return exit::RUN_ERROR;
            }
        }
    }
    println!(
        "uwml vcan: listening on {} (socketcand protocol; join with socketcand://{}/vcan0 or python-can interface=\"socketcand\")",
        hub.local_addr(),
        hub.local_addr()
    );
    if let Some(p) = &hub.cfg.unix {
        println!(
            "uwml vcan: also listening on {} (join with socketcand://{}/vcan0)",
            p.display(),
            p.display()
        );
    }
    let _ = io::stdout().flush();
    let _ = quiet;
    let result = hub.run(Some(&stop_rx));
    for id in ids {
        signal_hook::low_level::unregister(id);
    }
    match result {
        Ok(s) => {
            print_stats(&s);
            let _ = io::stdout().flush();
            exit::OK
        }
        Err(e) => {
            eprintln!("uwml vcan: {e}");
            exit::RUN_ERROR
        }
    }
}
