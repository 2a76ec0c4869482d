//! The joint resistances τf (seal) and τs (compensation oil), with the operating-point factors
//! memoised per environment.

use super::*;
use crate::math::{self, Vec3, ZERO3};

/// `exp(arg)` memoised for one argument: the operating-point factors exp(αp p) of the seal's
/// bf(p) and μ(p, T) of the oil are computed when the environment is set, not every step.
///
/// A lookup hits only when the argument computed from the current fields equals the stored one
/// bit for bit, so a model whose `pub` fields (`env`, `params`) were changed directly stays
/// exact: it just evaluates `exp` again until `set_environment` refreshes the memo.
#[derive(Clone, Copy, Debug)]
struct ExpMemo {
    arg: f64,
    value: f64,
}

impl ExpMemo {
    fn new(arg: f64) -> Self {
        ExpMemo {
            arg,
            value: math::exp(arg),
        }
    }

    #[inline]
    fn exp(&self, arg: f64) -> f64 {
        if arg == self.arg {
            self.value
        } else {
            math::exp(arg)
        }
    }
}

/// The memoised pressure (and temperature) factors of the three joints' τf and τs.
#[derive(Clone, Copy, Debug)]
pub struct PressureFactors {
    seal: [ExpMemo; 3],
    oil: [ExpMemo; 3],
}

/// A memo carries no state of its own (it reproduces `exp` of the fields exactly), so it never
/// makes two models unequal.
impl PartialEq for PressureFactors {
    fn eq(&self, _other: &Self) -> bool {
        true
    }
}

impl PressureFactors {
    /// The factors of `params` at `env` (one `exp` per joint and term).
    pub fn new(params: &UnderwaterParams, env: &Environment) -> Self {
        let p = env.pressure_mpa;
        PressureFactors {
            seal: core::array::from_fn(|j| match &params.seal[j] {
                SealModel::Parametric(s) => ExpMemo::new(s.pressure_exponent(p)),
                SealModel::Table(_) => ExpMemo::new(0.0),
            }),
            oil: core::array::from_fn(|j| match &params.oil[j] {
                OilModel::Parametric(o) => ExpMemo::new(o.exponent(p, env.temperature_c)),
                OilModel::Table(_) => ExpMemo::new(0.0),
            }),
        }
    }
}

/// The joint torques τf (seal) and τs (oil) [N·m] of all joints at `dq` [rad/s] in `env`
/// (docs/disturbances.md "Dynamic seal resistance τf", "Compensation-oil viscous resistance τs").
#[inline]
pub fn joint_resistance(params: &UnderwaterParams, dq: &Vec3, env: &Environment) -> (Vec3, Vec3) {
    let mut tf = ZERO3;
    let mut ts = ZERO3;
    for j in 0..3 {
        tf[j] = params.seal[j].torque(dq[j], env);
        ts[j] = params.oil[j].torque(dq[j], env);
    }
    (tf, ts)
}

/// [`joint_resistance`] with the operating-point factors from `memo`: bit-identical.
#[inline]
pub fn joint_resistance_memo(
    params: &UnderwaterParams,
    dq: &Vec3,
    env: &Environment,
    memo: &PressureFactors,
) -> (Vec3, Vec3) {
    let p = env.pressure_mpa;
    let mut tf = ZERO3;
    let mut ts = ZERO3;
    for j in 0..3 {
        tf[j] = match &params.seal[j] {
            SealModel::Parametric(s) => {
                s.torque_with(dq[j], p, memo.seal[j].exp(s.pressure_exponent(p)))
            }
            SealModel::Table(t) => t.eval(dq[j], p),
        };
        ts[j] = match &params.oil[j] {
            OilModel::Parametric(o) => {
                let e = memo.oil[j].exp(o.exponent(p, env.temperature_c));
                o.coefficient_with(e) * dq[j]
            }
            OilModel::Table(t) => t.eval(dq[j], p),
        };
    }
    (tf, ts)
}
