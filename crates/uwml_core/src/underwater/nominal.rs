//! The controller's nominal underwater model: the rigid nominal plus the nominal share of each
//! underwater term (eq. 4).

use super::*;
use crate::dynamics::NominalDynamics;
use crate::error::check_range;
use crate::math::{self, Mat3, Vec3, ZERO3};

/// How the controller's nominal model derives from the true one (eq. 4's "testing errors").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NominalSplit {
    /// τfn = `seal_factor` × τf \[1\]; 0.9 by default. Allowed [0, 2].
    pub seal_factor: f64,
    /// τsn = `oil_factor` × τs \[1\]; 0.9 by default. Allowed [0, 2].
    pub oil_factor: f64,
    /// τwn = `hydro_factor` × (drag + buoyancy) with the true CD and geometry \[1\]; 1.0 by
    /// default. Allowed [0, 2].
    pub hydro_factor: f64,
}

impl NominalSplit {
    /// The default split of docs/disturbances.md.
    pub const DEFAULT: NominalSplit = NominalSplit {
        seal_factor: 0.9,
        oil_factor: 0.9,
        hydro_factor: 1.0,
    };
    /// Validate the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range(
            "nominal.seal_factor",
            "1",
            "[0, 2]",
            self.seal_factor,
            0.0,
            2.0,
        )?;
        check_range(
            "nominal.oil_factor",
            "1",
            "[0, 2]",
            self.oil_factor,
            0.0,
            2.0,
        )?;
        check_range(
            "nominal.hydro_factor",
            "1",
            "[0, 2]",
            self.hydro_factor,
            0.0,
            2.0,
        )
    }
}

impl Default for NominalSplit {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// A nominal model with underwater terms (eqs. 7, 18): `Mn = Mrigid (+ MA)` and bias
/// `Fn = rigid bias + kf τf + ks τs − kw (drag + buoyancy)`.
///
/// The controller never sees q̈, so the added mass can only enter through Mn (where
/// `terms.added_mass` is set, as in `paper-sim-uw`). With `terms = Terms::NONE` it is exactly
/// its rigid part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnderwaterNominal<D> {
    /// The rigid-body nominal model (e.g. `LegParams`).
    pub rigid: D,
    /// The (true) underwater parameters the nominal terms are derived from.
    pub params: UnderwaterParams,
    /// Factors from true to nominal terms.
    pub split: NominalSplit,
    /// Terms included in the nominal model.
    pub terms: Terms,
    /// Current operating point (a run-time input). Change it with
    /// [`UnderwaterNominal::set_environment`] (validated; refreshes the memoised pressure
    /// factors); assigning the field directly is exact too, only slower (see `ExpMemo`).
    pub env: Environment,
    /// Quadrature of the Morison integrals.
    pub quadrature: Quadrature,
    /// exp(αp p) of each seal and μ(p, T)/μref of each oil model at `env`.
    factors: PressureFactors,
}

impl<D> UnderwaterNominal<D> {
    /// Build and validate; `terms`: which underwater terms the controller compensates.
    pub fn new(
        rigid: D,
        params: UnderwaterParams,
        split: NominalSplit,
        terms: Terms,
        env: Environment,
    ) -> Result<Self, ParamError> {
        params.validate()?;
        split.validate()?;
        env.validate()?;
        Ok(Self {
            rigid,
            params,
            split,
            terms,
            env,
            quadrature: Quadrature::GaussLegendre8,
            factors: PressureFactors::new(&params, &env),
        })
    }

    /// Change the operating point (depth, oil temperature) between steps; a rejected `env`
    /// leaves the model unchanged. The pressure factors exp(αp p) of τf and μ(p, T) of τs are
    /// evaluated here, once, instead of in every step.
    pub fn set_environment(&mut self, env: Environment) -> Result<(), ParamError> {
        env.validate()?;
        self.env = env;
        self.factors = PressureFactors::new(&self.params, &env);
        Ok(())
    }
}

impl<D: NominalDynamics> NominalDynamics for UnderwaterNominal<D> {
    fn mass_matrix(&self, q: &Vec3) -> Mat3 {
        let m = self.rigid.mass_matrix(q);
        if !self.terms.added_mass {
            return m;
        }
        let am_only = Terms {
            added_mass: true,
            ..Terms::NONE
        };
        let h = hydro_terms(&self.params.hydro, q, &ZERO3, self.quadrature, am_only);
        math::mat_add(&m, &h.added_mass)
    }

    fn bias(&self, q: &Vec3, dq: &Vec3) -> Vec3 {
        let mut b = self.rigid.bias(q, dq);
        let t = Terms {
            added_mass: false,
            ..self.terms
        };
        if t.any_hydro() {
            let h = hydro_terms(&self.params.hydro, q, dq, self.quadrature, t);
            let tw = math::add(&h.drag, &h.buoyancy);
            b = math::axpy(&b, -self.split.hydro_factor, &tw);
        }
        if self.terms.seal || self.terms.oil {
            let (tf, ts) = joint_resistance_memo(&self.params, dq, &self.env, &self.factors);
            if self.terms.seal {
                b = math::axpy(&b, self.split.seal_factor, &tf);
            }
            if self.terms.oil {
                b = math::axpy(&b, self.split.oil_factor, &ts);
            }
        }
        b
    }

    /// `mass_matrix` and `bias` from ONE `hydro_terms` pass (one `link_frames`, two point
    /// Jacobians per link) and the rigid model's own `mass_and_bias`. Added mass, drag and
    /// buoyancy accumulate separately in `hydro_terms`, so this is bit-identical to the two calls.
    fn mass_and_bias(&self, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        let (mut m, mut b) = self.rigid.mass_and_bias(q, dq);
        if self.terms.any_hydro() {
            let h = hydro_terms(&self.params.hydro, q, dq, self.quadrature, self.terms);
            if self.terms.added_mass {
                m = math::mat_add(&m, &h.added_mass);
            }
            if self.terms.drag || self.terms.buoyancy {
                let tw = math::add(&h.drag, &h.buoyancy);
                b = math::axpy(&b, -self.split.hydro_factor, &tw);
            }
        }
        if self.terms.seal || self.terms.oil {
            let (tf, ts) = joint_resistance_memo(&self.params, dq, &self.env, &self.factors);
            if self.terms.seal {
                b = math::axpy(&b, self.split.seal_factor, &tf);
            }
            if self.terms.oil {
                b = math::axpy(&b, self.split.oil_factor, &ts);
            }
        }
        (m, b)
    }
}
