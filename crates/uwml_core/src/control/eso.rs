//! Linear extended state observer (ESO), eqs. (7)–(12), discretised as docs/discretisation.md step 1.
//!
//! Per joint, `x̂1 ≈ q` \[rad\], `x̂2 ≈ q̇` [rad/s], `x̂3 ≈ −Mn⁻¹Δ` [rad/s²], the lumped uncertainty
//! of eq. (5) as an acceleration. The gains place all observer poles at `−ω0`:
//! `p(s) = (s + 1)³` (9) gives `l = (3, 3, 1)`:
//!
//! ```text
//! ẋ̂1 = x̂2 + 3 ω0 (q − x̂1)
//! ẋ̂2 = Mn⁻¹ (τa − Fn(q, q̇)) + x̂3 + 3 ω0² (q − x̂1)
//! ẋ̂3 = ω0³ (q − x̂1)
//! ```
//!
//! For a disturbance with `|ẋ3| ≤ h0` the steady observation errors are (from (11)) at most
//! `x̃1 = h0/ω0³`, `x̃2 = 3 h0/ω0²`, `x̃3 = 3 h0/ω0` — the `O(1/ω0^c)` of Theorem 1 (12); a constant
//! disturbance is estimated without steady error.

use super::ObserverInit;
use crate::math::{Mat3, Vec3};

/// ESO parameters (`Copy`): bandwidth and period. Validated by the owning controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eso {
    /// Observer bandwidth `ω0` [rad/s] (paper: 60).
    pub omega0: f64,
    /// Step `h` \[s\].
    pub h: f64,
}

/// ESO state: `x̂` and whether it has been initialised since construction or reset.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EsoState {
    /// `[x̂1, x̂2, x̂3]`, each a joint vector (rad, rad/s, rad/s²).
    pub x: [Vec3; 3],
    /// False until the first step after construction / reset.
    pub initialised: bool,
}

impl EsoState {
    /// The estimate as a matrix with rows `x̂1, x̂2, x̂3`.
    pub fn as_rows(&self) -> Mat3 {
        self.x
    }
}

impl Eso {
    /// docs/discretisation.md step 1. On the first call after reset, initialise from `init` and do not
    /// advance. Otherwise one forward-Euler step whose innovation uses the current sample `q(k)`
    /// and whose model term is `acc_model = Mn(q(k))⁻¹ (τa − Fn(q(k), q̇(k)))` [rad/s²] with `τa`
    /// the torque applied over `[k−1, k]`. `acc_model` is only called when advancing.
    #[inline]
    pub fn update<F: FnOnce() -> Vec3>(
        &self,
        state: &mut EsoState,
        init: ObserverInit,
        q: &Vec3,
        dq: &Vec3,
        acc_model: F,
    ) {
        Self::update_with(&self.gains(), state, init, q, dq, acc_model);
    }

    /// [`update`](Self::update) with the gains computed beforehand by [`gains`](Self::gains), for
    /// a controller that computes them once when its parameters are set.
    #[inline]
    pub fn update_with<F: FnOnce() -> Vec3>(
        gains: &EsoGains,
        state: &mut EsoState,
        init: ObserverInit,
        q: &Vec3,
        dq: &Vec3,
        acc_model: F,
    ) {
        if !state.initialised {
            state.x = match init {
                ObserverInit::Measured => [*q, *dq, [0.0; 3]],
                ObserverInit::Zero => [[0.0; 3]; 3],
            };
            state.initialised = true;
            return;
        }
        let a = acc_model();
        let g = gains;
        let x = &mut state.x;
        for i in 0..3 {
            // All three derivatives read the state at k (forward Euler): the innovation and the
            // old x̂2, x̂3 are read before any of them is written.
            let e = q[i] - x[0][i];
            let (x2, x3) = (x[1][i], x[2][i]);
            x[0][i] += g.h * x2 + g.h_g1 * e;
            x[1][i] += g.h * (a[i] + x3) + g.h_g2 * e;
            x[2][i] += g.h_g3 * e;
        }
    }

    /// The gains of (9), `l = (3, 3, 1)` at bandwidth `ω0`, times the period `h`.
    #[inline]
    pub fn gains(&self) -> EsoGains {
        let (w, h) = (self.omega0, self.h);
        EsoGains {
            h,
            h_g1: h * (3.0 * w),
            h_g2: h * (3.0 * w * w),
            h_g3: h * (w * w * w),
        }
    }
}

