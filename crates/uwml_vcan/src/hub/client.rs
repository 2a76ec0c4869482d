//! Per-client and per-channel state of the hub, and the non-blocking write of a client's queue.

use std::io::{self, Write};
use std::time::Instant;

use uwml_can::socketcand::Parser;
use uwml_can::socketcand_client::Stream;

use crate::load::BusLoad;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Mode {
    /// Greeted, waiting for `< open >`.
    New,
    /// Channel open, broadcast-manager mode: no frames delivered.
    Bcm,
    /// Raw mode: every frame of the channel is delivered.
    Raw,
}

pub(super) struct Client {
    pub(super) stream: Stream,
    pub(super) peer: String,
    pub(super) parser: Parser,
    pub(super) mode: Mode,
    pub(super) channel: Option<usize>,
    /// Unsent bytes (complete messages only, so a partial write never cuts one for good).
    pub(super) out: Vec<u8>,
    /// No write before this instant (the join delay after `< ok >` to `< rawmode >`).
    pub(super) hold_until: Option<Instant>,
    pub(super) rx_frames: u64,
    pub(super) tx_frames: u64,
    /// Error replies sent for malformed messages (at most [`super::MAX_ERROR_REPLIES`]).
    pub(super) error_replies: u32,
    pub(super) dead: Option<String>,
}

pub(super) struct Channel {
    pub(super) name: String,
    pub(super) load: BusLoad,
    pub(super) frames: u64,
    pub(super) overload_warnings: u64,
}

/// Write as much of the client's queue as the socket takes now (one write call normally).
pub(super) fn flush_client(c: &mut Client, writes: &mut u64) {
    while !c.out.is_empty() && c.dead.is_none() {
        match c.stream.write(&c.out) {
            Ok(0) => c.dead = Some("write returned 0".into()),
            Ok(n) => {
                *writes += 1;
                c.out.drain(..n);
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => return,
            Err(e) => c.dead = Some(e.to_string()),
        }
    }
}
