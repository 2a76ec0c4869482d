//! Simulated Elmo CiA 402 drives with leg physics (`uwml plant`).
//!
//! - [`od`]: the object dictionary, built from the EDS file `elmo_gold_twitter.eds`;
//! - [`sdo`]: the SDO server; [`cia402`]: the power state machine table;
//! - [`drive`]: one drive (NMT, heartbeat, SYNC, PDO, EMCY, 402, CST, brake) as a sans-I/O
//!   state machine;
//! - [`physics`]: the scenario's true plant and sensors from `uwml_core`, with the brakes;
//! - [`plant`]: drives and physics on a bus, fault injection, the true trajectory;
//! - [`cli`]: the `uwml plant` program ([`cli_main`]).

pub mod cia402;
pub mod cli;
pub mod drive;
pub mod faults;
pub mod od;
pub mod physics;
pub mod plant;
pub mod sdo;

pub use cli::cli_main;
pub use drive::{Drive, DriveEvent, DriveParams, NmtState};
pub use plant::{PlantOptions, PlantSim};
