//! The rig's stages between the plant and the controller: the drive's torque command, the
//! joint sensors, the actuator stage with its delay, and the mass mismatch of the true leg.

use super::*;
use crate::prng::Xoshiro256StarStar;
use crate::sim;
use uwml_core::drivetrain::DriveTrain;
use uwml_core::leg::LegParams;
use uwml_core::math::{self, Vec3};

/// The drive's treatment of a torque command (CiA 402 CST, Elmo Gold): the command is sent as an
/// INT16 in per mille of rated torque (rounded to `resolution_per_mille`) and clipped to the
/// joint torque limit. `Copy` configuration only; there is no state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive {
    step: f64,
    limit: f64,
}

impl Drive {
    /// A drive from a validated drive train; `quantise` / `limit` select the two effects
    /// (the command step [`DriveTrain::torque_step_nm`], the limit
    /// [`DriveTrain::joint_torque_limit_nm`]).
    pub fn from_drive_train(d: &DriveTrain, quantise: bool, limit: bool) -> Drive {
        Drive {
            step: if quantise { d.torque_step_nm() } else { 0.0 },
            limit: if limit {
                d.joint_torque_limit_nm()
            } else {
                f64::INFINITY
            },
        }
    }

    /// A drive from the bench file's `[drive]` section (the same numbers as
    /// [`Drive::from_drive_train`] of [`BenchParams::drive_train`]).
    pub fn new(p: &DriveParams, quantise: bool, limit: bool) -> Drive {
        Drive {
            step: if quantise { p.torque_step() } else { 0.0 },
            limit: if limit {
                p.joint_torque_limit()
            } else {
                f64::INFINITY
            },
        }
    }

    /// The joint torque limit in force [N·m] (∞ when off).
    pub fn limit(&self) -> f64 {
        self.limit
    }

    /// The torque the motor produces for command `tau` [N·m]. Non-finite commands give 0.
    pub fn apply(&self, tau: &Vec3) -> Vec3 {
        let mut out = [0.0; 3];
        for j in 0..3 {
            let mut t = if tau[j].is_finite() { tau[j] } else { 0.0 };
            if self.step > 0.0 {
                // The INT16 per-mille command saturates at ±32767 steps.
                let k = libm::round(t / self.step).clamp(-32767.0, 32767.0);
                t = k * self.step;
            }
            out[j] = t.clamp(-self.limit, self.limit);
        }
        out
    }
}

/// The joint sensors: position counts, velocity counts and noise from a seeded PRNG.
///
/// `Copy`; the PRNG state is part of it, so a copy replays the same noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointSensors {
    q_quantum: f64,
    v_quantum: f64,
    noise_std: f64,
    rng: Xoshiro256StarStar,
}

impl JointSensors {
    /// Sensors from a validated drive train's counts: position per count `2π /
    /// position_counts_per_joint_rev`, velocity per count/s `2π / velocity_counts_per_joint_rev`
    /// \[rad, rad/s\], plus Gaussian velocity noise of `noise_std_rad_s` \[rad/s\].
    /// `quantise` selects the count quantisation, `noise` the velocity noise; `seed` the PRNG.
    pub fn from_drive_train(
        d: &DriveTrain,
        noise_std_rad_s: f64,
        quantise: bool,
        noise: bool,
        seed: u64,
    ) -> JointSensors {
        let tau = 2.0 * core::f64::consts::PI;
        JointSensors {
            q_quantum: if quantise {
                tau / d.position_counts_per_joint_rev
            } else {
                0.0
            },
            v_quantum: if quantise {
                tau / d.velocity_counts_per_joint_rev
            } else {
                0.0
            },
            noise_std: if noise { noise_std_rad_s } else { 0.0 },
            rng: Xoshiro256StarStar::seed_from_u64(seed),
        }
    }

    /// Sensors from validated parameters. `quantise` selects the count quantisation, `noise` the
    /// velocity noise; `gear_ratio` maps motor counts to the joint; `seed` the PRNG.
    pub fn new(
        p: &SensorParams,
        gear_ratio: f64,
        quantise: bool,
        noise: bool,
        seed: u64,
    ) -> JointSensors {
        let tau = 2.0 * core::f64::consts::PI;
        JointSensors {
            q_quantum: if quantise { p.position_quantum() } else { 0.0 },
            // 0x606C is counts/s of the motor sensor: one count/s at the joint.
            v_quantum: if quantise {
                tau / (p.velocity_counts_per_motor_rev * gear_ratio)
            } else {
                0.0
            },
            noise_std: if noise {
                p.velocity_noise_std_rad_s
            } else {
                0.0
            },
            rng: Xoshiro256StarStar::seed_from_u64(seed),
        }
    }

    /// Measure the true joint state `(q, q̇)` [rad, rad/s]: `(q_meas, q̇_meas)`.
    pub fn measure(&mut self, q: &Vec3, dq: &Vec3) -> (Vec3, Vec3) {
        let mut qm = *q;
        let mut dqm = *dq;
        for j in 0..3 {
            if self.q_quantum > 0.0 {
                qm[j] = libm::round(q[j] / self.q_quantum) * self.q_quantum;
            }
            if self.noise_std > 0.0 {
                dqm[j] += self.noise_std * self.rng.next_normal();
            }
            if self.v_quantum > 0.0 {
                dqm[j] = libm::round(dqm[j] / self.v_quantum) * self.v_quantum;
            }
        }
        (qm, dqm)
    }
}

/// The leg with every link mass and inertia tensor scaled by `factor` (centres of mass kept): the
/// true leg of a mass mismatch. Scaling both keeps every link physically consistent.
pub fn scaled_leg(leg: &LegParams, factor: f64) -> LegParams {
    let mut out = *leg;
    for link in out.links.iter_mut() {
        link.mass *= factor;
        link.inertia = math::mat_scale(factor, &link.inertia);
    }
    out
}

impl sim::Sensor for JointSensors {
    fn measure(&mut self, _k: u64, _t: f64, q: &Vec3, dq: &Vec3) -> (Vec3, Vec3) {
        JointSensors::measure(self, q, dq)
    }
}

/// The drives as a closed-loop actuator stage: per-mille resolution and torque limit
/// ([`Drive`]), applied `delay_periods` (0 or 1) late — a type-1 RPDO acts at the next SYNC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchActuator {
    drive: Drive,
    delay_periods: u8,
    held: Vec3,
}

impl BenchActuator {
    /// An actuator stage; the first delayed period applies zero torque.
    pub fn new(drive: Drive, delay_periods: u8) -> Self {
        BenchActuator {
            drive,
            delay_periods,
            held: [0.0; 3],
        }
    }
}

impl sim::Actuator for BenchActuator {
    fn apply(&mut self, _k: u64, tau_cmd: &Vec3) -> Vec3 {
        let now = self.drive.apply(tau_cmd);
        if self.delay_periods == 0 {
            now
        } else {
            core::mem::replace(&mut self.held, now)
        }
    }
}
