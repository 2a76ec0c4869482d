//! Simulated Elmo CiA 402 drives with leg physics (`uwml plant`).
//!
//! - [`od`]: the object dictionary, built from the EDS file `elmo_gold_twitter.eds`;
//! - [`sdo`]: the SDO server; [`cia402`]: the power state machine table;
//! - [`drive`]: one drive (NMT, heartbeat, SYNC, PDO, EMCY, 402, CST, brake) as a sans-I/O
//!   state machine.

pub mod cia402;
pub mod drive;
pub mod od;
pub mod sdo;

pub use drive::{Drive, DriveEvent, DriveParams, NmtState};
