//! One simulated Elmo Gold Twitter: CiA 301 (NMT, heartbeat, SDO, SYNC, PDO, EMCY) and CiA 402
//! (power state machine, cyclic synchronous torque, quick stop, fault reaction, 0x6007) with a
//! holding brake, as a sans-I/O state machine.
//!
//! Time and received frames go in ([`Drive::on_frame`], [`Drive::poll`]); frames to send come
//! out ([`Drive::drain_frames`]); the physics reads the joint torque and the brake
//! ([`Drive::joint_torque_nm`], [`Drive::brake_locked`]) and writes the measured joint state
//! ([`Drive::set_feedback`]). Nothing here reads a clock, so a run is replayable.
//!
//! Order at SYNC k (docs/canopen.md "Timing semantics"): the RPDOs latched before SYNC k are
//! applied, the drive's output for [t_k, t_k+1] is fixed, then the synchronous TPDOs are
//! sampled from the feedback of t_k and sent.
//!
//! By concern: this module has the parameters, the drive's state, its accessors, fault
//! injection and the inputs ([`Drive::on_frame`], [`Drive::poll`]); `comm` the CiA 301 side
//! (NMT, heartbeat producer and consumers, SYNC, PDOs, EMCY and the error history); `power`
//! the CiA 402 side (power state machine, fault reaction, brake, the torque output); `objects`
//! the object-dictionary writes with their checks (the SDO server's [`OdAccess`]).

use std::collections::VecDeque;
use uwml_canopen::sdo::AbortCode;

use uwml_can::Frame;

use crate::cia402::{statusword_bits, transition, Command, State402};
use crate::error::DriveSimError;
use crate::od::{decode_int, Access, ObjectDictionary};
use crate::sdo::{OdAccess, SdoServer};

mod comm;
mod objects;
mod power;

/// Scaling and hardware of one joint's drive train (configuration, not state).
///
/// Joint torque = `gear_ratio × efficiency × kt_nm_per_a × I`, with the motor current
/// `I = 0x6071 / 1000 × 0x6075 / 1000` [A]: on the Gold line the torque per mille is relative to
/// the rated current (docs/canopen.md, "Elmo particulars"). The defaults are the committed bench file
/// `scenarios/paper-experiment.bench.toml` ([`DriveParams::from_bench`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveParams {
    /// Reducer ratio (Benrun BHS32-160: 160) [-], > 0.
    pub gear_ratio: f64,
    /// Reducer efficiency [-], in (0, 1].
    pub efficiency: f64,
    /// Motor torque constant [N·m/A], > 0.
    pub kt_nm_per_a: f64,
    /// Rated current, the per-mille basis of 0x6071 (commissioned into 0x6075) [mA], 1–10^6.
    pub rated_current_ma: u32,
    /// Peak current of the power stage [A], > 0: a hard limit below 0x6072/0x6073.
    pub peak_current_a: f64,
    /// Counts of 0x6064 per joint revolution (the joint position sensor) [counts/rev], > 0.
    pub position_counts_per_joint_rev: f64,
    /// Counts of 0x606C (counts/s) per joint revolution (motor sensor × gear) [counts/rev], > 0.
    pub velocity_counts_per_joint_rev: f64,
}

impl Default for DriveParams {
    fn default() -> Self {
        match uwml_sim::rig::BenchParams::paper_experiment() {
            Ok(b) => DriveParams::from_bench(&b),
            // The committed bench file is checked by the core's tests; keep a usable fallback.
            Err(_) => DriveParams {
                gear_ratio: 160.0,
                efficiency: 0.8,
                kt_nm_per_a: 0.1,
                rated_current_ma: 15_000,
                peak_current_a: 30.0,
                position_counts_per_joint_rev: 65_536.0,
                velocity_counts_per_joint_rev: 16_384.0 * 160.0,
            },
        }
    }
}

impl DriveParams {
    /// The drive train of a bench file (the same numbers the pure simulation uses).
    pub fn from_bench(b: &uwml_sim::rig::BenchParams) -> DriveParams {
        DriveParams::from_drive_train(&b.drive_train())
    }

