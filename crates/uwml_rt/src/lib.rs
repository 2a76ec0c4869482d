//! The 1 kHz deployment runtime (`uwml rt`).
