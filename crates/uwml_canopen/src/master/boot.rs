//! The boot sequence of the master: NMT reset, per-drive SDO configuration and PDO remap with
//! read-back, NMT start, CiA 402 enable (the phases of [`BootPhase`]), and the SDO script each
//! drive runs through.

use super::*;

/// Boot phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum BootPhase {
    /// Not started.
    #[default]
    Idle,
    /// NMT reset sent; waiting for every drive's boot-up.
    Resetting,
    /// SDO configuration, PDO remap, mapping read-back, mode CST and its read-back.
    Configuring,
    /// NMT start sent; waiting for every drive's heartbeat to report operational.
    Starting,
    /// CiA 402: fault reset (if asked) and enable to operation enabled — needs the cyclic calls
    /// ([`Master::on_sync`] and [`Master::finish_cycle`]) since the controlword is in RPDO1.
    Enabling,
    /// Finished.
    Done,
    /// Stopped on an error ([`Event::BootFailed`]).
    Failed,
}

/// Why the boot stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BootError {
    /// No boot-up message from `node` within the boot timeout.
    NoBootUp {
        /// The drive.
        node: NodeId,
    },
    /// An SDO transfer failed.
    Sdo(SdoError),
    /// A read-back differs from what was written (mapping, mode display 0x6061).
    ReadBack {
        /// The drive.
        node: NodeId,
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Expected value.
        expected: u32,
        /// Value read.
        got: u32,
    },
    /// 0x6502 lacks the bit of CST (bit 9).
    ModeNotSupported {
        /// The drive.
        node: NodeId,
        /// 0x6502 as read.
        supported: u32,
    },
    /// No operational heartbeat within the boot timeout after NMT start.
    NotOperational {
        /// The drive.
        node: NodeId,
        /// Last reported state.
        state: Option<NmtState>,
    },
    /// The drive is in Fault and the boot was not asked to reset faults.
    DriveFault {
        /// The drive.
        node: NodeId,
        /// Its statusword.
        statusword: u16,
    },
    /// Operation enabled not reached within the boot timeout (or the request was interrupted).
    EnableFailed {
        /// The drive.
        node: NodeId,
        /// Where it is.
        state: Option<State402>,
    },
    /// A drive sent a boot-up message after its configuration started (it reset).
    UnexpectedReset {
        /// The drive.
        node: NodeId,
    },
    /// The SDO client refused a request (script too long for its buffer): a configuration bug.
    Script {
        /// The drive.
        node: NodeId,
    },
}

impl core::fmt::Display for BootError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            BootError::NoBootUp { node } => write!(f, "node {}: no boot-up message", node.get()),
            BootError::Sdo(e) => write!(f, "{e}"),
            BootError::ReadBack {
                node,
                index,
                sub,
                expected,
                got,
            } => write!(
                f,
                "node {}: 0x{index:04X}:{sub:02X} read back 0x{got:X}, expected 0x{expected:X}",
                node.get()
            ),
            BootError::ModeNotSupported { node, supported } => write!(
                f,
                "node {}: 0x6502 = 0x{supported:08X} lacks bit 9 (CST)",
                node.get()
            ),
            BootError::NotOperational { node, state } => {
                write!(
                    f,
                    "node {}: not operational after NMT start (state {state:?})",
                    node.get()
                )
            }
            BootError::DriveFault { node, statusword } => {
                write!(
                    f,
                    "node {}: drive in Fault (statusword 0x{statusword:04X})",
                    node.get()
                )
            }
            BootError::EnableFailed { node, state } => {
                write!(
                    f,
                    "node {}: operation enabled not reached (state {state:?})",
                    node.get()
                )
            }
            BootError::UnexpectedReset { node } => {
                write!(
                    f,
                    "node {}: boot-up message during configuration",
                    node.get()
                )
            }
            BootError::Script { node } => write!(f, "node {}: boot script refused", node.get()),
        }
    }
}

impl core::error::Error for BootError {}

/// One step of a boot script.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SdoOp {
    /// Nothing (padding).
    #[default]
    Nop,
    /// Expedited write of the low `size` bytes of `value`.
    Write {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Value.
        value: u32,
        /// Bytes, 1/2/4.
        size: u8,
    },
    /// Read and check.
    Read {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// What to check.
        check: Check,
    },
}

