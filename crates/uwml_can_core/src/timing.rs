//! Bus time: the time a classical CAN frame occupies the wire with worst-case bit stuffing
//! (docs/canopen.md, "Bus budget"), and (with `std`) the process's monotonic clock the socket
//! backends stamp received frames with.
//!
//! Worst-case stuffing: the stuffed region (SOF through CRC) of `n` bits can carry at most
//! ⌊(n − 1) / 4⌋ stuff bits (a stuff bit after the first 5 equal bits, then one every 4 bits when
//! the stuff bits themselves start new runs). The fixed tail (CRC delimiter, ACK slot and
//! delimiter, 7 bits EOF, 3 bits intermission) is not stuffed. At 1 Mbit/s this gives the table of
//! docs/canopen.md: 0 B 55 µs, 1 B 65 µs, 2 B 75 µs, 4 B 95 µs, 8 B 135 µs (standard identifiers).

#[cfg(feature = "std")]
use std::sync::OnceLock;
#[cfg(feature = "std")]
use std::time::Instant;

use crate::frame::Frame;

/// The default bit rate of the leg's bus [bit/s] (docs/canopen.md).
pub const DEFAULT_BITRATE: u32 = 1_000_000;

/// Unstuffed, not-stuffable tail of every frame: CRC delimiter 1, ACK 2, EOF 7, intermission 3.
const TAIL_BITS: u32 = 13;

/// Bits on the wire of a frame with `data_len` data bytes (0–8; larger values are clamped to 8),
/// including worst-case stuff bits and the 3-bit intermission.
///
/// Standard: 34 + 8·n stuffable bits (SOF, 11 id, RTR, IDE, r0, 4 DLC, data, 15 CRC);
/// extended: 54 + 8·n (SOF, 11 id, SRR, IDE, 18 id, RTR, r1, r0, 4 DLC, data, 15 CRC).
pub fn frame_bits_worst(extended: bool, data_len: u8) -> u32 {
    let n = u32::from(data_len.min(8));
    let stuffable = if extended { 54 } else { 34 } + 8 * n;
    stuffable + (stuffable - 1) / 4 + TAIL_BITS
}

/// Bits on the wire of `frame` with worst-case stuffing; a remote frame carries no data bytes.
pub fn frame_bits(frame: &Frame) -> u32 {
    let n = if frame.rtr { 0 } else { frame.len };
    frame_bits_worst(frame.extended, n)
}

/// Busy time of `frame` on a bus at `bitrate` bit/s, worst-case stuffing [ns].
/// 1 Mbit/s: 55 000 ns (0 B) … 135 000 ns (8 B), standard identifiers.
pub fn frame_time_ns(frame: &Frame, bitrate: u32) -> u64 {
    bits_to_ns(frame_bits(frame), bitrate)
}

/// Busy time of `frame` at `bitrate` bit/s, worst-case stuffing, in whole µs rounded up [µs].
pub fn frame_time_us(frame: &Frame, bitrate: u32) -> u64 {
    frame_time_ns(frame, bitrate).div_ceil(1000)
}

fn bits_to_ns(bits: u32, bitrate: u32) -> u64 {
    // A zero bit rate is rejected where it is configured; guard anyway so this never divides by 0.
    let br = u64::from(bitrate.max(1));
    (u64::from(bits) * 1_000_000_000).div_ceil(br)
}

#[cfg(feature = "std")]
/// Microseconds since the first call in this process, on the monotonic clock [µs].
/// The receive timestamps of the `socketcan://` and `socketcand://` backends use this clock, so
/// they compare directly with [`instant_from_us`] deadlines.
pub fn monotonic_us() -> u64 {
    let e = epoch();
    u64::try_from(e.elapsed().as_micros()).unwrap_or(u64::MAX)
}

#[cfg(feature = "std")]
/// The `Instant` of a [`monotonic_us`] time stamp.
pub fn instant_from_us(t_us: u64) -> Instant {
    epoch() + std::time::Duration::from_micros(t_us)
}

#[cfg(feature = "std")]
fn epoch() -> Instant {
    static EPOCH: OnceLock<Instant> = OnceLock::new();
    *EPOCH.get_or_init(Instant::now)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canopen_md_table_at_1_mbit() {
        // docs/canopen.md "Bus budget": 0 B 55 µs, 1 B 65 µs, 2 B 75 µs, 4 B 95 µs, 8 B 135 µs.
        for (n, us) in [(0u8, 55u64), (1, 65), (2, 75), (4, 95), (8, 135)] {
            let f = Frame::new(0x181, &[0u8; 8][..usize::from(n)]).unwrap();
            assert_eq!(frame_time_ns(&f, DEFAULT_BITRATE), us * 1000, "{n} bytes");
            assert_eq!(frame_time_us(&f, DEFAULT_BITRATE), us);
        }
        // Extended 8-byte frame: 118 stuffable bits + 29 stuff + 13 tail = 160.
        assert_eq!(frame_bits_worst(true, 8), 160);
        assert_eq!(frame_bits_worst(true, 0), 80);
        // Remote frames carry no data on the wire.
        let mut r = Frame::new(0x701, &[]).unwrap();
        r.rtr = true;
        r.len = 8;
        assert_eq!(frame_bits(&r), 55);
        // 500 kbit/s doubles the time.
        let f = Frame::new(0x080, &[]).unwrap();
        assert_eq!(frame_time_ns(&f, 500_000), 110_000);
    }
}
