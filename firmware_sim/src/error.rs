//! The one error type of the simulated drives and `uwml plant`: each variant names the
//! parameter or flag, its unit and what is allowed.

use std::path::PathBuf;

use uwml_can::BusError;

use crate::drive::MAX_SYNC_TIMEOUT_PERIODS;

/// Why a drive, the bus simulator or a run could not be set up or went on.
#[derive(Debug, thiserror::Error)]
pub enum DriveSimError {
    /// A drive-train parameter outside its range.
    #[error("drive parameter {field} = {value} {unit}: allowed {allowed}")]
    DriveParam {
        /// The field of [`crate::DriveParams`].
        field: &'static str,
        /// The value given.
        value: f64,
        /// Its unit ("" for a ratio).
        unit: &'static str,
        /// The allowed range.
        allowed: &'static str,
    },
    /// A node id outside 1–127.
    #[error("node id {0}: allowed 1–127")]
    NodeId(u8),
    /// A SYNC-loss timeout outside 1–[`MAX_SYNC_TIMEOUT_PERIODS`] [SYNC periods].
    #[error("SYNC timeout {0} periods: allowed 1–{max} periods", max = MAX_SYNC_TIMEOUT_PERIODS)]
    SyncTimeout(u32),
    /// Not one to three nodes (`--nodes`).
    #[error("--nodes: {0} nodes given, allowed 1–3 (one per joint)")]
    NodeCount(usize),
    /// A node given twice (`--nodes`).
    #[error("--nodes: node {0} given twice")]
    DuplicateNode(u8),
    /// The truth file could not be created (`--truth`).
    #[error("--truth {}: cannot create: {source}", path.display())]
    TruthCreate {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The truth file could not be written (`--truth`).
    #[error("--truth: {0}")]
    Truth(std::io::Error),
    /// The bus refused a send.
    #[error("bus: {0}")]
    Bus(BusError),
    /// The physics period (the bench file's `timing.h_s`) outside what a SYNC period can be.
    #[error(
        "scenario {scenario:?}: timing.h_s = {h_s:e} s (the bench file's period): allowed [{min:e}, {max}] s",
        min = crate::bus_sim::MIN_PERIOD_S,
        max = crate::bus_sim::MAX_PERIOD_S
    )]
    Period {
        /// The scenario's name.
        scenario: &'static str,
        /// The period given \[s\].
        h_s: f64,
    },
    /// A run duration (`--duration` or the scenario's `duration_s`) outside its range \[s\].
    #[error(
        "duration {0:e} s (--duration or the scenario's duration_s): allowed (0, {max:e}] s",
        max = crate::bus_sim::MAX_DURATION_S
    )]
    Duration(f64),
    /// A hold time (`--hold`) outside its range \[s\].
    #[error("hold {0:e} s (--hold): allowed [0, {max}] s", max = crate::bus_sim::MAX_HOLD_S)]
    Hold(f64),
    /// The scenario or its bench file could not be used (the message names the key).
    #[error(transparent)]
    Scenario(#[from] crate::physics::PhysicsError),
}
