//! The C parameter structs: the fields of the Python/Rust parameter types with the same names,
//! per-joint fields as `double[3]`, `observer_init` and `delay_periods` as `uint8_t`, `tau_max`
//! as `double[3]` with `INFINITY` for "no limit". Conversions to the core's types check what the
//! core's types cannot express (`observer_init` codes, per-joint infinite limits); the core's
//! `validate()` checks the rest when the controller is built.

use crate::codes::*;
use uwml_core::control::{AfsmcParams, AstSmcEsoParams, ObserverInit, SmcEsoParams, SmcParams};
use uwml_core::math::Vec3;

/// ASTSMC-ESO parameters, eqs. (13)-(36) (docs/control.md). Units as in the core's
/// `AstSmcEsoParams`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UwmlAstSmcEsoParams {
    /// Control period `h` `[s]`, in (0, 1] (the paper: 1e-3).
    pub h: f64,
    /// ESO bandwidth `omega0` `[rad/s]` (9) (the paper: 60).
    pub omega0: f64,
    /// Sliding-surface slope `lambda1` (15) `[1/s]`.
    pub lambda1: [f64; 3],
    /// Linear gain `k10` (21) `[1/s]`.
    pub k10: [f64; 3],
    /// Integral linear gain `k20` (21) `[1/s^2]`.
    pub k20: [f64; 3],
    /// Super-twisting gain `alpha0` (21) `[rad^0.5/s^1.5]`.
    pub alpha0: [f64; 3],
    /// Integral switching gain `beta0` (21) `[rad/s^3]`.
    pub beta0: [f64; 3],
    /// Low-pass time constant `Tlp` of (31) `[s]`.
    pub t_lp: [f64; 3],
    /// `a` of (35) `[1]`.
    pub a: [f64; 3],
    /// Initial adaptive value `l0` (32) `[1]`.
    pub l0: [f64; 3],
    /// First-layer adaptation rate `rho0` (33) `[1/s]`.
    pub rho0: [f64; 3],
    /// Second-layer adaptation gain `gamma` (34) `[1/s^2]`.
    pub gamma: [f64; 3],
    /// Dead zone `delta0` of (36) `[1]`, >= 0.
    pub delta0: [f64; 3],
    /// `epsilon` of (35), the floor of `L` `[1]`.
    pub epsilon: [f64; 3],
    /// Symmetric torque limit per joint `[N.m]`; `INFINITY` = no limit on that joint.
    pub tau_max: [f64; 3],
    /// `UWML_OBSERVER_INIT_MEASURED` or `UWML_OBSERVER_INIT_ZERO`.
    pub observer_init: u8,
    /// Actuation delay in control periods, 0 or 1 (docs/discretisation.md).
    pub delay_periods: u8,
    /// Explicit tail padding (ignored; the presets write zeros), so a PLC mirror of the struct
    /// has the same size without relying on its compiler's packing.
    pub _reserved: [u8; 6],
}

/// SMC-ESO parameters, eqs. (17)-(19) (docs/control.md).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UwmlSmcEsoParams {
    /// Control period `h` `[s]`, in (0, 1].
    pub h: f64,
    /// ESO bandwidth `omega0` `[rad/s]` (9).
    pub omega0: f64,
    /// Sliding-surface slope `lambda1` (15) `[1/s]`.
    pub lambda1: [f64; 3],
    /// Linear reaching gain `lambda2` (19) `[1/s]`.
    pub lambda2: [f64; 3],
    /// Switching gain `lambdar` (19) `[rad/s^2]`.
    pub lambda_r: [f64; 3],
    /// Boundary layer `delta` [rad/s]: 0 = `sign(s)` as (19), > 0 = `sat(s/delta)`.
    pub delta: [f64; 3],
    /// Symmetric torque limit per joint `[N.m]`; `INFINITY` = no limit on that joint.
    pub tau_max: [f64; 3],
    /// `UWML_OBSERVER_INIT_MEASURED` or `UWML_OBSERVER_INIT_ZERO`.
    pub observer_init: u8,
    /// Actuation delay in control periods, 0 or 1.
    pub delay_periods: u8,
    /// Explicit tail padding (ignored).
    pub _reserved: [u8; 6],
}

