//! Sans-I/O CANopen master (CiA 301 and CiA 402) for the three Elmo drives of the leg.
//!
//! Protocol building blocks, reusable on the server side (simulated drives):
//! [`cob`] (COB-IDs, node id), [`nmt`] (NMT commands/states, heartbeat frames), [`sdo`] (abort
//! codes, SDO command-byte codecs), [`emcy`] (EMCY codec), [`pdo`] (PDO mapping pack/unpack and
//! the remap procedure), [`ds402`] (statusword/controlword, the CiA 402 transition table).
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod cob;
#[cfg(feature = "config")]
pub mod config;
pub mod drive;
pub mod drive402;
pub mod ds402;
pub mod emcy;
pub mod fixed;
pub mod master;
pub mod nmt;
pub mod pdo;
pub mod sdo;
pub mod sdo_client;

pub use uwml_can::Frame;

/// A standard data frame from an id known to be ≤ 0x7FF and ≤ 8 bytes (callers guarantee both;
/// longer data is cut at 8 so this never panics).
pub(crate) fn frame_of(id: u32, data: &[u8]) -> Frame {
    let n = data.len().min(8);
    let mut d = [0u8; 8];
    d[..n].copy_from_slice(&data[..n]);
    Frame {
        id: id & 0x7FF,
        extended: false,
        rtr: false,
        len: n as u8,
        data: d,
        timestamp_us: 0,
    }
}
