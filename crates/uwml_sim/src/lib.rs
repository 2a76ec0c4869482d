//! # uwml_sim
//!
//! The simulation side of uwml, built on [`uwml_core`] (what runs on the robot): the true plant
//! integrated with RK4 between control instants ([`plant`], [`underwater_plant`]), the
//! closed-loop runner ([`sim`]), the named scenarios ([`scenario`]) and their files
//! ([`scenario_file`]), the emulated test rig of `paper-experiment` ([`rig`]), the tracking
//! metrics of Table 7 ([`metrics`]) and a seeded PRNG ([`prng`]).
//!
//! The step paths allocate nothing (the zero-allocation tests pin it); only the file readers use
//! `std`. Conventions and units are those of docs/conventions.md; the scenarios and metrics are
//! described in docs/scenarios.md.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod metrics;
pub mod plant;
pub mod prng;
pub mod rig;
pub mod scenario;
pub mod scenario_file;
pub mod sim;
pub mod underwater_plant;

pub use underwater_plant::UnderwaterPlant;
