//! [`DriveLink`] over `uwml_canopen`'s sans-I/O [`Master`] and a [`CanBus`]: this module only
//! moves frames between the two and keeps time; every protocol decision is the master's.

use std::time::{Duration, Instant};

use uwml_can::{BusError, BusErrorKind, CanBus, Frame};
use uwml_canopen::drive::MasterConfig;
use uwml_canopen::ds402::{objects as obj, State402};
use uwml_canopen::master::{Actions, BootError, BootOptions, BootPhase, Event, Master};
use uwml_core::math::Vec3;

use crate::link::{DriveCheck, DriveLink, Feedback, LinkError};
use crate::rtos::monotonic_ns;
use crate::supervisor::{DriveState, SafetyAction};

/// Frames remembered per cycle for the bus log and the load accounting.
const LOG_CAP: usize = 256;
/// Frames received per poll.
const RX_CAP: usize = 64;

/// EMCY error code 0x0000 is "error reset / no error" (CiA 301).
const EMCY_RESET: u16 = 0x0000;

/// The bus handle: any backend, or on a lock-step `mem://` bus the concrete handle, so the
/// link can move the bus's virtual clock with the cycles.
enum Bus {
    Boxed(Box<dyn CanBus + Send>),
    Mem(uwml_can::mem::MemBus),
}

/// The CANopen link.
pub struct CanopenLink {
    /// The bus.
    bus: Bus,
    master: Master,
    actions: Actions,
    n: usize,
    lockstep: bool,
    /// Offset of the master's clock in lock-step: the cyclic phase's virtual time starts here.
    now_us: u64,
    log: [(u64, Frame, bool); LOG_CAP],
    log_len: usize,
    log_dropped: u64,
    rx: [Frame; RX_CAP],
    emcy: Option<(u8, u16)>,
    hb_lost: Option<u8>,
    last_tpdo_ns: Option<u64>,
    hb_enabled: bool,
    sync_at_start: u64,
    /// Frames of the boot (unbounded: the boot may allocate; the cycle does not).
    boot_log: Vec<(u64, Frame, bool)>,
    /// Polled by the boot (see [`CanopenLink::set_stop`]).
    stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// The master's boot failure as it was reported (its event is cleared with the actions),
    /// with the phase it happened in.
    boot_failure: Option<(BootPhase, BootError)>,
    /// The last boot phase seen before a failure (for the message).
    boot_phase_seen: BootPhase,
    booting: bool,
    last_sync_ns: Option<u64>,
}

fn bus_err(e: BusError) -> LinkError {
    if e.is_fatal() || e.kind() == BusErrorKind::Disconnected {
        LinkError::Disconnected(e.to_string())
    } else {
        LinkError::Other(e.to_string())
    }
}

fn drive_state(s: Option<State402>) -> DriveState {
    match s {
        None => DriveState::Unknown,
        Some(State402::OperationEnabled) => DriveState::OperationEnabled,
        Some(State402::QuickStopActive) => DriveState::QuickStopActive,
        Some(State402::Fault) | Some(State402::FaultReactionActive) => DriveState::Fault,
        Some(_) => DriveState::Disabled,
    }
}

