//! The true underwater plant of the simulation: the rigid true dynamics plus the true underwater
//! terms of docs/disturbances.md — added mass in the plant, drag and buoyancy τw, seal τf and
//! oil τs — and the unmodelled reflected rotor inertia.
//!
//! The models themselves (and the controller's nominal share of them) are in
//! [`uwml_core::underwater`]; this is the plant that integrates them.

use uwml_core::error::{check_range, ParamError};
use uwml_core::math::{self, Mat3, Vec3, ZERO3};
use uwml_core::underwater::{
    hydro_terms, joint_resistance_memo, Environment, PressureFactors, Quadrature, Terms,
    UnderwaterParams,
};

use crate::plant::PlantDynamics;

/// The true plant dynamics with underwater terms (eq. 3): `M = Mrigid(t) + MA + diag(N² Jm)`,
/// bias `= rigid bias(t) + τf + τs − (drag + buoyancy)`.
///
/// `rotor_inertia` is the reflected rotor (and wave generator) inertia N² Jm per joint
/// [kg·m²] — not in the paper's nominal model; zero switches it off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnderwaterPlant<D> {
    /// The rigid-body true dynamics (possibly time-varying, e.g. the paper's condition (38)).
    pub rigid: D,
    /// True underwater parameters.
    pub params: UnderwaterParams,
    /// Terms included in the plant.
    pub terms: Terms,
    /// Reflected rotor inertia N² Jm per joint [kg·m²]; zero = off.
    pub rotor_inertia: Vec3,
    /// Current operating point (a run-time input). Change it with
    /// [`UnderwaterPlant::set_environment`] (validated; refreshes the memoised pressure
    /// factors); assigning the field directly is exact too, only slower (see `ExpMemo`).
    pub env: Environment,
    /// Quadrature of the Morison integrals.
    pub quadrature: Quadrature,
    /// exp(αp p) of each seal and μ(p, T)/μref of each oil model at `env`.
    factors: PressureFactors,
}

impl<D> UnderwaterPlant<D> {
    /// Build and validate. `rotor_inertia` [kg·m²] per joint must lie in [0, 100].
    pub fn new(
        rigid: D,
        params: UnderwaterParams,
        terms: Terms,
        rotor_inertia: Vec3,
        env: Environment,
    ) -> Result<Self, ParamError> {
        params.validate()?;
        env.validate()?;
        for &j in &rotor_inertia {
            check_range("plant.rotor_inertia", "kg*m^2", "[0, 100]", j, 0.0, 100.0)?;
        }
        Ok(Self {
            rigid,
            params,
            terms,
            rotor_inertia,
            env,
            quadrature: Quadrature::GaussLegendre8,
            factors: PressureFactors::new(&params, &env),
        })
    }

    /// Change the operating point (depth, oil temperature) between steps; a rejected `env`
    /// leaves the model unchanged. The pressure factors of τf and τs are evaluated here, once.
    pub fn set_environment(&mut self, env: Environment) -> Result<(), ParamError> {
        env.validate()?;
        self.env = env;
        self.factors = PressureFactors::new(&self.params, &env);
        Ok(())
    }

    /// The true underwater torques at `(q, dq)`: (τf, τs, τw without added mass, MA).
    pub fn disturbance(&self, q: &Vec3, dq: &Vec3) -> (Vec3, Vec3, Vec3, Mat3) {
        let h = hydro_terms(&self.params.hydro, q, dq, self.quadrature, self.terms);
        let (mut tf, mut ts) = joint_resistance_memo(&self.params, dq, &self.env, &self.factors);
        if !self.terms.seal {
            tf = ZERO3;
        }
        if !self.terms.oil {
            ts = ZERO3;
        }
        (tf, ts, math::add(&h.drag, &h.buoyancy), h.added_mass)
    }
}

impl<D: PlantDynamics> PlantDynamics for UnderwaterPlant<D> {
    fn mass_matrix(&self, t: f64, q: &Vec3) -> Mat3 {
        let mut m = self.rigid.mass_matrix(t, q);
        if self.terms.added_mass {
            let am_only = Terms {
                added_mass: true,
                ..Terms::NONE
            };
            let h = hydro_terms(&self.params.hydro, q, &ZERO3, self.quadrature, am_only);
            m = math::mat_add(&m, &h.added_mass);
        }
        for j in 0..3 {
            m[j][j] += self.rotor_inertia[j];
        }
        m
    }

    fn bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> Vec3 {
        let mut b = self.rigid.bias(t, q, dq);
        let th = Terms {
            added_mass: false,
            ..self.terms
        };
        if th.any_hydro() {
            let h = hydro_terms(&self.params.hydro, q, dq, self.quadrature, th);
            b = math::sub(&b, &math::add(&h.drag, &h.buoyancy));
        }
        if self.terms.seal || self.terms.oil {
            let (tf, ts) = joint_resistance_memo(&self.params, dq, &self.env, &self.factors);
            if self.terms.seal {
                b = math::add(&b, &tf);
            }
            if self.terms.oil {
                b = math::add(&b, &ts);
            }
        }
        b
    }

    /// `mass_matrix` and `bias` from ONE `hydro_terms` pass and the rigid plant's own
    /// `mass_and_bias` (the RK4 stages call this); bit-identical to the two calls.
    fn mass_and_bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        let (mut m, mut b) = self.rigid.mass_and_bias(t, q, dq);
        if self.terms.any_hydro() {
            let h = hydro_terms(&self.params.hydro, q, dq, self.quadrature, self.terms);
            if self.terms.added_mass {
                m = math::mat_add(&m, &h.added_mass);
            }
            if self.terms.drag || self.terms.buoyancy {
                b = math::sub(&b, &math::add(&h.drag, &h.buoyancy));
            }
        }
        for j in 0..3 {
            m[j][j] += self.rotor_inertia[j];
        }
        if self.terms.seal || self.terms.oil {
            let (tf, ts) = joint_resistance_memo(&self.params, dq, &self.env, &self.factors);
            if self.terms.seal {
                b = math::add(&b, &tf);
            }
            if self.terms.oil {
                b = math::add(&b, &ts);
            }
        }
        (m, b)
    }
}
