//! The AFSMC baseline, eqs. (41)–(44) with docs/control.md's resolutions:
//!
//! ```text
//! τ    = Mn (q̈_ref + λ1 e2) + Fn(q, q̇) + λ2 s + λr                          (41)
//! λr,i = θ̂iᵀ ψ̄(si)                                                          (42)
//! θ̂̇i  = +Γi si ψ̄(si), θ̂(0) = 0, |θ̂ij| ≤ θmax (projection)                  (43), sign per docs/control.md
//! ψj(si) = exp(−((si − cj)/wi)²), cj = −π/12 + (j−1) π/24, j = 1…5             (44)
//! ```
//!
//! ψ̄ are the memberships normalised to sum 1 (the centre-of-gravity defuzzifier of Table 5's
//! singleton rules). With `e = x_ref − x` and `+λr` in τ, `V = ½ sᵀMn s + Σ θ̃ᵀθ̃/(2Γ)` decreases
//! under `θ̂̇ = +Γ s ψ̄`; the printed minus sign would make the fuzzy term push `s` away from 0.

use super::{
    check, inputs_finite, limit_torque, ControlOutput, Controller, ParamError, Reference,
    RunOptions, NAN3,
};
use crate::dynamics::NominalDynamics;
use crate::math::{abs, add, exp, mat_vec, sub, Vec3};
use core::f64::consts::PI;

/// Number of fuzzy sets per joint (NB, NS, ZE, PS, PB; Table 5).
pub const N_RULES: usize = 5;

/// AFSMC parameters (`Copy`). Table 6 names: λ → `lambda1`, k1 → `lambda2`, Γ → `gamma`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AfsmcParams {
    /// Control period `h` \[s\].
    pub h: f64,
    /// Sliding-surface slope `λ1` [1/s].
    pub lambda1: Vec3,
    /// Linear gain `λ2` [N·m·s/rad].
    pub lambda2: Vec3,
    /// Adaptation gain `Γ` (43) [N·m·s/rad · 1/s].
    pub gamma: Vec3,
    /// Gaussian widths `wi` of (44) [rad/s]: (3π/48, 20π/48, 3π/48) as printed (joint 2's may be
    /// an extraction error of the paper's text; kept as printed, docs/control.md).
    pub widths: Vec3,
    /// Projection bound on every weight, `|θ̂ij| ≤ θmax` [N·m].
    pub theta_max: Vec3,
    /// Actuation delay in periods, 0 or 1 (used by the runner's actuator).
    pub delay_periods: u8,
    /// Symmetric torque limit per joint [N·m]; `None` = unlimited.
    pub tau_max: Option<Vec3>,
}

impl AfsmcParams {
    /// Table 6: λ = (400, 600, 600), k1 = (10, 20, 8), Γ = 1500; widths of (44); the paper
    /// gives no projection bound: θmax = 500 N·m, about three times SMC's λr (the fixed
    /// switching gain AFSMC replaces), so the projection only catches runaway.
    pub const fn table6() -> Self {
        AfsmcParams {
            h: 1e-3,
            lambda1: [400.0, 600.0, 600.0],
            lambda2: [10.0, 20.0, 8.0],
            gamma: [1500.0, 1500.0, 1500.0],
            widths: [3.0 * PI / 48.0, 20.0 * PI / 48.0, 3.0 * PI / 48.0],
            theta_max: [500.0, 500.0, 500.0],
            delay_periods: 0,
            tau_max: None,
        }
    }
    /// Check every field (finite; gains, widths, θmax > 0; `h > 0`; delay 0/1).
    pub fn validate(&self) -> Result<(), ParamError> {
        check::common(self.h, self.delay_periods, &self.tau_max)?;
        check::positive3("lambda1", "1/s", &self.lambda1)?;
        check::positive3("lambda2", "N·m·s/rad", &self.lambda2)?;
        check::positive3("gamma", "N·m/rad", &self.gamma)?;
        check::positive3("widths", "rad/s", &self.widths)?;
        check::positive3("theta_max", "N·m", &self.theta_max)?;
        Ok(())
    }
}

