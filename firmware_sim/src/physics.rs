//! The leg behind the drives: `uwml_core`'s true plant of a scenario (rigid, underwater or the
//! emulated bench), its sensors, RK4 with the torque held over a period, and the brakes.
//!
//! The plant is built exactly as `uwml_sim::sim::run_scenario` builds it, so a lock-step run
//! over the bus can be compared with the pure simulation of the same scenario.
//!
//! Brake model: an engaged brake locks its joint rigidly (an infinitely stiff hold): the joint's
//! velocity is set to zero when it locks and its acceleration is constrained to zero, while the
//! free joints move under the full coupled dynamics with the locked joint's row and column taken
//! out of the mass matrix. With every brake free the integration is the core's, bit for bit.

use uwml_core::error::ParamError;
use uwml_core::leg::{IkError, LegParams};
use uwml_core::math::{Mat3, Vec3};
use uwml_core::traj::Gait;
use uwml_core::underwater::{Environment, Terms, UnderwaterParams};
use uwml_sim::plant::PlantDynamics;
use uwml_sim::plant::{integrate, PaperConditions, PlantState, RigidPlant};
use uwml_sim::rig::{resolve_scenario, scaled_leg, BenchFileError, BenchParams, JointSensors};
use uwml_sim::scenario::{BenchModel, InitialState, PlantModel, Scenario};
use uwml_sim::sim::{ReferenceSource, SimError};
use uwml_sim::UnderwaterPlant;

/// The true dynamics of a scenario.
// Built once per run and stepped in place: boxing the larger variant would only add an
// allocation and an indirection per RK4 stage.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug)]
pub enum TrueDynamics {
    /// Rigid leg with the paper's schedule (38)/(39).
    Rigid(RigidPlant),
    /// Rigid leg plus underwater terms, rotor inertia (`paper-sim-uw`, benches).
    Underwater(UnderwaterPlant<RigidPlant>),
}

impl PlantDynamics for TrueDynamics {
    fn mass_matrix(&self, t: f64, q: &Vec3) -> Mat3 {
        match self {
            TrueDynamics::Rigid(p) => p.mass_matrix(t, q),
            TrueDynamics::Underwater(p) => p.mass_matrix(t, q),
        }
    }
    fn bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> Vec3 {
        match self {
            TrueDynamics::Rigid(p) => p.bias(t, q, dq),
            TrueDynamics::Underwater(p) => p.bias(t, q, dq),
        }
    }
    // The models' shared-work path, so the RK4 stages evaluate exactly what the pure run does.
    fn mass_and_bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        match self {
            TrueDynamics::Rigid(p) => p.mass_and_bias(t, q, dq),
            TrueDynamics::Underwater(p) => p.mass_and_bias(t, q, dq),
        }
    }
}

/// `inner` with the joints of `locked` held by their brakes: `q̈_l = 0` exactly (the torque
/// passed for a locked joint must be 0), the free joints see `M_ff q̈_f = τ_f − bias_f`.
struct Locked<'a, P> {
    inner: &'a P,
    locked: [bool; 3],
}

impl<P: PlantDynamics> PlantDynamics for Locked<'_, P> {
    fn mass_matrix(&self, t: f64, q: &Vec3) -> Mat3 {
        let mut m = self.inner.mass_matrix(t, q);
        for l in 0..3 {
            if self.locked[l] {
                for j in 0..3 {
                    m[l][j] = 0.0;
                    m[j][l] = 0.0;
                }
                m[l][l] = 1.0;
            }
        }
        m
    }
    fn bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> Vec3 {
        self.mass_and_bias(t, q, dq).1
    }
    fn mass_and_bias(&self, t: f64, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        let (mut m, mut b) = self.inner.mass_and_bias(t, q, dq);
        for l in 0..3 {
            if self.locked[l] {
                for j in 0..3 {
                    m[l][j] = 0.0;
                    m[j][l] = 0.0;
                }
                m[l][l] = 1.0;
                b[l] = 0.0;
            }
        }
        (m, b)
    }
}

/// The simulated leg: true dynamics, sensors and state, stepped one control period at a time.
#[derive(Clone, Debug)]
pub struct Physics {
    /// True dynamics.
    pub dynamics: TrueDynamics,
    /// The bench's sensors (`None`: exact measurement).
    pub sensors: Option<JointSensors>,
    /// The bench parameters the drives are commissioned from.
    pub bench: BenchParams,
    /// Kinematics of the true foot.
    pub leg: LegParams,
    /// Plant state at `t = k h`.
    pub x: PlantState,
    /// Periods stepped so far.
    pub k: u64,
    /// Period [s].
    pub h: f64,
    /// RK4 sub-steps per period.
    pub substeps: usize,
    /// The scenario (resolved).
    pub scenario: Scenario,
}

