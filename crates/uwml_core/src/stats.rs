//! Streaming error statistics: per-axis max, mean and standard deviation of `|x|` with Welford's
//! update (docs/scenarios.md, "Metrics").
//!
//! Welford's mean/M2 update loses no precision over 10⁵ samples of ~1e-3 (a naive sum of
//! squares would cancel). Used by the simulation's metrics (Table 7's `Me`, `μe`, `σe`) and by
//! the runtime's tracking statistics, so both report the same figures for the same samples.

use crate::math::{abs, sqrt, Vec3};

/// Streaming max / mean / standard deviation of `|x|` per axis.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AxisStats {
    /// Samples seen.
    pub n: u64,
    /// `max |x|`.
    pub max: Vec3,
    /// Running mean of `|x|`.
    pub mean: Vec3,
    /// Running sum of squared deviations of `|x|` (Welford's M2).
    pub m2: Vec3,
}

impl AxisStats {
    /// No samples yet.
    pub const fn new() -> Self {
        AxisStats {
            n: 0,
            max: [0.0; 3],
            mean: [0.0; 3],
            m2: [0.0; 3],
        }
    }
    /// Add one sample.
    #[inline]
    pub fn push(&mut self, x: &Vec3) {
        self.n += 1;
        let n = self.n as f64;
        for i in 0..3 {
            let a = abs(x[i]);
            if a > self.max[i] || a.is_nan() {
                self.max[i] = a;
            }
            let d = a - self.mean[i];
            self.mean[i] += d / n;
            self.m2[i] += d * (a - self.mean[i]);
        }
    }
    /// Population standard deviation of `|x|` (0 with fewer than one sample).
    pub fn std(&self) -> Vec3 {
        if self.n == 0 {
            return [0.0; 3];
        }
        let n = self.n as f64;
        [
            sqrt(self.m2[0] / n),
            sqrt(self.m2[1] / n),
            sqrt(self.m2[2] / n),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn welford_matches_two_pass() {
        let xs: [f64; 7] = [1e-3, -2e-3, 3.5e-3, 0.0, -1e-3, 2.2e-3, 7e-4];
        let mut st = AxisStats::default();
        for &x in &xs {
            st.push(&[x, 2.0 * x, -x]);
        }
        let n = xs.len() as f64;
        let mean: f64 = xs.iter().map(|x| x.abs()).sum::<f64>() / n;
        let var: f64 = xs.iter().map(|x| (x.abs() - mean).powi(2)).sum::<f64>() / n;
        assert!((st.mean[0] - mean).abs() < 1e-18);
        assert!((st.std()[0] - var.sqrt()).abs() < 1e-15);
        assert!((st.std()[1] - 2.0 * var.sqrt()).abs() < 1e-15);
        assert_eq!(st.max[0], 3.5e-3);
    }
}