impl Default for AfsmcParams {
    fn default() -> Self {
        Self::table6()
    }
}

/// AFSMC state: the fuzzy weights `θ̂i` (one row of five per joint) [N·m].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AfsmcState {
    /// `θ̂[i][j]`: joint i, rule j.
    pub theta: [[f64; N_RULES]; 3],
}

/// Normalised memberships `ψ̄(s)` of (44) for width `w`: the Gaussians divided by their sum.
/// Computed relative to the nearest centre m, `ψj/ψm = exp(−(xj − xm)(xj + xm))` with
/// `xj = (s − cj)/w` — a difference of squares without the squares, so neither cancellation far
/// from the centres nor `∞ − ∞` for huge `s`: finite, summing to 1, for any finite `s` (the raw
/// Gaussians all underflow for `|s| ≳ 30 w`). One `exp` per set; the controller's step uses the
/// one-`exp`-per-joint form of `Fuzzy`, equal to rounding.
#[inline]
pub fn memberships(s: f64, w: f64) -> [f64; N_RULES] {
    let c = |j: usize| -PI / 12.0 + (j as f64) * PI / 24.0;
    // Nearest centre: the number of midpoints below s (robust where s − c rounds to s).
    let mut m = 0;
    for j in 0..N_RULES - 1 {
        if s > c(j) + PI / 48.0 {
            m = j + 1;
        }
    }
    let xm = (s - c(m)) / w;
    let mut psi = [0.0; N_RULES];
    let mut sum = 0.0;
    for (j, p) in psi.iter_mut().enumerate() {
        *p = if j == m {
            1.0
        } else {
            // (xj − xm)(xj + xm) ≥ 0; a product may overflow to +∞, whose exp is 0
            exp(-(((c(m) - c(j)) / w) * ((s - c(j)) / w + xm)))
        };
        sum += *p;
    }
    // sum ≥ 1 (the nearest centre contributes 1)
    for p in psi.iter_mut() {
        *p /= sum;
    }
    psi
}

/// The largest `d² = (Δ/w)²` (Δ = π/24 the spacing of the centres) for which [`Fuzzy`] takes
/// its one-`exp` path: its factors stay within `e^{±4d²}`, far inside the `f64` range. Only a
/// width below Δ/12 (0.022 rad/s) is past it (Table 6: d² = 0.44 and 0.01).
const D2_MAX: f64 = 144.0;

/// Width-only constants of (44) for one joint, so a step evaluates the five memberships with
/// one `exp` instead of five. The centres are evenly spaced, `c_j = c_m + (j − m) Δ`, so with
/// `x = (s − c_m)/w` relative to the nearest centre m and `d = Δ/w`,
/// `exp(−((s − c_j)/w)²) / exp(−x²) = exp(n t − n² d²)` with `n = j − m`, `t = 2 d x`:
/// the n-th power of `e^{±t}` times `κ_n = exp(−n² d²)`. Near the centres `|t| ≤ d²`; beyond
/// the outer centres only the powers that decay are needed, so nothing overflows.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Fuzzy {
    /// `1/w` [s/rad].
    inv_w: f64,
    /// `2 d / w` [s/rad]: `t = 2 d x = (2d/w)(s − c_m)`.
    two_d_over_w: f64,
    /// `κ_n = exp(−n² d²)`, n = 0…4.
    kappa: [f64; N_RULES],
    /// `d² ≤ D2_MAX`: the one-`exp` path applies; else the direct [`memberships`].
    fast: bool,
}

impl Fuzzy {
    fn of(w: f64) -> Self {
        let d = (PI / 24.0) / w;
        Fuzzy {
            inv_w: 1.0 / w,
            two_d_over_w: 2.0 * d / w,
            kappa: core::array::from_fn(|n| exp(-((n * n) as f64) * d * d)),
            fast: d * d <= D2_MAX,
        }
    }

