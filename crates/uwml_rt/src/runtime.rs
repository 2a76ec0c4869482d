//! The cyclic loop: absolute deadlines (or lock-step), SYNC, feedback, supervisor + controller,
//! RPDOs, telemetry — allocation-free per cycle after boot.

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use uwml_can::Frame;
use uwml_core::math::Vec3;

use crate::cycle::{apply_nan_hook, CycleCore};
use crate::link::{DriveLink, LinkError};
use crate::report::{FaultEntry, Report};
use crate::rtos::{monotonic_ns, realtime_us, sleep_until_ns_hybrid, stop_requested};
use crate::stats::{BusLoad, Histogram};
use crate::supervisor::{
    latency_bound_cycles, FaultKind, Observation, SafetyAction, SupervisorState,
};
use crate::telemetry::{Recorder, Row};

/// How to run the loop.
#[derive(Clone, Debug)]
pub struct LoopOptions {
    /// Lock-step: no wall-clock pacing; each cycle waits for its TPDOs (up to `lockstep_wait`).
    pub lockstep: bool,
    /// Period [µs].
    pub period_us: u32,
    /// TPDO deadline after SYNC in real time [µs].
    pub deadline_us: u32,
    /// In lock-step, how long (wall clock) a cycle waits for missing TPDOs before it counts as
    /// missed. Only matters when frames are really missing (fault tests).
    pub lockstep_wait: Duration,
    /// Hybrid wake-up margin [µs]: sleep to each SYNC time minus this, then spin (0 = sleep).
    pub wake_spin_us: u32,
    /// Cycles of the cyclic phase before the end-of-run stop (approach + settle + gait + rest).
    pub run_cycles: u64,
    /// Cycles kept after the safe state (SYNC continues; the held leg stays observed).
    pub post_stop_cycles: u64,
    /// NaN injection in the conversion path.
    pub nan_hook: Option<crate::cycle::NanHook>,
    /// Stop producing the master heartbeat from this cycle on (test of the drives' 0x6007).
    pub stop_master_heartbeat_at: Option<u64>,
    /// Injection cycles of faults made outside the runtime (plant-side), per kind, for the
    /// report's latency.
    pub expected_faults: Vec<(FaultKind, u64)>,
    /// N (for the report and the bounds).
    pub missed_tolerance: u32,
    /// Bus URI (report).
    pub bus: String,
    /// Controller name (report).
    pub controller: String,
    /// Host conditions (report).
    pub host: String,
}

/// What the loop produced.
pub struct LoopResult {
    /// The report.
    pub report: Report,
}