/// A check on a value read during boot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Check {
    /// Only that the read succeeds.
    #[default]
    None,
    /// Equals (compared on the bytes read, zero-extended).
    Equals(u32),
    /// Has all these bits (0x6502).
    BitsSet(u32),
    /// A statusword: feed it to the 402 controller.
    Statusword,
}

#[derive(Clone, Copy, Debug)]
pub(super) struct Script {
    ops: [SdoOp; MAX_SCRIPT],
    len: usize,
    pos: usize,
}

impl Default for Script {
    fn default() -> Self {
        Script {
            ops: [SdoOp::Nop; MAX_SCRIPT],
            len: 0,
            pos: 0,
        }
    }
}

impl Script {
    fn push(&mut self, op: SdoOp) -> bool {
        if self.len < MAX_SCRIPT {
            self.ops[self.len] = op;
            self.len += 1;
            true
        } else {
            false
        }
    }
    fn write(&mut self, index: u16, sub: u8, value: u32, size: u8) -> bool {
        self.push(SdoOp::Write {
            index,
            sub,
            value,
            size,
        })
    }
    fn read(&mut self, index: u16, sub: u8, check: Check) -> bool {
        self.push(SdoOp::Read { index, sub, check })
    }
    fn current(&self) -> Option<SdoOp> {
        (self.pos < self.len).then(|| self.ops[self.pos])
    }
}

/// Options of the boot sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BootOptions {
    /// Send the configured NMT reset first and wait for every boot-up (otherwise the drives are
    /// assumed to be pre-operational already).
    pub reset: bool,
    /// Finish with the CiA 402 enable to operation enabled (needs the cyclic calls).
    pub enable: bool,
    /// Clear a drive fault found at enable time with one reset edge (an explicit choice of the
    /// caller: without it a faulted drive fails the boot).
    pub fault_reset: bool,
}

impl Default for BootOptions {
    fn default() -> Self {
        BootOptions {
            reset: true,
            enable: true,
            fault_reset: false,
        }
    }
}

impl Master {
    /// Start the boot sequence: NMT reset → SDO configuration → PDO remap and read-back →
    /// mode CST and read-back → NMT start → (optionally) CiA 402 enable.
    ///
    /// Every boot-up polled after this call is taken as the answer to the reset, including one
    /// the drive sent *before* the reset that was still queued in the caller's receive path (a
    /// drive powered on just before the boot): its real answer then arrives during
    /// configuration and fails the boot with [`BootError::UnexpectedReset`]. Callers that can
    /// read the bus clock use [`Master::start_boot_stamped`], which ignores such boot-ups.
    pub fn start_boot(&mut self, opts: BootOptions, now_us: u64, out: &mut Actions) {
        self.start_boot_inner(opts, now_us, None, out);
    }

    /// [`Master::start_boot`] with the bus clock's reading when the NMT reset is handed to the
    /// bus (`bus_now_us` [µs], the clock of received frames' `timestamp_us`, e.g.
    /// `uwml_can::CanBus::now_us()` read just before sending `out.frames`). A boot-up whose
    /// `timestamp_us` is not later (an answer needs at least the reset's own frame time)
    /// predates this boot's reset: it is not counted as the reset's
    /// answer, nor as an unexpected reset later; it still reports [`Event::BootUp`] and, if
    /// nothing newer is known, the node's NMT state ([`Master::ignored_boot_ups`] counts them).
    /// Frames with `timestamp_us` = 0 (no time stamp) are accepted as before.
    pub fn start_boot_stamped(
        &mut self,
        opts: BootOptions,
        now_us: u64,
        bus_now_us: u64,
        out: &mut Actions,
    ) {
        self.start_boot_inner(opts, now_us, Some(bus_now_us), out);
    }

    fn start_boot_inner(
        &mut self,
        opts: BootOptions,
        now_us: u64,
        bus_now_us: Option<u64>,
        out: &mut Actions,
    ) {
        self.opts = opts;
        // A boot restarted mid-way must not take a late response for the new script.
        for d in self.drives.iter_mut().flatten() {
            if d.owner == SdoOwner::Boot {
                if let Some(f) = d.sdo.abort(AbortCode::General).send {
                    send(out, f);
                }
                d.owner = SdoOwner::None;
            }
        }
        if opts.reset {
            let reset = self.cfg.reset;
            for i in 0..MAX_DRIVES {
                if self.drive(i).is_some() {
                    self.nmt(reset, Some(i), out);
                }
                if let Some(d) = self.drives[i].as_mut() {
                    d.reset_bus_us = bus_now_us;
                }
            }
            self.enter(BootPhase::Resetting, now_us, out);
        } else {
            self.enter_configuring(now_us, out);
        }
    }