/// SMC parameters with a boundary layer, eq. (40) (docs/control.md).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UwmlSmcParams {
    /// Control period `h` `[s]`, in (0, 1].
    pub h: f64,
    /// Sliding-surface slope `lambda1` `[1/s]`.
    pub lambda1: [f64; 3],
    /// Linear gain `lambda2` `[N.m.s/rad]`.
    pub lambda2: [f64; 3],
    /// Switching gain `lambdar` `[N.m]`.
    pub lambda_r: [f64; 3],
    /// Boundary-layer thickness `delta` `[rad/s]`, > 0.
    pub delta: [f64; 3],
    /// Symmetric torque limit per joint `[N.m]`; `INFINITY` = no limit on that joint.
    pub tau_max: [f64; 3],
    /// Actuation delay in control periods, 0 or 1.
    pub delay_periods: u8,
    /// Explicit tail padding (ignored).
    pub _reserved: [u8; 7],
}

/// AFSMC parameters, eqs. (41)-(44) (docs/control.md).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UwmlAfsmcParams {
    /// Control period `h` `[s]`, in (0, 1].
    pub h: f64,
    /// Sliding-surface slope `lambda1` `[1/s]`.
    pub lambda1: [f64; 3],
    /// Linear gain `lambda2` `[N.m.s/rad]`.
    pub lambda2: [f64; 3],
    /// Adaptation gain `Gamma` (43).
    pub gamma: [f64; 3],
    /// Gaussian widths `wi` of (44) `[rad/s]`.
    pub widths: [f64; 3],
    /// Projection bound on every fuzzy weight `[N.m]`.
    pub theta_max: [f64; 3],
    /// Symmetric torque limit per joint `[N.m]`; `INFINITY` = no limit on that joint.
    pub tau_max: [f64; 3],
    /// Actuation delay in control periods, 0 or 1.
    pub delay_periods: u8,
    /// Explicit tail padding (ignored).
    pub _reserved: [u8; 7],
}

/// `double[3]` with `INFINITY` per joint -> the core's `Option<Vec3>`: all infinite = `None`
/// (no limit; the same step as the Rust API's), otherwise infinite joints get `f64::MAX`, which
/// clips nothing finite. NaN, <= 0 and -inf are left for the core's check to refuse.
fn tau_max_to_core(t: &[f64; 3]) -> Option<Vec3> {
    let inf = |x: f64| x == f64::INFINITY;
    if inf(t[0]) && inf(t[1]) && inf(t[2]) {
        None
    } else {
        Some(t.map(|x| if inf(x) { f64::MAX } else { x }))
    }
}

/// The core's `Option<Vec3>` -> `double[3]` (`None` = `INFINITY` on every joint).
fn tau_max_to_c(t: &Option<Vec3>) -> [f64; 3] {
    match t {
        None => [f64::INFINITY; 3],
        Some(v) => v.map(|x| if x == f64::MAX { f64::INFINITY } else { x }),
    }
}

fn observer_to_core(code: u8) -> Result<ObserverInit, i32> {
    match code {
        UWML_OBSERVER_INIT_MEASURED => Ok(ObserverInit::Measured),
        UWML_OBSERVER_INIT_ZERO => Ok(ObserverInit::Zero),
        _ => Err(UWML_E_OBSERVER_INIT),
    }
}

fn observer_to_c(o: ObserverInit) -> u8 {
    match o {
        ObserverInit::Measured => UWML_OBSERVER_INIT_MEASURED,
        ObserverInit::Zero => UWML_OBSERVER_INIT_ZERO,
    }
}

/// Conversion between a C parameter struct and the core's parameter type.
pub trait CParams: Copy {
    /// The core's parameter type.
    type Core: Copy;
    /// To the core's type; `Err` with a `UWML_E_*` code for what the core cannot represent.
    /// The core's `validate()` still runs when the controller is built.
    fn to_core(&self) -> Result<Self::Core, i32>;
    /// From the core's type (the presets).
    fn from_core(p: &Self::Core) -> Self;
}

