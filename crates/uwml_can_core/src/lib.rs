//! The dependency-free bottom of uwml's CAN stack: the classical CAN [`Frame`], the error kinds
//! and counters every backend reports, the bus-time arithmetic (worst-case bit stuffing) and,
//! with the default `std` feature, the [`CanBus`] trait, its [`BusError`] and the in-process
//! `mem://` bus ([`MemBus`]).
//!
//! Why a crate of its own: the CANopen master (`uwml_canopen`) is sans-I/O and `no_std`; it
//! needs the frame type but nothing that opens a socket. The socket backends and `open(uri)` are
//! in `uwml_can` (which re-exports everything here under the same names), the `uwml vcan` hub is
//! in `uwml_vcan`. See docs/can.md.
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
// Units are written in brackets after a description ("timestamp [µs]"): not intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod bus;
pub mod frame;
#[cfg(feature = "std")]
pub mod mem;
pub mod timing;

#[cfg(feature = "std")]
pub use bus::{BusError, CanBus};
pub use bus::{BusErrorKind, BusStats};
pub use frame::{Frame, FrameError};
#[cfg(feature = "std")]
pub use mem::MemBus;
