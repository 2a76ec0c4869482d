//! `uwml rt`: argument parsing, configuration, boot, the loop, the report.

use std::path::PathBuf;
use std::time::Duration;

use clap::error::ErrorKind;
use uwml_can::cli::{self, number, Verbosity};
use uwml_can::exit;
use uwml_canopen::drive::MasterConfig;
use uwml_core::dynamics::NominalDynamics;
use uwml_core::math::Vec3;

use crate::build::{BuildError, RtParts};
use crate::canopen_link::CanopenLink;
use crate::config::{ConfigError, RtConfig};
use crate::cycle::{CycleCore, NanHook};
use crate::link::DriveLink;
use crate::link::LinkError;
use crate::rtos::RtosError;
use crate::runtime::{run_loop, LoopOptions};
use crate::schedule::Schedule;
use crate::schedule::ScheduleError;
use crate::supervisor::{FaultKind, Supervisor, SupervisorParams};
use crate::telemetry::Recorder;
use crate::telemetry::TelemetryError;

/// What `uwml rt --help` says before the options.
const ABOUT: &str = "\
Runs the configured controller at the SYNC rate against the CiA 402 drives on the bus:
boot (NMT, SDO configuration, PDO remap, enable in CST), a quintic approach from the measured
pose to the gait start, the gait, then a braked stop. SIGINT/SIGTERM stop the leg the same way.
The summary (and the --check read-back) go to stdout, diagnostics to stderr (docs/api.md,
\"Command-line conventions\").";

/// The command line of `uwml rt` (clap; `--opt=value` or `--opt value`). Each value is checked
/// as it is parsed; [`parse_args`] gives the [`Args`] the program runs with.
#[derive(clap::Parser, Clone, Debug)]
#[command(name = "uwml rt", version, about = ABOUT, args_override_self = true,
          allow_negative_numbers = true)]
pub struct RtArgs {
    /// Runtime TOML (see configs/demo.toml and docs/deployment.md) (required)
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// socketcan://IFACE | socketcand://HOST:PORT/CHANNEL | mem://NAME (required)
    #[arg(long, value_name = "URI")]
    pub bus: Option<String>,
    /// No wall-clock pacing: each cycle waits for the TPDOs of its SYNC
    #[arg(long)]
    pub lockstep: bool,
    /// Gait duration [s], in (0, 86400] (default: trajectory.gait_cycles × 8 s)
    #[arg(long, value_name = "S",
          allow_hyphen_values = true, value_parser = number("--duration", 0.0f64, 86_400.0, true, "s"))]
    pub duration: Option<f64>,
    /// Write the JSON report (docs/api.md); the file must not exist yet
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Validate the configuration and read back every drive; moves nothing
    #[arg(long)]
    pub check: bool,
    /// Per-cycle CSV (t, q, dq, q_ref, tau, x3_hat, L, state, timing)
    #[arg(long, value_name = "FILE")]
    pub telemetry: Option<PathBuf>,
    /// candump-format log of every frame sent and received
    #[arg(long, value_name = "FILE")]
    pub bus_log: Option<PathBuf>,
    /// Test hook: joint J (1–3, default 1) of the converted position is NaN at cycle C ≥ 0 of
    /// the cyclic phase
    #[arg(long, value_name = "C[:J]", allow_hyphen_values = true, value_parser = nan_hook_arg)]
    pub inject_nan: Option<NanHook>,
    /// Test hook: stop producing the master heartbeat at cycle C ≥ 0
    #[arg(long, value_name = "C", allow_hyphen_values = true, value_parser = heartbeat_arg)]
    pub stop_master_heartbeat: Option<u64>,
    /// A fault injected outside the runtime (plant side) at SYNC cycle C of the cyclic phase,
    /// so the report can give its latency; K a report kind; repeatable
    #[arg(long, value_name = "K@C", action = clap::ArgAction::Append,
          value_parser = expect_fault_arg)]
    pub expect_fault: Vec<(FaultKind, u64)>,
    /// Lock-step: wall-clock wait for missing TPDOs [ms], 1–60000
    #[arg(long, value_name = "MS", default_value_t = 300,
          allow_hyphen_values = true, value_parser = number("--lockstep-wait-ms", 1u64, 60_000, false, "ms"))]
    pub lockstep_wait_ms: u64,
    /// `-v`/`-q`.
    #[command(flatten)]
    pub verbosity: Verbosity,
}