    /// [`memberships`]`(s, w)` to rounding (a few ulps; checked in the tests).
    #[inline]
    fn memberships(&self, s: f64, w: f64) -> [f64; N_RULES] {
        if !self.fast {
            return memberships(s, w);
        }
        // Nearest centre m: the number of midpoints below s (a tie either way gives the same
        // memberships).
        let m = (0..N_RULES - 1)
            .filter(|&j| s > -PI / 12.0 + (j as f64) * PI / 24.0 + PI / 48.0)
            .count();
        let c_m = -PI / 12.0 + (m as f64) * PI / 24.0;
        let t = self.two_d_over_w * (s - c_m);
        // e^{−|t|} ≤ 1 and its inverse: the powers toward the side t points to grow, the
        // others decay (only the decaying ones exist where |t| > d²).
        let down = exp(-abs(t));
        let up = 1.0 / down;
        let pow = |b: f64| {
            let b2 = b * b;
            [1.0, b, b2, b2 * b, b2 * b2]
        };
        let (pd, pu) = (pow(down), pow(up));
        let mut psi = [0.0; N_RULES];
        let mut sum = 0.0;
        for (j, p) in psi.iter_mut().enumerate() {
            let (n, toward) = if j >= m {
                (j - m, t > 0.0)
            } else {
                (m - j, t < 0.0)
            };
            *p = self.kappa[n] * if toward { pu[n] } else { pd[n] };
            sum += *p;
        }
        // sum ≥ 1 (the nearest centre contributes κ0 = 1)
        let inv = 1.0 / sum;
        for p in psi.iter_mut() {
            *p *= inv;
        }
        psi
    }
}

/// AFSMC with nominal model `N`.
#[derive(Clone, Debug)]
pub struct Afsmc<N: NominalDynamics> {
    params: AfsmcParams,
    /// Always `Fuzzy::of` the widths of `params` (set with them).
    fuzzy: [Fuzzy; 3],
    /// Controller state.
    pub state: AfsmcState,
    model: N,
}

impl<N: NominalDynamics> Afsmc<N> {
    /// Validate `params` and build the controller.
    pub fn new(params: AfsmcParams, model: N) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Afsmc {
            params,
            fuzzy: params.widths.map(Fuzzy::of),
            state: AfsmcState::default(),
            model,
        })
    }
    /// The parameters.
    pub fn params(&self) -> &AfsmcParams {
        &self.params
    }
}