    /// The simulated drive of the core's one drive-train description: the rated current goes
    /// into 0x6075 in whole mA, the rest as it is.
    pub fn from_drive_train(t: &uwml_core::drivetrain::DriveTrain) -> DriveParams {
        DriveParams {
            gear_ratio: t.gear_ratio,
            efficiency: t.efficiency,
            kt_nm_per_a: t.kt_nm_per_a,
            rated_current_ma: (t.rated_current_a * 1000.0).round() as u32,
            peak_current_a: t.peak_current_a,
            position_counts_per_joint_rev: t.position_counts_per_joint_rev,
            velocity_counts_per_joint_rev: t.velocity_counts_per_joint_rev,
        }
    }

    /// Check every field; the error names the field, its unit and the allowed range.
    pub fn validate(&self) -> Result<(), DriveSimError> {
        let check = |field: &'static str,
                     value: f64,
                     unit: &'static str,
                     ok: bool,
                     allowed: &'static str| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(DriveSimError::DriveParam {
                    field,
                    value,
                    unit,
                    allowed,
                })
            }
        };
        check(
            "gear_ratio",
            self.gear_ratio,
            "",
            self.gear_ratio > 0.0,
            "> 0",
        )?;
        check(
            "efficiency",
            self.efficiency,
            "",
            self.efficiency > 0.0 && self.efficiency <= 1.0,
            "(0, 1]",
        )?;
        check(
            "kt_nm_per_a",
            self.kt_nm_per_a,
            "N·m/A",
            self.kt_nm_per_a > 0.0,
            "> 0",
        )?;
        let r = f64::from(self.rated_current_ma);
        check(
            "rated_current_ma",
            r,
            "mA",
            (1.0..=1e6).contains(&r),
            "1–1000000",
        )?;
        check(
            "peak_current_a",
            self.peak_current_a,
            "A",
            self.peak_current_a > 0.0,
            "> 0",
        )?;
        for (n, v) in [
            (
                "position_counts_per_joint_rev",
                self.position_counts_per_joint_rev,
            ),
            (
                "velocity_counts_per_joint_rev",
                self.velocity_counts_per_joint_rev,
            ),
        ] {
            check(n, v, "counts/rev", v > 0.0, "> 0")?;
        }
        Ok(())
    }
}

/// The EMCY error codes the drive raises: the table of `uwml_canopen` (one for both sides).
pub use uwml_canopen::emcy::codes as emcy;
/// The NMT states (CiA 301), the master's type; a drive starts in `BootUp` (initialising, before
/// its boot-up message).
pub use uwml_canopen::nmt::NmtState;

#[derive(Clone, Debug, Default)]
struct Consumer {
    node: u8,
    time_ms: u16,
    last_us: Option<u64>,
    timed_out: bool,
}

#[derive(Clone, Debug, Default)]
struct Tpdo {
    sync_counter: u32,
    last_sent_us: Option<u64>,
    last_data: Option<Vec<u8>>,
}

#[derive(Clone, Debug, Default)]
struct Rpdo {
    latched: Option<Vec<u8>>,
    last_rx_us: Option<u64>,
    deadline_missed: bool,
}

/// What the power stage does (the torque source of the current state).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Power {
    /// No torque.
    Off,
    /// Operation enabled: follow the (limited) target torque.
    Follow,
    /// A commanded disable out of operation enabled: the last torque is held until the brake
    /// has locked (Elmo keeps the motor on for the brake engage delay).
    Hold { permille: f64 },
    /// Quick stop or fault reaction: torque ramps to zero with 0x6087; off once the brake locks.
    Ramp { from_permille: f64, t0_us: u64 },
}

/// The holding brake: commanded closed whenever the drive is not operation enabled; it locks
/// the joint `0x2F90` ms after the close command and frees it `0x2F91` ms after the open one.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Brake {
    closed_cmd: bool,
    change_at_us: u64,
}