    fn enter(&mut self, phase: BootPhase, now_us: u64, out: &mut Actions) {
        self.phase = phase;
        self.phase_deadline_us = now_us.saturating_add(self.cfg.boot_timeout_us);
        emit(out, Event::BootPhase(phase));
    }

    pub(super) fn fail(&mut self, e: BootError, out: &mut Actions) {
        self.phase = BootPhase::Failed;
        for d in self.drives.iter_mut().flatten() {
            if d.owner == SdoOwner::Boot {
                let step = d.sdo.abort(AbortCode::General);
                if let Some(f) = step.send {
                    send(out, f);
                }
                d.owner = SdoOwner::None;
            }
        }
        emit(out, Event::BootFailed(e));
    }

    fn enter_configuring(&mut self, now_us: u64, out: &mut Actions) {
        let master = self.cfg.master_node.get();
        let period = self.cfg.sync_period_us;
        for d in self.drives.iter_mut().flatten() {
            d.script = build_script(&d.cfg, master, period);
        }
        self.enter(BootPhase::Configuring, now_us, out);
    }

    pub(super) fn boot_poll(&mut self, now_us: u64, out: &mut Actions) {
        match self.phase {
            BootPhase::Resetting => {
                if self.drives.iter().flatten().all(|d| d.boot_seen) {
                    self.enter_configuring(now_us, out);
                } else if now_us >= self.phase_deadline_us {
                    let node = self
                        .drives
                        .iter()
                        .flatten()
                        .find(|d| !d.boot_seen)
                        .map(|d| d.cfg.node);
                    if let Some(node) = node {
                        self.fail(BootError::NoBootUp { node }, out);
                    }
                }
            }
            BootPhase::Configuring => {
                let mut refused = None;
                for d in self.drives.iter_mut().flatten() {
                    if d.sdo.busy() {
                        continue;
                    }
                    let Some(op) = d.script.current() else {
                        continue;
                    };
                    let t = self.cfg.sdo_timeout_us;
                    let r = match op {
                        SdoOp::Nop => {
                            d.script.pos += 1;
                            continue;
                        }
                        SdoOp::Write {
                            index,
                            sub,
                            value,
                            size,
                        } => {
                            let b = value.to_le_bytes();
                            d.sdo.download(
                                index,
                                sub,
                                &b[..usize::from(size.clamp(1, 4))],
                                now_us,
                                t,
                            )
                        }
                        SdoOp::Read { index, sub, .. } => d.sdo.upload(index, sub, now_us, t),
                    };
                    match r {
                        Ok(f) => {
                            d.owner = SdoOwner::Boot;
                            send(out, f);
                        }
                        Err(_) => refused = Some(d.cfg.node),
                    }
                }
                if let Some(node) = refused {
                    self.fail(BootError::Script { node }, out);
                    return;
                }
                let done = self
                    .drives
                    .iter()
                    .flatten()
                    .all(|d| d.script.current().is_none() && !d.sdo.busy());
                if done {
                    for i in 0..MAX_DRIVES {
                        if self.drive(i).is_some() {
                            self.nmt(NmtCommand::Start, Some(i), out);
                        }
                    }
                    self.enter(BootPhase::Starting, now_us, out);
                }
            }
            BootPhase::Starting => {
                let ok = |d: &Drive| {
                    d.nmt == Some(NmtState::Operational) || d.cfg.heartbeat_producer_ms == 0
                };
                if self.drives.iter().flatten().all(ok) {
                    if self.opts.enable {
                        self.enter(BootPhase::Enabling, now_us, out);
                        self.enabling_start(now_us, out);
                    } else {
                        self.phase = BootPhase::Done;
                        emit(out, Event::BootPhase(BootPhase::Done));
                        emit(out, Event::BootDone);
                    }
                } else if now_us >= self.phase_deadline_us {
                    if let Some(d) = self.drives.iter().flatten().find(|d| !ok(d)) {
                        let e = BootError::NotOperational {
                            node: d.cfg.node,
                            state: d.nmt,
                        };
                        self.fail(e, out);
                    }
                }
            }
            BootPhase::Enabling => {
                let deadline = self.phase_deadline_us;
                let mut all = true;
                let mut failed = None;
                for d in self.drives.iter_mut().flatten() {
                    let st = d.ctl.state();
                    if st == Some(State402::OperationEnabled) {
                        continue;
                    }
                    all = false;
                    if st == Some(State402::Fault) {
                        if !d.ctl.resetting() && d.ctl.request().is_none() {
                            if self.opts.fault_reset {
                                d.ctl
                                    .request_fault_reset(now_us, deadline.saturating_sub(now_us));
                            } else {
                                failed = Some(BootError::DriveFault {
                                    node: d.cfg.node,
                                    statusword: d.ctl.statusword().unwrap_or(0),
                                });
                            }
                        }
                    } else if d.ctl.request().is_none() && !d.ctl.resetting() {
                        d.ctl.request_state(
                            Target402::OperationEnabled,
                            now_us,
                            deadline.saturating_sub(now_us),
                        );
                    }
                    if now_us >= deadline {
                        failed = Some(BootError::EnableFailed {
                            node: d.cfg.node,
                            state: st,
                        });
                    }
                }
                if let Some(e) = failed {
                    self.fail(e, out);
                } else if all {
                    self.phase = BootPhase::Done;
                    emit(out, Event::BootPhase(BootPhase::Done));
                    emit(out, Event::BootDone);
                }
            }
            BootPhase::Idle | BootPhase::Done | BootPhase::Failed => {}
        }
    }

