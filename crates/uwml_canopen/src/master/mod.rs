//! The sans-I/O master: NMT and node-state tracking, heartbeat producer and consumer, SDO
//! clients (one per drive), EMCY consumer, the boot sequence driver, SYNC, TPDO decode and
//! RPDO encode, and one CiA 402 controller per drive.
//!
//! Every entry point takes the time in µs and pushes frames to send and events into a
//! caller-owned [`Actions`]; nothing reads a clock, blocks or allocates.
//!
//! By concern: this module has the master's state, its accessors, the requests and
//! [`Master::poll`] (received frames and timers); `boot` the boot sequence (phases, errors,
//! the per-drive SDO script); `cycle` the 1 kHz cycle (SYNC, TPDO decode, RPDO encode). The
//! types of both are re-exported here, so `master::BootPhase` and `master::SyncProducer` keep
//! their paths.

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

mod boot;
mod cycle;

pub use boot::{
    build_script_ops, interpolation_period, BootError, BootOptions, BootPhase, Check, SdoOp,
};
use boot::{sdo_step, Script};
pub use cycle::SyncProducer;
use cycle::{decode_tpdo, sync_mask};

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