impl Brake {
    fn locked(&self, now_us: u64) -> bool {
        if self.closed_cmd {
            now_us >= self.change_at_us
        } else {
            now_us < self.change_at_us
        }
    }
}

/// Faults injected from outside (the plant's fault file).
#[derive(Clone, Debug, Default)]
struct Injection {
    drop_tpdo: bool,
    delay_tpdo_us: u64,
    delayed: VecDeque<(u64, Frame)>,
    heartbeat_stopped: bool,
    bus_off: bool,
}

/// A noteworthy change inside the drive, for logs and tests.
#[derive(Clone, Debug, PartialEq)]
pub enum DriveEvent {
    /// NMT state changed.
    Nmt {
        /// Drive time [µs].
        t_us: u64,
        /// The new state.
        state: NmtState,
    },
    /// CiA 402 transition with its standard number.
    Transition {
        /// Drive time [µs].
        t_us: u64,
        /// The transition's number in CiA 402.
        number: u8,
        /// The state entered.
        to: State402,
    },
    /// An EMCY was raised (code; 0 = reset).
    Emcy {
        /// Drive time [µs].
        t_us: u64,
        /// The EMCY error code.
        code: u16,
    },
    /// The brake locked the joint.
    BrakeLocked {
        /// Drive time [µs].
        t_us: u64,
    },
    /// The brake freed the joint.
    BrakeFreed {
        /// Drive time [µs].
        t_us: u64,
    },
}

/// One simulated drive.
#[derive(Clone, Debug)]
pub struct Drive {
    node: u8,
    params: DriveParams,
    od: ObjectDictionary,
    sdo: SdoServer,
    nmt: NmtState,
    now_us: u64,
    next_hb_us: u64,
    consumers: [Consumer; 4],
    last_sync_us: Option<u64>,
    sync_lost: bool,
    /// SYNC periods (0x1006) without SYNC before the SYNC-loss reaction (default 3).
    sync_timeout_periods: u32,
    missed_setpoints: u32,
    rpdo: [Rpdo; 4],
    tpdo: [Tpdo; 4],
    state: State402,
    prev_cw: u16,
    errors: Vec<u16>,
    power: Power,
    brake: Brake,
    brake_was_locked: bool,
    torque_permille: f64,
    limited: bool,
    q_rad: f64,
    dq_rad_s: f64,
    inj: Injection,
    emcy_last_us: Option<u64>,
    emcy_queue: VecDeque<[u8; 8]>,
    out: Vec<Frame>,
    events: Vec<DriveEvent>,
}

/// The drives' default SYNC-loss timeout [SYNC periods] (docs/canopen.md).
pub const DEFAULT_SYNC_TIMEOUT_PERIODS: u32 = 3;
/// The widest SYNC-loss timeout a drive accepts [SYNC periods].
pub const MAX_SYNC_TIMEOUT_PERIODS: u32 = 10_000;

fn to_counts(x: f64, counts_per_rev: f64) -> i32 {
    let c = (x * counts_per_rev / core::f64::consts::TAU).round();
    if c.is_finite() {
        c.clamp(i32::MIN as f64, i32::MAX as f64) as i32
    } else {
        0
    }
}

fn frame(id: u32, data: &[u8]) -> Frame {
    // Ids come from 11-bit COB-ID fields masked with 0x7FF and payloads ≤ 8 bytes.
    Frame::new(id & 0x7FF, &data[..data.len().min(8)]).unwrap_or_default()
}

