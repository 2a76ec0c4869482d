//! The command-line conventions every uwml program shares (`uwml vcan`, `uwml plant`,
//! `uwml rt`, `uwml-can-peer`; docs/api.md, "Command-line conventions"):
//!
//! - arguments through clap ([`parse`]): `--opt=value` and `--opt value`, `--help` with each
//!   option's default and unit, a usage error is exit code 2 ([`exit::USAGE`]) and `--help` 0,
//!   both returned (never `std::process::exit`), so the programs run inside the Python
//!   extension too;
//! - numbers are range-checked where they are parsed ([`number`]): `nan`, `inf` and values
//!   outside the range are usage errors that name the option, its unit and the allowed range;
//! - diagnostics through `tracing` to stderr ([`init_logging`]), at the level of
//!   [`Verbosity`] (`-q` warnings and errors only, default info, `-v` debug, `-vv` trace) unless
//!   `RUST_LOG` is set. The programs' product (a summary, stats, a listening address) stays on
//!   stdout.
//!
//! Needs the `cli` feature (on by default).

use std::fmt;
use std::sync::OnceLock;

use clap::error::ErrorKind;
use clap::{ArgAction, CommandFactory};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::filter::{EnvFilter, LevelFilter};
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::prelude::*;
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::{reload, Registry};

use crate::exit;

/// `-v`/`--verbose` and `-q`/`--quiet`, flattened into each program's arguments.
#[derive(clap::Args, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Verbosity {
    /// More diagnostics on stderr: -v debug, -vv trace (RUST_LOG, when set, wins)
    #[arg(short = 'v', long = "verbose", action = ArgAction::Count)]
    pub verbose: u8,
    /// Quiet: only warnings and errors on stderr (nothing for a clean run); stdout unchanged
    #[arg(short = 'q', long = "quiet", conflicts_with = "verbose")]
    pub quiet: bool,
}

impl Verbosity {
    /// The most detailed level shown on stderr when `RUST_LOG` is not set.
    pub fn level(&self) -> LevelFilter {
        match (self.quiet, self.verbose) {
            (true, _) => LevelFilter::WARN,
            (false, 0) => LevelFilter::INFO,
            (false, 1) => LevelFilter::DEBUG,
            (false, _) => LevelFilter::TRACE,
        }
    }
}

/// The filter of the process's subscriber, replaced by each [`init_logging`] after the first
/// (a Python process runs several programs through `run_program`, each with its own `-v`/`-q`).
static FILTER: OnceLock<reload::Handle<EnvFilter, Registry>> = OnceLock::new();

/// Send this process's `tracing` diagnostics to stderr at the level of `v`, or as `RUST_LOG`
/// says when it is set (e.g. `RUST_LOG=uwml_rt=debug`). The subscriber is installed once per
/// process; a later call only changes its filter, and a subscriber installed by someone else
/// (an embedding program) is left alone. The level is process-wide: of two programs run at
/// once in one process, the later call's level applies to both.
pub fn init_logging(v: Verbosity) {
    let filter = filter_for(v, std::env::var("RUST_LOG").ok().as_deref());
    if let Some(h) = FILTER.get() {
        let _ = h.reload(filter);
        return;
    }
    let (layer, handle) = reload::Layer::new(filter);
    let fmt = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .event_format(Prefixed);
    if tracing_subscriber::registry()
        .with(layer)
        .with(fmt)
        .try_init()
        .is_ok()
    {
        let _ = FILTER.set(handle);
    }
}

/// The filter for `v`, unless `rust_log` is set (non-empty); a `RUST_LOG` that does not parse
/// keeps the flags' level and says so (once, on stderr: no subscriber exists yet to say it).
fn filter_for(v: Verbosity, rust_log: Option<&str>) -> EnvFilter {
    let level = EnvFilter::new(v.level().to_string());
    match rust_log.map(str::trim).filter(|s| !s.is_empty()) {
        None => level,
        Some(s) => EnvFilter::try_new(s).unwrap_or_else(|e| {
            eprintln!("uwml: RUST_LOG={s:?} ignored: {e}");
            level
        }),
    }
}