    fn enabling_start(&mut self, now_us: u64, out: &mut Actions) {
        // Requests are made by boot_poll on its next call; evaluate once now so a drive that is
        // already enabled finishes immediately.
        self.boot_poll(now_us, out);
    }

    // ---------------------------------------------------------------- the main entry point
}

/// Apply an SDO step: send its frame, route its outcome to the boot script or the user.
pub(super) fn sdo_step(d: &mut Drive, step: Step, out: &mut Actions) -> Option<BootError> {
    if let Some(f) = step.send {
        send(out, f);
    }
    let outcome = step.done?;
    let owner = core::mem::replace(&mut d.owner, SdoOwner::None);
    let node = d.cfg.node;
    match owner {
        SdoOwner::User | SdoOwner::None => {
            match outcome {
                Outcome::Uploaded { index, sub, len } => {
                    let mut b = [0u8; 8];
                    let n = len.min(8);
                    b[..n].copy_from_slice(&d.sdo.data()[..n]);
                    emit(
                        out,
                        Event::SdoRead {
                            node,
                            index,
                            sub,
                            len,
                            value: u64::from_le_bytes(b),
                        },
                    );
                }
                Outcome::Downloaded { index, sub } => {
                    emit(out, Event::SdoWritten { node, index, sub })
                }
                Outcome::Failed(e) => emit(out, Event::SdoFailed(e)),
            }
            None
        }
        SdoOwner::Boot => {
            let op = d.script.current();
            match outcome {
                Outcome::Failed(e) => return Some(BootError::Sdo(e)),
                Outcome::Downloaded { .. } => {}
                Outcome::Uploaded { index, sub, len } => {
                    let mut b = [0u8; 4];
                    let n = len.min(4);
                    b[..n].copy_from_slice(&d.sdo.data()[..n]);
                    let got = u32::from_le_bytes(b);
                    if let Some(SdoOp::Read { check, .. }) = op {
                        match check {
                            Check::None => {}
                            Check::Equals(expected) if expected != got => {
                                return Some(BootError::ReadBack {
                                    node,
                                    index,
                                    sub,
                                    expected,
                                    got,
                                })
                            }
                            Check::Equals(_) => {}
                            Check::BitsSet(bits) if got & bits != bits => {
                                return Some(BootError::ModeNotSupported {
                                    node,
                                    supported: got,
                                })
                            }
                            Check::BitsSet(_) => {}
                            Check::Statusword => {
                                d.fb.statusword = got as u16;
                                d.ctl.on_statusword(got as u16, |e| {
                                    out.events.push(Event::Ds402 { node, event: e });
                                });
                            }
                        }
                    }
                }
            }
            d.script.pos += 1;
            None
        }
    }
}

