//! Joint-space controllers of the paper, stepped at a fixed period `h` (docs/control.md, docs/discretisation.md).
//!
//! - [`eso`]: the linear extended state observer, eqs. (7)–(12).
//! - [`astsmc`]: ASTSMC-ESO, eqs. (13)–(36), the paper's contribution.
//! - [`smceso`]: SMC-ESO, eqs. (17)–(19).
//! - [`smc`]: the SMC baseline with a boundary layer, eq. (40).
//! - [`afsmc`]: the adaptive fuzzy SMC baseline, eqs. (41)–(44).
//! - [`validate`]: the sufficient gain conditions of Theorem 2 / (A17) as per-joint findings.
//!
//! Every controller is a `Params` value (`Copy`, validated once) plus a `State` (what a reset or a
//! snapshot touches) plus the nominal model `N: NominalDynamics` it compensates. They share one
//! step shape, the [`Controller`] trait: measurement and reference in, torque and diagnostics out.
//! The step never fails and never allocates: parameters were validated when the controller was
//! built, and a non-finite measurement or reference yields zero torque with `input_fault` set.
//!
//! Each step follows docs/discretisation.md exactly: (1) observer, (2) control law and torque limit, (3) forward
//! Euler advance of the controller's own states.

pub mod afsmc;
pub mod astsmc;
pub mod eso;
mod kind;
pub mod smc;
pub mod smceso;
pub mod validate;

pub use afsmc::{Afsmc, AfsmcParams, AfsmcState};
pub use astsmc::{AstSmcEso, AstSmcEsoParams, AstSmcEsoState};
pub use eso::{Eso, EsoState};
pub use kind::ControllerKind;
pub use smc::{Smc, SmcParams, SmcState};
pub use smceso::{SmcEso, SmcEsoParams, SmcEsoState};
pub use validate::{validate_gains, Condition, Finding, Findings};

use crate::dynamics::NominalDynamics;
use crate::math::Vec3;

/// How the observer state is initialised at the first step after construction or reset (docs/discretisation.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ObserverInit {
    /// `x̂ = (q, q̇, 0)` from the first measurement (the default; what hardware wants).
    #[default]
    Measured,
    /// `x̂ = 0` (the paper's simulation, Section 5.1).
    Zero,
}

impl ObserverInit {
    /// The API name: `"measured"` or `"zero"`.
    pub fn name(self) -> &'static str {
        match self {
            ObserverInit::Measured => "measured",
            ObserverInit::Zero => "zero",
        }
    }
    /// Parse the API name (`"measured"` / `"zero"`).
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "measured" => Some(ObserverInit::Measured),
            "zero" => Some(ObserverInit::Zero),
            _ => None,
        }
    }
}

/// The joint reference at step k (the paper's subscript d): position \[rad\], velocity [rad/s],
/// acceleration [rad/s²].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Reference {
    /// `q_ref` \[rad\].
    pub q: Vec3,
    /// `q̇_ref` [rad/s].
    pub dq: Vec3,
    /// `q̈_ref` [rad/s²].
    pub ddq: Vec3,
}

/// What every controller step returns: the torque and the diagnostics that telemetry, Python and
/// the tests read (STYLE: "return diagnostics from the step").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlOutput {
    /// Torque command after the torque limit [N·m] — what is sent to the drives.
    pub tau: Vec3,
    /// Torque before the limit [N·m].
    pub tau_unlimited: Vec3,
    /// Sliding variable `s = e2 + λ1 e1` (15) [rad/s].
    pub s: Vec3,
    /// Observer state at step k after its update, rows `x̂1` \[rad\], `x̂2` [rad/s], `x̂3` [rad/s²];
    /// NaN for controllers without an observer.
    pub x_hat: [Vec3; 3],
    /// Adaptive function `L = max(l0 + l, ε)` (32) used at step k \[1\]; NaN where not applicable.
    pub l_gain: Vec3,
    /// Per joint: the torque limit clipped the output at this step.
    pub saturated: [bool; 3],
    /// A measurement or reference was not finite: the output is zero torque and no state moved.
    pub input_fault: bool,
}

/// NaN diagnostics for a controller without an observer (`x_hat`) or adaptive gain (`l_gain`).
pub(crate) const NAN3: Vec3 = [f64::NAN; 3];

impl ControlOutput {
    /// Complete the output of a step that ran: the limited torque and `sat`, the per-joint
    /// sign of the clipping returned by [`limit_torque`] (0 = not clipped). The step has written
    /// the other fields itself (in place, so nothing is copied twice).
    #[inline]
    pub(crate) fn finish(&mut self, tau: Vec3, sat: [i8; 3]) {
        self.tau = tau;
        self.saturated = [sat[0] != 0, sat[1] != 0, sat[2] != 0];
        self.input_fault = false;
    }