impl CanopenLink {
    /// A link for `cfg` (the drives) over the bus at `uri`. In lock-step the master's clock is
    /// virtual in the cyclic phase (k × period after the boot), and over `mem://` the bus's
    /// virtual clock is moved along with it.
    pub fn open(uri: &str, cfg: MasterConfig, lockstep: bool) -> Result<CanopenLink, LinkError> {
        // On a lock-step mem:// bus the link keeps the concrete handle, to move the bus's
        // virtual clock with the cycles.
        let bus = match uwml_can::BusUri::parse(uri) {
            Ok(uwml_can::BusUri::Mem { name }) if lockstep => {
                Bus::Mem(uwml_can::mem::MemBus::open(&name))
            }
            _ => Bus::Boxed(
                uwml_can::open(uri).map_err(|e| LinkError::Other(format!("{uri}: {e}")))?,
            ),
        };
        let n = cfg.n_drives();
        Ok(CanopenLink {
            bus,
            master: Master::new(cfg),
            actions: Actions::new(),
            n,
            lockstep,
            now_us: 0,
            log: [(0, Frame::default(), false); LOG_CAP],
            log_len: 0,
            log_dropped: 0,
            rx: [Frame::default(); RX_CAP],
            emcy: None,
            hb_lost: None,
            last_tpdo_ns: None,
            hb_enabled: true,
            sync_at_start: 0,
            boot_log: Vec::new(),
            booting: true,
            last_sync_ns: None,
            stop: None,
            boot_failure: None,
            boot_phase_seen: BootPhase::Idle,
        })
    }

    /// The stop flag (SIGINT/SIGTERM) the boot polls: a stop request during the boot ends it
    /// (the drives are put back by [`DriveLink::shutdown`]) instead of enabling them first.
    pub fn set_stop(&mut self, flag: std::sync::Arc<std::sync::atomic::AtomicBool>) {
        self.stop = Some(flag);
    }

    /// The master (read-only), e.g. for tests.
    pub fn master(&self) -> &Master {
        &self.master
    }

    fn bus(&mut self) -> &mut dyn CanBus {
        match &mut self.bus {
            Bus::Boxed(b) => b.as_mut(),
            Bus::Mem(m) => m,
        }
    }

    /// The master's clock in lock-step during cycle k of the cyclic phase: the boot's end plus
    /// k periods — the same instant for its SYNC, its receptions and its RPDOs.
    fn lockstep_time_us(&self) -> u64 {
        let k = self.master.cycle().saturating_sub(self.sync_at_start + 1);
        self.now_us + k * u64::from(self.master.config().sync_period_us)
    }

    fn wall_us(&self) -> u64 {
        monotonic_ns() / 1000
    }

    fn log_frame(&mut self, t_us: u64, f: &Frame, sent: bool) {
        if self.booting {
            self.boot_log.push((t_us, *f, sent));
        } else if self.log_len < LOG_CAP {
            self.log[self.log_len] = (t_us, *f, sent);
            self.log_len += 1;
        } else {
            self.log_dropped += 1;
        }
    }

    /// Send what the master queued, in one batch (one write on socketcand).
    fn flush(&mut self, t_us: u64) -> Result<(), LinkError> {
        let n = self.actions.frames.len();
        if n > 0 {
            let frames: [Frame; 64] = {
                let mut a = [Frame::default(); 64];
                let src = self.actions.frames.as_slice();
                let m = src.len().min(64);
                a[..m].copy_from_slice(&src[..m]);
                a
            };
            // The master produces its own heartbeat; a test can silence it (0x6007 test).
            let mut out = [Frame::default(); 64];
            let mut m = 0;
            for f in &frames[..n.min(64)] {
                if !self.hb_enabled
                    && !f.extended
                    && f.id == 0x700 + u32::from(self.master.config().master_node.get())
                {
                    continue;
                }
                out[m] = *f;
                m += 1;
            }
            for f in &out[..m] {
                self.log_frame(t_us, f, true);
            }
            self.bus().send_batch(&out[..m]).map_err(bus_err)?;
        }
        self.handle_events();
        self.actions.clear();
        Ok(())
    }

    fn handle_events(&mut self) {
        for e in self.actions.events.as_slice() {
            match *e {
                Event::Emcy { node, emcy } if emcy.code != EMCY_RESET => {
                    self.emcy.get_or_insert((node.get(), emcy.code));
                }
                Event::HeartbeatLost { node } => {
                    self.hb_lost.get_or_insert(node.get());
                }
                Event::BootFailed(b) => {
                    self.boot_failure.get_or_insert((self.boot_phase_seen, b));
                }
                _ => {}
            }
        }
    }