/// Why a scenario cannot become the drive simulator's physics. Every message starts with
/// `scenario` and names what failed; `uwml plant` prints it as it is.
#[derive(Debug, thiserror::Error)]
pub enum PhysicsError {
    /// The scenario could not be resolved (its rig, windows or run options).
    #[error("scenario: {0}")]
    Resolve(#[from] SimError),
    /// The committed rig file did not read (the rig's own tests guard it).
    #[error("scenario: {0}")]
    RigFile(#[from] BenchFileError<'static>),
    /// A plant or rig parameter outside its range.
    #[error("scenario: {0}")]
    Param(#[from] ParamError),
    /// The reference at t = 0 has no joint solution (an on-path start).
    #[error("scenario: reference at t = 0: {0}")]
    Reference(#[from] IkError),
    /// The scenario pairs a plant and a rig the drive simulator does not model.
    #[error("scenario {name:?}: plant/bench pair not supported")]
    Unsupported {
        /// The scenario's name.
        name: &'static str,
    },
}

impl Physics {
    /// The plant, sensors and initial state of `scenario` (bench noise seeded with `seed`).
    pub fn from_scenario(scenario: &Scenario, seed: u64) -> Result<Physics, PhysicsError> {
        let s = resolve_scenario(scenario)?;
        let committed = BenchParams::paper_experiment()?;
        let paper = LegParams::paper();
        let (dynamics, sensors, bench) = match (s.plant, s.bench) {
            (PlantModel::Rigid(conditions), BenchModel::Ideal) => (
                TrueDynamics::Rigid(RigidPlant {
                    leg: paper,
                    conditions,
                }),
                None,
                committed,
            ),
            (PlantModel::Underwater(conditions), BenchModel::Ideal) => {
                let p = UnderwaterPlant::new(
                    RigidPlant {
                        leg: paper,
                        conditions,
                    },
                    UnderwaterParams::DEFAULT,
                    Terms::ALL,
                    [0.0; 3],
                    Environment::DEPTH_1000M,
                )?;
                (TrueDynamics::Underwater(p), None, committed)
            }
            (PlantModel::Bench, BenchModel::Bench(setup)) => {
                // As uwml_sim::rig::run_bench builds it.
                let b = setup.params;
                let e = setup.effects;
                b.validate()?;
                let true_leg = if e.mass_mismatch {
                    scaled_leg(&paper, b.link_mass_factor)
                } else {
                    paper
                };
                let terms = if e.underwater {
                    Terms::ALL
                } else {
                    Terms::NONE
                };
                let rotor = if e.rotor_inertia {
                    [b.reflected_rotor_inertia(); 3]
                } else {
                    [0.0; 3]
                };
                let p = UnderwaterPlant::new(
                    RigidPlant {
                        leg: true_leg,
                        conditions: PaperConditions::none(),
                    },
                    UnderwaterParams::DEFAULT,
                    terms,
                    rotor,
                    b.underwater.env,
                )?;
                let sensors = JointSensors::new(
                    &b.sensor,
                    b.drive.gear_ratio,
                    e.quantisation,
                    e.velocity_noise,
                    seed,
                );
                (TrueDynamics::Underwater(p), Some(sensors), b)
            }
            _ => return Err(PhysicsError::Unsupported { name: s.name }),
        };
        let x = match s.initial {
            InitialState::At(q) => PlantState { q, dq: [0.0; 3] },
            InitialState::OnPath => {
                let (r, _) = Gait::paper().sample(0.0)?;
                PlantState { q: r.q, dq: r.dq }
            }
        };
        let h = bench.h_s;
        let h = if matches!(s.bench, BenchModel::Bench(_)) {
            h
        } else {
            1e-3
        };
        Ok(Physics {
            dynamics,
            sensors,
            bench,
            leg: paper,
            x,
            k: 0,
            h,
            substeps: s.substeps,
            scenario: s,
        })
    }

    /// Plant time `k h` [s].
    pub fn t(&self) -> f64 {
        self.k as f64 * self.h
    }

    /// The measurement of the current state by the joint sensors (advances the noise PRNG).
    pub fn measure(&mut self) -> (Vec3, Vec3) {
        match &mut self.sensors {
            Some(s) => s.measure(&self.x.q, &self.x.dq),
            None => (self.x.q, self.x.dq),
        }
    }

    /// True foot position [m].
    pub fn foot(&self) -> Vec3 {
        self.leg.fk(&self.x.q)
    }

    /// Advance one period with the motor torques `tau` [N·m] held and the brakes `locked`.
    pub fn step(&mut self, tau: &Vec3, locked: [bool; 3]) {
        let t = self.t();
        if locked.iter().any(|&l| l) {
            let mut x = self.x;
            let mut tau_free = *tau;
            for j in 0..3 {
                if locked[j] {
                    x.dq[j] = 0.0; // the brake stops the joint when it locks
                    tau_free[j] = 0.0;
                }
            }
            let plant = Locked {
                inner: &self.dynamics,
                locked,
            };
            let mut next = integrate(&plant, t, &x, &tau_free, self.h, self.substeps);
            for j in 0..3 {
                if locked[j] {
                    next.q[j] = x.q[j];
                    next.dq[j] = 0.0;
                }
            }
            self.x = next;
        } else {
            self.x = integrate(&self.dynamics, t, &self.x, tau, self.h, self.substeps);
        }
        self.k += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use uwml_sim::scenario::by_name;

    #[test]
    fn locked_leg_does_not_move_and_free_leg_falls() {
        let mut p = Physics::from_scenario(by_name("paper-experiment").unwrap(), 1).unwrap();
        let q0 = p.x.q;
        for _ in 0..2000 {
            p.step(&[0.0; 3], [true; 3]);
        }
        assert_eq!(p.x.q, q0);
        // Joint 2 locked, 1 and 3 free: the knee falls, the hip pitch holds exactly.
        for _ in 0..200 {
            p.step(&[0.0; 3], [false, true, false]);
        }
        assert_eq!(p.x.q[1], q0[1]);
        assert!((p.x.q[2] - q0[2]).abs() > 1e-3, "{:?}", p.x.q);
    }
}
