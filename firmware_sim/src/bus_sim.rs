//! The simulated drives on a bus (`uwml plant`): one simulated drive per joint on a bus, the leg physics behind them, the
//! injected faults, and the true trajectory (`--truth`).
//!
//! [`DriveBusSim`] is sans-I/O (time and frames in, frames out); [`run`] connects it to a
//! [`CanBus`]. Lock-step: the physics advances exactly one period per SYNC and the drives' clock
//! is the SYNC count × period, so nothing depends on host load. Real time: the drives keep their
//! own clock (the host's monotonic clock); the physics advances one period per SYNC while SYNC
//! is alive and on the drives' own clock when it is not (lost master, cut cable), so a leg whose
//! master has gone keeps falling or is held by its brakes, as a real one would.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use uwml_can::{CanBus, Frame};

use crate::drive::{Drive, DriveParams};
use crate::error::DriveSimError;
use crate::faults::{Fault, FaultKind};
use crate::physics::Physics;

/// Writes one CSV row per plant cycle: the true joint and foot trajectory.
pub struct Truth {
    out: BufWriter<File>,
    rows: u64,
}

impl Truth {
    /// Create `path` and write the header.
    pub fn create(path: &Path) -> Result<Truth, DriveSimError> {
        let f = File::create(path).map_err(|source| DriveSimError::TruthCreate {
            path: path.to_path_buf(),
            source,
        })?;
        let mut out = BufWriter::new(f);
        writeln!(
            out,
            "cycle,t_s,q1_rad,q2_rad,q3_rad,dq1_rad_s,dq2_rad_s,dq3_rad_s,foot_x_m,foot_y_m,foot_z_m,\
             tau1_nm,tau2_nm,tau3_nm,brake1,brake2,brake3,sw1,sw2,sw3,clock"
        )
        .map_err(DriveSimError::Truth)?;
        Ok(Truth { out, rows: 0 })
    }

    fn row(&mut self, r: &TruthRow) -> std::io::Result<()> {
        let x = &r.x;
        writeln!(
            self.out,
            "{},{:.6},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{},0x{:04X},0x{:04X},0x{:04X},{}",
            r.k,
            r.t,
            x.q[0],
            x.q[1],
            x.q[2],
            x.dq[0],
            x.dq[1],
            x.dq[2],
            r.foot[0],
            r.foot[1],
            r.foot[2],
            r.tau[0],
            r.tau[1],
            r.tau[2],
            u8::from(r.locked[0]),
            u8::from(r.locked[1]),
            u8::from(r.locked[2]),
            r.sw[0],
            r.sw[1],
            r.sw[2],
            if r.by_sync { "sync" } else { "own" }
        )?;
        self.rows += 1;
        if self.rows.is_multiple_of(1000) {
            self.out.flush()?;
        }
        Ok(())
    }

    /// Flush to disk.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// The state of one plant cycle, before the step: `x(t_k)` and what acts over `[t_k, t_k+1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthRow {
    /// Cycle k.
    pub k: u64,
    /// `t_k = k h` [s].
    pub t: f64,
    /// True state at `t_k`.
    pub x: uwml_sim::plant::PlantState,
    /// True foot position [m].
    pub foot: [f64; 3],
    /// Motor torque at the joint over `[t_k, t_k+1]` [N·m].
    pub tau: [f64; 3],
    /// Brakes locked over `[t_k, t_k+1]`.
    pub locked: [bool; 3],
    /// Statuswords.
    pub sw: [u16; 3],
    /// Stepped by a SYNC (else by the drives' own clock).
    pub by_sync: bool,
}

/// Settings of a plant.
#[derive(Clone, Debug)]
pub struct DriveBusOptions {
    /// Node ids, one per joint in joint order (1–3 of them; joints without a drive stay braked).
    pub nodes: Vec<u8>,
    /// Scenario (resolved by [`Physics::from_scenario`]).
    pub scenario: uwml_sim::scenario::Scenario,
    /// Seed of the bench's sensor noise.
    pub seed: u64,
    /// Scheduled faults.
    pub faults: Vec<Fault>,
    /// Brake engage delay written into 0x2F90 [ms] (`None`: the EDS default, 20 ms).
    pub brake_engage_ms: Option<u16>,
}