    /// Receive what is queued until `deadline` or until `done(master)`; feed the master.
    fn pump(
        &mut self,
        deadline: Instant,
        now_us: &dyn Fn(&Self) -> u64,
        done: &dyn Fn(&Master) -> bool,
    ) -> Result<bool, LinkError> {
        loop {
            let mut n = 0;
            // Block for the first frame, then drain what is queued without waiting.
            match self.bus().recv_deadline(deadline) {
                Ok(Some(f)) => {
                    self.rx[0] = f;
                    n = 1;
                    while n < RX_CAP {
                        match self.bus().try_recv() {
                            Ok(Some(f)) => {
                                self.rx[n] = f;
                                n += 1;
                            }
                            Ok(None) => break,
                            Err(e) if e.kind() == BusErrorKind::Disconnected || e.is_fatal() => {
                                return Err(bus_err(e))
                            }
                            Err(_) => break,
                        }
                    }
                }
                Ok(None) => {}
                Err(e) if e.kind() == BusErrorKind::Disconnected || e.is_fatal() => {
                    return Err(bus_err(e))
                }
                Err(_) => {}
            }
            let t = now_us(self);
            let rx_ns = monotonic_ns();
            for i in 0..n {
                let f = self.rx[i];
                self.log_frame(t, &f, false);
            }
            let rx = self.rx;
            self.master.poll(t, &rx[..n], &mut self.actions);
            self.flush(t)?;
            if n > 0 && self.master.feedback_complete() {
                self.last_tpdo_ns.get_or_insert(rx_ns);
            }
            if done(&self.master) {
                return Ok(true);
            }
            if Instant::now() >= deadline {
                return Ok(false);
            }
        }
    }

    fn one_sdo_read(&mut self, i: usize, index: u16, sub: u8) -> Result<u64, String> {
        let t = self.wall_us();
        self.master
            .sdo_read(i, index, sub, 500_000, t, &mut self.actions)
            .map_err(|e| format!("SDO read 0x{index:04X}:{sub}: {e:?}"))?;
        self.flush(t).map_err(|e| e.to_string())?;
        let deadline = Instant::now() + Duration::from_millis(1000);
        loop {
            let f = match self.bus().recv_deadline(deadline) {
                Ok(Some(f)) => Some(f),
                Ok(None) => {
                    return Err(format!(
                        "SDO read 0x{index:04X}:{sub}: no answer within 1 s"
                    ))
                }
                Err(e) => return Err(e.to_string()),
            };
            let t = self.wall_us();
            let rx: Vec<Frame> = f.into_iter().collect();
            self.master.poll(t, &rx, &mut self.actions);
            let mut result = None;
            for e in self.actions.events.as_slice() {
                match *e {
                    Event::SdoRead {
                        index: ix,
                        sub: s,
                        value,
                        ..
                    } if ix == index && s == sub => result = Some(Ok(value)),
                    Event::SdoFailed(err) => {
                        result = Some(Err(format!("SDO read 0x{index:04X}:{sub}: {err:?}")))
                    }
                    _ => {}
                }
            }
            self.flush(t).map_err(|e| e.to_string())?;
            if let Some(r) = result {
                return r;
            }
        }
    }
}

