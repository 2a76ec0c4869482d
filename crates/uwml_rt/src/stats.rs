//! Timing and bus-load statistics, accumulated per cycle without allocation.
//!
//! Percentiles come from fixed histograms with 1 µs bins (0–20 ms, larger values clamp into the
//! last bin but the exact maximum is kept), so an unbounded run costs a constant 160 kB and no
//! per-cycle allocation. Bus time uses worst-case bit stuffing (docs/canopen.md "Bus budget").

/// Bins of a latency histogram: 1 µs each, 0 … 19 999 µs.
pub const HIST_BINS: usize = 20_000;

/// Worst-case-stuffed transmission time of a classical CAN data frame at 1 Mbit/s [µs]
/// (one bit = 1 µs): the bus stack's one bit count ([`uwml_can::timing::frame_bits_worst`]),
/// `47 + 8n + ⌊(34 + 8n − 1)/4⌋` bits for an 11-bit id (Davis et al. 2007),
/// `67 + 8n + ⌊(54 + 8n − 1)/4⌋` for a 29-bit id. Gives the 55/65/75/95/135 µs.
pub fn frame_time_us(len: u8, extended: bool) -> u32 {
    uwml_can::timing::frame_bits_worst(extended, len)
}

/// A latency histogram with exact maximum and count.
#[derive(Clone, Debug)]
pub struct Histogram {
    bins: Vec<u32>,
    count: u64,
    max_us: f64,
    sum_us: f64,
}

/// Percentiles of a histogram [µs].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 99.9th percentile.
    pub p999: f64,
    /// Maximum (exact).
    pub max: f64,
    /// Mean (exact).
    pub mean: f64,
    /// Number of samples.
    pub count: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// An empty histogram (allocates its bins once, here).
    pub fn new() -> Histogram {
        Histogram {
            bins: vec![0; HIST_BINS],
            count: 0,
            max_us: 0.0,
            sum_us: 0.0,
        }
    }

    /// Add one sample [µs]; negative or non-finite samples count as 0.
    pub fn add(&mut self, us: f64) {
        let v = if us.is_finite() && us > 0.0 { us } else { 0.0 };
        let i = (v as usize).min(HIST_BINS - 1);
        self.bins[i] += 1;
        self.count += 1;
        self.sum_us += v;
        if v > self.max_us {
            self.max_us = v;
        }
    }

    /// Number of samples.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The q-quantile (0 ≤ q ≤ 1) as the upper edge of the bin holding it, never above the max.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = 0u64;
        for (i, &c) in self.bins.iter().enumerate() {
            seen += u64::from(c);
            if seen >= rank {
                return ((i + 1) as f64).min(self.max_us);
            }
        }
        self.max_us
    }

    /// p50, p99, p99.9, max, mean.
    pub fn percentiles(&self) -> Percentiles {
        Percentiles {
            p50: self.quantile(0.5),
            p99: self.quantile(0.99),
            p999: self.quantile(0.999),
            max: self.max_us,
            mean: if self.count > 0 {
                self.sum_us / self.count as f64
            } else {
                0.0
            },
            count: self.count,
        }
    }
}

/// Window of the `window_worst` figure: 100 cycles of 1 ms.
pub const WINDOW_CYCLES: usize = 100;

/// Bus-time accounting per cycle: the cyclic frames' busy time (for `cyclic_worst`), all frames
/// in a sliding window of 100 cycles (for `window_worst`), and the run mean.
#[derive(Clone, Debug)]
pub struct BusLoad {
    period_us: u32,
    cur_cyclic_us: u32,
    cur_all_us: u32,
    ring: [u32; WINDOW_CYCLES],
    ring_pos: usize,
    ring_sum: u64,
    ring_filled: usize,
    cyclic_worst_us: u32,
    window_worst_us: u64,
    total_us: u64,
    cycles: u64,
}

/// Bus-load figures of a run [% of the period / window / run].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BusLoadReport {
    /// Largest busy time of one cycle's cyclic frames / period.
    pub cyclic_worst: f64,
    /// Largest busy time of all frames in any 100-cycle window / window.
    pub window_worst: f64,
    /// Busy time of all frames over the run / run time.
    pub mean: f64,
}

