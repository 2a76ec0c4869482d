//! Tracking metrics of Table 7 (after \[35\]), streaming and allocation-free (docs/scenarios.md).
//!
//! Per axis of the true foot position error `e = p_ref − p`: `Me = max |e|`, `μe = mean |e|`,
//! `σe` = standard deviation of `|e|` (population, divided by n), all in mm over a time window.
//! The mean and variance use Welford's update, so 10⁵ samples of ~1e-3 mm lose no precision.
//! Alongside, per window: the largest joint error `max |q_ref − q|` \[rad\] and the peak torque
//! `max |τ|` [N·m] per joint.

use crate::plant::Interval;
use uwml_core::math::{abs, Vec3};
/// The per-axis accumulator, moved to [`uwml_core::stats`] so the runtime can use it too.
pub use uwml_core::stats::AxisStats;

/// `Me`, `μe`, `σe` per axis \[mm\].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct FootMetrics {
    /// `Me = max |e|` \[mm\].
    pub me: Vec3,
    /// `μe = mean |e|` \[mm\].
    pub mu_e: Vec3,
    /// `σe = std |e|` \[mm\].
    pub sigma_e: Vec3,
}

/// All figures of one time window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowMetrics {
    /// The window `[t0, t1]` \[s\].
    pub window: Interval,
    /// Foot error statistics, stored in mm.
    pub foot_mm: AxisStats,
    /// `max |q_ref − q|` per joint \[rad\].
    pub joint_err_max: Vec3,
    /// `max |τ|` of the command per joint [N·m].
    pub tau_peak: Vec3,
}

impl WindowMetrics {
    /// An empty accumulator for `window`.
    pub const fn new(window: Interval) -> Self {
        WindowMetrics {
            window,
            foot_mm: AxisStats {
                n: 0,
                max: [0.0; 3],
                mean: [0.0; 3],
                m2: [0.0; 3],
            },
            joint_err_max: [0.0; 3],
            tau_peak: [0.0; 3],
        }
    }
    /// Add the sample at `t` \[s\] if it lies in the window: foot error \[m\], joint error \[rad\],
    /// torque [N·m].
    #[inline]
    pub fn push(&mut self, t: f64, foot_err_m: &Vec3, joint_err: &Vec3, tau: &Vec3) {
        if !self.window.contains(t) {
            return;
        }
        self.foot_mm.push(&[
            foot_err_m[0] * 1e3,
            foot_err_m[1] * 1e3,
            foot_err_m[2] * 1e3,
        ]);
        for i in 0..3 {
            let e = abs(joint_err[i]);
            if e > self.joint_err_max[i] || e.is_nan() {
                self.joint_err_max[i] = e;
            }
            let a = abs(tau[i]);
            if a > self.tau_peak[i] || a.is_nan() {
                self.tau_peak[i] = a;
            }
        }
    }
    /// Table 7's figures \[mm\].
    pub fn foot(&self) -> FootMetrics {
        FootMetrics {
            me: self.foot_mm.max,
            mu_e: self.foot_mm.mean,
            sigma_e: self.foot_mm.std(),
        }
    }
}

/// Most windows a scenario reports besides its metrics window.
pub const MAX_WINDOWS: usize = 8;

/// The metrics window of a scenario plus its per-condition windows, fed one sample per step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScenarioMetrics {
    /// The scenario's metrics window (e.g. 2–100 s for `paper-sim`).
    pub overall: WindowMetrics,
    /// Per-condition windows (first `n_windows` valid).
    pub windows: [WindowMetrics; MAX_WINDOWS],
    /// Number of valid entries in `windows`.
    pub n_windows: usize,
}

impl ScenarioMetrics {
    /// Accumulators for `overall` and up to [`MAX_WINDOWS`] of `windows` (extra ones ignored).
    pub fn new(overall: Interval, windows: &[Interval]) -> Self {
        let mut w = [WindowMetrics::new(Interval { t0: 0.0, t1: -1.0 }); MAX_WINDOWS];
        let n = windows.len().min(MAX_WINDOWS);
        for i in 0..n {
            w[i] = WindowMetrics::new(windows[i]);
        }
        ScenarioMetrics {
            overall: WindowMetrics::new(overall),
            windows: w,
            n_windows: n,
        }
    }
    /// Add one sample to every window containing `t`.
    #[inline]
    pub fn push(&mut self, t: f64, foot_err_m: &Vec3, joint_err: &Vec3, tau: &Vec3) {
        self.overall.push(t, foot_err_m, joint_err, tau);
        for w in self.windows[..self.n_windows].iter_mut() {
            w.push(t, foot_err_m, joint_err, tau);
        }
    }
    /// The valid per-condition windows.
    pub fn windows(&self) -> &[WindowMetrics] {
        &self.windows[..self.n_windows]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_only_take_their_samples() {
        let mut m = ScenarioMetrics::new(
            Interval { t0: 2.0, t1: 10.0 },
            &[
                Interval { t0: 2.0, t1: 5.0 },
                Interval { t0: 5.0, t1: 10.0 },
            ],
        );
        m.push(1.0, &[1.0; 3], &[1.0; 3], &[100.0; 3]); // outside: ignored everywhere
        m.push(3.0, &[1e-3, 0.0, 0.0], &[1e-6, 0.0, 0.0], &[10.0, 0.0, 0.0]);
        m.push(7.0, &[0.0, 2e-3, 0.0], &[0.0, 2e-6, 0.0], &[0.0, 20.0, 0.0]);
        assert_eq!(m.overall.foot_mm.n, 2);
        assert_eq!(m.overall.foot().me, [1.0, 2.0, 0.0]);
        assert_eq!(m.windows()[0].foot().me, [1.0, 0.0, 0.0]);
        assert_eq!(m.windows()[1].tau_peak, [0.0, 20.0, 0.0]);
        assert_eq!(m.windows()[0].joint_err_max, [1e-6, 0.0, 0.0]);
    }
}
