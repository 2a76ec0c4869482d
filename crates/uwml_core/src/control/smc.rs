//! The SMC baseline, eq. (40) with the boundary layer of Section 6.1 (docs/control.md):
//!
//! ```text
//! τ = Mn (q̈_ref + λ1 e2) + Fn(q, q̇) + λ2 s + λr sat(s/δ)
//! ```
//!
//! Unlike (19), `λ2 s + λr sat(s/δ)` is a torque here (not multiplied by `Mn`).

use super::smceso::switching;
use super::{
    check, inputs_finite, limit_torque, ControlOutput, Controller, ParamError, Reference,
    RunOptions, NAN3,
};
use crate::dynamics::NominalDynamics;
use crate::math::{add, mat_vec, sub, Vec3};

/// SMC parameters (`Copy`). Table 6 names: λ → `lambda1`, k1 → `lambda2`, k2 → `lambda_r`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmcParams {
    /// Control period `h` \[s\].
    pub h: f64,
    /// Sliding-surface slope `λ1` [1/s].
    pub lambda1: Vec3,
    /// Linear gain `λ2` [N·m·s/rad].
    pub lambda2: Vec3,
    /// Switching gain `λr` [N·m].
    pub lambda_r: Vec3,
    /// Boundary-layer thickness `δ` [rad/s] (> 0).
    pub delta: Vec3,
    /// Actuation delay in periods, 0 or 1 (used by the runner's actuator; SMC has no observer).
    pub delay_periods: u8,
    /// Symmetric torque limit per joint [N·m]; `None` = unlimited.
    pub tau_max: Option<Vec3>,
}

impl SmcParams {
    /// Table 6: λ = (400, 600, 600), k1 = (10, 20, 8), k2 = (150, 180, 100), δ = 0.1.
    pub const fn table6() -> Self {
        SmcParams {
            h: 1e-3,
            lambda1: [400.0, 600.0, 600.0],
            lambda2: [10.0, 20.0, 8.0],
            lambda_r: [150.0, 180.0, 100.0],
            delta: [0.1, 0.1, 0.1],
            delay_periods: 0,
            tau_max: None,
        }
    }
    /// Check every field (finite; gains and δ > 0; `h > 0`; delay 0/1).
    pub fn validate(&self) -> Result<(), ParamError> {
        check::common(self.h, self.delay_periods, &self.tau_max)?;
        check::positive3("lambda1", "1/s", &self.lambda1)?;
        check::positive3("lambda2", "N·m·s/rad", &self.lambda2)?;
        check::positive3("lambda_r", "N·m", &self.lambda_r)?;
        check::positive3("delta", "rad/s", &self.delta)?;
        Ok(())
    }
}

impl Default for SmcParams {
    fn default() -> Self {
        Self::table6()
    }
}

/// SMC has no dynamic state; the type exists so every controller has the same shape.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SmcState;

/// SMC with nominal model `N`.
#[derive(Clone, Debug)]
pub struct Smc<N: NominalDynamics> {
    params: SmcParams,
    /// Controller state (none).
    pub state: SmcState,
    model: N,
}

impl<N: NominalDynamics> Smc<N> {
    /// Validate `params` and build the controller.
    pub fn new(params: SmcParams, model: N) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Smc {
            params,
            state: SmcState,
            model,
        })
    }
    /// The parameters.
    pub fn params(&self) -> &SmcParams {
        &self.params
    }
}

impl<N: NominalDynamics> Controller for Smc<N> {
    #[inline]
    fn step_into(&mut self, q: &Vec3, dq: &Vec3, r: &Reference, out: &mut ControlOutput) {
        if !inputs_finite(q, dq, r) {
            *out = ControlOutput::fault();
            return;
        }
        let p = &self.params;
        // One call: models that share work between Mn and Fn (the rigid leg's trigonometry,
        // the underwater model's quadrature) do it once per step.
        let (mn, f) = self.model.mass_and_bias(q, dq);
        let e1 = sub(&r.q, q);
        let e2 = sub(&r.dq, dq);
        let mut s = [0.0; 3];
        let mut acc = [0.0; 3];
        let mut sw = [0.0; 3];
        for i in 0..3 {
            s[i] = e2[i] + p.lambda1[i] * e1[i];
            acc[i] = r.ddq[i] + p.lambda1[i] * e2[i];
            sw[i] = p.lambda2[i] * s[i] + p.lambda_r[i] * switching(s[i], p.delta[i]);
        }
        let tau_unlimited = add(&add(&mat_vec(&mn, &acc), &f), &sw);
        let (tau, sat) = limit_torque(&tau_unlimited, &p.tau_max);
        out.tau_unlimited = tau_unlimited;
        out.s = s;
        out.x_hat = [NAN3; 3];
        out.l_gain = NAN3;
        out.finish(tau, sat);
    }
    fn reset(&mut self) {}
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
        self.reset();
        Ok(())
    }
}