impl Drive {
    /// A drive for node `node_id` (1–127) with its joint's drive train; it is powered off
    /// until [`Drive::power_on`].
    pub fn new(node_id: u8, params: DriveParams) -> Result<Drive, DriveSimError> {
        if !(1..=127).contains(&node_id) {
            return Err(DriveSimError::NodeId(node_id));
        }
        params.validate()?;
        let mut od = ObjectDictionary::elmo(node_id);
        // The commissioned rated current survives NMT resets, like a stored parameter.
        od.set_default_int(0x6075, 0, i64::from(params.rated_current_ma));
        Ok(Drive {
            node: node_id,
            params,
            od,
            sdo: SdoServer::default(),
            nmt: NmtState::BootUp,
            now_us: 0,
            next_hb_us: 0,
            consumers: Default::default(),
            last_sync_us: None,
            sync_lost: false,
            sync_timeout_periods: DEFAULT_SYNC_TIMEOUT_PERIODS,
            missed_setpoints: 0,
            rpdo: Default::default(),
            tpdo: Default::default(),
            state: State402::NotReadyToSwitchOn,
            prev_cw: 0,
            errors: Vec::new(),
            power: Power::Off,
            brake: Brake {
                closed_cmd: true,
                change_at_us: 0,
            },
            brake_was_locked: true,
            torque_permille: 0.0,
            limited: false,
            q_rad: 0.0,
            dq_rad_s: 0.0,
            inj: Injection::default(),
            emcy_last_us: None,
            emcy_queue: VecDeque::new(),
            out: Vec::new(),
            events: Vec::new(),
        })
    }

    /// Commission a numeric object: set its value and the default NMT resets restore (as a
    /// stored parameter would be), without SDO checks.
    pub fn commission(&mut self, index: u16, sub: u8, v: i64) {
        self.od.set_default_int(index, sub, v);
    }

    /// Node id.
    pub fn node_id(&self) -> u8 {
        self.node
    }
    /// NMT state.
    pub fn nmt_state(&self) -> NmtState {
        self.nmt
    }
    /// CiA 402 state.
    pub fn state(&self) -> State402 {
        self.state
    }
    /// The statusword 0x6041 as it stands.
    pub fn statusword(&self) -> u16 {
        let mut sw = statusword_bits(self.state) | 0x0200; // bit 9 remote: controlled over CAN
        if self.limited && self.state == State402::OperationEnabled {
            sw |= 0x0800;
        }
        if self.state == State402::OperationEnabled
            && self.od.int(0x6061, 0) == 10
            && !self.brake_was_locked
        {
            sw |= 0x1000; // CST: the drive follows the target torque
        }
        sw
    }
    /// The object dictionary (read access, for tests and tools).
    pub fn od(&self) -> &ObjectDictionary {
        &self.od
    }
    /// Drive-train parameters.
    pub fn params(&self) -> &DriveParams {
        &self.params
    }
    /// Whether the brake holds the joint (as of the last update).
    pub fn brake_locked(&self) -> bool {
        self.brake_was_locked
    }
    /// Motor torque command as of the last update [per mille of rated torque].
    pub fn torque_permille(&self) -> f64 {
        self.torque_permille
    }
    /// Joint torque the motor applies through the reducer over the current period [N·m].
    pub fn joint_torque_nm(&self) -> f64 {
        self.torque_permille * self.nm_per_permille()
    }
    /// Joint torque of one per mille [N·m].
    pub fn nm_per_permille(&self) -> f64 {
        let rated_a = self.od.int(0x6075, 0) as f64 / 1000.0;
        rated_a / 1000.0 * self.params.kt_nm_per_a * self.params.gear_ratio * self.params.efficiency
    }
    /// Active error codes (EMCY codes not yet reset).
    pub fn errors(&self) -> &[u16] {
        &self.errors
    }
    /// Drain the event log.
    pub fn take_events(&mut self) -> Vec<DriveEvent> {
        std::mem::take(&mut self.events)
    }

    /// The joint state the drive's encoder sees [rad], [rad/s]; quantised to counts when
    /// sampled into 0x6064/0x606C.
    pub fn set_feedback(&mut self, q_rad: f64, dq_rad_s: f64) {
        self.q_rad = q_rad;
        self.dq_rad_s = dq_rad_s;
    }

    /// 0x6064 counts for a joint angle [rad] (the position sensor's quantisation).
    pub fn position_counts(&self, q_rad: f64) -> i32 {
        to_counts(q_rad, self.params.position_counts_per_joint_rev)
    }