/// Drives and physics on one bus.
pub struct DriveBusSim {
    /// The leg.
    pub physics: Physics,
    /// One drive per node, in joint order.
    pub drives: Vec<Drive>,
    faults: Vec<(Fault, bool, bool)>,
    /// Period [µs].
    pub period_us: u64,
    /// Set by a `disconnect` fault: the bus must be dropped.
    pub disconnected: bool,
    last_sync_us: Option<u64>,
    own_next_us: u64,
    /// Time of the last SYNC in lock-step (the drives' clock between SYNCs) [µs].
    pub lockstep_now_us: u64,
    /// Rows of the truth (also kept when no file is written: the last one).
    pub last_row: Option<TruthRow>,
    truth: Option<Truth>,
    /// Every row, when `keep_rows` (in-process tests).
    pub rows: Vec<TruthRow>,
    /// Keep every row in `rows`.
    pub keep_rows: bool,
    /// SYNCs received.
    pub syncs: u64,
}

/// The shortest physics (= SYNC) period the simulator runs [s]: 100 µs.
pub const MIN_PERIOD_S: f64 = 1e-4;
/// The longest physics (= SYNC) period the simulator runs [s]: 100 ms.
pub const MAX_PERIOD_S: f64 = 0.1;
/// The longest plant time of one run (`--duration`, a scenario's `duration_s`) [s]: 10 days.
pub const MAX_DURATION_S: f64 = 864_000.0;
/// The longest hold after a `disconnect` fault [s].
pub const MAX_HOLD_S: f64 = 3600.0;

impl DriveBusSim {
    /// Build drives and physics; drives stay off until [`DriveBusSim::power_on`].
    pub fn new(opts: &DriveBusOptions) -> Result<DriveBusSim, DriveSimError> {
        if opts.nodes.is_empty() || opts.nodes.len() > 3 {
            return Err(DriveSimError::NodeCount(opts.nodes.len()));
        }
        for (i, n) in opts.nodes.iter().enumerate() {
            if opts.nodes[..i].contains(n) {
                return Err(DriveSimError::DuplicateNode(*n));
            }
        }
        let physics =
            Physics::from_scenario(&opts.scenario, opts.seed).map_err(DriveSimError::Scenario)?;
        let params = DriveParams::from_bench(&physics.bench);
        let mut drives = Vec::new();
        for &n in &opts.nodes {
            drives.push(Drive::new(n, params)?);
        }
        if let Some(ms) = opts.brake_engage_ms {
            for d in &mut drives {
                d.commission(0x2F90, 0, i64::from(ms));
            }
        }
        // The physics period is the drives' SYNC period: outside what a CANopen SYNC can be
        // (docs/canopen.md: 250 µs – 100 ms) the loops make no sense, and a period that rounds
        // to 0 µs never advances the drives' clock (h_s = 1e-300 spun forever).
        let h = physics.h;
        if !(MIN_PERIOD_S..=MAX_PERIOD_S).contains(&h) {
            return Err(DriveSimError::Period {
                scenario: physics.scenario.name,
                h_s: h,
            });
        }
        let period_us = (h * 1e6).round() as u64;
        Ok(DriveBusSim {
            physics,
            drives,
            faults: opts.faults.iter().map(|f| (*f, false, false)).collect(),
            period_us,
            disconnected: false,
            last_sync_us: None,
            own_next_us: 0,
            lockstep_now_us: 0,
            last_row: None,
            truth: None,
            rows: Vec::new(),
            keep_rows: false,
            syncs: 0,
        })
    }

    /// Set every drive's SYNC-loss timeout [SYNC periods, 1–10000] (see
    /// [`Drive::set_sync_timeout_periods`]); the physics' own clock takes over after the same
    /// gap.
    pub fn set_sync_timeout_periods(&mut self, periods: u32) -> Result<(), DriveSimError> {
        for d in &mut self.drives {
            d.set_sync_timeout_periods(periods)?;
        }
        Ok(())
    }

    /// Write the truth to `truth`.
    pub fn set_truth(&mut self, truth: Truth) {
        self.truth = Some(truth);
    }

    /// Flush the truth file.
    pub fn flush(&mut self) -> Result<(), DriveSimError> {
        if let Some(t) = &mut self.truth {
            t.flush().map_err(DriveSimError::Truth)?;
        }
        Ok(())
    }

    /// Power every drive on (boot-up messages).
    pub fn power_on(&mut self, now_us: u64, out: &mut Vec<Frame>) {
        for d in &mut self.drives {
            d.power_on(now_us);
            d.drain_frames(out);
        }
        self.own_next_us = now_us + self.period_us;
    }

    fn is_sync(&self, f: &Frame) -> bool {
        let cob = self
            .drives
            .first()
            .map_or(0x80, |d| d.od().int(0x1005, 0) as u32 & 0x7FF);
        !f.extended && !f.rtr && f.id == cob
    }

