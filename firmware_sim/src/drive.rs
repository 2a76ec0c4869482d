//! One simulated Elmo Gold Twitter: CiA 301 (NMT, heartbeat, SDO, SYNC, PDO, EMCY) and CiA 402
//! (power state machine, cyclic synchronous torque, quick stop, fault reaction, 0x6007) with a
//! holding brake, as a sans-I/O state machine.
//!
//! Time and received frames go in ([`Drive::on_frame`], [`Drive::poll`]); frames to send come
//! out ([`Drive::drain_frames`]); the physics reads the joint torque and the brake
//! ([`Drive::joint_torque_nm`], [`Drive::brake_locked`]) and writes the measured joint state
//! ([`Drive::set_feedback`]). Nothing here reads a clock, so a run is replayable.
//!
//! Order at SYNC k (CANOPEN.md "Timing semantics"): the RPDOs latched before SYNC k are
//! applied, the drive's output for [t_k, t_k+1] is fixed, then the synchronous TPDOs are
//! sampled from the feedback of t_k and sent.

use std::collections::VecDeque;

use uwml_can::Frame;

use crate::cia402::{statusword_bits, transition, Command, State402};
use crate::od::{decode_int, Access, ObjectDictionary};
use crate::sdo::{abort, OdAccess, SdoServer};

