//! The sans-I/O master: NMT and node-state tracking, heartbeat producer and consumer, SDO
//! clients (one per drive), EMCY consumer, the boot sequence driver, SYNC, TPDO decode and
//! RPDO encode, and one CiA 402 controller per drive.
//!
//! Every entry point takes the time in µs and pushes frames to send and events into a
//! caller-owned [`Actions`]; nothing reads a clock, blocks or allocates.

use crate::cob::{self, Cob, NodeId};
use crate::drive::{DriveConfig, MasterConfig, TorqueCommand, MAX_DRIVES};
use crate::drive402::{Drive402, Ds402Event};
use crate::ds402::{objects as obj, OpMode, State402, Target402};
use crate::emcy::Emcy;
use crate::fixed::FixedVec;
use crate::frame_of;
use crate::nmt::{Heartbeat, NmtCommand, NmtState};
use crate::pdo::{self, PdoDir, RemapSequence};
use crate::sdo::AbortCode;
use crate::sdo_client::{Outcome, SdoClient, SdoError, StartError, Step};
use uwml_can_core::Frame;

/// Capacity of [`Actions::frames`].
pub const MAX_FRAMES: usize = 64;
/// Capacity of [`Actions::events`].
pub const MAX_EVENTS: usize = 64;
/// Capacity of one drive's boot script (configuration + remap + read-back + mode).
pub const MAX_SCRIPT: usize = 192;

/// Frames to send and events, filled by the master; the caller sends/handles and clears them.
#[derive(Clone, Copy, Debug, Default)]
pub struct Actions {
    /// Frames to put on the bus, in order.
    pub frames: FixedVec<Frame, MAX_FRAMES>,
    /// What happened.
    pub events: FixedVec<Event, MAX_EVENTS>,
}

impl Actions {
    /// Empty.
    pub fn new() -> Self {
        Self::default()
    }
    /// Empty both lists (drop counters are kept).
    pub fn clear(&mut self) {
        self.frames.clear();
        self.events.clear();
    }
}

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

/// What the master reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// A boot-up message (heartbeat state 0x00) from a drive.
    BootUp {
        /// The drive.
        node: NodeId,
    },
    /// A boot-up message from a drive after the boot finished: it reset on its own.
    UnexpectedBootUp {
        /// The drive.
        node: NodeId,
    },
    /// The NMT state reported by a heartbeat changed.
    NmtState {
        /// The drive.
        node: NodeId,
        /// New state.
        state: NmtState,
    },
    /// No heartbeat from a drive within its consumer time.
    HeartbeatLost {
        /// The drive.
        node: NodeId,
    },
    /// Heartbeats from a drive resumed after a loss.
    HeartbeatRestored {
        /// The drive.
        node: NodeId,
    },
    /// An emergency message.
    Emcy {
        /// The drive.
        node: NodeId,
        /// The message.
        emcy: Emcy,
    },
    /// An EMCY-id frame that does not decode (wrong length): kept as raw data.
    BadEmcy {
        /// The drive.
        node: NodeId,
        /// The frame.
        frame: Frame,
    },
    /// A user SDO read finished: `len` bytes in [`Master::sdo_data`]; `value` = first 8 LE.
    SdoRead {
        /// The drive.
        node: NodeId,
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Bytes.
        len: usize,
        /// The first ≤ 8 bytes, little-endian.
        value: u64,
    },
    /// A user SDO write was acknowledged.
    SdoWritten {
        /// The drive.
        node: NodeId,
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// A user SDO transfer failed (the abort frame, if ours, is in the frames).
    SdoFailed(SdoError),
    /// A CiA 402 controller event.
    Ds402 {
        /// The drive.
        node: NodeId,
        /// What.
        event: Ds402Event,
    },
    /// The boot entered a phase.
    BootPhase(BootPhase),
    /// The boot finished.
    BootDone,
    /// The boot stopped.
    BootFailed(BootError),
    /// A drive's cyclic feedback (its SYNC TPDOs) was missing for more than the tolerance N.
    LostFeedback {
        /// The drive.
        node: NodeId,
        /// Consecutive missed cycles.
        missed: u16,
    },
}