    /// Handle a frame received at `now_us` (in lock-step: ignored for SYNC, which sets the
    /// clock to `k × period`); the drives' answers go to `out`.
    pub fn on_frame(&mut self, now_us: u64, f: &Frame, lockstep: bool, out: &mut Vec<Frame>) {
        if self.disconnected {
            return;
        }
        if self.is_sync(f) {
            let now = if lockstep {
                self.physics.k * self.period_us
            } else {
                now_us
            };
            self.apply_faults(now);
            if self.disconnected {
                return; // cut at this cycle: this SYNC never reaches the drives
            }
            self.lockstep_now_us = now;
            self.syncs += 1;
            self.last_sync_us = Some(now);
            let (qm, dqm) = self.physics.measure();
            for (j, d) in self.drives.iter_mut().enumerate() {
                d.set_feedback(qm[j], dqm[j]);
                d.on_frame(now, f);
            }
            self.step(true);
            for d in &mut self.drives {
                d.poll(now);
                d.drain_frames(out);
            }
            self.own_next_us = now + self.period_us;
        } else {
            let now = if lockstep {
                self.lockstep_now_us
            } else {
                now_us
            };
            for d in &mut self.drives {
                d.on_frame(now, f);
                d.drain_frames(out);
            }
        }
    }

    /// Advance the drives' own clock to `now_us` (real time, or the hold after a disconnect in
    /// lock-step): heartbeats and timeouts; while SYNC is not alive (none for 3 periods) the
    /// physics advances one period per period of this clock.
    pub fn poll(&mut self, now_us: u64, out: &mut Vec<Frame>) {
        let sync_period = self
            .drives
            .first()
            .map_or(0, |d| d.od().int(0x1006, 0) as u64)
            .max(self.period_us);
        let timeout = self
            .drives
            .first()
            .map_or(u64::from(crate::drive::DEFAULT_SYNC_TIMEOUT_PERIODS), |d| {
                u64::from(d.sync_timeout_periods())
            });
        let alive = self
            .last_sync_us
            .is_some_and(|t| now_us.saturating_sub(t) <= timeout * sync_period);
        if !alive {
            while self.own_next_us <= now_us {
                let t = self.own_next_us;
                self.apply_faults(t);
                let (q, dq) = (self.physics.x.q, self.physics.x.dq);
                for (j, d) in self.drives.iter_mut().enumerate() {
                    d.set_feedback(q[j], dq[j]);
                    d.poll(t);
                }
                self.step(false);
                self.own_next_us += self.period_us;
            }
        }
        for d in &mut self.drives {
            d.poll(now_us);
            if !self.disconnected {
                d.drain_frames(out);
            }
        }
        if self.disconnected {
            let mut sink = Vec::new();
            for d in &mut self.drives {
                d.drain_frames(&mut sink);
            }
        }
    }

    fn step(&mut self, by_sync: bool) {
        let mut tau = [0.0; 3];
        let mut locked = [true; 3];
        let mut sw = [0u16; 3];
        for (j, d) in self.drives.iter().enumerate() {
            tau[j] = d.joint_torque_nm();
            locked[j] = d.brake_locked();
            sw[j] = d.statusword();
        }
        let row = TruthRow {
            k: self.physics.k,
            t: self.physics.t(),
            x: self.physics.x,
            foot: self.physics.foot(),
            tau,
            locked,
            sw,
            by_sync,
        };
        if let Some(t) = &mut self.truth {
            if let Err(e) = t.row(&row) {
                tracing::error!("--truth: write failed: {e}; no further rows");
                self.truth = None;
            }
        }
        if self.keep_rows {
            self.rows.push(row);
        }
        self.last_row = Some(row);
        self.physics.step(&tau, locked);
    }

    fn apply_faults(&mut self, now_us: u64) {
        let k = self.physics.k;
        for i in 0..self.faults.len() {
            let (f, started, ended) = self.faults[i];
            if !started && k >= f.cycle {
                self.faults[i].1 = true;
                tracing::info!(
                    "cycle {k}: injecting {} on node {:?}",
                    f.kind_name(),
                    f.node
                );
                self.set_fault(&f, now_us, true);
            }
            if started && !ended {
                if let Some(d) = f.duration {
                    if k >= f.cycle + d {
                        self.faults[i].2 = true;
                        self.set_fault(&f, now_us, false);
                    }
                }
            }
        }
    }