    /// The output of a step that refused non-finite input: zero torque, NaN diagnostics.
    pub fn fault() -> Self {
        ControlOutput {
            tau: [0.0; 3],
            tau_unlimited: [0.0; 3],
            s: [f64::NAN; 3],
            x_hat: [[f64::NAN; 3]; 3],
            l_gain: [f64::NAN; 3],
            saturated: [false; 3],
            input_fault: true,
        }
    }
}

/// The one step shape shared by all controllers (docs/discretisation.md): measurement `q(k)` \[rad\],
/// `q̇(k)` [rad/s] and the reference at `t_k = k h` in, torque and diagnostics out.
pub trait Controller {
    /// One control period writing its torque and diagnostics into `out` (every field of `out`
    /// is overwritten). Never fails, never allocates. The primitive every controller
    /// implements: a caller that keeps one `ControlOutput` (a 1 kHz loop, a binding) saves
    /// moving its 27 `f64` per period.
    fn step_into(&mut self, q: &Vec3, dq: &Vec3, reference: &Reference, out: &mut ControlOutput);
    /// One control period returning the output: [`step_into`](Self::step_into) on a local
    /// output, the same law and the same result.
    #[inline]
    fn step(&mut self, q: &Vec3, dq: &Vec3, reference: &Reference) -> ControlOutput {
        let mut out = ControlOutput::fault();
        self.step_into(q, dq, reference, &mut out);
        out
    }
    /// Back to the initial state; the next step initialises the observer again.
    fn reset(&mut self);
    /// Control period `h` \[s\].
    fn period(&self) -> f64;
    /// Periods between a command and its application by the drives (0 or 1, docs/discretisation.md).
    fn delay_periods(&self) -> u8;
    /// Replace the run options a scenario fixes (docs/api.md) — `observer_init`, `delay_periods`,
    /// `tau_max` — keeping the gains, and reset. The options are validated first.
    fn set_run_options(&mut self, options: &RunOptions) -> Result<(), ParamError>;
}

/// The options a scenario imposes on a controller's parameters (docs/scenarios.md, docs/api.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunOptions {
    /// Observer initialisation (ignored by controllers without an observer).
    pub observer_init: ObserverInit,
    /// 0 or 1 control periods of actuation delay.
    pub delay_periods: u8,
    /// Symmetric torque limit per joint [N·m]; `None` = unlimited.
    pub tau_max: Option<Vec3>,
}

/// The core's parameter error, defined in [`crate::error`].
pub use crate::error::ParamError;

/// Validation helpers shared by the parameter types.
pub(crate) mod check {
    use super::ParamError;
    use crate::math::Vec3;

    /// `v` finite and `> 0`.
    pub fn positive(field: &'static str, unit: &'static str, v: f64) -> Result<(), ParamError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(ParamError {
                field,
                joint: None,
                unit,
                allowed: "finite and > 0",
                value: v,
            })
        }
    }
    /// Every element finite and `> 0`.
    pub fn positive3(field: &'static str, unit: &'static str, v: &Vec3) -> Result<(), ParamError> {
        for (i, x) in v.iter().enumerate() {
            if !(x.is_finite() && *x > 0.0) {
                return Err(ParamError {
                    field,
                    joint: Some(i as u8 + 1),
                    unit,
                    allowed: "finite and > 0",
                    value: *x,
                });
            }
        }
        Ok(())
    }
    /// Every element finite and `≥ 0`.
    pub fn nonneg3(field: &'static str, unit: &'static str, v: &Vec3) -> Result<(), ParamError> {
        for (i, x) in v.iter().enumerate() {
            if !(x.is_finite() && *x >= 0.0) {
                return Err(ParamError {
                    field,
                    joint: Some(i as u8 + 1),
                    unit,
                    allowed: "finite and >= 0",
                    value: *x,
                });
            }
        }
        Ok(())
    }
    /// The run options common to every controller: `h > 0`, delay 0/1, `tau_max` positive.
    pub fn common(h: f64, delay_periods: u8, tau_max: &Option<Vec3>) -> Result<(), ParamError> {
        if !(h.is_finite() && h > 0.0 && h <= 1.0) {
            return Err(ParamError {
                field: "h",
                joint: None,
                unit: "s",
                allowed: "finite, > 0 and <= 1",
                value: h,
            });
        }
        if delay_periods > 1 {
            return Err(ParamError {
                field: "delay_periods",
                joint: None,
                unit: "control periods",
                allowed: "0 or 1",
                value: delay_periods as f64,
            });
        }
        if let Some(t) = tau_max {
            positive3("tau_max", "N·m", t)?;
        }
        Ok(())
    }
}

/// The torques applied by the drives over the last two periods, for the observer's `τa`
/// (docs/discretisation.md: the output of step k−1, or of k−2 with one period of delay).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AppliedTorque {
    /// Limited output of step k−1 [N·m].
    pub prev1: Vec3,
    /// Limited output of step k−2 [N·m].
    pub prev2: Vec3,
}

