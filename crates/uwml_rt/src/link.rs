//! The boundary between the cyclic loop and the CANopen master: what one cycle needs from the
//! drives. The implementation over `uwml_canopen`'s sans-I/O master and a `CanBus` is
//! [`crate::canopen_link::CanopenLink`]; the loop only sees this trait, so it is tested with a
//! scripted link as well.

use std::time::Instant;

use uwml_can::Frame;
use uwml_core::math::Vec3;

use crate::supervisor::{DriveState, SafetyAction};

/// The link failed in a way the loop cannot continue from (boot, or a lost connection).
#[derive(Clone, Debug, PartialEq)]
pub enum LinkError {
    /// The bus connection is gone (the hub died, the interface went away).
    Disconnected(String),
    /// Anything else, with a message naming the node and object where there is one.
    Other(String),
}

impl std::fmt::Display for LinkError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinkError::Disconnected(s) => write!(f, "bus disconnected: {s}"),
            LinkError::Other(s) => f.write_str(s),
        }
    }
}

impl std::error::Error for LinkError {}

/// What the drives reported in the current cycle (after unit conversion).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Feedback {
    /// Every drive's TPDO1 of this SYNC arrived.
    pub complete: bool,
    /// No drive's synchronous TPDO of this SYNC arrived.
    pub none_received: bool,
    /// Joint positions [rad] (the last received where incomplete).
    pub q: Vec3,
    /// Joint velocities [rad/s].
    pub dq: Vec3,
    /// Each drive's state from its last statusword.
    pub drives: [DriveState; 3],
    /// An EMCY received this cycle (node, code), resets excluded.
    pub emcy: Option<(u8, u16)>,
    /// A drive heartbeat consumer timed out this cycle (node).
    pub heartbeat_lost: Option<u8>,
    /// Receive time of the last TPDO1 of this SYNC [ns, CLOCK_MONOTONIC], when complete.
    pub last_tpdo_ns: Option<u64>,
}

/// What `--check` read back from one drive.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveCheck {
    /// Node id.
    pub node: u8,
    /// Lines `object: value (expected …) ok|MISMATCH`.
    pub lines: Vec<String>,
    /// All read-backs matched.
    pub ok: bool,
}

/// What the loop asks of the master. All methods are called from the cycle thread.
pub trait DriveLink {
    /// Read back identity, modes and PDO mapping of every drive; moves nothing.
    fn check(&mut self) -> Result<Vec<DriveCheck>, LinkError>;

    /// Boot: NMT, SDO configuration, remap, CiA 402 enable in CST with zero torque... except
    /// that zero torque drops the leg: `hold_tau` gives the torque to command from the moment
    /// each drive is enabled (gravity at the measured pose). Returns the measured pose [rad].
    fn boot(&mut self, hold_tau: &dyn Fn(&Vec3) -> Vec3) -> Result<Vec3, LinkError>;

    /// Start cycle `k` at `now_us` [µs on the master's clock]: send SYNC (and the master's
    /// heartbeat when due, unless `heartbeat_enabled` is false).
    fn start_cycle(
        &mut self,
        k: u64,
        now_us: u64,
        heartbeat_enabled: bool,
    ) -> Result<(), LinkError>;

    /// Process received frames until every TPDO1 of this SYNC is in (returns true) or
    /// `deadline` passes (false).
    fn collect(&mut self, deadline: Instant) -> Result<bool, LinkError>;

    /// This cycle's feedback.
    fn feedback(&self) -> Feedback;

    /// Send this cycle's RPDOs: the command as a controlword (Control/HoldLast: enable
    /// operation; QuickStop: quick stop) and the torque [N·m].
    fn send(&mut self, command: SafetyAction, tau: &Vec3) -> Result<(), LinkError>;

    /// Hand every frame sent or received since the last call to `f(time_us, frame, sent)`
    /// (bus log and bus-load accounting). Must not allocate.
    fn drain_frames(&mut self, f: &mut dyn FnMut(u64, &Frame, bool));

    /// Worst-case wire time of this cycle's RPDOs [µs] (for the late-send check).
    fn rpdo_wire_us(&self) -> u32;

    /// Leave the drives braked: quick stop / disable, NMT pre-operational. Best effort.
    fn shutdown(&mut self) -> Result<(), LinkError>;

    /// When the last SYNC of the boot was sent [ns, CLOCK_MONOTONIC], so the cyclic phase
    /// continues the SYNC train without a gap (a gap of 3 periods stops the drives).
    fn last_sync_ns(&self) -> Option<u64> {
        None
    }

    /// SYNCs produced during the boot: cycle k of the cyclic phase is the drives' cycle
    /// `k + sync_offset()` (their count of SYNCs, from 0).
    fn sync_offset(&self) -> u64;

    /// The drives' heartbeat consumer time as the master sees it [ms] (for the report's bound).
    fn drive_heartbeat_timeout_ms(&self) -> u32;
}
