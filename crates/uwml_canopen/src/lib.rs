//! Sans-I/O CANopen master (CiA 301 and CiA 402) for the three Elmo drives of the leg.
//!
//! Nothing here reads a clock, touches a socket or allocates in the cycle: time comes in as
//! `now_us`, received frames as a slice, and frames to send plus events go out into a
//! caller-owned, fixed-capacity [`master::Actions`]. The same master runs over `mem://`, the
//! `uwml vcan` hub or SocketCAN — the caller owns the bus (see `examples/canopen_probe.rs`).
//!
//! # Using the master (the runtime's view)
//!
//! ```text
//! let cfg = config::parse_str(&toml)?.master;     // or build drive::MasterConfig directly
//! let mut m = Master::new(cfg);
//! let mut out = Actions::new();
//!
//! // Boot: an explicit state machine, advanced by poll(). With the bus clock (the clock of the
//! // received frames' timestamp_us), boot-ups received before the reset are not its answer.
//! m.start_boot_stamped(BootOptions { reset: true, enable: true, fault_reset: false },
//!                      now_us, bus.now_us(), &mut out);   // or start_boot(opts, now_us, &mut out)
//! loop {
//!     bus.send_batch(out.frames.as_slice()); handle(out.events.as_slice()); out.clear();
//!     let rx = /* frames received since the last call */;
//!     m.poll(now_us, &rx, &mut out);                // SDO, NMT, heartbeat, EMCY, TPDOs, timers
//!     if m.boot_phase() >= Starting { /* run the cycle below: the 402 enable rides on RPDO1 */ }
//!     if m.boot_phase() == BootPhase::Done or Failed { break }
//! }
//!
//! // Cycle k (1 kHz, on absolute deadlines):
//! m.on_sync_stamped(now_us, bus.now_us(), &mut out); // SYNC k out (send at once); or on_sync
//! m.poll(now_us, &rx, &mut out);                    // TPDO1(k) → m.feedback(i): counts + rad, rad/s
//! if m.feedback_complete() { /* all TPDO1 of SYNC k arrived: compute */ }
//! m.finish_cycle(&torque_nm, &mut out);             // RPDO1(k): controlword + target torque [‰]
//! ```
//!
//! A synchronous TPDO belongs to the SYNC it was sampled at: one polled after `finish_cycle`
//! of cycle k, or (with the bus time of `on_sync_stamped`) received before SYNC k+1 was sent,
//! is late for k ([`master::Master::late_tpdos`]) and never completes cycle k+1. Velocity
//! actual may have its own sensor's scaling ([`drive::DriveConfig::velocity_counts_per_joint_rev`]).
//!
//! Boot phases ([`master::BootPhase`]): `Resetting` (NMT reset, wait for every boot-up) →
//! `Configuring` (per drive, in parallel, one SDO at a time per server: 0x1017, 0x1016, 0x1006,
//! 0x6007, 0x605A, 0x60C2, 0x6072, optional 0x2F75; the remap of RPDO1–4/TPDO1–4; read-back of
//! every enabled mapping; 0x6502 bit 9; 0x6060 = 10 and 0x6061 read back; 0x6041) → `Starting`
//! (NMT start, wait for operational heartbeats) → `Enabling` (CiA 402 transitions 2, 3, 4 by
//! RPDO1, torque 0 until operation enabled) → `Done`; any failure is [`master::BootError`] in
//! [`master::Event::BootFailed`] and stops the boot. Every wait has a deadline
//! ([`drive::MasterConfig::boot_timeout_us`], per SDO [`drive::MasterConfig::sdo_timeout_us`]).
//!
//! Power states change only on request ([`master::Master::request_state`],
//! [`master::Master::quick_stop`], [`master::Master::fault_reset`] — one rising edge of bit 7);
//! without one the controlword holds the present state, and a request is cancelled when the drive
//! faults, so nothing is re-enabled behind the caller's back. Missed feedback is counted per drive
//! at `finish_cycle` against the tolerance N ([`master::Event::LostFeedback`] beyond it).
//!
//! # Building blocks, reusable by CANopen servers (simulated drives)
//!
//! [`cob`] (COB-IDs, node id), [`nmt`] (NMT commands/states, heartbeat frames), [`sdo`] (abort
//! codes ↔ u32, SDO command-byte codecs both directions), [`sdo_client`], [`emcy`] (EMCY codec,
//! Elmo bytes), [`pdo`] (mapping pack/unpack, the remap procedure as SDO writes), [`ds402`]
//! (statusword/controlword, the transition table with the standard's numbers, modes),
//! [`drive402`] (the master-side 402 controller), [`drive`] (configuration as data) and, with
//! the `config` feature, [`config`] (TOML with errors naming key, unit and range).
//!
//! # Features
//!
//! `std` (default) and `config` (default; TOML, implies `std`). Without default features the
//! crate is `no_std` and uses no allocator: everything above except [`config`] is available
//! (scripts/check_nostd.sh links it into a freestanding binary).
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
// Units are written in brackets, `[µs]`, `[ms]`, `[‰]`: not intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]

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

pub use uwml_can_core::Frame;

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