/// The boot script of one drive: configuration writes, PDO remap of every RPDO/TPDO, read-back
/// of every enabled mapping, mode CST with read-back, the statusword.
pub fn build_script_ops(
    cfg: &DriveConfig,
    master_node: u8,
    sync_period_us: u32,
) -> ([SdoOp; MAX_SCRIPT], usize) {
    let s = build_script(cfg, master_node, sync_period_us);
    (s.ops, s.len)
}

fn build_script(cfg: &DriveConfig, master_node: u8, sync_period_us: u32) -> Script {
    let mut s = Script::default();
    let node = cfg.node;
    s.write(0x1017, 0, u32::from(cfg.heartbeat_producer_ms), 2);
    if cfg.master_heartbeat_consumer_ms > 0 {
        s.write(
            0x1016,
            1,
            (u32::from(master_node) << 16) | u32::from(cfg.master_heartbeat_consumer_ms),
            4,
        );
    }
    s.write(0x1006, 0, sync_period_us, 4);
    s.write(
        obj::ABORT_CONNECTION_OPTION,
        0,
        cfg.abort_connection_option as u16 as u32,
        2,
    );
    s.write(
        obj::QUICK_STOP_OPTION,
        0,
        cfg.quick_stop_option as u16 as u32,
        2,
    );
    let (value, exp) = interpolation_period(sync_period_us);
    s.write(obj::INTERPOLATION_PERIOD, 1, u32::from(value), 1);
    s.write(obj::INTERPOLATION_PERIOD, 2, exp as u8 as u32, 1);
    s.write(
        obj::MAX_TORQUE,
        0,
        u32::from(cfg.scaling.max_torque_permille),
        2,
    );
    if let Some(n) = cfg.extrapolation_cycles {
        s.write(0x2F75, 0, u32::from(n), 2);
    }
    for (dir, specs) in [
        (PdoDir::Rpdo, &cfg.layout.rpdo),
        (PdoDir::Tpdo, &cfg.layout.tpdo),
    ] {
        for (k, spec) in specs.iter().enumerate() {
            let num = k as u8 + 1;
            let comm = spec.comm_for(dir, num, node);
            if let Ok(seq) = RemapSequence::new(dir, num, comm.as_ref(), &spec.mapping) {
                for w in seq.writes() {
                    s.write(w.index, w.sub, w.value, w.size);
                }
            }
        }
    }
    // Read the mapping back: count, entries, COB-ID — the drive may have refused silently.
    for (dir, specs) in [
        (PdoDir::Rpdo, &cfg.layout.rpdo),
        (PdoDir::Tpdo, &cfg.layout.tpdo),
    ] {
        for (k, spec) in specs.iter().enumerate() {
            if !spec.enabled {
                continue;
            }
            let num = k as u8 + 1;
            let (Ok(ci), Ok(mi)) = (pdo::comm_index(dir, num), pdo::map_index(dir, num)) else {
                continue;
            };
            s.read(mi, 0, Check::Equals(spec.mapping.entries().len() as u32));
            for (j, e) in spec.mapping.entries().iter().enumerate() {
                s.read(mi, j as u8 + 1, Check::Equals(e.to_u32()));
            }
            s.read(ci, 2, Check::Equals(u32::from(spec.transmission_type)));
            s.read(ci, 1, Check::Equals(spec.cob_id_for(dir, num, node)));
        }
    }
    if cfg.check_supported_modes {
        s.read(
            obj::SUPPORTED_DRIVE_MODES,
            0,
            Check::BitsSet(OpMode::Cst.supported_bit().unwrap_or(0)),
        );
    }
    s.write(
        obj::MODES_OF_OPERATION,
        0,
        OpMode::Cst.code() as u8 as u32,
        1,
    );
    s.read(
        obj::MODES_OF_OPERATION_DISPLAY,
        0,
        Check::Equals(OpMode::Cst.code() as u8 as u32),
    );
    s.read(obj::STATUSWORD, 0, Check::Statusword);
    s
}

/// 0x60C2 {value, index} for a period: value × 10^index s (1 ms = {1, −3}).
#[allow(clippy::manual_is_multiple_of)] // is_multiple_of needs Rust 1.87; the workspace allows 1.80
pub fn interpolation_period(period_us: u32) -> (u8, i8) {
    if period_us % 1000 == 0 && period_us / 1000 <= 255 {
        ((period_us / 1000) as u8, -3)
    } else if period_us % 100 == 0 && period_us / 100 <= 255 {
        ((period_us / 100) as u8, -4)
    } else {
        (period_us.min(255) as u8, -6)
    }
}
