//! Bus-time accounting: the time a classical CAN frame occupies the wire with worst-case bit
//! stuffing, and the load figures of CANOPEN.md "Bus budget" (`cyclic_worst`, `window_worst`,
//! mean), shared by the hub and the runtime.
//!
//! Worst-case stuffing: the stuffed region (SOF through CRC) of `n` bits can carry at most
//! ⌊(n − 1) / 4⌋ stuff bits (a stuff bit after the first 5 equal bits, then one every 4 bits when
//! the stuff bits themselves start new runs). The fixed tail (CRC delimiter, ACK slot and
//! delimiter, 7 bits EOF, 3 bits intermission) is not stuffed. At 1 Mbit/s this gives the table of
//! CANOPEN.md: 0 B 55 µs, 1 B 65 µs, 2 B 75 µs, 4 B 95 µs, 8 B 135 µs (standard identifiers).

use std::collections::VecDeque;
use std::sync::OnceLock;
use std::time::Instant;

use crate::frame::Frame;

/// The default bit rate of the leg's bus [bit/s] (SPEC §9).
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

/// Microseconds since the first call in this process, on the monotonic clock [µs].
/// The receive timestamps of the `socketcan://` and `socketcand://` backends use this clock, so
/// they compare directly with [`instant_from_us`] deadlines.
pub fn monotonic_us() -> u64 {
    let e = epoch();
    u64::try_from(e.elapsed().as_micros()).unwrap_or(u64::MAX)
}

/// The `Instant` of a [`monotonic_us`] time stamp.
pub fn instant_from_us(t_us: u64) -> Instant {
    epoch() + std::time::Duration::from_micros(t_us)
}

fn epoch() -> Instant {
    static EPOCH: OnceLock<Instant> = OnceLock::new();
    *EPOCH.get_or_init(Instant::now)
}

/// How the accountant finds cycle boundaries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CycleClock {
    /// A new cycle starts at every SYNC (standard id 0x080) frame; before the first SYNC, and
    /// while none arrives, cycles fall back to wall-clock slots of `cycle_us`.
    Sync,
    /// Cycles are consecutive slots of `cycle_us` on the frames' time stamps.
    WallClock,
}

/// Bus-load accountant (CANOPEN.md "Bus budget"): feeds on (time, frame) pairs and keeps the
/// busy time of the current cycle, the worst cycle, a sliding window and the run total.
///
/// All figures use worst-case stuffing. Time is an argument (`t_us`), so the accountant is
/// deterministic and the same code serves the hub (wall clock) and lock-step runs (virtual time).
#[derive(Clone, Debug)]
pub struct BusLoad {
    bitrate: u32,
    cycle_us: u64,
    window_us: u64,
    clock: CycleClock,
    /// Start of the current cycle [µs], None before the first frame.
    cycle_start_us: Option<u64>,
    /// Whether the current cycle was opened by a SYNC.
    cycle_from_sync: bool,
    cycle_busy_ns: u64,
    cycle_worst_ns: u64,
    cycles: u64,
    overloaded_cycles: u64,
    window: VecDeque<(u64, u64)>,
    window_busy_ns: u64,
    window_worst_ns: u64,
    first_us: Option<u64>,
    last_us: u64,
    total_busy_ns: u64,
    frames: u64,
}

/// A snapshot of [`BusLoad`]'s figures. Fractions of the bus (1.0 = 100 %).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadReport {
    /// Frames accounted.
    pub frames: u64,
    /// Closed cycles (the current, open cycle is included in `cyclic_worst` but not counted).
    pub cycles: u64,
    /// Largest busy time of one cycle / cycle period.
    pub cyclic_worst: f64,
    /// Largest busy time in any window (default 100 ms) / window length.
    pub window_worst: f64,
    /// Total busy time / time from the first to the last frame (at least one cycle period).
    pub mean: f64,
    /// Cycles whose busy time exceeded the cycle period.
    pub overloaded_cycles: u64,
}

impl BusLoad {
    /// An accountant for `bitrate` bit/s, cycles of `cycle_us` µs and windows of `window_us` µs.
    /// Zero values are replaced by 1 (the CLI validates them before they get here).
    pub fn new(bitrate: u32, cycle_us: u64, window_us: u64, clock: CycleClock) -> BusLoad {
        BusLoad {
            bitrate: bitrate.max(1),
            cycle_us: cycle_us.max(1),
            window_us: window_us.max(1),
            clock,
            cycle_start_us: None,
            cycle_from_sync: false,
            cycle_busy_ns: 0,
            cycle_worst_ns: 0,
            cycles: 0,
            overloaded_cycles: 0,
            window: VecDeque::new(),
            window_busy_ns: 0,
            window_worst_ns: 0,
            first_us: None,
            last_us: 0,
            total_busy_ns: 0,
            frames: 0,
        }
    }

    /// The leg's defaults: 1 Mbit/s, 1 ms cycles bounded by SYNC, 100 ms windows.
    pub fn leg_default() -> BusLoad {
        BusLoad::new(DEFAULT_BITRATE, 1000, 100_000, CycleClock::Sync)
    }

