//! The bench's facts (drives, sensors, mass mismatch, rotor, underwater operating point,
//! timing) and the switches of its effects.

use super::*;
use uwml_core::drivetrain::DriveTrain;
use uwml_core::error::{check_pos, check_range, ParamError};
use uwml_core::underwater::{Environment, NominalSplit};

/// Drive and reducer facts (the same hardware on every joint, paper Table 4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveParams {
    /// Reducer ratio N \[1\]. Allowed [1, 1000].
    pub gear_ratio: f64,
    /// Reducer efficiency η \[1\]. Allowed (0, 1].
    pub efficiency: f64,
    /// Motor torque constant Kt [N·m/A]. Allowed (0, 10].
    pub motor_kt_nm_per_a: f64,
    /// Rated current, the per-mille basis of the torque command \[A\]. Allowed (0, 1000].
    pub rated_current_a: f64,
    /// Peak current of the drive \[A\]. Allowed [rated, 2000].
    pub peak_current_a: f64,
    /// Command resolution [‰ of rated torque]. Allowed [0, 100]; 0 = continuous.
    pub resolution_per_mille: f64,
    /// Reducer repeated peak torque [N·m]. Allowed (0, 1e5].
    pub gear_peak_torque_nm: f64,
}

impl DriveParams {
    /// The torque part of the drive train (the counts are the sensor section's; NaN here, no
    /// torque formula reads them): the formulas below are [`DriveTrain`]'s, defined once.
    fn torque_train(&self) -> DriveTrain {
        DriveTrain {
            gear_ratio: self.gear_ratio,
            efficiency: self.efficiency,
            kt_nm_per_a: self.motor_kt_nm_per_a,
            rated_current_a: self.rated_current_a,
            peak_current_a: self.peak_current_a,
            gear_peak_torque_nm: self.gear_peak_torque_nm,
            resolution_per_mille: self.resolution_per_mille,
            position_counts_per_joint_rev: f64::NAN,
            velocity_counts_per_joint_rev: f64::NAN,
        }
    }
    /// Joint torque at rated current, `N η Kt I_rated` \[N·m\]: 1000 ‰.
    pub fn rated_joint_torque(&self) -> f64 {
        self.torque_train().rated_joint_torque_nm()
    }
    /// The joint torque limit: min(motor peak through the gear, reducer peak) \[N·m\].
    pub fn joint_torque_limit(&self) -> f64 {
        self.torque_train().joint_torque_limit_nm()
    }
    /// One command step at the joint \[N·m\] (0 = continuous).
    pub fn torque_step(&self) -> f64 {
        self.torque_train().torque_step_nm()
    }
    /// Validate the ranges documented on the fields ([`DriveTrain::validate_torque`]: the
    /// ranges are defined once, with the drive train).
    pub fn validate(&self) -> Result<(), ParamError> {
        self.torque_train().validate_torque()
    }
}

/// Sensor facts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorParams {
    /// Counts per joint revolution of the joint position sensor \[1\]. Allowed [16, 2^31].
    pub position_counts_per_joint_rev: f64,
    /// Counts per motor revolution of the motor-side sensor giving the velocity \[1\].
    /// Allowed [16, 2^31].
    pub velocity_counts_per_motor_rev: f64,
    /// Standard deviation of the joint velocity noise [rad/s]. Allowed [0, 1].
    pub velocity_noise_std_rad_s: f64,
}

impl SensorParams {
    /// Joint position per count \[rad\].
    pub fn position_quantum(&self) -> f64 {
        2.0 * core::f64::consts::PI / self.position_counts_per_joint_rev
    }
    /// Validate the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        let max = 2147483648.0;
        check_range(
            "sensor.position_counts_per_joint_rev",
            "1",
            "[16, 2^31]",
            self.position_counts_per_joint_rev,
            16.0,
            max,
        )?;
        check_range(
            "sensor.velocity_counts_per_motor_rev",
            "1",
            "[16, 2^31]",
            self.velocity_counts_per_motor_rev,
            16.0,
            max,
        )?;
        check_range(
            "sensor.velocity_noise_std_rad_s",
            "rad/s",
            "[0, 1]",
            self.velocity_noise_std_rad_s,
            0.0,
            1.0,
        )
    }
}

/// Underwater operating point and nominal split of the bench.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnderwaterBench {
    /// Pressure and oil temperature.
    pub env: Environment,
    /// True → nominal factors.
    pub split: NominalSplit,
    /// Whether the controller's Mn includes the added mass.
    pub added_mass_in_mn: bool,
}

/// Which bench effects are active (for the ablation: each alone, or all).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Effects {
    /// Torque limit and per-mille command resolution of the drives.
    pub torque: bool,
    /// One (or `delay_periods`) period(s) of actuation delay.
    pub delay: bool,
    /// Position quantisation (and velocity count quantisation).
    pub quantisation: bool,
    /// Velocity noise.
    pub velocity_noise: bool,
    /// True link masses and inertias scaled by `link_mass_factor`.
    pub mass_mismatch: bool,
    /// Underwater terms (true in the plant, nominal in the controller).
    pub underwater: bool,
    /// Reflected rotor inertia N² Jm in the plant only.
    pub rotor_inertia: bool,
}