    /// 0x606C counts/s for a joint velocity [rad/s] (the motor sensor through the gear).
    pub fn velocity_counts(&self, dq_rad_s: f64) -> i32 {
        to_counts(dq_rad_s, self.params.velocity_counts_per_joint_rev)
    }

    /// Append the frames to send to `buf`.
    pub fn drain_frames(&mut self, buf: &mut Vec<Frame>) {
        buf.append(&mut self.out);
    }

    /// SYNC periods (0x1006) without a SYNC after which the drive takes its communication
    /// error reaction (0x6007, EMCY 0x8100). CiA 301 leaves the SYNC-loss timeout to the vendor;
    /// the default 3 is that of docs/canopen.md. A timing measurement on a host that stalls for tens of ms
    /// widens it (bench profile, `uwml plant --sync-timeout-periods`), so a stall is counted as
    /// missed cycles instead of ending the run. Allowed 1–[`MAX_SYNC_TIMEOUT_PERIODS`].
    pub fn set_sync_timeout_periods(&mut self, periods: u32) -> Result<(), DriveSimError> {
        if !(1..=MAX_SYNC_TIMEOUT_PERIODS).contains(&periods) {
            return Err(DriveSimError::SyncTimeout(periods));
        }
        self.sync_timeout_periods = periods;
        Ok(())
    }

    /// The SYNC-loss timeout [SYNC periods].
    pub fn sync_timeout_periods(&self) -> u32 {
        self.sync_timeout_periods
    }

    // ---- injection ---------------------------------------------------------------------

    /// Injected drive fault: EMCY `code` (Elmo code in byte 3 for 0xFF00) and the fault
    /// reaction of 0x605E.
    pub fn inject_fault(&mut self, now_us: u64, code: u16, elmo_code: u8) {
        self.advance(now_us);
        self.raise_fault(code, [0, elmo_code, 0, 0, 0]);
        self.update();
    }
    /// Drop (`true`) or resume sending TPDOs.
    pub fn set_drop_tpdo(&mut self, on: bool) {
        self.inj.drop_tpdo = on;
    }
    /// Delay every TPDO by `delay_us` (0 = none).
    pub fn set_delay_tpdo_us(&mut self, delay_us: u64) {
        self.inj.delay_tpdo_us = delay_us;
    }
    /// Stop (`true`) or resume the heartbeat producer.
    pub fn set_heartbeat_stopped(&mut self, on: bool) {
        self.inj.heartbeat_stopped = on;
    }
    /// Enter (`true`) or leave bus-off: no frames in or out; entering triggers the 0x6007
    /// reaction, leaving sends EMCY 0x8140.
    pub fn set_bus_off(&mut self, now_us: u64, on: bool) {
        self.advance(now_us);
        if on && !self.inj.bus_off {
            self.inj.bus_off = true;
            self.out.clear();
            self.comm_error(None);
        } else if !on && self.inj.bus_off {
            self.inj.bus_off = false;
            self.add_error(emcy::BUS_OFF_RECOVERED, [0; 5]);
        }
        self.update();
    }

    // ---- inputs ------------------------------------------------------------------------

    /// Power the drive on at `now_us`: boot-up message, pre-operational, 402 transitions 0/1.
    pub fn power_on(&mut self, now_us: u64) {
        self.now_us = now_us;
        self.reset_application(now_us);
    }

    fn reset_application(&mut self, now_us: u64) {
        self.od.restore_defaults(0x0000, 0xFFFF);
        self.errors.clear();
        self.set_state(State402::NotReadyToSwitchOn, 0);
        self.power = Power::Off;
        self.close_brake();
        self.set_state(State402::SwitchOnDisabled, 1);
        self.prev_cw = 0;
        self.reset_communication(now_us);
    }