    /// Account `frame` seen at `t_us` [µs]. Returns `Some(busy_ns)` of the cycle that this frame
    /// closed when that cycle was overloaded (busy time above the cycle period), else None.
    pub fn on_frame(&mut self, t_us: u64, frame: &Frame) -> Option<u64> {
        let t_us = t_us.max(self.last_us);
        let busy = frame_time_ns(frame, self.bitrate);
        let is_sync = !frame.extended && frame.id == 0x080;
        let mut overloaded = None;
        match self.cycle_start_us {
            None => {
                self.cycle_start_us = Some(t_us);
                self.cycle_from_sync = is_sync;
            }
            Some(start) => {
                let new_cycle = match self.clock {
                    CycleClock::Sync if is_sync => true,
                    // Without SYNC (or when SYNC stops), fall back to wall-clock slots.
                    CycleClock::Sync => {
                        t_us >= start + self.cycle_us * 2
                            || (!self.cycle_from_sync && t_us >= start + self.cycle_us)
                    }
                    CycleClock::WallClock => t_us >= start + self.cycle_us,
                };
                if new_cycle {
                    overloaded = self.close_cycle();
                    self.cycle_start_us = Some(match self.clock {
                        CycleClock::WallClock => t_us - (t_us - start) % self.cycle_us,
                        CycleClock::Sync => t_us,
                    });
                    self.cycle_from_sync = is_sync;
                }
            }
        }
        self.cycle_busy_ns += busy;
        self.cycle_worst_ns = self.cycle_worst_ns.max(self.cycle_busy_ns);

        // Sliding window over frame start times: drop frames older than the window.
        self.window.push_back((t_us, busy));
        self.window_busy_ns += busy;
        while let Some(&(t0, b0)) = self.window.front() {
            if t0 + self.window_us <= t_us {
                self.window.pop_front();
                self.window_busy_ns -= b0;
            } else {
                break;
            }
        }
        self.window_worst_ns = self.window_worst_ns.max(self.window_busy_ns);

        self.first_us.get_or_insert(t_us);
        self.last_us = t_us;
        self.total_busy_ns += busy;
        self.frames += 1;
        overloaded
    }

    fn close_cycle(&mut self) -> Option<u64> {
        self.cycles += 1;
        let busy = self.cycle_busy_ns;
        self.cycle_busy_ns = 0;
        if busy > self.cycle_us * 1000 {
            self.overloaded_cycles += 1;
            Some(busy)
        } else {
            None
        }
    }

    /// The figures so far.
    pub fn report(&self) -> LoadReport {
        let span_us = match self.first_us {
            Some(f) => (self.last_us - f).max(self.cycle_us),
            None => self.cycle_us,
        };
        LoadReport {
            frames: self.frames,
            cycles: self.cycles,
            cyclic_worst: self.cycle_worst_ns as f64 / (self.cycle_us as f64 * 1000.0),
            window_worst: self.window_worst_ns as f64 / (self.window_us as f64 * 1000.0),
            mean: self.total_busy_ns as f64 / (span_us as f64 * 1000.0),
            overloaded_cycles: self.overloaded_cycles,
        }
    }

    /// The cycle period [µs].
    pub fn cycle_us(&self) -> u64 {
        self.cycle_us
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canopen_md_table_at_1_mbit() {
        // CANOPEN.md "Bus budget": 0 B 55 µs, 1 B 65 µs, 2 B 75 µs, 4 B 95 µs, 8 B 135 µs.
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

    #[test]
    fn leg_layout_is_74_5_percent() {
        // SYNC + 3 × RPDO(4 B) + 3 × TPDO(8 B) = 745 µs per 1000 µs cycle.
        let mut acc = BusLoad::leg_default();
        for k in 0..200u64 {
            let t = k * 1000;
            acc.on_frame(t, &Frame::new(0x080, &[]).unwrap());
            for n in 1..=3 {
                acc.on_frame(t + 10 * n, &Frame::new(0x180 + n as u32, &[0; 8]).unwrap());
            }
            for n in 1..=3 {
                acc.on_frame(t + 500 + n, &Frame::new(0x200 + n as u32, &[0; 4]).unwrap());
            }
        }
        let r = acc.report();
        assert!((r.cyclic_worst - 0.745).abs() < 1e-12, "{r:?}");
        assert!((r.window_worst - 0.745).abs() < 1e-12, "{r:?}");
        assert_eq!(r.cycles, 199);
        assert_eq!(r.overloaded_cycles, 0);
        // One more 8-byte frame per drive overruns the cycle (CANOPEN.md).
        let mut acc = BusLoad::leg_default();
        for k in 0..3u64 {
            acc.on_frame(k * 1000, &Frame::new(0x080, &[]).unwrap());
            for n in 1..=6u64 {
                acc.on_frame(
                    k * 1000 + n,
                    &Frame::new(0x180 + n as u32, &[0; 8]).unwrap(),
                );
            }
            for n in 1..=3u64 {
                acc.on_frame(
                    k * 1000 + 10 + n,
                    &Frame::new(0x200 + n as u32, &[0; 4]).unwrap(),
                );
            }
        }
        assert_eq!(acc.report().overloaded_cycles, 2);
        assert!(acc.report().cyclic_worst > 1.0);
    }

    #[test]
    fn wall_clock_cycles_and_window() {
        let mut acc = BusLoad::new(DEFAULT_BITRATE, 1000, 100_000, CycleClock::WallClock);
        let f = Frame::new(0x123, &[0; 8]).unwrap();
        // A burst of 10 frames in one ms, then one frame per ms.
        for i in 0..10 {
            acc.on_frame(i, &f);
        }
        for k in 1..300u64 {
            acc.on_frame(k * 1000, &f);
        }
        let r = acc.report();
        assert!((r.cyclic_worst - 1.35).abs() < 1e-12, "{r:?}");
        assert_eq!(r.overloaded_cycles, 1);
        // The worst 100 ms window holds the burst (10) plus 99 single frames.
        assert!(
            (r.window_worst - 109.0 * 135.0 / 100_000.0).abs() < 1e-12,
            "{r:?}"
        );
        let mean = 309.0 * 135.0 / 299_000.0;
        assert!((r.mean - mean).abs() < 1e-12, "{r:?}");
    }
}