/// `h` and `h · (3 ω0, 3 ω0², ω0³)`: the observer gains of (9) times the period, so one Euler
/// step is a few multiply-adds per joint. Parameter-only; computed by [`Eso::gains`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EsoGains {
    /// Step `h` \[s\].
    pub h: f64,
    /// `h · 3 ω0` \[1\].
    pub h_g1: f64,
    /// `h · 3 ω0²` [1/s].
    pub h_g2: f64,
    /// `h · ω0³` [1/s²].
    pub h_g3: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Drive the ESO with the exact samples of `q̈ = x3(t)` (no torque, no model) and return the
    /// worst `|x3 − x̂3|` over `[t_from, t_end]` and the final `x3 − x̂3`.
    fn run(
        omega0: f64,
        x3: impl Fn(f64) -> f64,
        q: impl Fn(f64) -> f64,
        dq: impl Fn(f64) -> f64,
        t_from: f64,
        t_end: f64,
    ) -> (f64, f64) {
        let eso = Eso { omega0, h: 1e-3 };
        let mut st = EsoState::default();
        let n = (t_end / eso.h).round() as usize;
        let mut worst: f64 = 0.0;
        let mut last = 0.0;
        for k in 0..=n {
            let t = k as f64 * eso.h;
            let qv = [q(t); 3];
            let dqv = [dq(t); 3];
            eso.update(&mut st, ObserverInit::Measured, &qv, &dqv, || [0.0; 3]);
            // After the update at sample k, x̂ approximates the state at k+1 (forward Euler).
            let err = x3(t + eso.h) - st.x[2][0];
            if t >= t_from {
                worst = worst.max(err.abs());
            }
            last = err;
        }
        (worst, last)
    }

    #[test]
    fn constant_disturbance_is_estimated_without_steady_error() {
        // q = c t²/2 is the motion of q̈ = x3 = c from rest.
        let c = 2.5;
        for &w in &[30.0, 60.0, 120.0] {
            // the observer settles within ~20/ω0 s; check after 40/ω0
            let (worst, _) = run(w, |_| c, |t| 0.5 * c * t * t, |t| c * t, 40.0 / w, 3.0);
            assert!(worst < 1e-6 * c, "ω0 = {w}: |x̃3| = {worst}");
        }
    }

    #[test]
    fn ramp_disturbance_error_is_three_slope_over_omega0() {
        // q̈ = x3 = r t: steady x̃3 = 3 r / ω0 (from eq. 11); forward Euler adds O(h) relative error.
        let r = 4.0;
        for &w in &[20.0, 40.0, 60.0, 120.0] {
            let (_, last) = run(
                w,
                |t| r * t,
                |t| r * t * t * t / 6.0,
                |t| 0.5 * r * t * t,
                1.0,
                4.0,
            );
            let expected = 3.0 * r / w;
            let rel = (last - expected).abs() / expected;
            assert!(
                rel < 0.02 + 2.0 * w * 1e-3,
                "ω0 = {w}: x̃3 = {last}, 3r/ω0 = {expected}"
            );
            // and it is bounded by 3 h0/ω0 (Theorem 1, eq. 12), up to the discretisation error
            assert!(last.abs() <= expected * (1.0 + 2.0 * w * 1e-3));
        }
    }

    #[test]
    fn zero_init_starts_at_zero_and_measured_init_at_the_sample() {
        let eso = Eso {
            omega0: 60.0,
            h: 1e-3,
        };
        let mut a = EsoState::default();
        eso.update(
            &mut a,
            ObserverInit::Zero,
            &[1.0, 2.0, 3.0],
            &[4.0, 5.0, 6.0],
            || [9.0; 3],
        );
        assert_eq!(a.x, [[0.0; 3]; 3]);
        let mut b = EsoState::default();
        let mut called = false;
        eso.update(
            &mut b,
            ObserverInit::Measured,
            &[1.0, 2.0, 3.0],
            &[4.0, 5.0, 6.0],
            || {
                called = true;
                [9.0; 3]
            },
        );
        assert!(!called, "the first step initialises and does not advance");
        assert_eq!(b.x, [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [0.0; 3]]);
        // the next step advances with the model term
        eso.update(
            &mut b,
            ObserverInit::Measured,
            &[1.0, 2.0, 3.0],
            &[4.0, 5.0, 6.0],
            || [9.0; 3],
        );
        assert!((b.x[1][0] - (4.0 + 1e-3 * 9.0)).abs() < 1e-15);
        assert!((b.x[0][0] - (1.0 + 1e-3 * 4.0)).abs() < 1e-15);
    }
}
