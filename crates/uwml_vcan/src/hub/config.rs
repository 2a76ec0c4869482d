//! The hub's settings: [`HubConfig`], its defaults and its command line ([`VcanArgs`]).

use std::path::PathBuf;
use std::time::Duration;

use uwml_can::cli::{number, Verbosity};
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
    /// Print only the final stats: no per-client lines, no warnings (`--quiet`; the level of
    /// the process's `tracing` subscriber filters them too).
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

/// What `uwml vcan --help` says before the options.
const ABOUT: &str = "\
A userspace CAN bus: a socketcand-protocol server relaying every frame to every other client on the
same channel (no echo), in one order. Join with python-can
  can.Bus(interface=\"socketcand\", host=\"127.0.0.1\", port=29536, channel=\"vcan0\", tcp_tune=True)
or the bus URI socketcand://127.0.0.1:29536/vcan0. Stop with Ctrl-C (SIGINT) or SIGTERM; the stats
(frames, clients, bus load with worst-case stuffing: cyclic_worst, window_worst, mean) are printed
on stdout, diagnostics on stderr (docs/api.md, \"Command-line conventions\").";

/// The command line of `uwml vcan` (clap; `--opt=value` or `--opt value`). Each number is
/// range-checked as it is parsed ([`uwml_can::cli::number`]); [`VcanArgs::into_config`] gives
/// the [`HubConfig`].
#[derive(clap::Parser, Clone, Debug)]
#[command(name = "uwml vcan", version, about = ABOUT, args_override_self = true,
          allow_negative_numbers = true)]
pub struct VcanArgs {
    /// Address to bind; non-loopback needs --allow-non-loopback
    #[arg(long, value_name = "H", default_value = "127.0.0.1")]
    pub host: String,
    /// TCP port, 0 = any free port (the chosen one is printed)
    #[arg(long, value_name = "P", default_value_t = DEFAULT_PORT,
          allow_hyphen_values = true, value_parser = number("--port", 0u16, 65535, false, "(TCP port)"))]
    pub port: u16,
    /// Also listen on the Unix-domain socket PATH (absolute, 2–107 bytes); Rust clients join
    /// with socketcand:///PATH/vcan0 (same protocol, no TCP stack)
    #[arg(long, value_name = "PATH", value_parser = unix_path)]
    pub unix: Option<PathBuf>,
    /// Write all traffic in candump log format: (sec.usec) CHANNEL ID#DATA
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Allow binding to an address other than 127.0.0.0/8 or ::1
    #[arg(long)]
    pub allow_non_loopback: bool,
    /// Bit rate for the bus-time accounting [bit/s], 1–1000000
    #[arg(long, value_name = "BPS", default_value_t = DEFAULT_BITRATE,
          allow_hyphen_values = true, value_parser = number("--bitrate", 1u32, 1_000_000, false, "bit/s"))]
    pub bitrate: u32,
    /// Cycle period for cyclic_worst [µs], 1–1000000
    #[arg(long, value_name = "US", default_value_t = 1000,
          allow_hyphen_values = true, value_parser = number("--cycle-us", 1u64, 1_000_000, false, "µs"))]
    pub cycle_us: u64,
    /// Window for window_worst [ms], 1–60000
    #[arg(long, value_name = "MS", default_value_t = 100,
          allow_hyphen_values = true, value_parser = number("--window-ms", 1u64, 60_000, false, "ms"))]
    pub window_ms: u64,
    /// Cycle boundaries: at SYNC 0x080 frames (sync) or wall-clock slots (wall)
    #[arg(long, value_name = "sync|wall", default_value = "sync", value_parser = cycle_clock_arg)]
    pub cycle_clock: CycleClock,
    /// Hold frames for a new client this long after its < ok > [ms], 0–1000
    #[arg(long, value_name = "MS", default_value_t = 20,
          allow_hyphen_values = true, value_parser = number("--join-delay-ms", 0u64, 1000, false, "ms"))]
    pub join_delay_ms: u64,
    /// Most clients at once, 1–1024
    #[arg(long, value_name = "N", default_value_t = 64,
          allow_hyphen_values = true, value_parser = number("--max-clients", 1usize, 1024, false, "clients"))]
    pub max_clients: usize,
    /// Stop after S seconds [s], 0 < S ≤ 1e6 (default: run until a signal)
    #[arg(long, value_name = "S",
          allow_hyphen_values = true, value_parser = number("--duration", 0.0f64, 1e6, true, "s (omit it to run until a signal)"))]
    pub duration: Option<f64>,
    /// `-v`/`-q`; `--quiet` also keeps the per-client lines off (only the final stats, on stdout).
    #[command(flatten)]
    pub verbosity: Verbosity,
}