thread_local! {
    /// True on the loop's thread while it runs cycles (after setup, before the report), so a
    /// counting allocator in a test can check that the cycles allocate nothing.
    pub static IN_CYCLES: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Lock-step wait for TPDOs after a missed cycle.
const LOCKSTEP_MISSED_WAIT: Duration = Duration::from_millis(2);

fn is_cyclic(f: &Frame) -> bool {
    // The cyclic frames of docs/canopen.md: SYNC, RPDO1 (type 1) and TPDO1 (type 1).
    !f.extended
        && (f.id == 0x080 || (0x181..=0x1FF).contains(&f.id) || (0x201..=0x27F).contains(&f.id))
}

/// Run the cyclic phase. The link must be booted. Returns the report; link errors other than a
/// disconnect end the loop early with what was gathered.
pub fn run_loop(
    link: &mut dyn DriveLink,
    core: &mut CycleCore,
    opts: &LoopOptions,
    recorder: &Recorder,
    stop: &AtomicBool,
) -> LoopResult {
    let period_ns = u64::from(opts.period_us) * 1000;
    let mut sync_hist = Histogram::new();
    let mut period_hist = Histogram::new();
    let mut compute_hist = Histogram::new();
    let mut bus = BusLoad::new(opts.period_us);
    // Continue the boot's SYNC train one period after its last SYNC: the drives stop
    // themselves after 3 periods without SYNC.
    let now0 = monotonic_ns();
    let mut t0 = match link.last_sync_ns() {
        Some(t) if !opts.lockstep => (t + period_ns).max(now0 + 20_000),
        _ => now0 + period_ns,
    };
    let mut slips: u64 = 0;
    let mut last_sync_ns: Option<u64> = None;
    let mut late_send = false;
    let mut prev_complete = true;
    let mut disconnected = false;
    let mut end_cycle: Option<u64> = None;
    let mut k: u64 = 0;
    let log_frames = recorder.logs_frames();
    let wall0_us = realtime_us();
    let mono0_us = monotonic_ns() / 1000;
    // Bus-log time stamps: wall time; lock-step frames carry the master's (virtual) clock.
    let to_wall = move |t_us: u64| {
        if opts.lockstep {
            wall0_us + t_us
        } else {
            (wall0_us + t_us).saturating_sub(mono0_us)
        }
    };
    // Cycles on the CLI and in the report are the drives' SYNC count (the fault files' cycles).
    let off = link.sync_offset();
    let nan_hook = opts.nan_hook.map(|h| crate::cycle::NanHook {
        cycle: h.cycle.saturating_sub(off),
        joint: h.joint,
    });
    let stop_hb = opts.stop_master_heartbeat_at.map(|c| c.saturating_sub(off));
    // The boot's frames go to the bus log, not into the cyclic load figures.
    link.drain_frames(&mut |t_us, f, _sent| {
        if log_frames {
            recorder.frame(to_wall(t_us), f);
        }
    });

    IN_CYCLES.with(|c| c.set(true));
    loop {
        let target_ns = t0 + k * period_ns;
        if !opts.lockstep {
            sleep_until_ns_hybrid(target_ns, u64::from(opts.wake_spin_us) * 1000);
        }
        let now_us = if opts.lockstep {
            k * u64::from(opts.period_us)
        } else {
            monotonic_ns() / 1000
        };
        let hb = stop_hb.is_none_or(|c| k < c);
        let sync_ns = monotonic_ns();
        // Woken more than half a period late (a host stall): re-anchor the schedule on this
        // SYNC instead of sending the overdue ones back to back — a burst would give every
        // following cycle a TPDO deadline already in the past and turn one stall into N misses.
        if !opts.lockstep && sync_ns > target_ns + period_ns / 2 {
            t0 = sync_ns - k * period_ns;
            slips += 1;
        }
        let period_err = match last_sync_ns {
            Some(p) if !opts.lockstep => {
                (sync_ns as f64 - p as f64 - period_ns as f64).abs() / 1000.0
            }
            _ => f64::NAN,
        };
        last_sync_ns = Some(sync_ns);
        if period_err.is_finite() {
            period_hist.add(period_err);
        }

        let mut complete = false;
        if !disconnected {
            match link.start_cycle(k, now_us, hb) {
                Ok(()) => {}
                Err(LinkError::Disconnected(_)) => disconnected = true,
                Err(LinkError::Other(_)) => {}
            }
        }
        if !disconnected {
            let deadline = if opts.lockstep {
                // Wait long for the TPDOs of a healthy bus (host load must not make a cycle
                // miss); once a cycle has missed, the frames are really gone (fault tests), so
                // later cycles wait only briefly and the run keeps its pace.
                Instant::now()
                    + if prev_complete {
                        opts.lockstep_wait
                    } else {
                        LOCKSTEP_MISSED_WAIT
                    }
            } else {
                // The deadline is on CLOCK_MONOTONIC; Instant is the same clock on Linux.
                let now_ns = monotonic_ns();
                // The TPDO deadline counts from the SYNC actually sent.
                let dl_ns = sync_ns + u64::from(opts.deadline_us) * 1000;
                Instant::now() + Duration::from_nanos(dl_ns.saturating_sub(now_ns))
            };
            match link.collect(deadline) {
                Ok(c) => complete = c,
                Err(LinkError::Disconnected(_)) => disconnected = true,
                Err(LinkError::Other(_)) => {}
            }
        }
        prev_complete = complete;
        let fb = link.feedback();
        let tpdo_ns = fb.last_tpdo_ns.unwrap_or_else(monotonic_ns);
        let sync_to_tpdo = if complete {
            (tpdo_ns.saturating_sub(sync_ns)) as f64 / 1000.0
        } else {
            f64::NAN
        };
        if complete {
            sync_hist.add(sync_to_tpdo);
        }
        let mut q = fb.q;
        apply_nan_hook(nan_hook, k, &mut q);
        let finite = q.iter().chain(fb.dq.iter()).all(|x| x.is_finite());
        let obs = Observation {
            cycle: k,
            feedback_complete: complete,
            feedback_none: fb.none_received,
            late_send,
            finite,
            q,
            dq: fb.dq,
            drives: fb.drives,
            emcy: fb.emcy,
            heartbeat_lost: fb.heartbeat_lost,
            disconnected,
            stop_requested: stop_requested(stop) || k >= opts.run_cycles,
        };
        let res = core.step(&obs);
        if !disconnected && res.command != SafetyAction::None {
            if let Err(LinkError::Disconnected(_)) = link.send(res.command, &res.tau) {
                disconnected = true;
            }
        }
        let sent_ns = monotonic_ns();
        compute_hist.add(sent_ns.saturating_sub(tpdo_ns) as f64 / 1000.0);
        // The RPDOs must be on the wire before the next SYNC (docs/canopen.md).
        late_send = !opts.lockstep
            && sent_ns + u64::from(link.rpdo_wire_us()) * 1000 > t0 + (k + 1) * period_ns;

        // Cyclic frames of this cycle: its SYNC, one RPDO1 and one TPDO1 per node (a TPDO1
        // of the previous SYNC arriving late is that cycle's, not a second one of this).
        let mut seen = [0u128; 3];
        link.drain_frames(&mut |t_us, f, _sent| {
            let cyc = is_cyclic(f) && {
                // Slot: 0 SYNC, 1 TPDO1 (0x180 + node), 2 RPDO1 (0x200 + node).
                let (slot, node) = match f.id {
                    0x080 => (0, 0),
                    0x181..=0x1FF => (1, f.id - 0x180),
                    _ => (2, f.id & 0x7F),
                };
                let bit = 1u128 << node;
                let first = seen[slot] & bit == 0;
                seen[slot] |= bit;
                first
            };
            bus.frame(f.len, f.extended, cyc);
            if log_frames {
                let t = to_wall(t_us);
                recorder.frame(t, f);
            }
        });
        bus.end_cycle();

        let out = res.output;
        recorder.row(&Row {
            cycle: k,
            t: k as f64 * f64::from(opts.period_us) * 1e-6,
            phase: res.phase.code(),
            state: core.supervisor().state().code(),
            q,
            dq: fb.dq,
            q_ref: res.reference.q,
            tau: res.tau,
            x3_hat: out.map_or([f64::NAN; 3], |o| o.x_hat[2]),
            l: out.map_or([f64::NAN; 3], |o| o.l_gain),
            sync_to_tpdo_us: sync_to_tpdo,
            period_error_us: period_err,
            compute_us: sent_ns.saturating_sub(tpdo_ns) as f64 / 1000.0,
            missed: !complete,
        });

        let st = core.supervisor().state();
        if end_cycle.is_none() && (matches!(st, SupervisorState::Safe { .. }) || disconnected) {
            end_cycle = Some(
                k + if disconnected {
                    0
                } else {
                    opts.post_stop_cycles
                },
            );
        }
        // A stop that never reaches safe (a drive that does not answer) ends after a bound too.
        if end_cycle.is_none() && matches!(st, SupervisorState::Stopping { .. }) {
            let since = core
                .supervisor()
                .fault()
                .map(|f| f.detected_cycle)
                .or(core.supervisor().stop_cycle())
                .unwrap_or(k);
            if k >= since + opts.post_stop_cycles.max(1000) {
                end_cycle = Some(k);
            }
        }
        if end_cycle.is_some_and(|e| k >= e) {
            break;
        }
        k += 1;
    }

    IN_CYCLES.with(|c| c.set(false));
    let sup = core.supervisor();
    let mut faults = Vec::new();
    if let Some(mut rec) = sup.fault() {
        rec.detected_cycle += off;
        rec.safe_cycle = rec.safe_cycle.map(|c| c + off);
        let consumer_cycles =
            (link.drive_heartbeat_timeout_ms() * 1000).div_ceil(opts.period_us.max(1));
        let injected = match rec.kind {
            FaultKind::NonFinite => opts.nan_hook.map(|h| h.cycle),
            FaultKind::LostMasterHeartbeat if opts.stop_master_heartbeat_at.is_some() => {
                opts.stop_master_heartbeat_at
            }
            _ => None,
        }
        .or_else(|| {
            opts.expected_faults
                .iter()
                .find(|(kind, _)| *kind == rec.kind)
                .map(|(_, c)| *c)
        });
        faults.push(FaultEntry {
            record: rec,
            injected_cycle: injected,
            reaction: if sup.bus_gone() {
                "none_reachable"
            } else {
                "quick_stop"
            },
            bound_cycles: latency_bound_cycles(rec.kind, opts.missed_tolerance, consumer_cycles),
        });
    }
    let je = core.joint_error().max();
    let fe = core.foot_error();
    let mm = |v: Vec3| [v[0] * 1e3, v[1] * 1e3, v[2] * 1e3];
    let report = Report {
        cycles: core.joint_error().count(),
        total_cycles: k + 1,
        missed_cycles: sup.missed_total(),
        max_consecutive_missed: sup.max_missed_run(),
        missed_cycle_tolerance: opts.missed_tolerance,
        foot_error_mm: [mm(fe.max()), mm(fe.mean()), mm(fe.std())],
        foot_error_source: "measured",
        joint_error_rad_max: je,
        sync_to_tpdo_us: sync_hist.percentiles(),
        period_error_us: period_hist.percentiles(),
        compute_us: compute_hist.percentiles(),
        bus_load_pct: bus.report(),
        faults,
        lockstep: opts.lockstep,
        host: opts.host.clone(),
        controller: opts.controller.clone(),
        bus: opts.bus.clone(),
        sync_offset: off,
        schedule_slips: slips,
        telemetry_dropped: 0,
        boot_failure: None,
        outcome: match sup.state() {
            SupervisorState::Safe { fault: Some(_) }
            | SupervisorState::Stopping { fault: Some(_) } => "fault",
            _ if sup.stop_cycle().is_some_and(|c| c < opts.run_cycles) => "stopped",
            _ => "completed",
        },
        // Filled in by the caller, which knows the configuration file.
        provenance: Default::default(),
    };
    LoopResult { report }
}
