//! The simulated leg: true dynamics integrated with RK4 between control instants, torque held
//! (docs/discretisation.md, docs/scenarios.md).
//!
//! [`RigidPlant`] is the paper's simulation plant (Section 5): the rigid-body dynamics of eq. (3)
//! without underwater terms, with the paper's time schedule of disturbances —
//! condition 2 (38) on `[20, 40]` s: true `M, C, G` = nominal × `(1 + 0.5 sin(0.25π t))`
//! (rigid-body terms only), condition 3 (39) on `[60, 80]` s: `d = 50 sin(0.25π t)` N·m on every
//! joint; nominal elsewhere. Any other plant implements
//! [`PlantDynamics`] and uses the same integrator.

use core::f64::consts::PI;
use uwml_core::leg::{LegParams, RigidBodyTerms, RigidLeg};
use uwml_core::math::{add, axpy, mat_scale, scale, sin, solve_spd_adj, sub, Mat3, Vec3};

/// The true dynamics a simulated plant integrates (eq. 3), possibly time-varying
/// (the paper's conditions (38) and (39)).
pub trait PlantDynamics {
    /// True joint-space inertia at time `t` \[s\], including added mass and reflected rotor
    /// inertia where the model has them [kg·m²].
    fn mass_matrix(&self, t: f64, q: &Vec3) -> Mat3;
    /// True bias torque `C q̇ + G + τf + τs − τw + d(t)` at time `t` \[s\] [N·m], such that
    /// `M q̈ = τ − bias`.
    fn bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> Vec3;
    /// `(M(t, q), bias(t, q, q̇))` together [kg·m², N·m]. The RK4 stages of
    /// [`integrate`] call this once per evaluation; models that share
    /// work between the two (trigonometry, quadrature) override it.
    fn mass_and_bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        (self.mass_matrix(t, q), self.bias(t, q, dq))
    }
}

/// A closed time interval `[t0, t1]` \[s\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Start \[s\].
    pub t0: f64,
    /// End \[s\].
    pub t1: f64,
}

impl Interval {
    /// `t0 ≤ t ≤ t1`.
    #[inline]
    pub fn contains(&self, t: f64) -> bool {
        t >= self.t0 && t <= self.t1
    }
}

/// The paper's disturbance schedule (38)/(39); each condition can be switched off (`None`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperConditions {
    /// Condition 2 (38): interval of the parameter variation (paper: `[20, 40]`).
    pub parametric: Option<Interval>,
    /// Relative amplitude of (38) \[1\] (paper: 0.5).
    pub parametric_amplitude: f64,
    /// Condition 3 (39): interval of the external torque (paper: `[60, 80]`).
    pub external: Option<Interval>,
    /// Amplitude of (39) [N·m] (paper: 50).
    pub external_amplitude: f64,
    /// Angular frequency of both (38) and (39) [rad/s] (paper: 0.25π).
    pub omega: f64,
}

impl PaperConditions {
    /// The schedule of Section 5.2: (38) on `[20, 40]`, (39) on `[60, 80]`.
    pub const fn paper() -> Self {
        PaperConditions {
            parametric: Some(Interval { t0: 20.0, t1: 40.0 }),
            parametric_amplitude: 0.5,
            external: Some(Interval { t0: 60.0, t1: 80.0 }),
            external_amplitude: 50.0,
            omega: 0.25 * PI,
        }
    }
    /// No disturbance at all (condition 1 throughout).
    pub const fn none() -> Self {
        PaperConditions {
            parametric: None,
            parametric_amplitude: 0.0,
            external: None,
            external_amplitude: 0.0,
            omega: 0.25 * PI,
        }
    }
    /// Factor `1 + 0.5 sin(0.25π t)` of (38) at `t` \[s\], or 1 outside its interval.
    #[inline]
    pub fn parametric_factor(&self, t: f64) -> f64 {
        match self.parametric {
            Some(w) if w.contains(t) => 1.0 + self.parametric_amplitude * sin(self.omega * t),
            _ => 1.0,
        }
    }
    /// External torque `d(t)` of (39) on every joint [N·m], or 0 outside its interval.
    #[inline]
    pub fn external_torque(&self, t: f64) -> f64 {
        match self.external {
            Some(w) if w.contains(t) => self.external_amplitude * sin(self.omega * t),
            _ => 0.0,
        }
    }
    /// The schedule applied to the rigid-body terms at `t`: `(C q̇ + G) k(t) + d(t)` [N·m] with
    /// `k` of (38) and `d` of (39) — the plants' bias, one body for every leg representation.
    #[inline]
    fn bias(&self, t: f64, rb: &RigidBodyTerms) -> Vec3 {
        self.bias_scaled(self.parametric_factor(t), t, rb)
    }
    /// `(M k(t), bias)` from one set of rigid-body terms and one evaluation of `k` (the same
    /// arithmetic as the separate `mass_matrix` and [`bias`](Self::bias), so bit-identical).
    #[inline]
    fn mass_and_bias(&self, t: f64, rb: &RigidBodyTerms) -> (Mat3, Vec3) {
        let k = self.parametric_factor(t);
        (mat_scale(k, &rb.m), self.bias_scaled(k, t, rb))
    }
    #[inline]
    fn bias_scaled(&self, k: f64, t: f64, rb: &RigidBodyTerms) -> Vec3 {
        let d = self.external_torque(t);
        let b = scale(k, &add(&rb.c_dq, &rb.g));
        [b[0] + d, b[1] + d, b[2] + d]
    }
}

