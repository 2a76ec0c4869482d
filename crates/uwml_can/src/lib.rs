//! CAN frames, the `CanBus` trait and its backends, selected by URI with [`open`]:
//! `socketcan://IFACE` (Linux SocketCAN), `socketcand://HOST:PORT/CHANNEL` (a socketcand server,
//! e.g. the `uwml vcan` hub) and `mem://NAME` (in-process, deterministic, for lock-step tests).
//! [`timing`] has the worst-case bus-time accounting; [`socketcand`] the protocol parser and
//! formatter. See docs/can.md.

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
