//! Bus-load accounting of the hub: the load figures of docs/canopen.md "Bus budget"
//! (`cyclic_worst`, `window_worst`, mean) over the frames it relays, with worst-case stuffing
//! ([`uwml_can::timing::frame_time_ns`]).

use std::collections::VecDeque;

use uwml_can::timing::{frame_time_ns, DEFAULT_BITRATE};
use uwml_can::Frame;

/// How the accountant finds cycle boundaries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CycleClock {
    /// A new cycle starts at every SYNC (standard id 0x080) frame; before the first SYNC, and
    /// while none arrives, cycles fall back to wall-clock slots of `cycle_us`.
    Sync,
    /// Cycles are consecutive slots of `cycle_us` on the frames' time stamps.
    WallClock,
}

/// Bus-load accountant (docs/canopen.md "Bus budget"): feeds on (time, frame) pairs and keeps the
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
        self.drop_older_than_window(t_us);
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

    /// Drop the sliding window's frames that are older than the window at `t_us` [µs] (those
    /// the next frame would drop: the figures do not change) and give their memory back. The hub
    /// calls it for channels no client has open: a closed channel keeps its figures for the
    /// final stats, but not the ~16 B per frame of its last window (≈ 90 kB after a lock-step
    /// run, which floods the window), so a long-lived hub serving run after run stays flat.
    pub fn expire(&mut self, t_us: u64) {
        self.drop_older_than_window(t_us);
        self.window.shrink_to_fit();
    }

    /// Drop the frames that started a whole window or more before `t_us` (the sliding window of
    /// `push`; `expire` also gives the buffer's memory back, which `push` must not do per frame).
    fn drop_older_than_window(&mut self, t_us: u64) {
        while let Some(&(t0, b0)) = self.window.front() {
            if t0 + self.window_us <= t_us {
                self.window.pop_front();
                self.window_busy_ns -= b0;
            } else {
                break;
            }
        }
    }

    /// Frames held in the sliding window now, and the window buffer's capacity [frames].
    pub fn window_held(&self) -> (usize, usize) {
        (self.window.len(), self.window.capacity())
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
        // One more 8-byte frame per drive overruns the cycle (docs/canopen.md).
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
    fn expire_frees_the_window_and_keeps_the_figures() {
        // A lock-step-like flood: 10^4 frames within one window.
        let mut acc = BusLoad::leg_default();
        let f = Frame::new(0x181, &[0; 8]).unwrap();
        for i in 0..10_000u64 {
            acc.on_frame(i * 5, &f);
        }
        let before = acc.report();
        assert_eq!(acc.window_held().0, 10_000);
        // Inside the window nothing may go (a client may rejoin the channel at once).
        acc.expire(50_000);
        assert_eq!(acc.window_held().0, 10_000);
        assert_eq!(acc.report(), before);
        // One window after the last frame: empty, the buffer given back, the figures kept.
        acc.expire(49_995 + 100_000);
        let (len, cap) = acc.window_held();
        assert_eq!(len, 0);
        assert!(cap < 64, "window buffer still holds {cap} frames of memory");
        assert_eq!(acc.report(), before);
        // Accounting goes on as if nothing had happened.
        acc.on_frame(200_000, &f);
        assert_eq!(acc.report().frames, 10_001);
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
