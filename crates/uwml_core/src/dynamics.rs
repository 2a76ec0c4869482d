//! The dynamics interface of the controllers' nominal models (the simulated plant's is
//! `uwml_sim::plant::PlantDynamics`).
//!
//! Every model of the leg — rigid body only, with underwater terms, nominal or true — is seen
//! through these traits, so a controller or a plant is written once and composed with any model.
//! The joint-space equation of motion is eq. (3) of the paper:
//! `τ = M(q) q̈ + C(q, q̇) q̇ + G(q) + τf + τs − τw + d`.

use crate::math::{Mat3, Vec3};

/// The nominal model a controller compensates (eqs. 7, 18): `Mn(q)` and the bias
/// `Fn(q, q̇) = Cn q̇ + Gn + τfn + τsn − τwn`.
pub trait NominalDynamics {
    /// Nominal joint-space inertia `Mn(q)` [kg·m²], symmetric positive definite.
    fn mass_matrix(&self, q: &Vec3) -> Mat3;
    /// Nominal bias torque `Cn(q, q̇) q̇ + Gn(q) + τfn + τsn − τwn` [N·m].
    fn bias(&self, q: &Vec3, dq: &Vec3) -> Vec3;
    /// `(Mn(q), Fn(q, q̇))` together [kg·m², N·m]. Models that share work between the two (the
    /// rigid leg shares its trigonometry) override this; the controllers' hot path calls it.
    fn mass_and_bias(&self, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        (self.mass_matrix(q), self.bias(q, dq))
    }
}
