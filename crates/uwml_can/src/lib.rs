//! CAN frames, the `CanBus` trait and its backends (`socketcan://`, `socketcand://`, `mem://`).

pub mod frame;

pub use frame::{Frame, FrameError};
