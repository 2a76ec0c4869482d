//! CAN frames, the `CanBus` trait and its backends (`socketcan://`, `socketcand://`, `mem://`).
