//! The emulated test bench of `paper-experiment` (docs/scenarios.md, the paper's Section 6): drive torque
//! limit and per-mille resolution, sensor quantisation and velocity noise from a seeded PRNG,
//! link-mass mismatch, unmodelled reflected rotor inertia, underwater operating point, and one
//! period of actuation delay.
//!
//! The values come from one committed file, `scenarios/paper-experiment.bench.toml`, each with its
//! source or reason. It is compiled in ([`PAPER_EXPERIMENT_TOML`]) and parsed here by a small
//! `no_std`, allocation-free reader of the TOML subset it uses, so every consumer — the Python
//! package, the simulated drives, the tests — reads the same numbers. [`Effects`] switches each
//! effect on or off, for the ablation of `uwml compare`.
//!
//! - [`Drive`]: what an Elmo drive in CST mode does to a torque command: the command travels as an
//!   INT16 in per mille of rated torque (CiA 402 0x6071), so it is rounded to 1 ‰ and clipped to
//!   the joint torque limit.
//! - [`JointSensors`]: the joint position is a count of the joint-side resolver; the joint velocity is
//!   the motor-side count rate through the gear, with Gaussian noise of the differencing error.
//! - [`scaled_leg`]: the true leg with masses and inertias scaled (mass mismatch).
//!
//! Modules by concern: [`params`] (the facts of the bench file and the effect switches),
//! [`file`](mod@file) (its reader), [`stages`] (drive, sensors, actuator stage, mass mismatch) and
//! [`run`] (building and running a rig scenario).

pub mod file;
pub mod params;
pub mod run;
pub mod stages;

pub use file::*;
pub use params::*;
pub use run::*;
pub use stages::*;

/// The committed bench file of `paper-experiment`, compiled in.
///
/// The canonical file is the repository's `scenarios/paper-experiment.bench.toml`; the crate
/// compiles in its byte-identical copy `data/paper-experiment.bench.toml` so that it packages
/// on its own (`cargo package`), and `tests/bench_file.rs` fails when the two differ.
pub const PAPER_EXPERIMENT_TOML: &str = include_str!("../../data/paper-experiment.bench.toml");