/// Scaling and hardware of one joint's drive train (configuration, not state).
///
/// Joint torque = `gear_ratio × efficiency × kt_nm_per_a × I`, with the motor current
/// `I = 0x6071 / 1000 × 0x6075 / 1000` [A]: on the Gold line the torque per mille is relative to
/// the rated current (CANOPEN.md, "Elmo particulars"). The defaults are the committed bench file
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
        DriveParams {
            gear_ratio: b.drive.gear_ratio,
            efficiency: b.drive.efficiency,
            kt_nm_per_a: b.drive.motor_kt_nm_per_a,
            rated_current_ma: (b.drive.rated_current_a * 1000.0).round() as u32,
            peak_current_a: b.drive.peak_current_a,
            position_counts_per_joint_rev: b.sensor.position_counts_per_joint_rev,
            velocity_counts_per_joint_rev: b.sensor.velocity_counts_per_motor_rev
                * b.drive.gear_ratio,
        }
    }

    /// Check every field; the error names the field, its unit and the allowed range.
    pub fn validate(&self) -> Result<(), String> {
        let check = |name: &str, v: f64, unit: &str, ok: bool, range: &str| {
            if v.is_finite() && ok {
                Ok(())
            } else {
                Err(format!(
                    "drive parameter {name} = {v} {unit}: allowed {range}"
                ))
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

/// NMT states (CiA 301) with their heartbeat codes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NmtState {
    /// Initialising (before the boot-up message).
    Initialising,
    /// Pre-operational (0x7F): SDO, no PDO.
    PreOperational,
    /// Operational (0x05): SDO and PDO.
    Operational,
    /// Stopped (0x04): NMT and heartbeat only.
    Stopped,
}

impl NmtState {
    /// The state byte of the heartbeat.
    pub fn code(self) -> u8 {
        match self {
            NmtState::Initialising => 0x00,
            NmtState::PreOperational => 0x7F,
            NmtState::Operational => 0x05,
            NmtState::Stopped => 0x04,
        }
    }
}

/// EMCY error codes the drive raises (CiA 301 / CiA 402 classes).
pub mod emcy {
    /// Communication error (SYNC lost).
    pub const COMMUNICATION: u16 = 0x8100;
    /// Recovered from bus-off.
    pub const BUS_OFF_RECOVERED: u16 = 0x8140;
    /// Heartbeat or life guard error.
    pub const HEARTBEAT: u16 = 0x8130;
    /// PDO not processed because of a length error.
    pub const PDO_LENGTH: u16 = 0x8210;
    /// RPDO timeout (missed setpoints beyond 0x2F75, or the RPDO event timer).
    pub const RPDO_TIMEOUT: u16 = 0x8250;
    /// Elmo-specific (Elmo code in byte 3): the default injected drive fault.
    pub const ELMO: u16 = 0xFF00;
}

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
    Nmt { t_us: u64, state: NmtState },
    /// CiA 402 transition with its standard number.
    Transition { t_us: u64, number: u8, to: State402 },
    /// An EMCY was raised (code; 0 = reset).
    Emcy { t_us: u64, code: u16 },
    /// The brake locked the joint.
    BrakeLocked { t_us: u64 },
    /// The brake freed the joint.
    BrakeFreed { t_us: u64 },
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

/// The drives' default SYNC-loss timeout [SYNC periods] (CANOPEN.md).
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
    pub fn new(node_id: u8, params: DriveParams) -> Result<Drive, String> {
        if !(1..=127).contains(&node_id) {
            return Err(format!("node id {node_id}: allowed 1–127"));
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
            nmt: NmtState::Initialising,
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
    /// the default 3 is CANOPEN.md's. A timing measurement on a host that stalls for tens of ms
    /// widens it (bench profile, `uwml plant --sync-timeout-periods`), so a stall is counted as
    /// missed cycles instead of ending the run. Allowed 1–[`MAX_SYNC_TIMEOUT_PERIODS`].
    pub fn set_sync_timeout_periods(&mut self, periods: u32) -> Result<(), String> {
        if !(1..=MAX_SYNC_TIMEOUT_PERIODS).contains(&periods) {
            return Err(format!(
                "SYNC timeout {periods} periods: allowed 1–{MAX_SYNC_TIMEOUT_PERIODS} periods"
            ));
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
        self.nmt = NmtState::Initialising;
        self.send(0x700 + u32::from(self.node), &[0x00]); // boot-up
        self.set_nmt(NmtState::PreOperational);
        let hb = self.od.int(0x1017, 0) as u64;
        self.next_hb_us = now_us + hb * 1000;
        self.refresh_live();
    }

    /// Handle a frame received at `now_us`.
    pub fn on_frame(&mut self, now_us: u64, f: &Frame) {
        self.advance(now_us);
        if self.inj.bus_off || f.extended || f.rtr || self.nmt == NmtState::Initialising {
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
        if self.nmt == NmtState::Initialising {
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

    fn set_nmt(&mut self, s: NmtState) {
        if self.nmt != s {
            self.nmt = s;
            self.events.push(DriveEvent::Nmt {
                t_us: self.now_us,
                state: s,
            });
        }
    }

    fn nmt_command(&mut self, cs: u8) {
        match cs {
            0x01 => self.set_nmt(NmtState::Operational),
            0x02 => {
                self.set_nmt(NmtState::Stopped);
                self.comm_error(None);
            }
            0x80 => {
                self.set_nmt(NmtState::PreOperational);
                self.comm_error(None);
            }
            0x81 => {
                let now = self.now_us;
                self.reset_application(now);
            }
            0x82 => {
                self.comm_error(None);
                let now = self.now_us;
                self.reset_communication(now);
            }
            _ => {}
        }
    }

    fn rebuild_consumers(&mut self) {
        for i in 0..4 {
            let v = self.od.int(0x1016, i as u8 + 1) as u32;
            self.consumers[i] = Consumer {
                node: ((v >> 16) & 0x7F) as u8,
                time_ms: (v & 0xFFFF) as u16,
                last_us: None,
                timed_out: false,
            };
        }
    }

    fn on_heartbeat(&mut self, node: u8, state: u8) {
        for i in 0..4 {
            let c = &mut self.consumers[i];
            // Monitoring starts with the first heartbeat (not the boot-up message, CiA 301).
            if c.time_ms > 0 && c.node == node && state != 0x00 {
                c.last_us = Some(self.now_us);
                if c.timed_out {
                    c.timed_out = false;
                    self.clear_error(emcy::HEARTBEAT);
                }
            }
        }
    }

    fn on_sync(&mut self) {
        let now = self.now_us;
        self.last_sync_us = Some(now);
        if self.sync_lost {
            self.sync_lost = false;
            self.clear_error(emcy::COMMUNICATION);
        }
        if self.nmt != NmtState::Operational {
            return;
        }
        // 1. Apply the RPDOs latched before this SYNC (only the newest one is buffered).
        let mut got_setpoint = false;
        let mut sync_rpdo_configured = false;
        for k in 0..4 {
            let cob = self.od.int(0x1400 + k as u16, 1) as u32;
            if cob & 0x8000_0000 == 0 && self.od.int(0x1400 + k as u16, 2) == 1 {
                sync_rpdo_configured = true;
            }
            if let Some(data) = self.rpdo[k].latched.take() {
                got_setpoint = true;
                self.apply_rpdo(k, &data);
            }
        }
        // 0x2F75: missed synchronous setpoints tolerated in operation enabled.
        if self.state == State402::OperationEnabled && sync_rpdo_configured {
            if got_setpoint {
                self.missed_setpoints = 0;
            } else {
                self.missed_setpoints += 1;
                let tol = self.od.int(0x2F75, 0) as u32;
                if tol > 0 && self.missed_setpoints == tol + 1 {
                    self.comm_error(Some(emcy::RPDO_TIMEOUT));
                }
            }
        } else {
            self.missed_setpoints = 0;
        }
        // 2. The output for [t_k, t_k+1].
        self.update();
        // 3. Sample and send the synchronous TPDOs.
        self.refresh_live();
        for k in 0..4 {
            let cob = self.od.int(0x1800 + k as u16, 1) as u32;
            let ttype = self.od.int(0x1800 + k as u16, 2) as u32;
            if cob & 0x8000_0000 != 0 || !(1..=240).contains(&ttype) {
                continue;
            }
            self.tpdo[k].sync_counter += 1;
            if self.tpdo[k].sync_counter >= ttype {
                self.tpdo[k].sync_counter = 0;
                let data = self.pack_tpdo(k);
                self.tpdo[k].last_sent_us = Some(now);
                self.tpdo[k].last_data = Some(data.clone());
                self.send_tpdo(cob & 0x7FF, &data);
            }
        }
    }

    fn mapping(&self, map_index: u16) -> Vec<(u16, u8, u8)> {
        let n = self.od.int(map_index, 0).clamp(0, 8) as u8;
        (1..=n)
            .map(|s| {
                let v = self.od.int(map_index, s) as u32;
                ((v >> 16) as u16, (v >> 8) as u8, v as u8)
            })
            .collect()
    }

    fn pack_tpdo(&mut self, k: usize) -> Vec<u8> {
        let mut data = Vec::with_capacity(8);
        for (idx, sub, bits) in self.mapping(0x1A00 + k as u16) {
            let n = usize::from(bits / 8);
            let v = self
                .od
                .get(idx, sub)
                .map(|e| e.value.clone())
                .unwrap_or_default();
            let mut b = v;
            b.resize(n, 0);
            data.extend_from_slice(&b);
        }
        data.truncate(8);
        data
    }

    fn on_rpdo(&mut self, k: usize, data: &[u8]) {
        let need: usize = self
            .mapping(0x1600 + k as u16)
            .iter()
            .map(|m| usize::from(m.2 / 8))
            .sum();
        if data.len() < need {
            self.add_error(emcy::PDO_LENGTH, [0; 5]);
            return;
        }
        self.rpdo[k].last_rx_us = Some(self.now_us);
        if self.rpdo[k].deadline_missed {
            self.rpdo[k].deadline_missed = false;
            self.clear_error(emcy::RPDO_TIMEOUT);
        }
        if self.od.int(0x1400 + k as u16, 2) == 1 {
            // Synchronous: executed at the next SYNC; a newer one silently replaces it.
            self.rpdo[k].latched = Some(data.to_vec());
        } else {
            self.apply_rpdo(k, data);
        }
    }

    fn apply_rpdo(&mut self, k: usize, data: &[u8]) {
        let mut pos = 0;
        for (idx, sub, bits) in self.mapping(0x1600 + k as u16) {
            let n = usize::from(bits / 8);
            if pos + n > data.len() {
                break;
            }
            let bytes = data[pos..pos + n].to_vec();
            pos += n;
            // A value the drive refuses (e.g. an unsupported mode) is ignored, as over SDO.
            let _ = self.write_object(idx, sub, &bytes);
        }
    }

    fn check_event_tpdos(&mut self) {
        if self.nmt != NmtState::Operational {
            return;
        }
        self.refresh_live();
        let now = self.now_us;
        for k in 0..4 {
            let cob = self.od.int(0x1800 + k as u16, 1) as u32;
            let ttype = self.od.int(0x1800 + k as u16, 2);
            if cob & 0x8000_0000 != 0 || !(ttype == 254 || ttype == 255) {
                continue;
            }
            let data = self.pack_tpdo(k);
            let inhibit_us = self.od.int(0x1800 + k as u16, 3) as u64 * 100;
            let timer_us = self.od.int(0x1800 + k as u16, 5) as u64 * 1000;
            let t = &self.tpdo[k];
            let changed = t.last_data.as_deref() != Some(&data[..]);
            let timer_due = timer_us > 0 && t.last_sent_us.is_none_or(|l| now >= l + timer_us);
            let inhibited = inhibit_us > 0 && t.last_sent_us.is_some_and(|l| now < l + inhibit_us);
            if (changed || timer_due) && !inhibited {
                self.tpdo[k].last_sent_us = Some(now);
                self.tpdo[k].last_data = Some(data.clone());
                self.send_tpdo(cob & 0x7FF, &data);
            }
        }
    }

    fn refresh_live(&mut self) {
        let pos = self.position_counts(self.q_rad);
        let vel = self.velocity_counts(self.dq_rad_s);
        self.od.set_int(0x6064, 0, i64::from(pos));
        self.od.set_int(0x606C, 0, i64::from(vel));
        let t = self.torque_permille.round() as i64;
        self.od.set_int(0x6077, 0, t);
        self.od.set_int(0x6078, 0, t);
        self.od.set_int(0x6041, 0, i64::from(self.statusword()));
        self.od.set_int(0x1001, 0, i64::from(self.error_register()));
    }

    fn error_register(&self) -> u8 {
        let mut r = 0u8;
        for &c in &self.errors {
            r |= 0x01;
            r |= match c >> 12 {
                0x2 => 0x02,
                0x3 => 0x04,
                0x4 => 0x08,
                0x8 => 0x10,
                0xF => 0x80,
                _ => 0,
            };
        }
        r
    }

    fn add_error(&mut self, code: u16, mfr: [u8; 5]) {
        if !self.errors.contains(&code) {
            self.errors.push(code);
        }
        // 0x1003: newest first, at most 8; sub0 is the count.
        let n = (self.od.int(0x1003, 0) as u8).min(7);
        for s in (1..=n).rev() {
            let v = self.od.int(0x1003, s);
            self.od.set_int(0x1003, s + 1, v);
        }
        self.od.set_int(0x1003, 1, i64::from(code));
        self.od.set_int(0x1003, 0, i64::from(n + 1));
        self.od.set_int(0x603F, 0, i64::from(code));
        let reg = self.error_register();
        self.od.set_int(0x1001, 0, i64::from(reg));
        let c = code.to_le_bytes();
        self.queue_emcy([c[0], c[1], reg, mfr[0], mfr[1], mfr[2], mfr[3], mfr[4]]);
        self.events.push(DriveEvent::Emcy {
            t_us: self.now_us,
            code,
        });
    }

    fn clear_error(&mut self, code: u16) {
        let before = self.errors.len();
        self.errors.retain(|&c| c != code);
        if before != self.errors.len() && self.errors.is_empty() {
            self.od.set_int(0x603F, 0, 0);
            self.queue_emcy([0; 8]);
            self.events.push(DriveEvent::Emcy {
                t_us: self.now_us,
                code: 0,
            });
        }
    }

    fn queue_emcy(&mut self, payload: [u8; 8]) {
        if matches!(self.nmt, NmtState::PreOperational | NmtState::Operational) {
            self.emcy_queue.push_back(payload);
        }
    }

    fn flush_emcy(&mut self) {
        let cob = self.od.int(0x1014, 0) as u32;
        let inhibit_us = self.od.int(0x1015, 0) as u64 * 100;
        while let Some(p) = self.emcy_queue.front().copied() {
            if cob & 0x8000_0000 != 0 {
                self.emcy_queue.clear();
                return;
            }
            if inhibit_us > 0
                && self
                    .emcy_last_us
                    .is_some_and(|l| self.now_us < l + inhibit_us)
            {
                return;
            }
            self.emcy_queue.pop_front();
            self.emcy_last_us = Some(self.now_us);
            self.send(cob & 0x7FF, &p);
        }
    }

    /// A communication fault (lost heartbeat, SYNC, setpoints; NMT stop; bus-off): EMCY
    /// `code` if given, then the 0x6007 reaction.
    fn comm_error(&mut self, code: Option<u16>) {
        if let Some(c) = code {
            self.add_error(c, [0; 5]);
        }
        match self.od.int(0x6007, 0) {
            1 => {
                if matches!(
                    self.state,
                    State402::ReadyToSwitchOn
                        | State402::SwitchedOn
                        | State402::OperationEnabled
                        | State402::QuickStopActive
                ) {
                    self.enter_fault_reaction();
                }
            }
            2 => self.command(Command::DisableVoltage),
            3 => self.command(Command::QuickStop),
            _ => {}
        }
    }

    fn raise_fault(&mut self, code: u16, mfr: [u8; 5]) {
        self.add_error(code, mfr);
        if !matches!(self.state, State402::Fault | State402::FaultReactionActive) {
            self.enter_fault_reaction();
        }
    }

    fn enter_fault_reaction(&mut self) {
        let from_torque = self.torque_permille;
        let was_powered = self.power != Power::Off;
        self.set_state(State402::FaultReactionActive, 13);
        self.close_brake();
        let option = self.od.int(0x605E, 0);
        self.power = if was_powered && option != 0 {
            Power::Ramp {
                from_permille: from_torque,
                t0_us: self.now_us,
            }
        } else {
            Power::Off
        };
    }

    fn command(&mut self, cmd: Command) {
        let Some((n, to)) = transition(self.state, cmd) else {
            return;
        };
        if to == State402::OperationEnabled && self.od.int(0x6061, 0) != 10 {
            return; // only CST is simulated: enabling without it is refused
        }
        let from = self.state;
        let torque = self.torque_permille;
        self.set_state(to, n);
        if to == State402::OperationEnabled {
            self.open_brake();
            self.power = Power::Follow;
            self.missed_setpoints = 0;
        } else if from == State402::OperationEnabled {
            self.close_brake();
            if to == State402::QuickStopActive {
                if self.od.int(0x605A, 0) == 0 {
                    self.power = Power::Off;
                    self.set_state(State402::SwitchOnDisabled, 12);
                } else {
                    self.power = Power::Ramp {
                        from_permille: torque,
                        t0_us: self.now_us,
                    };
                }
            } else {
                self.power = Power::Hold { permille: torque };
            }
        } else if to == State402::SwitchOnDisabled && from == State402::QuickStopActive {
            self.power = Power::Off;
        }
    }

    fn apply_controlword(&mut self, cw: u16) {
        let rising = cw & 0x80 != 0 && self.prev_cw & 0x80 == 0;
        self.prev_cw = cw;
        match self.state {
            State402::Fault => {
                if rising {
                    let had = !self.errors.is_empty();
                    self.errors.clear();
                    self.od.set_int(0x603F, 0, 0);
                    for c in &mut self.consumers {
                        c.timed_out = false;
                    }
                    if had {
                        self.queue_emcy([0; 8]);
                        self.events.push(DriveEvent::Emcy {
                            t_us: self.now_us,
                            code: 0,
                        });
                    }
                    self.set_state(State402::SwitchOnDisabled, 15);
                }
            }
            State402::FaultReactionActive | State402::NotReadyToSwitchOn => {}
            _ => {
                // Bit 7 clear: every such word decodes to one of the five commands.
                if let (0, Some(cmd)) = (cw & 0x80, Command::decode(cw)) {
                    self.command(cmd);
                }
            }
        }
    }

    fn set_state(&mut self, s: State402, number: u8) {
        if self.state != s || number == 0 {
            self.state = s;
            self.events.push(DriveEvent::Transition {
                t_us: self.now_us,
                number,
                to: s,
            });
        }
    }

    fn close_brake(&mut self) {
        if !self.brake.closed_cmd {
            let delay = self.od.int(0x2F90, 0) as u64 * 1000;
            self.brake = Brake {
                closed_cmd: true,
                change_at_us: self.now_us + delay,
            };
        }
    }

    fn open_brake(&mut self) {
        if self.brake.closed_cmd {
            let delay = self.od.int(0x2F91, 0) as u64 * 1000;
            self.brake = Brake {
                closed_cmd: false,
                change_at_us: self.now_us + delay,
            };
        }
    }

    fn torque_limit_permille(&self) -> f64 {
        let rated_ma = self.od.int(0x6075, 0).max(1) as f64;
        let peak = self.params.peak_current_a * 1000.0 / rated_ma * 1000.0;
        (self.od.int(0x6072, 0) as f64)
            .min(self.od.int(0x6073, 0) as f64)
            .min(peak)
    }

    /// Brake timing, automatic transitions and the output torque at `now_us`.
    fn update(&mut self) {
        let now = self.now_us;
        let locked = self.brake.locked(now);
        if locked != self.brake_was_locked {
            self.brake_was_locked = locked;
            self.events.push(if locked {
                DriveEvent::BrakeLocked { t_us: now }
            } else {
                DriveEvent::BrakeFreed { t_us: now }
            });
        }
        let limit = self.torque_limit_permille();
        self.limited = false;
        let torque = match self.power {
            Power::Off => 0.0,
            Power::Follow => {
                let target = self.od.int(0x6071, 0) as f64;
                self.limited = target.abs() > limit;
                target.clamp(-limit, limit)
            }
            Power::Hold { permille } => {
                if locked {
                    self.power = Power::Off;
                    0.0
                } else {
                    permille.clamp(-limit, limit)
                }
            }
            Power::Ramp {
                from_permille,
                t0_us,
            } => {
                if locked {
                    self.power = Power::Off;
                    0.0
                } else {
                    let slope = self.od.int(0x6087, 0) as f64;
                    let mag = (from_permille.abs() - slope * (now - t0_us) as f64 * 1e-6).max(0.0);
                    (mag * from_permille.signum()).clamp(-limit, limit)
                }
            }
        };
        self.torque_permille = torque;
        // Automatic transitions once the reaction has finished (power off).
        if self.power == Power::Off {
            match self.state {
                State402::FaultReactionActive => self.set_state(State402::Fault, 14),
                State402::QuickStopActive if (1..=4).contains(&self.od.int(0x605A, 0)) => {
                    self.set_state(State402::SwitchOnDisabled, 12)
                }
                _ => {}
            }
        }
    }

    /// Validation and side effects of a write to (index, sub) with `data` (already checked for
    /// existence, access and length when it comes from SDO).
    fn write_object(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), u32> {
        let entry = self.od.get(index, sub).ok_or(abort::NO_OBJECT)?;
        let dt = entry.data_type;
        let v = decode_int(dt, data);
        if dt.size().is_some() {
            if let Some(lo) = entry.low {
                if v < lo {
                    return Err(abort::VALUE_TOO_LOW);
                }
            }
            if let Some(hi) = entry.high {
                if v > hi {
                    return Err(abort::VALUE_TOO_HIGH);
                }
            }
        }
        match index {
            0x1003 => {
                if v != 0 {
                    return Err(abort::VALUE_RANGE);
                }
                for s in 1..=8 {
                    self.od.set_int(0x1003, s, 0);
                }
            }
            0x1005 => {
                // This drive consumes SYNC only (bit 30 = producer) with an 11-bit id.
                if v as u32 & 0x6000_0000 != 0 {
                    return Err(abort::VALUE_RANGE);
                }
            }
            0x1014 => {
                if v as u32 & 0x2000_0000 != 0 {
                    return Err(abort::VALUE_RANGE);
                }
            }
            0x1016 => {
                let node = ((v as u32 >> 16) & 0xFF) as u8;
                let time = v as u32 & 0xFFFF;
                if time > 0 {
                    for s in 1..=4u8 {
                        let o = self.od.int(0x1016, s) as u32;
                        if s != sub && (o & 0xFFFF) > 0 && ((o >> 16) & 0xFF) as u8 == node {
                            return Err(abort::PARAM_INCOMPATIBLE);
                        }
                    }
                }
            }
            0x1017 => {
                self.next_hb_us = self.now_us + v as u64 * 1000;
            }
            0x1400..=0x1403 | 0x1800..=0x1803 => self.check_pdo_comm(index, sub, v)?,
            0x1600..=0x1603 | 0x1A00..=0x1A03 => self.check_pdo_map(index, sub, v)?,
            0x6060 => {
                let supported = self.od.int(0x6502, 0) as u32;
                let ok = v == 0 || ((1..=32).contains(&v) && supported & (1 << (v - 1)) != 0);
                if !ok {
                    return Err(abort::VALUE_RANGE);
                }
                if self.state == State402::OperationEnabled && v != self.od.int(0x6061, 0) {
                    return Err(abort::DEVICE_STATE);
                }
            }
            0x6075 | 0x6076 => {
                if v <= 0 {
                    return Err(abort::VALUE_TOO_LOW);
                }
            }
            0x2F01 => {
                if data.len() > 32 {
                    return Err(abort::LENGTH_TOO_HIGH);
                }
            }
            _ => {}
        }
        self.od.set_bytes(index, sub, data);
        match index {
            0x1016 => self.rebuild_consumers(),
            0x6040 => self.apply_controlword(v as u16),
            0x6060 => self.od.set_int(0x6061, 0, v),
            _ => {}
        }
        Ok(())
    }

    fn check_pdo_comm(&self, index: u16, sub: u8, v: i64) -> Result<(), u32> {
        let is_tpdo = index >= 0x1800;
        let valid = self.od.int(index, 1) as u32 & 0x8000_0000 == 0;
        match sub {
            1 => {
                let new = v as u32;
                if new & 0x2000_0000 != 0 {
                    return Err(abort::VALUE_RANGE); // 29-bit PDOs not supported
                }
                let old = self.od.int(index, 1) as u32;
                // The CAN-ID of a valid PDO may not change: invalidate it first (CiA 301).
                if valid && new & 0x8000_0000 == 0 && (new & 0x7FF) != (old & 0x7FF) {
                    return Err(abort::VALUE_RANGE);
                }
                if new & 0x7FF == 0 {
                    return Err(abort::VALUE_RANGE);
                }
            }
            2 => {
                let ok = if is_tpdo {
                    (1..=240).contains(&v) || v == 254 || v == 255
                } else {
                    matches!(v, 1 | 254 | 255)
                };
                if !ok {
                    return Err(abort::VALUE_RANGE);
                }
            }
            3 => {
                if is_tpdo && valid {
                    return Err(abort::VALUE_RANGE);
                }
            }
            _ => {}
        }
        Ok(())
    }

    fn check_pdo_map(&self, index: u16, sub: u8, v: i64) -> Result<(), u32> {
        let is_tpdo = index >= 0x1A00;
        let comm = if is_tpdo {
            index - 0x1A00 + 0x1800
        } else {
            index - 0x1600 + 0x1400
        };
        if self.od.int(comm, 1) as u32 & 0x8000_0000 == 0 {
            return Err(abort::UNSUPPORTED_ACCESS); // remap only while the PDO is invalid
        }
        if sub == 0 {
            if v > 8 {
                return Err(abort::VALUE_TOO_HIGH);
            }
            let mut bits = 0u32;
            for s in 1..=v as u8 {
                let m = self.od.int(index, s) as u32;
                self.check_map_entry(is_tpdo, m)
                    .map_err(|_| abort::PARAM_INCOMPATIBLE)?;
                bits += m & 0xFF;
            }
            if bits > 64 {
                return Err(abort::MAPPING_TOO_LONG);
            }
        } else {
            if self.od.int(index, 0) != 0 {
                return Err(abort::UNSUPPORTED_ACCESS); // entries change only with sub0 = 0
            }
            if v != 0 {
                self.check_map_entry(is_tpdo, v as u32)?;
            }
        }
        Ok(())
    }

    fn check_map_entry(&self, is_tpdo: bool, m: u32) -> Result<(), u32> {
        let (idx, sub, bits) = ((m >> 16) as u16, (m >> 8) as u8, m & 0xFF);
        let e = self.od.get(idx, sub).ok_or(abort::NO_OBJECT)?;
        let access_ok = if is_tpdo {
            e.access.readable()
        } else {
            e.access.writable()
        };
        if !e.pdo_mappable || !access_ok {
            return Err(abort::NOT_MAPPABLE);
        }
        if e.data_type.size().map(|s| s as u32 * 8) != Some(bits) {
            return Err(abort::PARAM_INCOMPATIBLE);
        }
        Ok(())
    }
}

impl OdAccess for Drive {
    fn sdo_read(&mut self, index: u16, sub: u8) -> Result<Vec<u8>, u32> {
        if !self.od.has_index(index) {
            return Err(abort::NO_OBJECT);
        }
        self.refresh_live();
        let e = self.od.get(index, sub).ok_or(abort::NO_SUB_INDEX)?;
        if !e.access.readable() {
            return Err(abort::WRITE_ONLY);
        }
        Ok(e.value.clone())
    }

    fn sdo_check_write(&mut self, index: u16, sub: u8) -> Result<(), u32> {
        if !self.od.has_index(index) {
            return Err(abort::NO_OBJECT);
        }
        let e = self.od.get(index, sub).ok_or(abort::NO_SUB_INDEX)?;
        match e.access {
            Access::Rw | Access::Wo => Ok(()),
            Access::Ro | Access::Const => Err(abort::READ_ONLY),
        }
    }

    fn sdo_size(&self, index: u16, sub: u8) -> Option<usize> {
        self.od.get(index, sub).and_then(|e| e.data_type.size())
    }

    fn sdo_write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), u32> {
        self.sdo_check_write(index, sub)?;
        let e = self.od.get(index, sub).ok_or(abort::NO_SUB_INDEX)?;
        if let Some(n) = e.data_type.size() {
            if data.len() > n {
                return Err(abort::LENGTH_TOO_HIGH);
            }
            if data.len() < n {
                return Err(abort::LENGTH_TOO_LOW);
            }
        }
        self.write_object(index, sub, data)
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
            let e = d.set_sync_timeout_periods(bad).unwrap_err();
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
        let e = Drive::new(1, bad).unwrap_err();
        assert!(e.contains("efficiency") && e.contains("(0, 1]"), "{e}");
        assert!(Drive::new(0, DriveParams::default())
            .unwrap_err()
            .contains("1–127"));
    }
}