impl DriveLink for CanopenLink {
    fn check(&mut self) -> Result<Vec<DriveCheck>, LinkError> {
        let cfg = *self.master.config();
        let mut out = Vec::new();
        for (i, d) in cfg.drives().enumerate() {
            let node = d.node.get();
            let mut lines = Vec::new();
            let mut ok = true;
            let mut silent = false;
            let mut read =
                |link: &mut Self, what: &str, index: u16, sub: u8, expect: Option<u64>| {
                    if silent {
                        return;
                    }
                    match link.one_sdo_read(i, index, sub) {
                        Ok(v) => {
                            let verdict = match expect {
                                Some(e) if e != v => {
                                    ok = false;
                                    format!("MISMATCH (expected 0x{e:X})")
                                }
                                Some(_) => "ok".to_string(),
                                None => "read".to_string(),
                            };
                            lines.push(format!("{what} 0x{index:04X}:{sub} = 0x{v:X} {verdict}"));
                        }
                        Err(e) => {
                            ok = false;
                            // A drive that does not answer at all: say so once, not per object.
                            silent = e.contains("no answer");
                            let tail = if silent {
                                " — drive not answering, remaining reads skipped"
                            } else {
                                ""
                            };
                            lines.push(format!("{what} 0x{index:04X}:{sub}: {e}{tail}"));
                        }
                    }
                };
            read(self, "vendor id", 0x1018, 1, None);
            read(self, "product code", 0x1018, 2, None);
            read(self, "revision", 0x1018, 3, None);
            read(
                self,
                "supported drive modes",
                obj::SUPPORTED_DRIVE_MODES,
                0,
                None,
            );
            read(
                self,
                "mode display",
                obj::MODES_OF_OPERATION_DISPLAY,
                0,
                None,
            );
            read(self, "statusword", obj::STATUSWORD, 0, None);
            for (dir, base, specs) in [
                ("RPDO", 0x1600u16, &d.layout.rpdo),
                ("TPDO", 0x1A00u16, &d.layout.tpdo),
            ] {
                for (k, spec) in specs.iter().enumerate() {
                    if !spec.enabled {
                        continue;
                    }
                    let entries = spec.mapping.entries();
                    let idx = base + k as u16;
                    read(
                        self,
                        &format!("{dir}{} count", k + 1),
                        idx,
                        0,
                        Some(entries.len() as u64),
                    );
                    for (s, e) in entries.iter().enumerate() {
                        let word = (u64::from(e.index) << 16)
                            | (u64::from(e.sub) << 8)
                            | u64::from(e.bits);
                        read(
                            self,
                            &format!("{dir}{} entry {}", k + 1, s + 1),
                            idx,
                            s as u8 + 1,
                            Some(word),
                        );
                    }
                }
            }
            // Supported modes must include CST (0x6502 bit 9).
            if let Some(l) = lines
                .iter_mut()
                .find(|l| l.starts_with("supported drive modes"))
            {
                if let Some(v) = l
                    .split("= 0x")
                    .nth(1)
                    .and_then(|s| s.split(' ').next())
                    .and_then(|h| u64::from_str_radix(h, 16).ok())
                {
                    if v & (1 << 9) == 0 {
                        ok = false;
                        l.push_str(" — CST (bit 9) NOT supported");
                    } else {
                        l.push_str(" — CST supported");
                    }
                }
            }
            out.push(DriveCheck { node, lines, ok });
        }
        Ok(out)
    }