fn nan_hook_arg(v: &str) -> Result<NanHook, String> {
    let (c, j) = v.split_once(':').unwrap_or((v, "1"));
    let cycle: u64 = c
        .parse()
        .map_err(|_| format!("--inject-nan {v:?}: cycle must be an integer ≥ 0"))?;
    let joint: usize = j
        .parse()
        .ok()
        .filter(|j| (1..=3).contains(j))
        .ok_or_else(|| format!("--inject-nan {v:?}: joint allowed 1–3"))?;
    Ok(NanHook {
        cycle,
        joint: joint - 1,
    })
}

fn heartbeat_arg(v: &str) -> Result<u64, String> {
    v.parse()
        .map_err(|_| format!("--stop-master-heartbeat {v:?}: cycle must be an integer ≥ 0"))
}

fn expect_fault_arg(v: &str) -> Result<(FaultKind, u64), String> {
    let (k, c) = v
        .split_once('@')
        .ok_or_else(|| format!("--expect-fault {v:?}: expected KIND@CYCLE"))?;
    let kind = FaultKind::parse(k).ok_or_else(|| {
        format!(
            "--expect-fault {v:?}: kind allowed {}",
            FaultKind::ALL.map(|k| k.as_str()).join(", ")
        )
    })?;
    let cycle: u64 = c
        .parse()
        .map_err(|_| format!("--expect-fault {v:?}: cycle must be an integer ≥ 0"))?;
    Ok((kind, cycle))
}

/// Parsed arguments.
#[derive(Clone, Debug, Default)]
pub struct Args {
    /// `--config`.
    pub config: Option<PathBuf>,
    /// `--bus`.
    pub bus: Option<String>,
    /// `--lockstep`.
    pub lockstep: bool,
    /// `--duration` [s].
    pub duration_s: Option<f64>,
    /// `--report`.
    pub report: Option<PathBuf>,
    /// `--check`.
    pub check: bool,
    /// `--telemetry`.
    pub telemetry: Option<PathBuf>,
    /// `--bus-log`.
    pub bus_log: Option<PathBuf>,
    /// `--inject-nan`.
    pub nan_hook: Option<NanHook>,
    /// `--stop-master-heartbeat`.
    pub stop_master_heartbeat: Option<u64>,
    /// `--expect-fault`.
    pub expected_faults: Vec<(FaultKind, u64)>,
    /// `--lockstep-wait-ms`.
    pub lockstep_wait_ms: u64,
}

/// Parse the command line (without the program name). `Ok(None)` for `--help` (and
/// `--version`); the error is the message clap prints (it names the option, unit and range).
pub fn parse_args(args: &[String]) -> Result<Option<Args>, UsageError> {
    match parse_cli(args) {
        Ok((a, _)) => Ok(Some(a)),
        Err(e) if !e.use_stderr() => Ok(None),
        Err(e) => Err(UsageError(e.to_string())),
    }
}

fn parse_cli(args: &[String]) -> Result<(Args, Verbosity), clap::Error> {
    let p = cli::parse::<RtArgs>(args)?;
    let missing = |m: &str| cli::usage_error::<RtArgs>(ErrorKind::MissingRequiredArgument, m);
    if p.config.is_none() {
        return Err(missing("--config FILE is required"));
    }
    if p.bus.is_none() {
        return Err(missing("--bus URI is required"));
    }
    Ok((
        Args {
            config: p.config,
            bus: p.bus,
            lockstep: p.lockstep,
            duration_s: p.duration,
            report: p.report,
            check: p.check,
            telemetry: p.telemetry,
            bus_log: p.bus_log,
            nan_hook: p.inject_nan,
            stop_master_heartbeat: p.stop_master_heartbeat,
            expected_faults: p.expect_fault,
            lockstep_wait_ms: p.lockstep_wait_ms,
        },
        p.verbosity,
    ))
}