impl Effects {
    /// All effects (the full bench).
    pub const ALL: Effects = Effects {
        torque: true,
        delay: true,
        quantisation: true,
        velocity_noise: true,
        mass_mismatch: true,
        underwater: true,
        rotor_inertia: true,
    };
    /// No effect (ideal plant, ideal sensors).
    pub const NONE: Effects = Effects {
        torque: false,
        delay: false,
        quantisation: false,
        velocity_noise: false,
        mass_mismatch: false,
        underwater: false,
        rotor_inertia: false,
    };
    /// The API names of the effects, in ablation order.
    pub const NAMES: [&'static str; 7] = [
        "torque",
        "delay",
        "quantisation",
        "velocity_noise",
        "mass_mismatch",
        "underwater",
        "rotor_inertia",
    ];
    /// Every effect on in `self` or in `other`.
    pub const fn union(self, other: Effects) -> Effects {
        Effects {
            torque: self.torque | other.torque,
            delay: self.delay | other.delay,
            quantisation: self.quantisation | other.quantisation,
            velocity_noise: self.velocity_noise | other.velocity_noise,
            mass_mismatch: self.mass_mismatch | other.mass_mismatch,
            underwater: self.underwater | other.underwater,
            rotor_inertia: self.rotor_inertia | other.rotor_inertia,
        }
    }
    /// The union of the effects named, in the scenario files' and the Python API's vocabulary:
    /// `"all"`, `"none"` or names of [`Effects::NAMES`]; `Err` with the first unknown name.
    pub fn from_names<'a>(names: impl IntoIterator<Item = &'a str>) -> Result<Effects, &'a str> {
        let mut e = Effects::NONE;
        for n in names {
            match n {
                "all" => e = Effects::ALL,
                "none" => {}
                other => e = e.union(Effects::only(other).ok_or(other)?),
            }
        }
        Ok(e)
    }
    /// Exactly one effect on, by its name in [`Effects::NAMES`]; `None` for an unknown name.
    pub fn only(name: &str) -> Option<Effects> {
        let mut e = Effects::NONE;
        match name {
            "torque" => e.torque = true,
            "delay" => e.delay = true,
            "quantisation" => e.quantisation = true,
            "velocity_noise" => e.velocity_noise = true,
            "mass_mismatch" => e.mass_mismatch = true,
            "underwater" => e.underwater = true,
            "rotor_inertia" => e.rotor_inertia = true,
            _ => return None,
        }
        Some(e)
    }
}

/// All bench parameters of one scenario file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchParams {
    /// Drives and reducers.
    pub drive: DriveParams,
    /// Sensors.
    pub sensor: SensorParams,
    /// True/nominal factor on link masses and inertias \[1\]. Allowed [0.5, 2].
    pub link_mass_factor: f64,
    /// Motor rotor inertia Jm [kg·m²], reflected as N² Jm. Allowed [0, 0.1].
    pub motor_inertia_kgm2: f64,
    /// Underwater operating point and nominal split.
    pub underwater: UnderwaterBench,
    /// Control period h \[s\]. Allowed (0, 0.1].
    pub h_s: f64,
    /// Actuation delay in control periods (0 or 1, docs/discretisation.md).
    pub delay_periods: u8,
}

impl BenchParams {
    /// The committed `paper-experiment` bench ([`PAPER_EXPERIMENT_TOML`]).
    pub fn paper_experiment() -> Result<BenchParams, BenchFileError<'static>> {
        Self::from_toml_str(PAPER_EXPERIMENT_TOML)
    }

    /// The drive train of this bench: the drive facts plus the sensor counts, the velocity
    /// counts per joint revolution being the motor sensor's counts per motor revolution times
    /// the gear ratio.
    pub fn drive_train(&self) -> uwml_core::drivetrain::DriveTrain {
        uwml_core::drivetrain::DriveTrain {
            gear_ratio: self.drive.gear_ratio,
            efficiency: self.drive.efficiency,
            kt_nm_per_a: self.drive.motor_kt_nm_per_a,
            rated_current_a: self.drive.rated_current_a,
            peak_current_a: self.drive.peak_current_a,
            gear_peak_torque_nm: self.drive.gear_peak_torque_nm,
            resolution_per_mille: self.drive.resolution_per_mille,
            position_counts_per_joint_rev: self.sensor.position_counts_per_joint_rev,
            velocity_counts_per_joint_rev: self.sensor.velocity_counts_per_motor_rev
                * self.drive.gear_ratio,
        }
    }

    /// Reflected rotor inertia N² Jm per joint [kg·m²].
    pub fn reflected_rotor_inertia(&self) -> f64 {
        self.drive.gear_ratio * self.drive.gear_ratio * self.motor_inertia_kgm2
    }

    /// Validate every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.drive.validate()?;
        self.sensor.validate()?;
        check_range(
            "mass.link_mass_factor",
            "1",
            "[0.5, 2]",
            self.link_mass_factor,
            0.5,
            2.0,
        )?;
        check_range(
            "rotor.motor_inertia_kgm2",
            "kg*m^2",
            "[0, 0.1]",
            self.motor_inertia_kgm2,
            0.0,
            0.1,
        )?;
        self.underwater.env.validate()?;
        self.underwater.split.validate()?;
        check_pos("timing.h_s", "s", "(0, 0.1]", self.h_s, 0.1)?;
        check_range(
            "timing.delay_periods",
            "periods",
            "{0, 1}",
            self.delay_periods as f64,
            0.0,
            1.0,
        )
    }
}