    fn boot(&mut self, hold_tau: &dyn Fn(&Vec3) -> Vec3) -> Result<Vec3, LinkError> {
        let timeout =
            Duration::from_micros(self.master.config().boot_timeout_us.max(1_000_000) * 2);
        let t_end = Instant::now() + timeout;
        let t = self.wall_us();
        // Stamp the reset with the bus clock so a boot-up the drives sent before it (e.g. a plant
        // that was already running) is not taken as the answer to our own NMT reset.
        let bus_now = self.bus().now_us();
        self.master
            .start_boot_stamped(BootOptions::default(), t, bus_now, &mut self.actions);
        self.flush(t)?;
        let period = Duration::from_micros(u64::from(self.master.config().sync_period_us));
        let mut tau = [0.0f64; 4];
        let mut next = Instant::now();
        loop {
            let phase = self.master.boot_phase();
            match phase {
                BootPhase::Done => break,
                BootPhase::Failed => {
                    // The event was taken when the actions were flushed (handle_events).
                    let why = match self.boot_failure {
                        Some((ph, b)) => format!("boot failed in phase {ph:?}: {b}"),
                        None => format!(
                            "boot failed after phase {:?} (no cause reported)",
                            self.boot_phase_seen
                        ),
                    };
                    return Err(LinkError::Other(why));
                }
                p => self.boot_phase_seen = p,
            }
            if self
                .stop
                .as_ref()
                .is_some_and(|f| crate::rtos::stop_requested(f))
            {
                return Err(LinkError::Other(format!(
                    "boot stopped by a signal in phase {phase:?}"
                )));
            }
            if Instant::now() >= t_end {
                return Err(LinkError::Other(format!(
                    "boot did not finish within {} s (phase {phase:?})",
                    timeout.as_secs()
                )));
            }
            // Once the drives are started, run cycles so the CiA 402 enable can progress (its
            // controlword travels in RPDO1, its statusword in TPDO2).
            if matches!(phase, BootPhase::Starting | BootPhase::Enabling) {
                let t = self.wall_us();
                self.last_sync_ns = Some(monotonic_ns());
                self.master.on_sync(t, &mut self.actions);
                self.flush(t)?;
                let wait = if self.lockstep {
                    Instant::now() + Duration::from_millis(200)
                } else {
                    next + period / 2
                };
                self.pump(wait, &|l: &Self| l.wall_us(), &|m: &Master| {
                    m.feedback_complete()
                })?;
                // Hold the leg from the first enabled cycle on: gravity at the measured pose.
                let mut q = [0.0; 3];
                for (j, qj) in q.iter_mut().enumerate().take(self.n.min(3)) {
                    *qj = self.master.feedback(j).map_or(0.0, |f| f.position_rad);
                }
                let h = hold_tau(&q);
                tau[..3].copy_from_slice(&h);
                let t = self.wall_us();
                self.master.finish_cycle(&tau[..self.n], &mut self.actions);
                self.flush(t)?;
                if !self.lockstep {
                    next += period;
                    crate::rtos::sleep_until_ns(
                        monotonic_ns()
                            + next.saturating_duration_since(Instant::now()).as_nanos() as u64,
                    );
                }
            } else {
                self.pump(
                    Instant::now() + Duration::from_millis(1),
                    &|l: &Self| l.wall_us(),
                    &|m: &Master| {
                        matches!(
                            m.boot_phase(),
                            BootPhase::Done | BootPhase::Failed | BootPhase::Starting
                        )
                    },
                )?;
                next = Instant::now();
            }
        }
        // The boot's own EMCY/heartbeat noise is not a cyclic-phase fault.
        self.emcy = None;
        self.hb_lost = None;
        self.now_us = self.wall_us();
        self.sync_at_start = self.master.cycle();
        self.booting = false;
        let mut q = [0.0; 3];
        for (j, qj) in q.iter_mut().enumerate().take(self.n.min(3)) {
            *qj = self.master.feedback(j).map_or(f64::NAN, |f| f.position_rad);
        }
        if !q.iter().all(|x| x.is_finite()) {
            return Err(LinkError::Other(
                "boot: no position feedback from every drive".into(),
            ));
        }
        Ok(q)
    }

    fn start_cycle(
        &mut self,
        _k: u64,
        now_us: u64,
        heartbeat_enabled: bool,
    ) -> Result<(), LinkError> {
        // In lock-step the loop passes k × period; the master's clock continues from the boot.
        let t = if self.lockstep {
            self.now_us + now_us
        } else {
            now_us
        };
        if let Bus::Mem(m) = &self.bus {
            m.set_time_us(now_us);
        }
        self.hb_enabled = heartbeat_enabled;
        self.emcy = None;
        self.hb_lost = None;
        self.last_tpdo_ns = None;
        // With the bus clock's reading at the SYNC, a TPDO of an earlier SYNC arriving late is
        // never taken for one of this SYNC (uwml_canopen: late TPDO attribution).
        let bus_now = self.bus().now_us();
        self.master.on_sync_stamped(t, bus_now, &mut self.actions);
        // Timers (heartbeat producer/consumer) advance with the SYNC.
        self.master.poll(t, &[], &mut self.actions);
        self.flush(t)
    }