    fn reset_communication(&mut self, now_us: u64) {
        self.od.restore_defaults(0x1000, 0x1FFF);
        self.sdo.reset();
        self.rpdo = Default::default();
        self.tpdo = Default::default();
        self.last_sync_us = None;
        self.sync_lost = false;
        self.missed_setpoints = 0;
        self.emcy_queue.clear();
        self.rebuild_consumers();
        self.nmt = NmtState::BootUp;
        self.send(0x700 + u32::from(self.node), &[0x00]); // boot-up
        self.set_nmt(NmtState::PreOperational);
        let hb = self.od.int(0x1017, 0) as u64;
        self.next_hb_us = now_us + hb * 1000;
        self.refresh_live();
    }

    /// Handle a frame received at `now_us`.
    pub fn on_frame(&mut self, now_us: u64, f: &Frame) {
        self.advance(now_us);
        if self.inj.bus_off || f.extended || f.rtr || self.nmt == NmtState::BootUp {
            return;
        }
        let id = f.id;
        let node = u32::from(self.node);
        let data = f.payload();
        if id == 0x000 {
            if data.len() >= 2 && (data[1] == 0 || u32::from(data[1]) == node) {
                self.nmt_command(data[0]);
            }
        } else if id == (self.od.int(0x1005, 0) as u32 & 0x7FF) && self.nmt != NmtState::Stopped {
            self.on_sync();
        } else if id == 0x600 + node {
            if matches!(self.nmt, NmtState::PreOperational | NmtState::Operational) {
                let mut sdo = std::mem::take(&mut self.sdo);
                let r = sdo.on_request(now_us, data, self);
                self.sdo = sdo;
                if let Some(resp) = r {
                    self.send(0x580 + node, &resp);
                }
            }
        } else if (0x701..=0x77F).contains(&id) && !data.is_empty() {
            self.on_heartbeat((id - 0x700) as u8, data[0]);
        } else if self.nmt == NmtState::Operational {
            for k in 0..4 {
                let cob = self.od.int(0x1400 + k as u16, 1) as u32;
                if cob & 0x8000_0000 == 0 && (cob & 0x7FF) == id {
                    self.on_rpdo(k, data);
                }
            }
        }
        self.after_input();
    }

    /// Advance the drive's own clock to `now_us`: heartbeats, consumer and SYNC timeouts,
    /// SDO timeouts, inhibit times, brake timing, delayed TPDOs.
    pub fn poll(&mut self, now_us: u64) {
        self.advance(now_us);
        if self.nmt == NmtState::BootUp {
            return;
        }
        let hb_ms = self.od.int(0x1017, 0) as u64;
        if hb_ms > 0 && now_us >= self.next_hb_us {
            if !self.inj.heartbeat_stopped {
                self.send(0x700 + u32::from(self.node), &[self.nmt.code()]);
            }
            self.next_hb_us += hb_ms * 1000;
            if self.next_hb_us <= now_us {
                self.next_hb_us = now_us + hb_ms * 1000;
            }
        }
        if !self.inj.bus_off {
            for i in 0..4 {
                let c = &self.consumers[i];
                if let (Some(last), false, true) = (c.last_us, c.timed_out, c.time_ms > 0) {
                    if now_us.saturating_sub(last) > u64::from(c.time_ms) * 1000 {
                        self.consumers[i].timed_out = true;
                        self.comm_error(Some(emcy::HEARTBEAT));
                    }
                }
            }
        }
        let period = self.od.int(0x1006, 0) as u64;
        if let (NmtState::Operational, Some(last), false) =
            (self.nmt, self.last_sync_us, self.sync_lost)
        {
            if period > 0
                && now_us.saturating_sub(last) > u64::from(self.sync_timeout_periods) * period
            {
                self.sync_lost = true;
                self.comm_error(Some(emcy::COMMUNICATION));
            }
        }
        if self.nmt == NmtState::Operational {
            for k in 0..4 {
                let timer_ms = self.od.int(0x1400 + k as u16, 5) as u64;
                let r = &self.rpdo[k];
                if let (Some(last), false, true) = (r.last_rx_us, r.deadline_missed, timer_ms > 0) {
                    if now_us.saturating_sub(last) > timer_ms * 1000 {
                        self.rpdo[k].deadline_missed = true;
                        self.comm_error(Some(emcy::RPDO_TIMEOUT));
                    }
                }
            }
        }
        if let Some(resp) = self.sdo.poll(now_us) {
            self.send(0x580 + u32::from(self.node), &resp);
        }
        self.after_input();
    }