pub use crate::build::{build_controller, nominal_model};

/// The CANopen master's configuration from the `[drives]` section.
pub fn master_config(cfg: &RtConfig) -> Result<MasterConfig, ConfigError> {
    crate::drives::master_config(cfg)
}

fn host_conditions(rt: &str) -> String {
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default();
    let rt_kernel = std::fs::read_to_string("/sys/kernel/realtime")
        .map(|s| s.trim() == "1")
        .unwrap_or(false);
    // The preemption model: PREEMPT_RT, or the dynamic model's current mode where debugfs shows
    // it (e.g. "none (voluntary) full" with the active one in parentheses), else the build tag.
    let version = std::fs::read_to_string("/proc/sys/kernel/version").unwrap_or_default();
    let dynamic = std::fs::read_to_string("/sys/kernel/debug/sched/preempt").ok();
    let cmdline = std::fs::read_to_string("/proc/cmdline").unwrap_or_default();
    let preempt_arg = cmdline
        .split_whitespace()
        .find(|a| a.starts_with("preempt="));
    let model = if rt_kernel {
        "PREEMPT_RT".to_string()
    } else if let Some(d) = dynamic {
        format!("not PREEMPT_RT, preemption {}", d.trim())
    } else if version.contains("PREEMPT_DYNAMIC") {
        format!(
            "not PREEMPT_RT, PREEMPT_DYNAMIC ({})",
            preempt_arg.unwrap_or("boot default")
        )
    } else {
        format!("not PREEMPT_RT, {}", version.trim())
    };
    let cpus = crate::rtos::online_cpus();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    format!(
        "{rt}; kernel {} ({model}); {cpus} CPUs; loadavg {}",
        kernel.trim(),
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    )
}

/// `uwml rt`: the exit code of [`uwml_can::exit`] (0 completed, 1 run error, 2 usage or
/// configuration error, 3 fault).
pub fn cli_main(args: &[String]) -> i32 {
    // The stop handler first, before parsing, reading or booting: a SIGINT/SIGTERM from the
    // first instruction on is a stop request (the boot and every loop poll the flag), never
    // lost to the default action or to an inherited "ignore".
    let stop = match crate::rtos::stop_flag() {
        Ok(f) => f,
        Err(e) => {
            // Before the subscriber (the level comes with the arguments): on stderr as it is.
            eprintln!("uwml rt: {e}");
            return exit::RUN_ERROR;
        }
    };
    let a = match parse_cli(args) {
        Ok((a, v)) => {
            cli::init_logging(v);
            a
        }
        Err(e) => return cli::exit_code(&e),
    };
    match run(&a, &stop) {
        Ok(code) => code,
        Err(e) => {
            tracing::error!("{e}");
            exit::RUN_ERROR
        }
    }
}

