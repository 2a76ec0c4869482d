//! CAN frames, the `CanBus` trait and its backends (`socketcan://`, `socketcand://`, `mem://`).

pub mod bus;
pub mod frame;
pub mod mem;
pub mod timing;

pub use bus::{open, BusError, BusErrorKind, BusStats, BusUri, CanBus};
pub use frame::{Frame, FrameError};
pub use mem::MemBus;