impl BusLoad {
    /// Accounting for a cycle of `period_us`.
    pub fn new(period_us: u32) -> BusLoad {
        BusLoad {
            period_us,
            cur_cyclic_us: 0,
            cur_all_us: 0,
            ring: [0; WINDOW_CYCLES],
            ring_pos: 0,
            ring_sum: 0,
            ring_filled: 0,
            cyclic_worst_us: 0,
            window_worst_us: 0,
            total_us: 0,
            cycles: 0,
        }
    }

    /// Account one frame seen (sent or received) in the current cycle.
    pub fn frame(&mut self, len: u8, extended: bool, cyclic: bool) {
        let t = frame_time_us(len, extended);
        self.cur_all_us += t;
        if cyclic {
            self.cur_cyclic_us += t;
        }
    }

    /// Close the current cycle.
    pub fn end_cycle(&mut self) {
        self.cyclic_worst_us = self.cyclic_worst_us.max(self.cur_cyclic_us);
        self.ring_sum -= u64::from(self.ring[self.ring_pos]);
        self.ring[self.ring_pos] = self.cur_all_us;
        self.ring_sum += u64::from(self.cur_all_us);
        self.ring_pos = (self.ring_pos + 1) % WINDOW_CYCLES;
        self.ring_filled = (self.ring_filled + 1).min(WINDOW_CYCLES);
        if self.ring_filled == WINDOW_CYCLES {
            self.window_worst_us = self.window_worst_us.max(self.ring_sum);
        }
        self.total_us += u64::from(self.cur_all_us);
        self.cycles += 1;
        self.cur_all_us = 0;
        self.cur_cyclic_us = 0;
    }

    /// The figures so far. A run shorter than one window reports its whole-run load as window.
    pub fn report(&self) -> BusLoadReport {
        let p = f64::from(self.period_us.max(1));
        let window = if self.ring_filled == WINDOW_CYCLES {
            self.window_worst_us as f64 / (WINDOW_CYCLES as f64 * p)
        } else if self.cycles > 0 {
            self.ring_sum as f64 / (self.ring_filled as f64 * p)
        } else {
            0.0
        };
        BusLoadReport {
            cyclic_worst: 100.0 * f64::from(self.cyclic_worst_us) / p,
            window_worst: 100.0 * window,
            mean: if self.cycles > 0 {
                100.0 * self.total_us as f64 / (self.cycles as f64 * p)
            } else {
                0.0
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_times_match_canopen_md() {
        let t: Vec<u32> = [0u8, 1, 2, 4, 8]
            .iter()
            .map(|&n| frame_time_us(n, false))
            .collect();
        assert_eq!(t, vec![55, 65, 75, 95, 135]);
        // SYNC + 3 × RPDO(4 B) + 3 × TPDO(8 B) = 745 µs (docs/canopen.md).
        assert_eq!(
            frame_time_us(0, false) + 3 * frame_time_us(4, false) + 3 * frame_time_us(8, false),
            745
        );
        assert!(frame_time_us(8, true) > frame_time_us(8, false));
    }

    #[test]
    fn histogram_percentiles() {
        let mut h = Histogram::new();
        for i in 0..1000 {
            h.add(i as f64 + 0.5);
        }
        let p = h.percentiles();
        assert_eq!(p.count, 1000);
        assert!((p.p50 - 500.0).abs() <= 1.0, "{p:?}");
        assert!((p.p99 - 990.0).abs() <= 1.0, "{p:?}");
        assert!((p.p999 - 999.0).abs() <= 1.0, "{p:?}");
        assert_eq!(p.max, 999.5);
        assert!((p.mean - 500.0).abs() < 1e-9);
        h.add(1e9);
        assert_eq!(h.percentiles().max, 1e9);
        h.add(f64::NAN);
        assert_eq!(h.count(), 1002);
    }

    #[test]
    fn bus_load_figures() {
        let mut b = BusLoad::new(1000);
        for k in 0..300 {
            b.frame(0, false, true);
            for _ in 0..3 {
                b.frame(4, false, true);
                b.frame(8, false, true);
            }
            if k % 100 == 50 {
                b.frame(1, false, false); // a heartbeat
            }
            b.end_cycle();
        }
        let r = b.report();
        assert!((r.cyclic_worst - 74.5).abs() < 1e-9, "{r:?}");
        assert!((r.window_worst - (74.5 + 0.065)).abs() < 1e-9, "{r:?}");
        assert!(
            (r.mean - (74.5 + 3.0 * 65.0 / 3000.0)).abs() < 1e-9,
            "{r:?}"
        );
    }
}