impl CParams for UwmlAstSmcEsoParams {
    type Core = AstSmcEsoParams;
    fn to_core(&self) -> Result<AstSmcEsoParams, i32> {
        Ok(AstSmcEsoParams {
            h: self.h,
            omega0: self.omega0,
            lambda1: self.lambda1,
            k10: self.k10,
            k20: self.k20,
            alpha0: self.alpha0,
            beta0: self.beta0,
            t_lp: self.t_lp,
            a: self.a,
            l0: self.l0,
            rho0: self.rho0,
            gamma: self.gamma,
            delta0: self.delta0,
            epsilon: self.epsilon,
            observer_init: observer_to_core(self.observer_init)?,
            delay_periods: self.delay_periods,
            tau_max: tau_max_to_core(&self.tau_max),
        })
    }
    fn from_core(p: &AstSmcEsoParams) -> Self {
        UwmlAstSmcEsoParams {
            h: p.h,
            omega0: p.omega0,
            lambda1: p.lambda1,
            k10: p.k10,
            k20: p.k20,
            alpha0: p.alpha0,
            beta0: p.beta0,
            t_lp: p.t_lp,
            a: p.a,
            l0: p.l0,
            rho0: p.rho0,
            gamma: p.gamma,
            delta0: p.delta0,
            epsilon: p.epsilon,
            tau_max: tau_max_to_c(&p.tau_max),
            observer_init: observer_to_c(p.observer_init),
            delay_periods: p.delay_periods,
            _reserved: [0; 6],
        }
    }
}

impl CParams for UwmlSmcEsoParams {
    type Core = SmcEsoParams;
    fn to_core(&self) -> Result<SmcEsoParams, i32> {
        Ok(SmcEsoParams {
            h: self.h,
            omega0: self.omega0,
            lambda1: self.lambda1,
            lambda2: self.lambda2,
            lambda_r: self.lambda_r,
            delta: self.delta,
            observer_init: observer_to_core(self.observer_init)?,
            delay_periods: self.delay_periods,
            tau_max: tau_max_to_core(&self.tau_max),
        })
    }
    fn from_core(p: &SmcEsoParams) -> Self {
        UwmlSmcEsoParams {
            h: p.h,
            omega0: p.omega0,
            lambda1: p.lambda1,
            lambda2: p.lambda2,
            lambda_r: p.lambda_r,
            delta: p.delta,
            tau_max: tau_max_to_c(&p.tau_max),
            observer_init: observer_to_c(p.observer_init),
            delay_periods: p.delay_periods,
            _reserved: [0; 6],
        }
    }
}

impl CParams for UwmlSmcParams {
    type Core = SmcParams;
    fn to_core(&self) -> Result<SmcParams, i32> {
        Ok(SmcParams {
            h: self.h,
            lambda1: self.lambda1,
            lambda2: self.lambda2,
            lambda_r: self.lambda_r,
            delta: self.delta,
            delay_periods: self.delay_periods,
            tau_max: tau_max_to_core(&self.tau_max),
        })
    }
    fn from_core(p: &SmcParams) -> Self {
        UwmlSmcParams {
            h: p.h,
            lambda1: p.lambda1,
            lambda2: p.lambda2,
            lambda_r: p.lambda_r,
            delta: p.delta,
            tau_max: tau_max_to_c(&p.tau_max),
            delay_periods: p.delay_periods,
            _reserved: [0; 7],
        }
    }
}

impl CParams for UwmlAfsmcParams {
    type Core = AfsmcParams;
    fn to_core(&self) -> Result<AfsmcParams, i32> {
        Ok(AfsmcParams {
            h: self.h,
            lambda1: self.lambda1,
            lambda2: self.lambda2,
            gamma: self.gamma,
            widths: self.widths,
            theta_max: self.theta_max,
            delay_periods: self.delay_periods,
            tau_max: tau_max_to_core(&self.tau_max),
        })
    }
    fn from_core(p: &AfsmcParams) -> Self {
        UwmlAfsmcParams {
            h: p.h,
            lambda1: p.lambda1,
            lambda2: p.lambda2,
            gamma: p.gamma,
            widths: p.widths,
            theta_max: p.theta_max,
            tau_max: tau_max_to_c(&p.tau_max),
            delay_periods: p.delay_periods,
            _reserved: [0; 7],
        }
    }
}
