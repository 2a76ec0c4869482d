//! The 1 kHz deployment runtime (`uwml rt`): the core's controller closed over CANopen.
//!
//! - [`build`]: [`config::RtConfig::build`], the configuration wired into master configuration,
//!   controller, nominal model and gait.
//! - [`config`]: the TOML configuration, validated with errors naming file, key, unit and range.
//! - [`schedule`]: approach, settle, gait: the reference at cycle k.
//! - [`cycle`]: one control cycle without I/O (hook, supervisor, controller, limits, metrics).
//! - [`canopen_link`]: the `DriveLink` over `uwml_canopen`'s master and a `CanBus`.
//! - [`drives`]: the `[drives]` section as the CANopen master's configuration.
//! - [`gains_file`]: the gains file (TOML, gains only) shared with the Python API.
//! - [`cli`]: `uwml rt` itself.
//! - [`link`]: what a cycle needs from the CANopen master (the `DriveLink` trait).
//! - [`runtime`]: the cyclic loop on absolute deadlines or in lock-step.
//! - [`report`]: the exit summary and the JSON report of docs/api.md.
//! - [`supervisor`]: the safety supervisor, a pure state machine stepped once per cycle.
//! - [`stats`]: timing percentiles and bus-load accounting, allocation-free per cycle.
//! - [`telemetry`]: telemetry CSV and candump-format bus log, written off the cycle.
//! - [`rtos`]: absolute-deadline sleep, SCHED_FIFO, mlockall, SIGINT/SIGTERM.

//!
//! Unsafe code: only [`rtos`] has it (clock_nanosleep, sched_setscheduler, mlockall,
//! sched_setaffinity and sysconf through libc, which std does not offer); every block there has
//! a SAFETY comment. The rest of the crate may not use it.
#![deny(unsafe_code)]
#![deny(missing_docs)]
// Units are written in brackets after a description ("period [µs]"): not intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod build;
pub mod canopen_link;
pub mod cli;
pub mod config;
pub mod cycle;
pub mod drives;
/// The gains file (its own crate, so the Python API has it where the runtime is not built).
pub use uwml_gains as gains_file;
pub mod link;
pub mod report;
#[allow(unsafe_code)]
pub mod rtos;
pub mod runtime;
pub mod schedule;
pub mod stats;
pub mod supervisor;
pub mod telemetry;

pub use build::{BuildError, RtParts};
pub use cli::cli_main;