/// The paper's simulation plant: rigid leg plus the schedule (38)/(39).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidPlant {
    /// True leg (Table 2).
    pub leg: LegParams,
    /// Disturbance schedule.
    pub conditions: PaperConditions,
}

impl RigidPlant {
    /// The leg of Table 2 with the paper's schedule.
    pub const fn paper() -> Self {
        RigidPlant {
            leg: LegParams::paper(),
            conditions: PaperConditions::paper(),
        }
    }
}

/// One body: the plant is evaluated through its prepared form (the same arithmetic, so the same
/// bits; [`RigidPlant::prepared`] once is cheaper than these per-call builds).
impl PlantDynamics for RigidPlant {
    /// `M(q) (1 + 0.5 sin(0.25π t))` on the interval of (38), else `M(q)` \[kg·m²\].
    #[inline]
    fn mass_matrix(&self, t: f64, q: &Vec3) -> Mat3 {
        self.prepared().mass_matrix(t, q)
    }
    /// `(C q̇ + G)(1 + 0.5 sin(0.25π t))` on (38)'s interval, plus `d(t)` of (39) \[N·m\].
    #[inline]
    fn bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> Vec3 {
        self.prepared().bias(t, q, dq)
    }
    /// Both of the above from one `rigid_body_terms` (one trigonometry, one `M`).
    #[inline]
    fn mass_and_bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        self.prepared().mass_and_bias(t, q, dq)
    }
}

impl RigidPlant {
    /// The same plant with the leg's parameter-only products formed once
    /// ([`RigidLeg`]): bit-identical results, cheaper RK4 stages.
    pub fn prepared(&self) -> PreparedRigidPlant {
        PreparedRigidPlant {
            leg: RigidLeg::new(self.leg),
            conditions: self.conditions,
        }
    }
}

/// [`RigidPlant`] with a [`RigidLeg`] (build it with [`RigidPlant::prepared`]): what
/// `paper-sim` integrates. Every method equals `RigidPlant`'s bit for bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreparedRigidPlant {
    leg: RigidLeg,
    conditions: PaperConditions,
}

impl PreparedRigidPlant {
    /// The leg.
    pub fn leg(&self) -> &RigidLeg {
        &self.leg
    }
    /// The disturbance schedule.
    pub fn conditions(&self) -> &PaperConditions {
        &self.conditions
    }
}

impl PlantDynamics for PreparedRigidPlant {
    /// As [`RigidPlant`]'s.
    fn mass_matrix(&self, t: f64, q: &Vec3) -> Mat3 {
        mat_scale(
            self.conditions.parametric_factor(t),
            &self.leg.mass_matrix(q),
        )
    }
    /// As [`RigidPlant`]'s.
    fn bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> Vec3 {
        self.conditions.bias(t, &self.leg.rigid_body_terms(q, dq))
    }
    /// As [`RigidPlant`]'s.
    #[inline]
    fn mass_and_bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        self.conditions
            .mass_and_bias(t, &self.leg.rigid_body_terms(q, dq))
    }
}

/// Joint-space state of the plant: `q` \[rad\], `q̇` [rad/s].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PlantState {
    /// Joint positions \[rad\].
    pub q: Vec3,
    /// Joint velocities [rad/s].
    pub dq: Vec3,
}

/// Forward dynamics `q̈ = M⁻¹ (τ − bias)` [rad/s²] at `t`. A true inertia that is not positive
/// definite (impossible for a physical plant) yields NaN, which the runner reports.
#[inline]
pub fn acceleration<P: PlantDynamics>(plant: &P, t: f64, q: &Vec3, dq: &Vec3, tau: &Vec3) -> Vec3 {
    let (m, bias) = plant.mass_and_bias(t, q, dq);
    let rhs = sub(tau, &bias);
    solve_spd_adj(&m, &rhs).unwrap_or([f64::NAN; 3])
}