    fn set_fault(&mut self, f: &Fault, now_us: u64, on: bool) {
        if f.kind == FaultKind::Disconnect {
            if on {
                self.disconnected = true;
            }
            return;
        }
        for d in self
            .drives
            .iter_mut()
            .filter(|d| f.node.is_none_or(|n| n == d.node_id()))
        {
            match f.kind {
                FaultKind::DriveFault { code, elmo_code } => {
                    if on {
                        d.inject_fault(now_us, code, elmo_code)
                    }
                }
                FaultKind::DropTpdo => d.set_drop_tpdo(on),
                FaultKind::DelayTpdo { delay_us } => {
                    d.set_delay_tpdo_us(if on { delay_us } else { 0 })
                }
                FaultKind::StopHeartbeat => d.set_heartbeat_stopped(on),
                FaultKind::BusOff => d.set_bus_off(now_us, on),
                FaultKind::Disconnect => {}
            }
        }
    }
}

/// How [`run`] ends.
#[derive(Clone, Debug, PartialEq)]
pub enum RunEnd {
    /// The stop flag was raised (SIGINT/SIGTERM).
    Stopped,
    /// The bus went away (the master closed an in-process bus, the hub closed).
    BusGone(String),
    /// The plant time limit was reached.
    Duration,
    /// A `disconnect` fault, followed by the hold on the drives' own clock.
    Disconnected,
}

/// Run `sim` on `bus` until `stop`, the bus goes away, `duration_s` of plant time, or (after a
/// `disconnect` fault) `hold_s` more of the drives' own clock in lock-step.
pub fn run(
    bus: Box<dyn CanBus + Send>,
    sim: &mut DriveBusSim,
    lockstep: bool,
    duration_s: Option<f64>,
    hold_s: f64,
    stop: &AtomicBool,
) -> Result<RunEnd, DriveSimError> {
    if let Some(d) = duration_s {
        if !(d > 0.0 && d <= MAX_DURATION_S) {
            return Err(DriveSimError::Duration(d));
        }
    }
    if !(0.0..=MAX_HOLD_S).contains(&hold_s) {
        return Err(DriveSimError::Hold(hold_s));
    }
    let mut bus = Some(bus);
    let t0 = Instant::now();
    let clock = |t0: &Instant| t0.elapsed().as_micros() as u64;
    let mut out = Vec::new();
    sim.power_on(if lockstep { 0 } else { clock(&t0) }, &mut out);
    if let Some(b) = bus.as_mut() {
        b.send_batch(&out).map_err(DriveSimError::Bus)?;
    }
    out.clear();
    let max_k = duration_s.map(|d| (d / sim.physics.h).round() as u64);
    let end = loop {
        if stop.load(Ordering::Relaxed) {
            break RunEnd::Stopped;
        }
        if max_k.is_some_and(|m| sim.physics.k >= m) {
            break RunEnd::Duration;
        }
        if sim.disconnected {
            if bus.take().is_some() {
                tracing::info!("cycle {}: disconnected from the bus", sim.physics.k);
            }
            if lockstep {
                // The drives go on on their own (virtual) clock for the hold time.
                let n = (hold_s / sim.physics.h).round() as u64;
                for i in 0..n {
                    // A long hold stays responsive to SIGINT/SIGTERM.
                    if i % 1024 == 0 && stop.load(Ordering::Relaxed) {
                        break;
                    }
                    let t = sim.lockstep_now_us + sim.period_us;
                    sim.lockstep_now_us = t;
                    sim.poll(t, &mut out);
                    out.clear();
                }
                break RunEnd::Disconnected;
            }
            std::thread::sleep(Duration::from_micros(sim.period_us.max(100)));
            sim.poll(clock(&t0), &mut out);
            out.clear();
            continue;
        }
        let Some(b) = bus.as_mut() else {
            break RunEnd::Disconnected;
        };
        let wait = if lockstep {
            Duration::from_millis(100)
        } else {
            Duration::from_micros(sim.period_us.max(100))
        };
        match b.recv_timeout(wait) {
            Ok(Some(f)) => {
                sim.on_frame(clock(&t0), &f, lockstep, &mut out);
                // Frames already queued (the rest of a master's batch) before answering.
                while let Ok(Some(f)) = b.try_recv() {
                    if sim.disconnected {
                        break;
                    }
                    sim.on_frame(clock(&t0), &f, lockstep, &mut out);
                }
            }
            Ok(None) => {}
            Err(e) if e.is_fatal() => break RunEnd::BusGone(e.to_string()),
            Err(e) => tracing::warn!("bus: {e}"),
        }
        if !lockstep {
            sim.poll(clock(&t0), &mut out);
        }
        if !out.is_empty() && !sim.disconnected {
            if let Err(e) = b.send_batch(&out) {
                if e.is_fatal() {
                    break RunEnd::BusGone(e.to_string());
                }
                tracing::warn!("bus: {e}");
            }
        }
        out.clear();
    };
    sim.flush()?;
    Ok(end)
}