impl AppliedTorque {
    /// `τa` over `[k−1, k]` for the given delay.
    #[inline]
    pub fn applied(&self, delay_periods: u8) -> Vec3 {
        if delay_periods == 0 {
            self.prev1
        } else {
            self.prev2
        }
    }
    /// Record the output of the current step.
    #[inline]
    pub fn push(&mut self, tau: &Vec3) {
        self.prev2 = self.prev1;
        self.prev1 = *tau;
    }
}

/// Clip `tau` to `±tau_max` element-wise; returns the clipped torque and per-joint saturation
/// direction (+1 clipped at the upper limit, −1 at the lower, 0 not clipped).
#[inline]
pub fn limit_torque(tau: &Vec3, tau_max: &Option<Vec3>) -> (Vec3, [i8; 3]) {
    match tau_max {
        None => (*tau, [0; 3]),
        Some(m) => {
            let mut out = *tau;
            let mut dir = [0i8; 3];
            for i in 0..3 {
                if tau[i] > m[i] {
                    out[i] = m[i];
                    dir[i] = 1;
                } else if tau[i] < -m[i] {
                    out[i] = -m[i];
                    dir[i] = -1;
                }
            }
            (out, dir)
        }
    }
}

/// True when the measurement and the reference are finite (the step's only refusal).
///
/// Branch-free: `x · 0` is `±0` for finite `x` and NaN for ±∞ or NaN, and a sum is NaN as soon
/// as one term is, so one comparison replaces fifteen `is_finite` branches. Same answer as
/// `is_finite3` on every vector (checked in the tests).
#[inline]
pub(crate) fn inputs_finite(q: &Vec3, dq: &Vec3, r: &Reference) -> bool {
    let z = |v: &Vec3| (v[0] * 0.0 + v[1] * 0.0) + v[2] * 0.0;
    ((z(q) + z(dq)) + (z(&r.q) + z(&r.dq)) + z(&r.ddq)) == 0.0
}

/// The parameters of any of the four controllers, so a scenario runner or a binding can hold
/// one without being generic over the controller type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnyParams {
    /// ASTSMC-ESO.
    AstSmcEso(AstSmcEsoParams),
    /// SMC-ESO.
    SmcEso(SmcEsoParams),
    /// SMC with boundary layer.
    Smc(SmcParams),
    /// AFSMC.
    Afsmc(AfsmcParams),
}

impl AnyParams {
    /// Control period `h` \[s\].
    pub fn h(&self) -> f64 {
        match self {
            AnyParams::AstSmcEso(p) => p.h,
            AnyParams::SmcEso(p) => p.h,
            AnyParams::Smc(p) => p.h,
            AnyParams::Afsmc(p) => p.h,
        }
    }
    /// Build the controller with nominal model `model` (validates the parameters).
    pub fn build<N: NominalDynamics>(&self, model: N) -> Result<AnyController<N>, ParamError> {
        Ok(match self {
            AnyParams::AstSmcEso(p) => AnyController::AstSmcEso(AstSmcEso::new(*p, model)?),
            AnyParams::SmcEso(p) => AnyController::SmcEso(SmcEso::new(*p, model)?),
            AnyParams::Smc(p) => AnyController::Smc(Smc::new(*p, model)?),
            AnyParams::Afsmc(p) => AnyController::Afsmc(Afsmc::new(*p, model)?),
        })
    }
}

/// Any of the four controllers behind one concrete type (static dispatch by `match`).
#[derive(Clone, Debug)]
pub enum AnyController<N: NominalDynamics> {
    /// ASTSMC-ESO.
    AstSmcEso(AstSmcEso<N>),
    /// SMC-ESO.
    SmcEso(SmcEso<N>),
    /// SMC.
    Smc(Smc<N>),
    /// AFSMC.
    Afsmc(Afsmc<N>),
}

macro_rules! any_dispatch {
    ($self:ident, $c:ident => $e:expr) => {
        match $self {
            AnyController::AstSmcEso($c) => $e,
            AnyController::SmcEso($c) => $e,
            AnyController::Smc($c) => $e,
            AnyController::Afsmc($c) => $e,
        }
    };
}

impl<N: NominalDynamics> Controller for AnyController<N> {
    #[inline]
    fn step_into(&mut self, q: &Vec3, dq: &Vec3, reference: &Reference, out: &mut ControlOutput) {
        any_dispatch!(self, c => c.step_into(q, dq, reference, out))
    }
    fn reset(&mut self) {
        any_dispatch!(self, c => c.reset())
    }
    fn period(&self) -> f64 {
        any_dispatch!(self, c => c.period())
    }
    fn delay_periods(&self) -> u8 {
        any_dispatch!(self, c => c.delay_periods())
    }
    fn set_run_options(&mut self, options: &RunOptions) -> Result<(), ParamError> {
        any_dispatch!(self, c => c.set_run_options(options))
    }
}
