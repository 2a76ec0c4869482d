//! CAN bus backends, selected by URI with [`open`]: `socketcan://IFACE` (Linux SocketCAN),
//! `socketcand://HOST:PORT/CHANNEL` (a socketcand server, e.g. the `uwml vcan` hub of
//! `uwml_vcan`) and `mem://NAME` (in-process, deterministic, for lock-step tests).
//!
//! The frame, the [`CanBus`] trait, its errors, [`MemBus`] and the frame-time arithmetic are
//! defined in the dependency-free `uwml_can_core` and re-exported here under the same paths
//! (`uwml_can::Frame`, `uwml_can::mem::MemBus`, `uwml_can::timing::frame_time_ns`), so users of
//! the backends need one crate. [`socketcand`] has the protocol parser and formatter (used by
//! the client here and the hub). See docs/can.md.
//!
//! Unsafe code: the crate calls poll(2) and socket(2) through libc, which std does not offer;
//! those calls are in [`sys`] (the only module allowed unsafe code), each with a SAFETY comment.
#![deny(unsafe_code)]
#![deny(missing_docs)]
// Units are written in brackets after a description ("timestamp [µs]"), as on `Frame`; rustdoc
// would take them for links.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod bus;
#[cfg(feature = "cli")]
pub mod cli;
pub mod exit;
pub use uwml_can_core::{frame, mem, timing};
pub mod socketcan_bus;
pub mod socketcand;
pub mod socketcand_client;
#[allow(unsafe_code)]
pub mod sys;
#[cfg(feature = "testkit")]
#[doc(hidden)]
pub mod testkit;

pub use bus::{open, BusError, BusErrorKind, BusStats, BusUri, CanBus};
pub use frame::{Frame, FrameError};
pub use mem::MemBus;
pub use socketcan_bus::SocketCanBus;
pub use socketcand_client::SocketcandBus;