/// Why `uwml rt` stopped before or after the loop (the loop's own faults are in the report).
#[derive(Debug, thiserror::Error)]
pub enum RtError {
    /// `--config` or `--bus` missing.
    #[error("--config and --bus are required")]
    MissingArgs,
    /// The configuration could not be read or wired.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// The CANopen link failed (open, check, boot).
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The reference schedule could not be built from the measured pose.
    #[error(transparent)]
    Schedule(#[from] ScheduleError),
    /// A telemetry or bus-log file could not be created.
    #[error(transparent)]
    Telemetry(#[from] TelemetryError),
    /// The stop signal handler could not be installed.
    #[error(transparent)]
    Rtos(#[from] RtosError),
    /// An output file (`--report`, `--telemetry`, `--bus-log`) cannot be used; checked before
    /// anything moves.
    #[error("{flag} {}: {why}", path.display())]
    Output {
        /// The flag.
        flag: String,
        /// The file.
        path: PathBuf,
        /// Why (exists, no directory, the same file as another output or the configuration).
        why: String,
    },
    /// The report could not be written.
    #[error("{}: the report could not be written: {source}", path.display())]
    ReportWrite {
        /// The report file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// A command line `uwml rt` does not accept: the message names the flag and what it allows.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Check the output files before anything moves: each must not exist yet (there is no
/// overwrite flag: a report of an earlier run is evidence), its directory must exist (no silent
/// creation), and no two outputs nor an output and the configuration may be the same file.
pub fn check_outputs(a: &Args) -> Result<(), RtError> {
    let outs: Vec<(&str, &PathBuf)> = [
        ("--report", a.report.as_ref()),
        ("--telemetry", a.telemetry.as_ref()),
        ("--bus-log", a.bus_log.as_ref()),
    ]
    .into_iter()
    .filter_map(|(f, p)| p.map(|p| (f, p)))
    .collect();
    let bad = |flag: &str, p: &PathBuf, why: String| RtError::Output {
        flag: flag.to_string(),
        path: p.clone(),
        why,
    };
    // Same file: compare the absolute paths with the directory resolved (the file itself does
    // not exist yet, except the configuration).
    let canon = |p: &PathBuf| -> Option<PathBuf> {
        let dir = match p.parent().filter(|d| !d.as_os_str().is_empty()) {
            Some(d) => d.canonicalize().ok()?,
            None => std::env::current_dir().ok()?.canonicalize().ok()?,
        };
        Some(dir.join(p.file_name()?))
    };
    let cfg = a.config.as_ref().and_then(|c| c.canonicalize().ok());
    for (i, (flag, p)) in outs.iter().enumerate() {
        if p.file_name().is_none() {
            return Err(bad(flag, p, "not a file name".into()));
        }
        if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            if !dir.is_dir() {
                return Err(bad(
                    flag,
                    p,
                    format!(
                        "the directory {} does not exist (create it first)",
                        dir.display()
                    ),
                ));
            }
        }
        let c = canon(p);
        if c.is_some() && c == cfg {
            return Err(bad(flag, p, "is the configuration file (--config)".into()));
        }
        if p.symlink_metadata().is_ok() {
            return Err(bad(
                flag,
                p,
                "exists (remove it or name a new file; an earlier run's output is not overwritten)"
                    .into(),
            ));
        }
        for (flag2, p2) in &outs[..i] {
            if c.is_some() && c == canon(p2) {
                return Err(bad(flag, p, format!("is also {flag2}")));
            }
        }
    }
    Ok(())
}

fn run(a: &Args, stop: &std::sync::Arc<std::sync::atomic::AtomicBool>) -> Result<i32, RtError> {
    let (Some(cfg_path), Some(bus)) = (a.config.as_ref(), a.bus.as_ref()) else {
        return Err(RtError::MissingArgs);
    };
    if !a.check {
        check_outputs(a)?;
    }
    let cfg = RtConfig::load(cfg_path).map_err(BuildError::from)?;
    let RtParts {
        master: mcfg,
        missed_tolerance: n_tol,
        controller,
        nominal,
        gait,
    } = cfg.build()?;
    tracing::debug!(
        "configuration {}: controller {}, {} drives, period {} µs, missed-cycle tolerance {n_tol}",
        cfg.file.display(),
        cfg.controller.kind.name(),
        mcfg.n_drives(),
        cfg.run.period_us
    );
    let h = f64::from(cfg.run.period_us) * 1e-6;
    let gait_s = a
        .duration_s
        .unwrap_or(cfg.trajectory.gait_cycles * gait.path.period);

    let mut link = CanopenLink::open(bus, mcfg, a.lockstep)?;
    link.set_stop(std::sync::Arc::clone(stop));

    if a.check {
        println!(
            "uwml rt --check: configuration {} valid ({} drives, N = {n_tol})",
            cfg.file.display(),
            mcfg.n_drives()
        );
        // The joint mapping as read (by label): a node on the wrong joint shows here first.
        for l in crate::drives::mapping_lines(&mcfg) {
            println!("mapping: {l}");
        }
        let checks = link.check()?;
        let mut ok = true;
        for c in &checks {
            println!("node {}: {}", c.node, if c.ok { "ok" } else { "FAILED" });
            for l in &c.lines {
                println!("  {l}");
            }
            ok &= c.ok;
        }
        return Ok(if ok { 0 } else { 1 });
    }

    let recorder = Recorder::new(
        a.telemetry.as_deref(),
        a.bus_log.as_deref(),
        bus_iface(bus),
        1 << 16,
    )?;
    // Held until the cyclic phase ends (dropping it withdraws the request).
    let mut cpu_latency = None;
    let rt = if a.lockstep {
        "lock-step (no real-time scheduling requested)".to_string()
    } else {
        let s = crate::rtos::enter_realtime(cfg.run.realtime_priority);
        let mut d = s.describe();
        if let Some(cpu) = cfg.run.cpu {
            match crate::rtos::pin_to_cpu(cpu) {
                Ok(()) => d.push_str(&format!(", pinned to CPU {cpu}")),
                Err(e) => {
                    tracing::warn!("{e}");
                    d.push_str(&format!(", not pinned ({e})"));
                }
            }
        }
        if let Some(us) = cfg.run.cpu_latency_us {
            match crate::rtos::request_cpu_latency(us) {
                Ok(g) => {
                    d.push_str(&format!(", CPU idle latency ≤ {us} µs (PM QoS)"));
                    cpu_latency = Some(g);
                }
                Err(e) => {
                    tracing::warn!("{e}");
                    d.push_str(&format!(", no CPU latency request ({e})"));
                }
            }
        }
        if cfg.run.wake_spin_us > 0 {
            d.push_str(&format!(
                ", hybrid wake-up (sleep to SYNC − {} µs, then spin)",
                cfg.run.wake_spin_us
            ));
        }
        if s.fifo_priority.is_none() || !s.memory_locked {
            tracing::warn!("not fully real-time: {d}");
        }
        d
    };

    // Boot; hold the leg against gravity and buoyancy from the first enabled cycle.
    let hold = |q: &Vec3| nominal.bias(q, &[0.0; 3]);
    if crate::rtos::stop_requested(stop) {
        // A stop before the boot: nothing was enabled, nothing moves.
        return stopped_before_cyclic(a, &cfg, bus, &rt, "before the boot");
    }
    let q0 = match link.boot(&hold) {
        Ok(q) => q,
        Err(e) => {
            let _ = link.shutdown();
            if crate::rtos::stop_requested(stop) {
                return stopped_before_cyclic(a, &cfg, bus, &rt, "during the boot");
            }
            // Still a report (the boot's failure in it), then the error (exit 1).
            let mut report = crate::report::Report {
                lockstep: a.lockstep,
                host: host_conditions(&rt),
                controller: cfg.controller.kind.name().to_string(),
                bus: bus.clone(),
                missed_cycle_tolerance: n_tol,
                outcome: "boot_failed",
                ..Default::default()
            };
            report.boot_failure = Some(e.to_string());
            if let Some(p) = &a.report {
                if let Err(source) = write_new(p, &report.to_json()) {
                    tracing::error!("{}: the report could not be written: {source}", p.display());
                }
            }
            return Err(e.into());
        }
    };
    tracing::info!(
        "boot done; measured pose q = [{:.4}, {:.4}, {:.4}] rad",
        q0[0],
        q0[1],
        q0[2]
    );
    let schedule = Schedule::new(
        gait,
        q0,
        cfg.trajectory.approach_s,
        cfg.trajectory.settle_s,
        gait_s,
        h,
    )?;
    let sup = Supervisor::new(SupervisorParams {
        missed_tolerance: n_tol,
        q_min: cfg.limits.q_min_rad,
        q_max: cfg.limits.q_max_rad,
        dq_max: cfg.limits.dq_max_rad_s,
    });
    let run_cycles = schedule.gait_end() + (0.2 / h) as u64;
    let mut core = CycleCore::new(controller, sup, schedule, cfg.limits.tau_max_nm, hold(&q0));
    let deadline_us = cfg
        .run
        .deadline_us
        .unwrap_or_else(|| default_deadline_us(cfg.run.period_us, link.rpdo_wire_us()));
    tracing::debug!(
        "compute deadline {deadline_us} µs after SYNC, {run_cycles} cycles, lock-step wait {} ms",
        a.lockstep_wait_ms
    );
    let opts = LoopOptions {
        lockstep: a.lockstep,
        period_us: cfg.run.period_us,
        deadline_us,
        lockstep_wait: Duration::from_millis(a.lockstep_wait_ms),
        wake_spin_us: cfg.run.wake_spin_us,
        run_cycles,
        post_stop_cycles: (cfg.run.post_stop_s / h).round() as u64,
        nan_hook: a.nan_hook,
        stop_master_heartbeat_at: a.stop_master_heartbeat,
        expected_faults: a.expected_faults.clone(),
        missed_tolerance: n_tol,
        bus: bus.clone(),
        controller: cfg.controller.kind.name().to_string(),
        host: host_conditions(&rt),
    };
    let res = run_loop(&mut link, &mut core, &opts, &recorder, stop);
    let _ = link.shutdown();
    drop(cpu_latency);
    crate::rtos::leave_realtime();
    let rec = recorder.finish();
    let mut report = res.report;
    report.telemetry_dropped = rec.dropped;
    report.provenance = crate::report::Provenance::now(
        &cfg_path.display().to_string(),
        &std::fs::read(cfg_path).unwrap_or_default(),
    );
    if let Some(e) = rec.error {
        tracing::error!("{e}");
    }
    print!("{}", report.summary());
    let code = match report.outcome {
        "fault" => exit::FAULT,
        _ => exit::OK,
    };
    if let Some(p) = &a.report {
        // The outcome's exit code wins over the report's (a fault stays 3): the leg's state
        // is what the caller must act on; the message says the report is missing.
        if let Err(source) = write_new(p, &report.to_json()) {
            let e = RtError::ReportWrite {
                path: p.clone(),
                source,
            };
            tracing::error!("{e}");
            return Ok(if code == exit::OK {
                exit::RUN_ERROR
            } else {
                code
            });
        }
    }
    Ok(code)
}

/// Write a file that must not exist yet (checked before the run; created now, exclusively).
fn write_new(p: &std::path::Path, text: &str) -> std::io::Result<()> {
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(p)?;
    f.write_all(text.as_bytes())?;
    f.sync_all()
}

/// A stop request before the cyclic phase: nothing was enabled (or the boot's enable was cut
/// short and the drives were put back): outcome `stopped`, exit 0, the report still written.
fn stopped_before_cyclic(
    a: &Args,
    cfg: &RtConfig,
    bus: &str,
    rt: &str,
    when: &str,
) -> Result<i32, RtError> {
    tracing::info!("stop requested {when}: nothing moved");
    let report = crate::report::Report {
        lockstep: a.lockstep,
        host: host_conditions(rt),
        controller: cfg.controller.kind.name().to_string(),
        bus: bus.to_string(),
        outcome: "stopped",
        ..Default::default()
    };
    print!("{}", report.summary());
    if let Some(p) = &a.report {
        if let Err(source) = write_new(p, &report.to_json()) {
            tracing::error!(
                "{}",
                RtError::ReportWrite {
                    path: p.clone(),
                    source
                }
            );
            return Ok(exit::RUN_ERROR);
        }
    }
    Ok(exit::OK)
}

/// The compute deadline after SYNC [µs]: the RPDOs must be on the wire before the next SYNC;
/// with their worst-case wire time and a margin of one heartbeat frame (docs/canopen.md: about 650 µs
/// for three 4-byte RPDOs at 1 ms).
pub fn default_deadline_us(period_us: u32, rpdo_wire_us: u32) -> u32 {
    // Margin: one 1-byte frame (65 µs, a heartbeat) that may sit in front of the RPDOs.
    let margin = crate::stats::frame_time_us(1, false);
    period_us
        .saturating_sub(rpdo_wire_us + margin)
        .max(period_us / 10)
}

fn bus_iface(uri: &str) -> &str {
    uri.rsplit(['/', ':'])
        .next()
        .filter(|s| !s.is_empty())
        .unwrap_or("can0")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn arguments() {
        let a = parse_args(&s(&[
            "--config",
            "c.toml",
            "--bus",
            "mem://x",
            "--lockstep",
            "--duration",
            "8",
            "--inject-nan",
            "500:2",
            "--expect-fault",
            "drive_fault@42",
        ]))
        .unwrap()
        .unwrap();
        assert!(a.lockstep);
        assert_eq!(a.duration_s, Some(8.0));
        assert_eq!(
            a.nan_hook,
            Some(NanHook {
                cycle: 500,
                joint: 1
            })
        );
        assert_eq!(a.expected_faults, vec![(FaultKind::DriveFault, 42)]);
        assert!(parse_args(&s(&["--help"])).unwrap().is_none());
        for bad in [
            vec!["--bus", "mem://x"],
            vec!["--config", "c"],
            vec!["--config", "c", "--bus", "b", "--duration", "-1"],
            vec!["--config", "c", "--bus", "b", "--inject-nan", "5:4"],
            vec!["--config", "c", "--bus", "b", "--expect-fault", "nope@3"],
            vec!["--config", "c", "--bus", "b", "--frobnicate"],
        ] {
            assert!(parse_args(&s(&bad)).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn deadline_from_layout() {
        // Three 4-byte RPDOs: 285 µs → 1000 − 285 − 65 = 650 µs (docs/canopen.md).
        assert_eq!(default_deadline_us(1000, 285), 650);
        assert_eq!(bus_iface("socketcand://127.0.0.1:29536/vcan0"), "vcan0");
        assert_eq!(bus_iface("socketcan://can0"), "can0");
        assert_eq!(bus_iface("mem://leg"), "leg");
    }

    #[test]
    fn equals_form_nan_and_defaults_in_help() {
        use clap::CommandFactory;
        let a = parse_args(&s(&[
            "--config=c.toml",
            "--bus=mem://x",
            "--duration=2.5",
            "--lockstep-wait-ms=40",
            "--expect-fault=drive_fault@1",
            "--expect-fault",
            "limit@2",
        ]))
        .unwrap()
        .unwrap();
        assert_eq!(a.duration_s, Some(2.5));
        assert_eq!(a.lockstep_wait_ms, 40);
        assert_eq!(
            a.expected_faults,
            vec![(FaultKind::DriveFault, 1), (FaultKind::Limit, 2)]
        );
        let base = ["--config", "c", "--bus", "b"];
        for (extra, want) in [
            (
                "--duration=nan",
                "--duration nan: nan is outside (0, 86400] s",
            ),
            ("--duration=-1", "--duration -1: -1 is outside (0, 86400] s"),
            ("--duration=inf", "(0, 86400] s"),
            (
                "--lockstep-wait-ms=1e9",
                "--lockstep-wait-ms 1e9: 1e9 is outside 1–60000 ms",
            ),
            ("--lockstep-wait-ms=0", "1–60000 ms"),
            ("--stop-master-heartbeat=-1", "cycle must be an integer ≥ 0"),
        ] {
            let mut v: Vec<&str> = base.to_vec();
            v.push(extra);
            let e = parse_args(&s(&v)).unwrap_err().0;
            assert!(e.contains(want), "{extra}: {e}");
        }
        let e = parse_args(&s(&["--config", "c"])).unwrap_err().0;
        assert!(e.contains("--bus URI is required"), "{e}");
        let help = RtArgs::command().render_help().to_string();
        for want in ["[default: 300]", "[ms]", "[s]", "--verbose", "--quiet"] {
            assert!(help.contains(want), "{want}: {help}");
        }
        assert_eq!(
            cli_main(&s(&["--config=c", "--bus=b", "--duration=nan"])),
            2
        );
        assert_eq!(cli_main(&s(&["--version"])), 0);
    }
}