/// `--cycle-clock`: `sync` or `wall`.
fn cycle_clock_arg(v: &str) -> Result<CycleClock, String> {
    match v {
        "sync" => Ok(CycleClock::Sync),
        "wall" => Ok(CycleClock::WallClock),
        other => Err(format!("--cycle-clock {other:?}: allowed sync or wall")),
    }
}

/// `--unix PATH`: an absolute path a `sockaddr_un` holds.
fn unix_path(p: &str) -> Result<PathBuf, String> {
    if !p.starts_with('/') || p.len() < 2 || p.len() > 107 {
        return Err(format!(
            "--unix {p:?}: an absolute socket path of 2–107 bytes"
        ));
    }
    Ok(PathBuf::from(p))
}

impl VcanArgs {
    /// The hub's settings from the parsed command line.
    pub fn into_config(self) -> HubConfig {
        HubConfig {
            host: self.host,
            port: self.port,
            unix: self.unix,
            log: self.log,
            allow_non_loopback: self.allow_non_loopback,
            bitrate: self.bitrate,
            cycle_us: self.cycle_us,
            window_us: self.window_ms * 1000,
            clock: self.cycle_clock,
            join_delay: Duration::from_millis(self.join_delay_ms),
            max_clients: self.max_clients,
            duration: self.duration.map(Duration::from_secs_f64),
            quiet: self.verbosity.quiet,
        }
    }
}

impl HubConfig {
    /// Parse command-line arguments (without the program name). `Ok(None)` for `--help` (and
    /// `--version`); the error is clap's message (it names the option, unit and range).
    pub fn from_args(args: &[String]) -> Result<Option<HubConfig>, String> {
        match uwml_can::cli::parse::<VcanArgs>(args) {
            Ok(a) => Ok(Some(a.into_config())),
            Err(e) if !e.use_stderr() => Ok(None),
            Err(e) => Err(e.to_string()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    fn a(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn equals_form_nan_and_defaults_in_help() {
        let c = HubConfig::from_args(&a(&["--port=0", "--join-delay-ms=5", "--cycle-clock=wall"]))
            .unwrap()
            .unwrap();
        assert_eq!(
            (c.port, c.join_delay, c.clock),
            (0, Duration::from_millis(5), CycleClock::WallClock)
        );
        for (bad, want) in [
            (
                "--join-delay-ms=nan",
                "--join-delay-ms nan: nan is outside 0–1000 ms",
            ),
            ("--window-ms=-1", "--window-ms -1: -1 is outside 1–60000 ms"),
            (
                "--max-clients=0",
                "--max-clients 0: 0 is outside 1–1024 clients",
            ),
            (
                "--duration=inf",
                "--duration inf: inf is outside (0, 1000000] s",
            ),
            ("--duration", "a value is required for '--duration <S>'"),
        ] {
            let e = HubConfig::from_args(&a(&[bad])).unwrap_err();
            assert!(e.contains(want), "{bad}: {e}");
        }
        let help = VcanArgs::command().render_help().to_string();
        for want in ["[default: 20]", "[ms]", "[µs]", "--quiet"] {
            assert!(help.contains(want), "{want}: {help}");
        }
        assert!(HubConfig::from_args(&a(&["--version"])).unwrap().is_none());
    }
}