    // ---- internals ---------------------------------------------------------------------

    fn advance(&mut self, now_us: u64) {
        self.now_us = self.now_us.max(now_us);
        // Delayed TPDOs whose time has come leave first, before anything of this instant.
        while let Some((t, _)) = self.inj.delayed.front() {
            if *t > self.now_us {
                break;
            }
            let (_, f) = self.inj.delayed.pop_front().unwrap_or_default();
            if !self.inj.bus_off {
                self.out.push(f);
            }
        }
    }

    fn after_input(&mut self) {
        self.update();
        self.flush_emcy();
        self.check_event_tpdos();
    }

    fn send(&mut self, id: u32, data: &[u8]) {
        if !self.inj.bus_off {
            self.out.push(frame(id, data));
        }
    }

    fn send_tpdo(&mut self, id: u32, data: &[u8]) {
        if self.inj.drop_tpdo || self.inj.bus_off {
            return;
        }
        let f = frame(id, data);
        if self.inj.delay_tpdo_us > 0 {
            self.inj
                .delayed
                .push_back((self.now_us + self.inj.delay_tpdo_us, f));
        } else {
            self.out.push(f);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sdo(d: &mut Drive, t: u64, p: [u8; 8]) {
        d.on_frame(t, &Frame::new(0x600 + u32::from(d.node), &p).unwrap());
    }

    /// EMCY 0x8100 (communication error: SYNC lost) among the frames sent so far.
    fn sync_lost_emcy(d: &mut Drive) -> bool {
        let mut out = Vec::new();
        d.drain_frames(&mut out);
        out.iter()
            .any(|f| f.id == 0x80 + u32::from(d.node) && f.payload()[..2] == [0x00, 0x81])
    }

    #[test]
    fn sync_timeout_is_three_periods_unless_widened() {
        for (periods, quiet_until_us, lost_after_us) in [(3u32, 2_900, 3_100), (50, 49_900, 50_100)]
        {
            let mut d = Drive::new(1, DriveParams::default()).unwrap();
            d.commission(0x1006, 0, 1000);
            d.power_on(0);
            if periods != DEFAULT_SYNC_TIMEOUT_PERIODS {
                d.set_sync_timeout_periods(periods).unwrap();
            }
            assert_eq!(d.sync_timeout_periods(), periods);
            d.on_frame(10, &Frame::new(0x000, &[0x01, 1]).unwrap());
            d.on_frame(1_000, &Frame::new(0x080, &[]).unwrap());
            d.poll(1_000 + quiet_until_us);
            assert!(!sync_lost_emcy(&mut d), "{periods} periods: lost too early");
            d.poll(1_000 + lost_after_us);
            assert!(sync_lost_emcy(&mut d), "{periods} periods: not lost");
        }
        let mut d = Drive::new(1, DriveParams::default()).unwrap();
        for bad in [0, MAX_SYNC_TIMEOUT_PERIODS + 1] {
            let e = d.set_sync_timeout_periods(bad).unwrap_err().to_string();
            assert!(e.contains("allowed 1–10000 periods"), "{e}");
        }
        assert_eq!(d.sync_timeout_periods(), 3);
    }

    #[test]
    fn shutdown_from_switch_on_disabled() {
        let mut d = Drive::new(1, DriveParams::default()).unwrap();
        d.power_on(0);
        sdo(&mut d, 0, [0x2B, 0x40, 0x60, 0, 0x06, 0, 0, 0]);
        let mut out = Vec::new();
        d.drain_frames(&mut out);
        assert_eq!(
            d.state(),
            State402::ReadyToSwitchOn,
            "{out:?} {:?}",
            d.take_events()
        );
    }
}

#[cfg(test)]
mod reaction_tests {
    use super::*;

    fn enabled(abort_option: i16) -> Drive {
        let mut d = Drive::new(1, DriveParams::default()).unwrap();
        d.power_on(0);
        let w = |d: &mut Drive, p: [u8; 8]| d.on_frame(0, &Frame::new(0x601, &p).unwrap());
        let o = abort_option.to_le_bytes();
        w(&mut d, [0x2B, 0x07, 0x60, 0, o[0], o[1], 0, 0]);
        w(&mut d, [0x2F, 0x60, 0x60, 0, 10, 0, 0, 0]);
        d.on_frame(0, &Frame::new(0x000, &[0x01, 0x01]).unwrap());
        for cw in [0x06u8, 0x07, 0x0F] {
            w(&mut d, [0x2B, 0x40, 0x60, 0, cw, 0, 0, 0]);
        }
        assert_eq!(d.state(), State402::OperationEnabled);
        d
    }

    #[test]
    fn abort_connection_options_on_nmt_stop() {
        // CiA 402 0x6007: 0 no action, 1 fault, 2 disable voltage, 3 quick stop.
        for (opt, want) in [
            (0, State402::OperationEnabled),
            (1, State402::FaultReactionActive),
            (2, State402::SwitchOnDisabled),
            (3, State402::QuickStopActive),
        ] {
            let mut d = enabled(opt);
            d.on_frame(1000, &Frame::new(0x000, &[0x02, 0x00]).unwrap());
            assert_eq!(d.state(), want, "0x6007 = {opt}");
            assert_eq!(d.nmt_state(), NmtState::Stopped);
            if opt != 0 {
                d.poll(1000 + 20_000);
                assert!(
                    d.brake_locked(),
                    "0x6007 = {opt}: braked after the engage delay"
                );
            }
        }
    }

    #[test]
    fn quick_stop_ramp_follows_0x6087_until_the_brake_locks() {
        let mut d = enabled(3);
        d.on_frame(
            0,
            &Frame::new(0x601, &[0x2B, 0x71, 0x60, 0, 0xE8, 0x03, 0, 0]).unwrap(),
        ); // 1000 ‰
        d.poll(0);
        assert_eq!(d.torque_permille(), 1000.0);
        d.on_frame(
            0,
            &Frame::new(0x601, &[0x2B, 0x40, 0x60, 0, 0x02, 0, 0, 0]).unwrap(),
        ); // quick stop
        assert_eq!(d.state(), State402::QuickStopActive);
        d.poll(10_000);
        assert!(
            (d.torque_permille() - 900.0).abs() < 1e-9,
            "{}",
            d.torque_permille()
        ); // 10000 ‰/s × 10 ms
        assert!(!d.brake_locked());
        d.poll(20_000);
        assert!(d.brake_locked());
        assert_eq!(d.torque_permille(), 0.0);
        // 0x605A = 6: stays in quick stop active; enable operation (16) brings it back.
        d.on_frame(
            20_000,
            &Frame::new(0x601, &[0x2B, 0x40, 0x60, 0, 0x0F, 0, 0, 0]).unwrap(),
        );
        assert_eq!(d.state(), State402::OperationEnabled);
    }

    #[test]
    fn enabling_requires_cst() {
        let mut d = Drive::new(2, DriveParams::default()).unwrap();
        d.power_on(0);
        for cw in [0x06u8, 0x07, 0x0F] {
            d.on_frame(
                0,
                &Frame::new(0x602, &[0x2B, 0x40, 0x60, 0, cw, 0, 0, 0]).unwrap(),
            );
        }
        assert_eq!(
            d.state(),
            State402::SwitchedOn,
            "no mode: operation enable refused"
        );
        assert!(d.brake_locked());
        let bad = DriveParams {
            efficiency: 1.5,
            ..DriveParams::default()
        };
        let e = Drive::new(1, bad).unwrap_err().to_string();
        assert!(e.contains("efficiency") && e.contains("(0, 1]"), "{e}");
        assert!(Drive::new(0, DriveParams::default())
            .unwrap_err()
            .to_string()
            .contains("1–127"));
    }
}