impl<N: NominalDynamics> Controller for Afsmc<N> {
    #[inline]
    fn step_into(&mut self, q: &Vec3, dq: &Vec3, r: &Reference, out: &mut ControlOutput) {
        if !inputs_finite(q, dq, r) {
            *out = ControlOutput::fault();
            return;
        }
        // By reference: copying the parameters (~300 bytes) cost a memcpy per step.
        let p = &self.params;
        // One call: models that share work between Mn and Fn (the rigid leg's trigonometry,
        // the underwater model's quadrature) do it once per step.
        let (mn, f) = self.model.mass_and_bias(q, dq);
        let e1 = sub(&r.q, q);
        let e2 = sub(&r.dq, dq);
        let mut s = [0.0; 3];
        let mut acc = [0.0; 3];
        let mut sw = [0.0; 3];
        let mut psi = [[0.0; N_RULES]; 3];
        for i in 0..3 {
            s[i] = e2[i] + p.lambda1[i] * e1[i];
            acc[i] = r.ddq[i] + p.lambda1[i] * e2[i];
            psi[i] = self.fuzzy[i].memberships(s[i], p.widths[i]);
            let lambda_r: f64 = (0..N_RULES)
                .map(|j| self.state.theta[i][j] * psi[i][j])
                .sum();
            sw[i] = p.lambda2[i] * s[i] + lambda_r;
        }
        let tau_unlimited = add(&add(&mat_vec(&mn, &acc), &f), &sw);
        let (tau, sat) = limit_torque(&tau_unlimited, &p.tau_max);

        // Advance θ̂ (43) with the projection; anti-windup: λr,i moves by h Γ s |ψ̄|² (sign of
        // s), so a joint saturated in the direction of sign(s) does not adapt.
        for i in 0..3 {
            let dir = if s[i] > 0.0 {
                1
            } else if s[i] < 0.0 {
                -1
            } else {
                0
            };
            if sat[i] != 0 && sat[i] == dir {
                continue;
            }
            for j in 0..N_RULES {
                let th = self.state.theta[i][j] + p.h * p.gamma[i] * s[i] * psi[i][j];
                self.state.theta[i][j] = th.clamp(-p.theta_max[i], p.theta_max[i]);
            }
        }
        out.tau_unlimited = tau_unlimited;
        out.s = s;
        out.x_hat = [NAN3; 3];
        out.l_gain = NAN3;
        out.finish(tau, sat);
    }
    fn reset(&mut self) {
        self.state = AfsmcState::default();
    }
    fn period(&self) -> f64 {
        self.params.h
    }
    fn delay_periods(&self) -> u8 {
        self.params.delay_periods
    }
    fn set_run_options(&mut self, o: &RunOptions) -> Result<(), ParamError> {
        let mut p = self.params;
        p.delay_periods = o.delay_periods;
        p.tau_max = o.tau_max;
        p.validate()?;
        self.params = p;
        self.fuzzy = p.widths.map(Fuzzy::of);
        self.reset();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_exp_memberships_equal_the_direct_ones() {
        // Table 6's widths, a narrow and a wide one, and one past D2_MAX (direct path).
        for w in [
            3.0 * PI / 48.0,
            20.0 * PI / 48.0,
            0.03,
            5.0,
            (PI / 24.0) / 13.0,
        ] {
            let f = Fuzzy::of(w);
            assert_eq!(f.fast, w > (PI / 24.0) / 12.0, "w = {w}");
            let mut worst = 0.0f64;
            for k in -40_000..=40_000 {
                // across every centre, the midpoints between them and far beyond the ends
                let s = k as f64 * 2.5e-5 * (1.0 + (k as f64 / 4e4).powi(8) * 4e4);
                let (a, b) = (f.memberships(s, w), memberships(s, w));
                assert!((a.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                for j in 0..N_RULES {
                    assert!(a[j].is_finite() && a[j] >= 0.0, "s = {s}, w = {w}");
                    worst = worst.max((a[j] - b[j]).abs());
                }
            }
            assert!(worst <= 4e-15, "w = {w}: {worst:e}");
        }
        // ties between two centres, exactly at a centre
        let f = Fuzzy::of(0.2);
        for s in [0.0, PI / 48.0, -PI / 48.0, -PI / 12.0, PI / 12.0] {
            let (a, b) = (f.memberships(s, 0.2), memberships(s, 0.2));
            for j in 0..N_RULES {
                assert!((a[j] - b[j]).abs() <= 4e-15, "s = {s}: {a:?} vs {b:?}");
            }
        }
        // |s| so large that squares of (s − c)/w would overflow (∞ − ∞): both forms give the
        // limit, only the outer set firing
        for w in [0.2, 1e-3] {
            for (s, one) in [(1e300, 4), (-1e300, 0), (f64::MAX, 4), (-f64::MAX, 0)] {
                let mut hot = [0.0; N_RULES];
                hot[one] = 1.0;
                assert_eq!(Fuzzy::of(w).memberships(s, w), hot, "s = {s}, w = {w}");
                assert_eq!(memberships(s, w), hot, "s = {s}, w = {w}");
            }
        }
    }

    #[test]
    fn memberships_sum_to_one_and_stay_finite() {
        for &s in &[-1e6, -3.0, -0.2, 0.0, 0.01, 0.3, 50.0, 1e9] {
            let m = memberships(s, 3.0 * PI / 48.0);
            let sum: f64 = m.iter().sum();
            assert!((sum - 1.0).abs() < 1e-12, "s={s}");
            assert!(m.iter().all(|x| x.is_finite() && *x >= 0.0));
        }
        // far out on the positive side only PB fires
        assert!((memberships(10.0, 0.2)[4] - 1.0).abs() < 1e-12);
        // at the centre of ZE, symmetric
        let m = memberships(0.0, 0.3);
        assert!((m[0] - m[4]).abs() < 1e-15 && (m[1] - m[3]).abs() < 1e-15);
    }
}