impl Default for Event {
    fn default() -> Self {
        Event::BootPhase(BootPhase::Idle)
    }
}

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
struct Script {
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

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SdoOwner {
    None,
    Boot,
    User,
}

/// Typed measurements decoded from a drive's TPDOs, raw and in joint units.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Feedback {
    /// Position actual 0x6064 [count].
    pub position_counts: i32,
    /// Velocity actual 0x606C [count/s].
    pub velocity_counts_s: i32,
    /// Torque actual 0x6077 [‰] (if mapped).
    pub torque_actual_permille: i16,
    /// Statusword 0x6041 (if mapped or read).
    pub statusword: u16,
    /// Joint angle [rad].
    pub position_rad: f64,
    /// Joint velocity [rad/s].
    pub velocity_rad_s: f64,
    /// Joint torque actual [N·m].
    pub torque_actual_nm: f64,
    /// Cycle (SYNC count) the last synchronous TPDO received was sampled at; 0 = none yet. A
    /// late TPDO keeps the number of the SYNC it belongs to, not the current one.
    pub sync_cycle: u64,
    /// Receive time of the last synchronous TPDO [µs].
    pub rx_us: u64,
    /// Synchronous TPDOs of the current SYNC received in time, i.e. before
    /// [`Master::finish_cycle`] (bit k−1 = TPDO k). Late ones of earlier SYNCs never count here.
    pub sync_tpdos_this_cycle: u8,
}

