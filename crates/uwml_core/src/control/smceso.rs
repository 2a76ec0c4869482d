//! SMC-ESO, eqs. (17)–(19) (Section 4.1):
//!
//! ```text
//! τ   = τeq + τsw                                                    (17)
//! τeq = Mn (q̈_ref + λ1 e2 − x̂3) + Fn(q, q̇)                          (18)
//! τsw = Mn (λ2 s + λr sign(s))                                       (19), λ2 where (19) prints λ1
//! ```
//!
//! `sign(s)` as printed; with `delta > 0` it is replaced by the boundary layer `sat(s/δ)` of the
//! SMC baseline (40) — a choice the paper leaves open, off (δ = 0) in [`SmcEsoParams::table6`].

use super::eso::{Eso, EsoGains, EsoState};
use super::{
    check, inputs_finite, limit_torque, AppliedTorque, ControlOutput, Controller, ObserverInit,
    ParamError, Reference, RunOptions, NAN3,
};
use crate::dynamics::NominalDynamics;
use crate::math::{add, mat_vec, sign, solve_spd_adj, sub, Vec3};

/// SMC-ESO parameters (`Copy`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmcEsoParams {
    /// Control period `h` \[s\].
    pub h: f64,
    /// ESO bandwidth `ω0` [rad/s].
    pub omega0: f64,
    /// Sliding-surface slope `λ1` (15) [1/s].
    pub lambda1: Vec3,
    /// Linear reaching gain `λ2` (19) [1/s].
    pub lambda2: Vec3,
    /// Switching gain `λr` (19) [rad/s²].
    pub lambda_r: Vec3,
    /// Boundary layer `δ` [rad/s]: 0 = `sign(s)` exactly as (19); > 0 = `sat(s/δ)`.
    pub delta: Vec3,
    /// Observer initialisation.
    pub observer_init: ObserverInit,
    /// Actuation delay in periods, 0 or 1.
    pub delay_periods: u8,
    /// Symmetric torque limit per joint [N·m]; `None` = unlimited.
    pub tau_max: Option<Vec3>,
}

impl SmcEsoParams {
    /// docs/control.md: the paper gives no table for SMC-ESO; use SMC's Table 6 gains
    /// (λ1 = λ, λ2 = k1, λr = k2) with `ω0 = 60` and the `sign(s)` of (19) (δ = 0).
    pub const fn table6() -> Self {
        SmcEsoParams {
            h: 1e-3,
            omega0: 60.0,
            lambda1: [400.0, 600.0, 600.0],
            lambda2: [10.0, 20.0, 8.0],
            lambda_r: [150.0, 180.0, 100.0],
            delta: [0.0; 3],
            observer_init: ObserverInit::Measured,
            delay_periods: 0,
            tau_max: None,
        }
    }
    /// Check every field (finite; gains > 0; δ ≥ 0; `h > 0`; delay 0/1).
    pub fn validate(&self) -> Result<(), ParamError> {
        check::common(self.h, self.delay_periods, &self.tau_max)?;
        check::positive("omega0", "rad/s", self.omega0)?;
        check::positive3("lambda1", "1/s", &self.lambda1)?;
        check::positive3("lambda2", "1/s", &self.lambda2)?;
        check::positive3("lambda_r", "rad/s²", &self.lambda_r)?;
        check::nonneg3("delta", "rad/s", &self.delta)?;
        Ok(())
    }
}

impl Default for SmcEsoParams {
    fn default() -> Self {
        Self::table6()
    }
}

/// SMC-ESO state: the observer only.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SmcEsoState {
    /// Observer.
    pub eso: EsoState,
    /// Torque applied over the last periods, for the observer.
    pub applied: AppliedTorque,
}

/// `sign(s)` for `delta = 0`, else the boundary layer `sat(s/δ)`.
#[inline]
pub(crate) fn switching(s: f64, delta: f64) -> f64 {
    if delta > 0.0 {
        (s / delta).clamp(-1.0, 1.0)
    } else {
        sign(s)
    }
}

/// The observer gains of (9) times `h` for `p`.
fn eso_gains(p: &SmcEsoParams) -> EsoGains {
    Eso {
        omega0: p.omega0,
        h: p.h,
    }
    .gains()
}

/// SMC-ESO with nominal model `N`.
#[derive(Clone, Debug)]
pub struct SmcEso<N: NominalDynamics> {
    params: SmcEsoParams,
    /// Always the observer gains of `params` (set with them), so the step does not re-form them.
    gains: EsoGains,
    /// Controller state.
    pub state: SmcEsoState,
    model: N,
}

impl<N: NominalDynamics> SmcEso<N> {
    /// Validate `params` and build the controller.
    pub fn new(params: SmcEsoParams, model: N) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(SmcEso {
            params,
            gains: eso_gains(&params),
            state: SmcEsoState::default(),
            model,
        })
    }
    /// The parameters.
    pub fn params(&self) -> &SmcEsoParams {
        &self.params
    }
}

impl<N: NominalDynamics> Controller for SmcEso<N> {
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
        let tau_a = self.state.applied.applied(p.delay_periods);
        Eso::update_with(
            &self.gains,
            &mut self.state.eso,
            p.observer_init,
            q,
            dq,
            || solve_spd_adj(&mn, &sub(&tau_a, &f)).unwrap_or([0.0; 3]),
        );
        let x3 = self.state.eso.x[2];
        let mut acc = [0.0; 3];
        for i in 0..3 {
            let e1 = r.q[i] - q[i];
            let e2 = r.dq[i] - dq[i];
            let s = e2 + p.lambda1[i] * e1;
            acc[i] = r.ddq[i] + p.lambda1[i] * e2 - x3[i]
                + p.lambda2[i] * s
                + p.lambda_r[i] * switching(s, p.delta[i]);
            out.s[i] = s;
        }
        // Mn (q̈_ref + λ1 e2 − x̂3) + Mn (λ2 s + λr sign s) + Fn, one product.
        out.tau_unlimited = add(&mat_vec(&mn, &acc), &f);
        let (tau, sat) = limit_torque(&out.tau_unlimited, &p.tau_max);
        self.state.applied.push(&tau);
        out.x_hat = self.state.eso.x;
        out.l_gain = NAN3;
        out.finish(tau, sat);
    }
    fn reset(&mut self) {
        self.state = SmcEsoState::default();
    }
    fn period(&self) -> f64 {
        self.params.h
    }
    fn delay_periods(&self) -> u8 {
        self.params.delay_periods
    }
    fn set_run_options(&mut self, o: &RunOptions) -> Result<(), ParamError> {
        let mut p = self.params;
        p.observer_init = o.observer_init;
        p.delay_periods = o.delay_periods;
        p.tau_max = o.tau_max;
        p.validate()?;
        self.params = p;
        self.gains = eso_gains(&p);
        self.reset();
        Ok(())
    }
}
