//! The hub's settings: [`HubConfig`], its defaults and its command-line parsing ([`USAGE`]).

use std::path::PathBuf;
use std::time::Duration;

use uwml_can::timing::DEFAULT_BITRATE;

use crate::load::CycleClock;

use super::DEFAULT_PORT;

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
    let v = v.ok_or_else(|| format!("{flag}: missing value ({unit}, allowed {lo}–{hi})"))?;
    let out_of_range = || format!("{flag} {v}: {v} is outside {lo}–{hi} {unit}");
    let x: T = match v.parse() {
        Ok(x) => x,
        // A number the type cannot hold (70000 for a port, -1 for a count) is out of range,
        // not "not a number".
        Err(_) if v.trim().parse::<f64>().is_ok() => return Err(out_of_range()),
        Err(_) => {
            return Err(format!(
                "{flag} {v:?}: not a number ({unit}, allowed {lo}–{hi})"
            ))
        }
    };
    // `!(in range)`: NaN compares false both ways and must fail here (it would panic later).
    if !(x >= lo && x <= hi) {
        return Err(out_of_range());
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
                        Some(other) => {
                            return Err(format!("--cycle-clock {other:?}: allowed sync or wall"))
                        }
                        None => return Err("--cycle-clock: missing value (sync or wall)".into()),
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
