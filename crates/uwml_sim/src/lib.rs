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
//!
//! Three seconds of the paper's Section 5 simulation (`paper-sim`) with ASTSMC-ESO and the
//! Table 3 gains, and the largest joint error after the start transient (the metrics window of
//! `paper-sim` starts at 2 s):
//!
//! ```
//! use uwml_core::control::{AnyParams, AstSmcEsoParams};
//! use uwml_sim::scenario::by_name;
//! use uwml_sim::sim::run_scenario;
//!
//! let scenario = by_name("paper-sim").expect("a built-in scenario");
//! let params = AnyParams::AstSmcEso(AstSmcEsoParams::table3());
//! let mut worst_joint_error = 0.0_f64; // [rad], over t >= 2 s
//! let summary = run_scenario(scenario, &params, Some(3.0), 1, |r| {
//!     if r.t >= 2.0 {
//!         for j in 0..3 {
//!             worst_joint_error = worst_joint_error.max((r.reference.q[j] - r.q[j]).abs());
//!         }
//!     }
//! })
//! .expect("the scenario runs");
//! assert_eq!(summary.n_steps, 3000); // h = 1 ms
//! assert!(worst_joint_error < 1e-4, "{worst_joint_error} rad");
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod metrics;
pub mod plant;
pub mod prng;
pub mod rig;
pub mod scenario;
pub mod scenario_file;
pub mod sim;
mod toml_subset;
pub mod twin;
pub mod uncertainty;
pub mod underwater_plant;

pub use underwater_plant::UnderwaterPlant;