/// The program a diagnostic belongs to, from the crate that emitted it: `uwml_rt::runtime`
/// -> `uwml rt`, `uwml_firmware_sim::…` -> `uwml plant`; other crates by their name.
fn program_of(target: &str) -> String {
    let krate = target.split("::").next().unwrap_or(target);
    match krate {
        "uwml_firmware_sim" | "uwml_plant" => "uwml plant".into(),
        "uwml_can_peer" => "uwml-can-peer".into(),
        k => match k.strip_prefix("uwml_") {
            Some(rest) => format!("uwml {rest}"),
            None => k.into(),
        },
    }
}

/// `uwml rt: message`, `uwml rt: warning: message`, `uwml rt: error: message`, and for debug and
/// trace the module too (`uwml rt: debug [uwml_rt::runtime]: message`): the form of the
/// programs' messages before they went through `tracing`, so scripts and people read them as
/// before; no timestamp (a log collector adds its own).
struct Prefixed;

impl<S, N> FormatEvent<S, N> for Prefixed
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut w: Writer<'_>,
        event: &Event<'_>,
    ) -> fmt::Result {
        let meta = event.metadata();
        write!(w, "{}: ", program_of(meta.target()))?;
        match *meta.level() {
            Level::ERROR => w.write_str("error: ")?,
            Level::WARN => w.write_str("warning: ")?,
            Level::INFO => {}
            Level::DEBUG => write!(w, "debug [{}]: ", meta.target())?,
            Level::TRACE => write!(w, "trace [{}]: ", meta.target())?,
        }
        ctx.field_format().format_fields(w.by_ref(), event)?;
        writeln!(w)
    }
}

/// Parse `args` (without the program name) into `P`. `--help` and `--version` come back as
/// the error clap makes for them (see [`exit_code`]); an invalid value's error is the message
/// of its value parser (which names the option, unit and range), not clap's wrapping of it.
pub fn parse<P: clap::Parser>(args: &[String]) -> Result<P, clap::Error> {
    parse_matches(args).map(|(p, _)| p)
}

/// [`parse`], and clap's matches too (for the order of the values of two options, from
/// `ArgMatches::indices_of`).
pub fn parse_matches<P: clap::Parser>(
    args: &[String],
) -> Result<(P, clap::ArgMatches), clap::Error> {
    let mut cmd = P::command();
    let name = cmd.get_name().to_string();
    let matches = cmd
        .try_get_matches_from_mut(std::iter::once(name).chain(args.iter().cloned()))
        .map_err(|e| plain_value_error(e, &mut cmd))?;
    let p = P::from_arg_matches(&matches).map_err(|e| e.format(&mut cmd))?;
    Ok((p, matches))
}

/// clap writes a value parser's error as `invalid value 'nan' for '--duration <S>': MESSAGE`;
/// our messages already start with the option and value, so show MESSAGE alone.
fn plain_value_error(e: clap::Error, cmd: &mut clap::Command) -> clap::Error {
    if e.kind() != ErrorKind::ValueValidation {
        return e;
    }
    match std::error::Error::source(&e) {
        Some(src) => clap::Error::raw(ErrorKind::ValueValidation, src.to_string()).format(cmd),
        None => e,
    }
}

/// A usage error found after parsing (a missing option, two options that contradict), in
/// clap's form (with the usage line) so every usage error reads alike.
pub fn usage_error<P: CommandFactory>(kind: ErrorKind, msg: impl fmt::Display) -> clap::Error {
    P::command().error(kind, msg)
}

/// Print a parse error (help and version to stdout, errors to stderr) and return the exit code
/// of [`exit`]: 0 for `--help`/`--version`, 2 ([`exit::USAGE`]) for a usage error.
pub fn exit_code(e: &clap::Error) -> i32 {
    // A closed stdout (`uwml rt --help | head -0`) is not an error of the program.
    let _ = e.print();
    if e.use_stderr() {
        exit::USAGE
    } else {
        exit::OK
    }
}

/// A value parser for a number of type `T` in `lo..=hi`, for clap's `value_parser = …`: the
/// message names `flag`, the `unit` and the range; `nan`, `inf` and anything the type cannot
/// hold (70000 for a port, -1 for a count) are outside the range. `lo_open` makes the lower
/// bound exclusive (`(0, 1e6] s`).
pub fn number<T>(
    flag: &'static str,
    lo: T,
    hi: T,
    lo_open: bool,
    unit: &'static str,
) -> impl Fn(&str) -> Result<T, String> + Clone + Send + Sync + 'static
where
    T: std::str::FromStr + PartialOrd + fmt::Display + Copy + Send + Sync + 'static,
{
    move |v: &str| check_number(flag, v, lo, hi, lo_open, unit)
}

