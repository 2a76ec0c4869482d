//! CAN frames, the `CanBus` trait and its backends, selected by URI with [`open`]:
//! `socketcan://IFACE` (Linux SocketCAN), `socketcand://HOST:PORT/CHANNEL` (a socketcand server,
//! e.g. the `uwml vcan` hub) and `mem://NAME` (in-process, deterministic, for lock-step tests).
//! [`timing`] has the worst-case bus-time accounting; [`socketcand`] the protocol parser and
//! formatter. See docs/can.md.

#![warn(missing_docs)]
// Units are written in brackets after a description ("timestamp [µs]"), as on `Frame`; rustdoc
// would take them for links.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod bus;
pub mod frame;
pub mod hub;
pub mod mem;
pub mod socketcan_bus;
pub mod socketcand;
pub mod socketcand_client;
mod sys;
pub mod timing;

pub use bus::{open, BusError, BusErrorKind, BusStats, BusUri, CanBus};
pub use frame::{Frame, FrameError};
pub use mem::MemBus;
pub use socketcan_bus::SocketCanBus;
pub use socketcand_client::SocketcandBus;