struct Drive {
    cfg: DriveConfig,
    sdo: SdoClient,
    owner: SdoOwner,
    nmt: Option<NmtState>,
    boot_seen: bool,
    /// Bus-clock time of the last NMT reset sent by the boot ([`Master::start_boot_stamped`]);
    /// heartbeats received before it predate the reset. `None` = unknown: all accepted.
    reset_bus_us: Option<u64>,
    /// Boot-up messages received before the reset they would otherwise answer.
    ignored_boot_ups: u32,
    hb_last_us: Option<u64>,
    hb_lost: bool,
    started: bool,
    ctl: Drive402,
    fb: Feedback,
    script: Script,
    missed: u16,
    lost_reported: bool,
    torque: TorqueCommand,
    sync_tpdo_mask: u8,
    /// `finish_cycle` ran for the current SYNC: synchronous TPDOs arriving now are late.
    cycle_closed: bool,
    /// Synchronous TPDOs that arrived after their cycle ended (see [`Master::late_tpdos`]).
    late_tpdos: u32,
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

/// The CANopen master for up to [`MAX_DRIVES`] drives.
pub struct Master {
    cfg: MasterConfig,
    drives: [Option<Drive>; MAX_DRIVES],
    phase: BootPhase,
    phase_deadline_us: u64,
    opts: BootOptions,
    hb_next_us: u64,
    cycle: u64,
    sync_us: u64,
    /// Bus-clock time of the current SYNC ([`Master::on_sync_stamped`]); `None` = unknown.
    sync_bus_us: Option<u64>,
}

fn emit(out: &mut Actions, e: Event) {
    out.events.push(e);
}

fn send(out: &mut Actions, f: Frame) {
    out.frames.push(f);
}

impl Master {
    /// A master for a validated configuration.
    pub fn new(cfg: MasterConfig) -> Master {
        let mut drives: [Option<Drive>; MAX_DRIVES] = [None, None, None, None];
        for (slot, d) in drives.iter_mut().zip(cfg.drives.iter()) {
            *slot = d.map(|c| Drive {
                cfg: c,
                sdo: SdoClient::new(c.node),
                owner: SdoOwner::None,
                nmt: None,
                boot_seen: false,
                reset_bus_us: None,
                ignored_boot_ups: 0,
                hb_last_us: None,
                hb_lost: false,
                started: false,
                ctl: Drive402::new(),
                fb: Feedback::default(),
                script: Script::default(),
                missed: 0,
                lost_reported: false,
                torque: TorqueCommand::default(),
                sync_tpdo_mask: sync_mask(&c),
                cycle_closed: false,
                late_tpdos: 0,
            });
        }
        Master {
            cfg,
            drives,
            phase: BootPhase::Idle,
            phase_deadline_us: 0,
            opts: BootOptions::default(),
            hb_next_us: 0,
            cycle: 0,
            sync_us: 0,
            sync_bus_us: None,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &MasterConfig {
        &self.cfg
    }

    /// Index of the drive with this node id.
    pub fn drive_index(&self, node: NodeId) -> Option<usize> {
        self.drives
            .iter()
            .position(|d| d.as_ref().is_some_and(|d| d.cfg.node == node))
    }

    fn drive(&self, i: usize) -> Option<&Drive> {
        self.drives.get(i).and_then(Option::as_ref)
    }

    /// The boot phase.
    pub fn boot_phase(&self) -> BootPhase {
        self.phase
    }

    /// Last NMT state of drive `i` reported by its heartbeat.
    pub fn nmt_state(&self, i: usize) -> Option<NmtState> {
        self.drive(i).and_then(|d| d.nmt)
    }

    /// Boot-up messages of drive `i` ignored because they were received before the boot's NMT
    /// reset was sent ([`Master::start_boot_stamped`]).
    pub fn ignored_boot_ups(&self, i: usize) -> u32 {
        self.drive(i).map_or(0, |d| d.ignored_boot_ups)
    }

    /// Whether drive `i`'s heartbeat is currently lost.
    pub fn heartbeat_lost(&self, i: usize) -> bool {
        self.drive(i).is_some_and(|d| d.hb_lost)
    }

    /// The CiA 402 controller of drive `i`.
    pub fn ds402(&self, i: usize) -> Option<&Drive402> {
        self.drive(i).map(|d| &d.ctl)
    }

    /// Decoded feedback of drive `i`.
    pub fn feedback(&self, i: usize) -> Option<&Feedback> {
        self.drive(i).map(|d| &d.fb)
    }

    /// The torque command last encoded for drive `i`.
    pub fn torque_command(&self, i: usize) -> Option<TorqueCommand> {
        self.drive(i).map(|d| d.torque)
    }

    /// Consecutive cycles drive `i`'s synchronous TPDOs were missing at [`Master::finish_cycle`].
    pub fn missed_cycles(&self, i: usize) -> u16 {
        self.drive(i).map_or(0, |d| d.missed)
    }

    /// Synchronous TPDO frames of drive `i` that arrived after their cycle ended — after
    /// [`Master::finish_cycle`] of the SYNC they were sampled at, or (with
    /// [`Master::on_sync_stamped`]) received before the current SYNC was sent. They update the
    /// measurement with the number of their own SYNC ([`Feedback::sync_cycle`]) but never count
    /// as the current cycle's feedback; the cycle they missed is counted by
    /// [`Master::missed_cycles`].
    pub fn late_tpdos(&self, i: usize) -> u32 {
        self.drive(i).map_or(0, |d| d.late_tpdos)
    }

    /// The current cycle k (number of SYNCs produced).
    pub fn cycle(&self) -> u64 {
        self.cycle
    }

    /// Data of the last SDO upload from drive `i`.
    pub fn sdo_data(&self, i: usize) -> &[u8] {
        self.drive(i).map_or(&[], |d| d.sdo.data())
    }

    // ---------------------------------------------------------------- NMT / user SDO / 402

    /// Send an NMT command to drive `i` (`None` = all nodes).
    pub fn nmt(&mut self, command: NmtCommand, drive: Option<usize>, out: &mut Actions) {
        let node = drive.and_then(|i| self.drive(i)).map(|d| d.cfg.node);
        send(out, command.frame(node));
        for (k, d) in self.drives.iter_mut().enumerate() {
            let Some(d) = d.as_mut() else { continue };
            if drive.is_none() || drive == Some(k) {
                d.started = command == NmtCommand::Start;
                if matches!(
                    command,
                    NmtCommand::ResetNode | NmtCommand::ResetCommunication
                ) {
                    // A resetting node sends nothing until its boot-up (a real drive may take
                    // seconds): the heartbeat consumer waits for that instead of timing out.
                    d.boot_seen = false;
                    d.hb_last_us = None;
                    d.hb_lost = false;
                    d.nmt = None;
                    // Sent without a bus time: later boot-ups cannot be dated against it.
                    d.reset_bus_us = None;
                }
            }
        }
    }

    /// Read `index:sub` of drive `i` (result as [`Event::SdoRead`] / [`Event::SdoFailed`]).
    pub fn sdo_read(
        &mut self,
        i: usize,
        index: u16,
        sub: u8,
        timeout_us: u64,
        now_us: u64,
        out: &mut Actions,
    ) -> Result<(), StartError> {
        let d = self
            .drives
            .get_mut(i)
            .and_then(Option::as_mut)
            .ok_or(StartError::NoSuchDrive(i))?;
        let f = d.sdo.upload(index, sub, now_us, timeout_us)?;
        d.owner = SdoOwner::User;
        send(out, f);
        Ok(())
    }

    /// Write `data` to `index:sub` of drive `i` (expedited ≤ 4 bytes, segmented above).
    #[allow(clippy::too_many_arguments)]
    pub fn sdo_write(
        &mut self,
        i: usize,
        index: u16,
        sub: u8,
        data: &[u8],
        timeout_us: u64,
        now_us: u64,
        out: &mut Actions,
    ) -> Result<(), StartError> {
        let d = self
            .drives
            .get_mut(i)
            .and_then(Option::as_mut)
            .ok_or(StartError::NoSuchDrive(i))?;
        let f = d.sdo.download(index, sub, data, now_us, timeout_us)?;
        d.owner = SdoOwner::User;
        send(out, f);
        Ok(())
    }

    /// Ask drive `i` for a CiA 402 state by a deadline (explicit; see [`Drive402`]).
    pub fn request_state(&mut self, i: usize, target: Target402, timeout_us: u64, now_us: u64) {
        if let Some(d) = self.drives.get_mut(i).and_then(Option::as_mut) {
            d.ctl.request_state(target, now_us, timeout_us);
        }
    }

    /// Quick stop drive `i` (held until the next request).
    pub fn quick_stop(&mut self, i: usize) {
        if let Some(d) = self.drives.get_mut(i).and_then(Option::as_mut) {
            d.ctl.request_quick_stop();
        }
    }

    /// Quick stop every drive.
    pub fn quick_stop_all(&mut self) {
        for d in self.drives.iter_mut().flatten() {
            d.ctl.request_quick_stop();
        }
    }

    /// One fault-reset edge on drive `i`; `false` if it is not in Fault.
    pub fn fault_reset(&mut self, i: usize, timeout_us: u64, now_us: u64) -> bool {
        self.drives
            .get_mut(i)
            .and_then(Option::as_mut)
            .is_some_and(|d| d.ctl.request_fault_reset(now_us, timeout_us))
    }

    // ---------------------------------------------------------------- boot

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

    fn fail(&mut self, e: BootError, out: &mut Actions) {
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

    fn boot_poll(&mut self, now_us: u64, out: &mut Actions) {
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

    /// Advance the master to `now_us` with the frames received since the last call: SDO
    /// responses, heartbeats, EMCY, TPDOs. Pushes frames to send and events into `out`.
    pub fn poll(&mut self, now_us: u64, rx: &[Frame], out: &mut Actions) {
        for f in rx {
            self.handle(now_us, f, out);
        }
        self.timers(now_us, out);
        self.boot_poll(now_us, out);
    }

    fn handle(&mut self, now_us: u64, f: &Frame, out: &mut Actions) {
        if f.extended || f.rtr {
            return;
        }
        // Configured TPDO COB-IDs first (they may differ from the predefined set).
        for d in self.drives.iter_mut().flatten() {
            for (k, spec) in d.cfg.layout.tpdo.iter().enumerate() {
                if spec.enabled && spec.cob_id_for(PdoDir::Tpdo, k as u8 + 1, d.cfg.node) == f.id {
                    decode_tpdo(d, k, f, now_us, self.cycle, self.sync_bus_us, out);
                    return;
                }
            }
        }
        let cob = cob::classify(f.id, false);
        let node = match cob {
            Cob::SdoTx(n) | Cob::Heartbeat(n) | Cob::Emcy(n) => n,
            _ => return,
        };
        let phase = self.phase;
        let mut boot_err = None;
        let Some(d) = self
            .drives
            .iter_mut()
            .flatten()
            .find(|d| d.cfg.node == node)
        else {
            return;
        };
        match cob {
            Cob::SdoTx(_) => {
                let step = d.sdo.on_frame(f, now_us);
                boot_err = sdo_step(d, step, out);
            }
            Cob::Heartbeat(_) => match Heartbeat::decode(f) {
                // Received before this boot's reset went out (queued in the caller's receive
                // path, e.g. the power-on boot-up): it describes the node before the reset, so
                // it neither answers the reset nor arms the heartbeat consumer (the node is
                // silent while it resets); the state is kept only if nothing newer is known.
                Some(hb)
                    if d.reset_bus_us
                        .is_some_and(|t| f.timestamp_us != 0 && f.timestamp_us <= t) =>
                {
                    if d.nmt.is_none() {
                        d.nmt = Some(match hb.state {
                            NmtState::BootUp => NmtState::PreOperational,
                            s => s,
                        });
                    }
                    if hb.state == NmtState::BootUp {
                        d.ignored_boot_ups = d.ignored_boot_ups.saturating_add(1);
                        emit(out, Event::BootUp { node });
                    }
                }
                Some(hb) if hb.state == NmtState::BootUp => {
                    d.boot_seen = true;
                    d.started = false;
                    d.hb_last_us = Some(now_us);
                    d.nmt = Some(NmtState::PreOperational);
                    match phase {
                        BootPhase::Configuring | BootPhase::Starting | BootPhase::Enabling => {
                            boot_err = Some(BootError::UnexpectedReset { node })
                        }
                        BootPhase::Done => emit(out, Event::UnexpectedBootUp { node }),
                        _ => {}
                    }
                    emit(out, Event::BootUp { node });
                }
                Some(hb) => {
                    d.hb_last_us = Some(now_us);
                    if d.hb_lost {
                        d.hb_lost = false;
                        emit(out, Event::HeartbeatRestored { node });
                    }
                    if d.nmt != Some(hb.state) {
                        d.nmt = Some(hb.state);
                        emit(
                            out,
                            Event::NmtState {
                                node,
                                state: hb.state,
                            },
                        );
                    }
                }
                None => {}
            },
            Cob::Emcy(_) => match Emcy::decode(f.payload()) {
                Ok(emcy) => emit(out, Event::Emcy { node, emcy }),
                Err(_) => emit(out, Event::BadEmcy { node, frame: *f }),
            },
            _ => {}
        }
        if let Some(e) = boot_err {
            self.fail(e, out);
        }
    }

    fn timers(&mut self, now_us: u64, out: &mut Actions) {
        // Heartbeat producer: the drives consume it (0x1016) and stop the leg when it stops.
        if self.cfg.master_heartbeat_ms > 0 && now_us >= self.hb_next_us {
            let period = u64::from(self.cfg.master_heartbeat_ms) * 1000;
            send(
                out,
                crate::nmt::heartbeat_frame(self.cfg.master_node, NmtState::Operational),
            );
            // Keep the grid; after a long gap (first call, stalled caller) restart it from now.
            self.hb_next_us = if now_us - self.hb_next_us >= period {
                now_us + period
            } else {
                self.hb_next_us + period
            };
        }
        let mut boot_err = None;
        for d in self.drives.iter_mut().flatten() {
            let node = d.cfg.node;
            // Heartbeat consumer: active from the first heartbeat on (CiA 301).
            if let Some(last) = d.hb_last_us {
                let limit = u64::from(d.cfg.heartbeat_consumer_ms) * 1000;
                if limit > 0 && !d.hb_lost && now_us.saturating_sub(last) > limit {
                    d.hb_lost = true;
                    emit(out, Event::HeartbeatLost { node });
                }
            }
            let step = d.sdo.poll(now_us);
            if let Some(e) = sdo_step(d, step, out) {
                boot_err = Some(e);
            }
            d.ctl.poll(now_us, |e| {
                out.events.push(Event::Ds402 { node, event: e });
            });
        }
        if let Some(e) = boot_err {
            self.fail(e, out);
        }
    }

    // ---------------------------------------------------------------- the cycle

    /// Start cycle k+1: the SYNC frame goes out now (the runtime calls this on its absolute
    /// deadline). Returns the new cycle number.
    ///
    /// Synchronous TPDOs polled after [`Master::finish_cycle`] of cycle k and before this call
    /// are late for k. Without the bus time the master cannot tell a TPDO of SYNC k that
    /// was received before SYNC k+1 but is polled only after this call (still queued in the
    /// caller's receive path) from one of SYNC k+1: use [`Master::on_sync_stamped`] for that.
    pub fn on_sync(&mut self, now_us: u64, out: &mut Actions) -> u64 {
        self.sync_inner(now_us, None, out)
    }

    /// [`Master::on_sync`] with the bus clock's reading when the SYNC is handed to the bus
    /// (`bus_now_us` [µs], the clock of received frames' `timestamp_us`, e.g.
    /// `uwml_can::CanBus::now_us()` read just before sending `out.frames`; on a bus that models
    /// the wire, when the SYNC starts on it). A synchronous TPDO whose `timestamp_us` is not
    /// later (an answer needs at least the SYNC's and its own frame time) was sampled at an
    /// earlier SYNC: it is late for that
    /// cycle ([`Master::late_tpdos`]) and never completes this one, so
    /// [`Master::feedback_complete`] needs frames received after this SYNC was sent. Frames with
    /// `timestamp_us` = 0 (no time stamp) count by arrival as with [`Master::on_sync`].
    pub fn on_sync_stamped(&mut self, now_us: u64, bus_now_us: u64, out: &mut Actions) -> u64 {
        self.sync_inner(now_us, Some(bus_now_us), out)
    }

    fn sync_inner(&mut self, now_us: u64, bus_now_us: Option<u64>, out: &mut Actions) -> u64 {
        self.cycle += 1;
        self.sync_us = now_us;
        self.sync_bus_us = bus_now_us;
        for d in self.drives.iter_mut().flatten() {
            d.fb.sync_tpdos_this_cycle = 0;
            d.cycle_closed = false;
        }
        send(out, frame_of(cob::SYNC, &[]));
        self.cycle
    }

    /// Whether every drive's synchronous TPDOs of the current SYNC arrived in time (late ones of
    /// earlier SYNCs never count, see [`Master::on_sync_stamped`]).
    pub fn feedback_complete(&self) -> bool {
        self.drives
            .iter()
            .flatten()
            .all(|d| d.fb.sync_tpdos_this_cycle & d.sync_tpdo_mask == d.sync_tpdo_mask)
    }

    /// End the cycle (its deadline): count missed feedback (against the tolerance N; once per
    /// SYNC) and encode RPDOs —
    /// controlword from each drive's 402 controller and the target torque from `torque_nm[i]`
    /// (joint N·m; 0 is sent unless the drive is operation enabled). Drives that were not sent
    /// NMT start get no RPDO.
    pub fn finish_cycle(&mut self, torque_nm: &[f64], out: &mut Actions) {
        let n_tol = self.cfg.missed_cycle_tolerance;
        for (i, d) in self.drives.iter_mut().enumerate() {
            let Some(d) = d.as_mut() else { continue };
            let node = d.cfg.node;
            // A second call for the same SYNC (e.g. a shutdown's last RPDO) is no new cycle.
            let closing = !d.cycle_closed;
            d.cycle_closed = true;
            if closing && d.started && d.sync_tpdo_mask != 0 {
                if d.fb.sync_tpdos_this_cycle & d.sync_tpdo_mask == d.sync_tpdo_mask {
                    d.missed = 0;
                    d.lost_reported = false;
                } else {
                    d.missed = d.missed.saturating_add(1);
                    if d.missed > n_tol && !d.lost_reported {
                        d.lost_reported = true;
                        emit(
                            out,
                            Event::LostFeedback {
                                node,
                                missed: d.missed,
                            },
                        );
                    }
                }
            }
            let cw = d.ctl.controlword();
            let want = torque_nm.get(i).copied().unwrap_or(0.0);
            d.torque = if d.ctl.torque_allowed() {
                d.cfg.scaling.torque_command(want)
            } else {
                TorqueCommand {
                    permille: 0,
                    ..d.cfg.scaling.torque_command(want)
                }
            };
            if !d.started {
                continue;
            }
            for (k, spec) in d.cfg.layout.rpdo.iter().enumerate() {
                if !spec.enabled {
                    continue;
                }
                let mut values = [0u64; pdo::MAX_ENTRIES];
                for (v, e) in values.iter_mut().zip(spec.mapping.entries()) {
                    *v = match e.index {
                        obj::CONTROLWORD => u64::from(cw),
                        obj::TARGET_TORQUE => u64::from(d.torque.permille as u16),
                        _ => 0,
                    };
                }
                let n = spec.mapping.entries().len();
                if let Ok((data, len)) = spec.mapping.pack(&values[..n]) {
                    let id = spec.cob_id_for(PdoDir::Rpdo, k as u8 + 1, node);
                    send(out, frame_of(id, &data[..usize::from(len)]));
                }
            }
        }
    }
}

/// A SYNC producer on a fixed period for callers without their own scheduler (the runtime
/// schedules [`Master::on_sync`] on absolute deadlines itself): `due` says when the next SYNC
/// is owed, keeping the grid (no drift) and skipping whole periods after a stall.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SyncProducer {
    period_us: u64,
    next_us: u64,
    skipped: u64,
}

impl SyncProducer {
    /// First SYNC at `start_us`, then every `period_us` (≥ 1).
    pub fn new(period_us: u64, start_us: u64) -> SyncProducer {
        SyncProducer {
            period_us: period_us.max(1),
            next_us: start_us,
            skipped: 0,
        }
    }

    /// Whether a SYNC is due at `now_us`; when it is, the next one is scheduled one period on
    /// the grid (periods missed entirely are counted in [`SyncProducer::skipped`], not sent).
    pub fn due(&mut self, now_us: u64) -> bool {
        if now_us < self.next_us {
            return false;
        }
        let late = (now_us - self.next_us) / self.period_us;
        self.skipped += late;
        self.next_us += (late + 1) * self.period_us;
        true
    }

    /// When the next SYNC is due [µs].
    pub fn next_us(&self) -> u64 {
        self.next_us
    }

    /// Periods skipped because the caller came too late.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}

fn sync_mask(c: &DriveConfig) -> u8 {
    let mut m = 0u8;
    for (k, s) in c.layout.tpdo.iter().enumerate() {
        if s.enabled && (1..=240).contains(&s.transmission_type) {
            m |= 1 << k;
        }
    }
    m
}

fn decode_tpdo(
    d: &mut Drive,
    k: usize,
    f: &Frame,
    now_us: u64,
    cycle: u64,
    sync_bus_us: Option<u64>,
    out: &mut Actions,
) {
    let spec = &d.cfg.layout.tpdo[k];
    let mut values = [0u64; pdo::MAX_ENTRIES];
    if spec.mapping.unpack(f.payload(), &mut values).is_err() {
        return; // short PDO: ignored (counts as missing)
    }
    let node = d.cfg.node;
    for (e, v) in spec.mapping.entries().iter().zip(values) {
        let s = pdo::sign_extend(v, e.bits);
        match e.index {
            obj::POSITION_ACTUAL => {
                d.fb.position_counts = s as i32;
                d.fb.position_rad = d.cfg.scaling.position_rad(s as i32);
            }
            obj::VELOCITY_ACTUAL => {
                d.fb.velocity_counts_s = s as i32;
                // The velocity sensor may differ from the position's (DriveConfig).
                d.fb.velocity_rad_s = d.cfg.velocity_rad_s(s as i32);
            }
            obj::TORQUE_ACTUAL => {
                d.fb.torque_actual_permille = s as i16;
                d.fb.torque_actual_nm = d.cfg.scaling.torque_nm(s as i16);
            }
            obj::STATUSWORD => {
                d.fb.statusword = v as u16;
                d.ctl.on_statusword(v as u16, |e| {
                    out.events.push(Event::Ds402 { node, event: e });
                });
            }
            _ => {}
        }
    }
    if d.sync_tpdo_mask & (1 << k) != 0 {
        // A synchronous TPDO belongs to the SYNC it was sampled at: received before the current
        // SYNC went out → the previous one; polled after this cycle's deadline → this one, late.
        let before_sync = sync_bus_us.is_some_and(|t| f.timestamp_us != 0 && f.timestamp_us <= t);
        d.fb.sync_cycle = if before_sync {
            cycle.saturating_sub(1)
        } else {
            cycle
        };
        d.fb.rx_us = now_us;
        if before_sync || d.cycle_closed {
            d.late_tpdos = d.late_tpdos.saturating_add(1);
        } else {
            d.fb.sync_tpdos_this_cycle |= 1 << k;
        }
    }
}

/// Apply an SDO step: send its frame, route its outcome to the boot script or the user.
fn sdo_step(d: &mut Drive, step: Step, out: &mut Actions) -> Option<BootError> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sync_producer_keeps_the_grid() {
        let mut s = SyncProducer::new(1000, 0);
        assert!(s.due(0));
        assert!(!s.due(999));
        assert!(s.due(1003));
        assert_eq!(s.next_us(), 2000);
        assert!(s.due(4500));
        assert_eq!((s.next_us(), s.skipped()), (5000, 2));
    }

    #[test]
    fn interpolation_period_encoding() {
        assert_eq!(interpolation_period(1000), (1, -3));
        assert_eq!(interpolation_period(2000), (2, -3));
        assert_eq!(interpolation_period(500), (5, -4));
        assert_eq!(interpolation_period(250), (250, -6));
    }
}
