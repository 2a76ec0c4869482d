//! `uwml vcan`: a userspace CAN bus. A socketcand-protocol server on loopback (TCP, or a
//! Unix-domain socket) that relays every frame to every other raw-mode client of a channel, in
//! one total order, with bus-load accounting and a candump-format log. Clients are the
//! `socketcand://` backend of `uwml_can`, python-can's socketcand interface or the real daemon's
//! peers. See docs/can.md.
//!
//! - [`hub`]: the server, its configuration and the `uwml vcan` program ([`cli_main`]);
//! - [`load`]: the per-cycle and per-window bus-time accountant (docs/canopen.md, "Bus budget").
//!
//! The hub's only system calls beyond std (poll(2)) are in `uwml_can::sys`, so this crate has no
//! unsafe code.
#![forbid(unsafe_code)]
#![deny(missing_docs)]
// Units are written in brackets after a description ("period [µs]"): not intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod hub;
pub mod load;

pub use hub::cli_main;