    fn collect(&mut self, deadline: Instant) -> Result<bool, LinkError> {
        if self.master.feedback_complete() {
            return Ok(true);
        }
        let lockstep = self.lockstep;
        let t_lock = self.lockstep_time_us();
        self.pump(
            deadline,
            &move |l: &Self| {
                if lockstep {
                    t_lock
                } else {
                    l.wall_us()
                }
            },
            &|m: &Master| m.feedback_complete(),
        )
    }

    fn feedback(&self) -> Feedback {
        let mut q = [f64::NAN; 3];
        let mut dq = [f64::NAN; 3];
        let mut drives = [DriveState::Unknown; 3];
        for j in 0..self.n.min(3) {
            if let Some(f) = self.master.feedback(j) {
                // The unit-conversion path (the master's scaling of each sensor's counts); the
                // NaN test hook acts on its result in the loop.
                q[j] = f.position_rad;
                dq[j] = f.velocity_rad_s;
            }
            drives[j] = drive_state(self.master.ds402(j).and_then(|c| c.state()));
        }
        let cycle = self.master.cycle();
        let none_received = (0..self.n).all(|j| {
            self.master
                .feedback(j)
                .is_none_or(|f| f.sync_cycle != cycle)
        });
        Feedback {
            complete: self.master.feedback_complete(),
            none_received,
            q,
            dq,
            drives,
            emcy: self.emcy,
            heartbeat_lost: self.hb_lost,
            last_tpdo_ns: self.last_tpdo_ns,
        }
    }

    fn send(&mut self, command: SafetyAction, tau: &Vec3) -> Result<(), LinkError> {
        if command == SafetyAction::QuickStop {
            self.master.quick_stop_all();
        }
        let mut t4 = [0.0; 4];
        t4[..3].copy_from_slice(tau);
        let t = if self.lockstep {
            self.lockstep_time_us()
        } else {
            self.wall_us()
        };
        self.master.finish_cycle(&t4[..self.n], &mut self.actions);
        self.flush(t)
    }

    fn drain_frames(&mut self, f: &mut dyn FnMut(u64, &Frame, bool)) {
        if !self.boot_log.is_empty() {
            for (t, fr, sent) in &self.boot_log {
                f(*t, fr, *sent);
            }
            self.boot_log = Vec::new();
        }
        for (t, fr, sent) in &self.log[..self.log_len] {
            f(*t, fr, *sent);
        }
        self.log_len = 0;
    }

    fn rpdo_wire_us(&self) -> u32 {
        let mut us = 0;
        for d in self.master.config().drives() {
            for spec in d.layout.rpdo.iter().filter(|s| s.enabled) {
                us += crate::stats::frame_time_us(spec.mapping.len_bytes(), false);
            }
        }
        us
    }

    fn shutdown(&mut self) -> Result<(), LinkError> {
        // Quick stop (brakes engage), then NMT pre-operational: PDOs stop, the drives stay braked.
        self.master.quick_stop_all();
        let t = self.wall_us();
        let t4 = [0.0; 4];
        self.master.finish_cycle(&t4[..self.n], &mut self.actions);
        self.master.nmt(
            uwml_canopen::nmt::NmtCommand::EnterPreOperational,
            None,
            &mut self.actions,
        );
        self.flush(t)
    }

    fn last_sync_ns(&self) -> Option<u64> {
        self.last_sync_ns
    }

    fn sync_offset(&self) -> u64 {
        self.sync_at_start
    }

    fn drive_heartbeat_timeout_ms(&self) -> u32 {
        self.master
            .config()
            .drives()
            .map(|d| u32::from(d.heartbeat_consumer_ms))
            .max()
            .unwrap_or(0)
    }
}
