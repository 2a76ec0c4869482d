//! Simulated Elmo CiA 402 drives with leg physics on a CAN bus (`uwml plant`).
//!
//! - [`od`]: the object dictionary, built from the EDS file `elmo_gold_twitter.eds`;
//! - [`sdo`]: the SDO server; [`cia402`]: the power state machine as the drive runs it;
//! - [`drive`]: one drive (NMT, heartbeat, SYNC, PDO, EMCY, 402, CST, brake) as a sans-I/O
//!   state machine;
//! - [`physics`]: the scenario's true plant and sensors from `uwml_core`, with the brakes;
//! - [`bus_sim`]: [`DriveBusSim`], the drives and the physics on a bus, fault injection, the
//!   true trajectory;
//! - [`faults`]: the fault-injection file; [`error`]: [`DriveSimError`];
//! - [`cli`]: the `uwml plant` program ([`cli_main`]).
//!
//! # Names
//!
//! The folder is `firmware_sim/` (the layout the project was specified with: the simulated
//! drive firmware beside the crates), the crate `uwml_firmware_sim` (the `uwml_` prefix every
//! crate of the workspace has), the program `uwml plant` / `uwml-plant` (what it is to the
//! runtime on the other end of the bus: the plant, drives and leg together). The bus-side
//! simulator type is [`DriveBusSim`], not "plant", so it is not confused with the core's
//! rigid-body plant that its physics integrates.
#![forbid(unsafe_code)]
#![deny(missing_docs)]
// Units are written in brackets after a description ("period [µs]"): not intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod bus_sim;
pub mod cia402;
pub mod cli;
pub mod drive;
pub mod error;
pub mod faults;
pub mod od;
pub mod physics;
pub mod sdo;

pub use bus_sim::{DriveBusOptions, DriveBusSim};
pub use cli::cli_main;
pub use drive::{Drive, DriveEvent, DriveParams, NmtState};
pub use error::DriveSimError;

/// The old name of [`DriveBusSim`].
#[deprecated(note = "renamed `DriveBusSim` (\"plant\" is the core's rigid-body plant)")]
pub type PlantSim = DriveBusSim;
/// The old name of [`DriveBusOptions`].
#[deprecated(note = "renamed `DriveBusOptions`")]
pub type PlantOptions = DriveBusOptions;

/// The old path of [`bus_sim`].
#[deprecated(note = "renamed `bus_sim`")]
pub mod plant {
    pub use crate::bus_sim::*;
}