/// Integrate the plant over `[t, t + h]` with the torque `tau` [N·m] held, by `substeps` classic
/// RK4 steps of `h / substeps` (docs/discretisation.md: default 10).
pub fn integrate<P: PlantDynamics>(
    plant: &P,
    t: f64,
    x: &PlantState,
    tau: &Vec3,
    h: f64,
    substeps: usize,
) -> PlantState {
    let n = substeps.max(1);
    let dt = h / n as f64;
    let mut q = x.q;
    let mut dq = x.dq;
    for i in 0..n {
        let ti = t + i as f64 * dt;
        let k1q = dq;
        let k1v = acceleration(plant, ti, &q, &dq, tau);
        let q2 = axpy(&q, 0.5 * dt, &k1q);
        let v2 = axpy(&dq, 0.5 * dt, &k1v);
        let k2v = acceleration(plant, ti + 0.5 * dt, &q2, &v2, tau);
        let q3 = axpy(&q, 0.5 * dt, &v2);
        let v3 = axpy(&dq, 0.5 * dt, &k2v);
        let k3v = acceleration(plant, ti + 0.5 * dt, &q3, &v3, tau);
        let q4 = axpy(&q, dt, &v3);
        let v4 = axpy(&dq, dt, &k3v);
        let k4v = acceleration(plant, ti + dt, &q4, &v4, tau);
        for j in 0..3 {
            q[j] += dt / 6.0 * (k1q[j] + 2.0 * v2[j] + 2.0 * v3[j] + v4[j]);
            dq[j] += dt / 6.0 * (k1v[j] + 2.0 * k2v[j] + 2.0 * k3v[j] + k4v[j]);
        }
    }
    PlantState { q, dq }
}

#[cfg(test)]
mod tests {
    use super::*;
    use uwml_core::math::norm_inf;

    #[test]
    fn schedule_matches_38_and_39() {
        let c = PaperConditions::paper();
        assert_eq!(c.parametric_factor(10.0), 1.0);
        assert!((c.parametric_factor(22.0) - (1.0 + 0.5 * sin(0.25 * PI * 22.0))).abs() < 1e-15);
        assert_eq!(c.external_torque(59.9), 0.0);
        assert!((c.external_torque(62.0) + 50.0).abs() < 1e-12); // sin(15.5π) = −1
        assert_eq!(c.external_torque(80.1), 0.0);
    }

    #[test]
    fn rk4_conserves_energy_of_the_free_leg() {
        // No gravity, no torque, no disturbance: kinetic energy ½ q̇ᵀ M q̇ is conserved.
        let mut leg = LegParams::paper();
        leg.gravity = 0.0;
        let plant = RigidPlant {
            leg,
            conditions: PaperConditions::none(),
        };
        let mut x = PlantState {
            q: [0.3, 0.2, -0.4],
            dq: [1.0, -0.5, 0.8],
        };
        let energy = |x: &PlantState| {
            let m = leg.mass_matrix(&x.q);
            0.5 * uwml_core::math::dot(&x.dq, &uwml_core::math::mat_vec(&m, &x.dq))
        };
        let e0 = energy(&x);
        for k in 0..2000 {
            x = integrate(&plant, k as f64 * 1e-3, &x, &[0.0; 3], 1e-3, 10);
        }
        assert!(
            ((energy(&x) - e0) / e0).abs() < 1e-9,
            "{} vs {}",
            energy(&x),
            e0
        );
    }

    #[test]
    fn prepared_plant_is_bit_identical() {
        let plant = RigidPlant::paper();
        let fast = plant.prepared();
        let mut a = PlantState {
            q: [0.294, 0.158, -0.105],
            dq: [0.2, -0.1, 0.3],
        };
        let mut b = a;
        // through both disturbance windows of (38) and (39)
        for k in 0..1000 {
            let t = 15.0 + 0.06 * k as f64;
            let tau = [sin(t), 150.0 + 10.0 * sin(2.0 * t), 5.0];
            assert_eq!(
                fast.mass_and_bias(t, &b.q, &b.dq),
                plant.mass_and_bias(t, &a.q, &a.dq)
            );
            assert_eq!(fast.mass_matrix(t, &b.q), plant.mass_matrix(t, &a.q));
            assert_eq!(fast.bias(t, &b.q, &b.dq), plant.bias(t, &a.q, &a.dq));
            a = integrate(&plant, t, &a, &tau, 1e-3, 2);
            b = integrate(&fast, t, &b, &tau, 1e-3, 2);
            assert_eq!(a, b);
        }
    }

    #[test]
    fn rk4_is_fourth_order() {
        // Halving the sub-step divides the error by ~16.
        let plant = RigidPlant::paper();
        let x0 = PlantState {
            q: [0.294, 0.158, -0.105],
            dq: [0.0; 3],
        };
        let tau = [1.0, 150.0, 5.0];
        let run = |n: usize| {
            let mut x = x0;
            for k in 0..200 {
                x = integrate(&plant, k as f64 * 1e-2, &x, &tau, 1e-2, n);
            }
            x
        };
        let reference = run(64);
        let e1 = norm_inf(&sub(&run(2).q, &reference.q));
        let e2 = norm_inf(&sub(&run(4).q, &reference.q));
        assert!(e1 / e2 > 12.0 && e1 / e2 < 20.0, "ratio {}", e1 / e2);
    }
}