/// The check behind [`number`], for a value that arrives another way (a configuration file).
pub fn check_number<T>(
    flag: &str,
    v: &str,
    lo: T,
    hi: T,
    lo_open: bool,
    unit: &str,
) -> Result<T, String>
where
    T: std::str::FromStr + PartialOrd + fmt::Display + Copy,
{
    let range = if lo_open {
        format!("({lo}, {hi}]")
    } else {
        format!("{lo}–{hi}")
    };
    let unit_sp = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    let out_of_range = || format!("{flag} {v}: {v} is outside {range}{unit_sp}");
    let x: T = match v.trim().parse() {
        Ok(x) => x,
        Err(_) if v.trim().parse::<f64>().is_ok() => return Err(out_of_range()),
        Err(_) => {
            return Err(format!(
                "{flag} {v:?}: not a number (allowed {range}{unit_sp})"
            ))
        }
    };
    // `!(in range)`: NaN compares false both ways and must fail here.
    let above_lo = if lo_open { x > lo } else { x >= lo };
    if !(above_lo && x <= hi) {
        return Err(out_of_range());
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(clap::Parser, Debug)]
    #[command(name = "uwml test", allow_negative_numbers = true)]
    struct T {
        /// a duration [s]
        #[arg(long, default_value_t = 2.0, value_parser = number("--hold", 0.0, 3600.0, false, "s"))]
        hold: f64,
        #[command(flatten)]
        v: Verbosity,
    }

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn equals_form_ranges_and_verbosity() {
        assert_eq!(parse::<T>(&s(&["--hold=3"])).unwrap().hold, 3.0);
        assert_eq!(parse::<T>(&s(&["--hold", "3"])).unwrap().hold, 3.0);
        assert_eq!(parse::<T>(&[]).unwrap().hold, 2.0);
        for bad in ["nan", "inf", "-1", "3601", "x"] {
            let e = parse::<T>(&s(&["--hold", bad])).unwrap_err();
            let m = e.to_string();
            assert!(m.contains("--hold") && m.contains("0–3600 s"), "{m}");
            assert!(!m.contains("invalid value"), "{m}");
            assert_eq!(e.kind(), ErrorKind::ValueValidation);
        }
        assert_eq!(
            parse::<T>(&s(&["-vv"])).unwrap().v.level(),
            LevelFilter::TRACE
        );
        assert_eq!(
            parse::<T>(&s(&["-q"])).unwrap().v.level(),
            LevelFilter::WARN
        );
        assert!(parse::<T>(&s(&["-q", "-v"])).is_err());
        let h = parse::<T>(&s(&["--help"])).unwrap_err();
        assert!(!h.use_stderr());
        assert!(h.to_string().contains("[default: 2]"), "{h}");
    }

    #[test]
    fn open_lower_bound_and_integers() {
        let d = number("--duration", 0.0, 1e6, true, "s");
        assert!(d("0").unwrap_err().contains("(0, 1000000] s"));
        assert_eq!(d("1e6").unwrap(), 1e6);
        let p = number("--port", 0u16, 65535, false, "");
        assert!(p("70000").unwrap_err().contains("70000 is outside 0–65535"));
        assert!(p("x").unwrap_err().contains("not a number"));
    }

    #[test]
    fn messages_name_their_program() {
        assert_eq!(program_of("uwml_rt::runtime"), "uwml rt");
        assert_eq!(program_of("uwml_firmware_sim::bus_sim"), "uwml plant");
        assert_eq!(program_of("uwml_vcan::hub"), "uwml vcan");
        assert_eq!(program_of("uwml_can_peer"), "uwml-can-peer");
        assert_eq!(program_of("other"), "other");
        // RUST_LOG wins over the flags; a bad one keeps the flags' level.
        let f = filter_for(Verbosity::default(), Some("uwml_rt=trace"));
        assert_eq!(f.max_level_hint(), Some(LevelFilter::TRACE));
        let f = filter_for(Verbosity::default(), Some(""));
        assert_eq!(f.max_level_hint(), Some(LevelFilter::INFO));
        init_logging(Verbosity::default());
        // A second program in the same process: no panic, only the filter changes.
        init_logging(Verbosity {
            verbose: 0,
            quiet: true,
        });
    }
}
