//! The emulated test bench of `paper-experiment` (docs/scenarios.md, the paper's Section 6): drive torque
//! limit and per-mille resolution, sensor quantisation and velocity noise from a seeded PRNG,
//! link-mass mismatch, unmodelled reflected rotor inertia, underwater operating point, and one
//! period of actuation delay.
//!
//! The values come from one committed file, `scenarios/paper-experiment.bench.toml`, each with its
//! source or reason. It is compiled in ([`PAPER_EXPERIMENT_TOML`]) and parsed here by a small
//! `no_std`, allocation-free reader of the TOML subset it uses, so every consumer — the Python
//! package, the simulated drives, the tests — reads the same numbers. [`Effects`] switches each
//! effect on or off, for the ablation of `uwml compare`.
//!
//! - [`Drive`]: what an Elmo drive in CST mode does to a torque command: the command travels as an
//!   INT16 in per mille of rated torque (CiA 402 0x6071), so it is rounded to 1 ‰ and clipped to
//!   the joint torque limit.
//! - [`JointSensors`]: the joint position is a count of the joint-side resolver; the joint velocity is
//!   the motor-side count rate through the gear, with Gaussian noise of the differencing error.
//! - [`scaled_leg`]: the true leg with masses and inertias scaled (mass mismatch).

use core::fmt;

use crate::plant::{PaperConditions, RigidPlant};
use crate::prng::Xoshiro256StarStar;
use crate::scenario::{BenchModel, Scenario};
use crate::sim::{self, run_closed_loop, LoopConfig, SimError, StepRecord};
use crate::underwater_plant::UnderwaterPlant;
use uwml_core::control::{AnyParams, ObserverInit, RunOptions};
use uwml_core::error::{check_pos, check_range, ParamError};
use uwml_core::leg::LegParams;
use uwml_core::math::{self, Vec3};
use uwml_core::traj::Gait;
use uwml_core::underwater::{
    Environment, NominalSplit, Terms, UnderwaterNominal, UnderwaterParams,
};

/// The committed bench file of `paper-experiment`, compiled in.
pub const PAPER_EXPERIMENT_TOML: &str =
    include_str!("../../../scenarios/paper-experiment.bench.toml");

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
    /// Joint torque at rated current, `N η Kt I_rated` [N·m]: 1000 ‰.
    pub fn rated_joint_torque(&self) -> f64 {
        self.gear_ratio * self.efficiency * self.motor_kt_nm_per_a * self.rated_current_a
    }
    /// The joint torque limit: min(motor peak through the gear, reducer peak) [N·m].
    pub fn joint_torque_limit(&self) -> f64 {
        let motor =
            self.gear_ratio * self.efficiency * self.motor_kt_nm_per_a * self.peak_current_a;
        motor.min(self.gear_peak_torque_nm)
    }
    /// One command step at the joint [N·m] (0 = continuous).
    pub fn torque_step(&self) -> f64 {
        self.rated_joint_torque() * self.resolution_per_mille / 1000.0
    }
    /// Validate the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range(
            "drive.gear_ratio",
            "1",
            "[1, 1000]",
            self.gear_ratio,
            1.0,
            1000.0,
        )?;
        check_pos("drive.efficiency", "1", "(0, 1]", self.efficiency, 1.0)?;
        check_pos(
            "drive.motor_kt_nm_per_a",
            "N*m/A",
            "(0, 10]",
            self.motor_kt_nm_per_a,
            10.0,
        )?;
        check_pos(
            "drive.rated_current_a",
            "A",
            "(0, 1000]",
            self.rated_current_a,
            1000.0,
        )?;
        check_range(
            "drive.peak_current_a",
            "A",
            "[rated_current_a, 2000]",
            self.peak_current_a,
            self.rated_current_a,
            2000.0,
        )?;
        check_range(
            "drive.resolution_per_mille",
            "per mille",
            "[0, 100]",
            self.resolution_per_mille,
            0.0,
            100.0,
        )?;
        check_pos(
            "drive.gear_peak_torque_nm",
            "N*m",
            "(0, 1e5]",
            self.gear_peak_torque_nm,
            1e5,
        )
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

/// Every `(section, key)` of a bench file, all required.
const BENCH_KEYS: [(&str, &str); 20] = [
    ("drive", "gear_ratio"),
    ("drive", "efficiency"),
    ("drive", "motor_kt_nm_per_a"),
    ("drive", "rated_current_a"),
    ("drive", "peak_current_a"),
    ("drive", "resolution_per_mille"),
    ("drive", "gear_peak_torque_nm"),
    ("sensor", "position_counts_per_joint_rev"),
    ("sensor", "velocity_counts_per_motor_rev"),
    ("sensor", "velocity_noise_std_rad_s"),
    ("mass", "link_mass_factor"),
    ("rotor", "motor_inertia_kgm2"),
    ("underwater", "pressure_mpa"),
    ("underwater", "temperature_c"),
    ("underwater", "seal_factor"),
    ("underwater", "oil_factor"),
    ("underwater", "hydro_factor"),
    ("underwater", "added_mass_in_mn"),
    ("timing", "h_s"),
    ("timing", "delay_periods"),
];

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

    /// Parse a bench file (the TOML subset described in the file's header). Every key of the
    /// committed file is required, unknown keys are errors, and the result is validated.
    pub fn from_toml_str(text: &str) -> Result<BenchParams, BenchFileError<'_>> {
        // Every field starts as NaN (or an impossible value) so a missing key is detected.
        let nan = f64::NAN;
        let mut p = BenchParams {
            drive: DriveParams {
                gear_ratio: nan,
                efficiency: nan,
                motor_kt_nm_per_a: nan,
                rated_current_a: nan,
                peak_current_a: nan,
                resolution_per_mille: nan,
                gear_peak_torque_nm: nan,
            },
            sensor: SensorParams {
                position_counts_per_joint_rev: nan,
                velocity_counts_per_motor_rev: nan,
                velocity_noise_std_rad_s: nan,
            },
            link_mass_factor: nan,
            motor_inertia_kgm2: nan,
            underwater: UnderwaterBench {
                env: Environment {
                    pressure_mpa: nan,
                    temperature_c: nan,
                },
                split: NominalSplit {
                    seal_factor: nan,
                    oil_factor: nan,
                    hydro_factor: nan,
                },
                added_mass_in_mn: false,
            },
            h_s: nan,
            delay_periods: 255,
        };
        let mut seen_added_mass = false;
        let mut seen: u32 = 0;
        let mut section = "";
        for (n, raw) in text.lines().enumerate() {
            let line_no = n + 1;
            let line = strip_comment(raw).trim();
            if line.is_empty() {
                continue;
            }
            if let Some(rest) = line.strip_prefix('[') {
                section = rest.strip_suffix(']').ok_or(BenchFileError::Syntax {
                    line: line_no,
                    message: "a section header must end with ']'",
                })?;
                section = section.trim();
                continue;
            }
            let (key, value) = line.split_once('=').ok_or(BenchFileError::Syntax {
                line: line_no,
                message: "expected `key = value`",
            })?;
            let key = key.trim();
            let value = value.trim();
            // A key given twice is an error (the second would silently win otherwise).
            if let Some(i) = BENCH_KEYS.iter().position(|k| *k == (section, key)) {
                if seen & (1 << i) != 0 {
                    return Err(BenchFileError::Duplicate {
                        line: line_no,
                        section,
                        key,
                    });
                }
                seen |= 1 << i;
            }
            let num = || -> Result<f64, BenchFileError<'_>> {
                value.parse::<f64>().map_err(|_| BenchFileError::Value {
                    line: line_no,
                    key,
                    expected: "a number",
                })
            };
            // Sensor counts are whole numbers: a fractional count is a typo, not a sensor.
            let count = || -> Result<f64, BenchFileError<'_>> {
                let x = num()?;
                if x.is_finite() && x != libm::trunc(x) {
                    return Err(BenchFileError::Value {
                        line: line_no,
                        key,
                        expected: "a whole number of counts",
                    });
                }
                Ok(x)
            };
            match (section, key) {
                ("drive", "gear_ratio") => p.drive.gear_ratio = num()?,
                ("drive", "efficiency") => p.drive.efficiency = num()?,
                ("drive", "motor_kt_nm_per_a") => p.drive.motor_kt_nm_per_a = num()?,
                ("drive", "rated_current_a") => p.drive.rated_current_a = num()?,
                ("drive", "peak_current_a") => p.drive.peak_current_a = num()?,
                ("drive", "resolution_per_mille") => p.drive.resolution_per_mille = num()?,
                ("drive", "gear_peak_torque_nm") => p.drive.gear_peak_torque_nm = num()?,
                ("sensor", "position_counts_per_joint_rev") => {
                    p.sensor.position_counts_per_joint_rev = count()?
                }
                ("sensor", "velocity_counts_per_motor_rev") => {
                    p.sensor.velocity_counts_per_motor_rev = count()?
                }
                ("sensor", "velocity_noise_std_rad_s") => {
                    p.sensor.velocity_noise_std_rad_s = num()?
                }
                ("mass", "link_mass_factor") => p.link_mass_factor = num()?,
                ("rotor", "motor_inertia_kgm2") => p.motor_inertia_kgm2 = num()?,
                ("underwater", "pressure_mpa") => p.underwater.env.pressure_mpa = num()?,
                ("underwater", "temperature_c") => p.underwater.env.temperature_c = num()?,
                ("underwater", "seal_factor") => p.underwater.split.seal_factor = num()?,
                ("underwater", "oil_factor") => p.underwater.split.oil_factor = num()?,
                ("underwater", "hydro_factor") => p.underwater.split.hydro_factor = num()?,
                ("underwater", "added_mass_in_mn") => {
                    p.underwater.added_mass_in_mn = match value {
                        "true" => true,
                        "false" => false,
                        _ => {
                            return Err(BenchFileError::Value {
                                line: line_no,
                                key,
                                expected: "true or false",
                            })
                        }
                    };
                    seen_added_mass = true;
                }
                ("timing", "h_s") => p.h_s = num()?,
                ("timing", "delay_periods") => {
                    p.delay_periods = match value {
                        "0" => 0,
                        "1" => 1,
                        _ => {
                            return Err(BenchFileError::Value {
                                line: line_no,
                                key,
                                expected: "0 or 1",
                            })
                        }
                    }
                }
                _ => {
                    return Err(BenchFileError::UnknownKey {
                        line: line_no,
                        section,
                        key,
                    })
                }
            }
        }
        if !seen_added_mass {
            return Err(BenchFileError::Missing {
                field: "underwater.added_mass_in_mn",
            });
        }
        p.validate().map_err(|e| {
            if e.value.is_nan() {
                BenchFileError::Missing { field: e.field }
            } else {
                BenchFileError::Param(e)
            }
        })?;
        Ok(p)
    }
}

/// Drop a `#` comment (the subset has no `#` inside values).
fn strip_comment(line: &str) -> &str {
    match line.find('#') {
        Some(i) => &line[..i],
        None => line,
    }
}

/// Why a bench file was rejected (line numbers are 1-based).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BenchFileError<'a> {
    /// A line is not `[section]` or `key = value`.
    Syntax {
        /// Line number.
        line: usize,
        /// What was expected.
        message: &'static str,
    },
    /// A key this format does not know.
    UnknownKey {
        /// Line number.
        line: usize,
        /// Section of the key.
        section: &'a str,
        /// The key.
        key: &'a str,
    },
    /// A key given twice.
    Duplicate {
        /// Line number of the second occurrence.
        line: usize,
        /// Section of the key.
        section: &'a str,
        /// The key.
        key: &'a str,
    },
    /// A value of the wrong type.
    Value {
        /// Line number.
        line: usize,
        /// The key.
        key: &'a str,
        /// What was expected.
        expected: &'static str,
    },
    /// A required key is absent.
    Missing {
        /// The field, `section.key`.
        field: &'static str,
    },
    /// A value outside its range.
    Param(ParamError),
}

impl fmt::Display for BenchFileError<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BenchFileError::Syntax { line, message } => write!(f, "line {line}: {message}"),
            BenchFileError::UnknownKey { line, section, key } => {
                write!(f, "line {line}: unknown key `{key}` in section [{section}]")
            }
            BenchFileError::Duplicate { line, section, key } => {
                write!(
                    f,
                    "line {line}: key `{key}` in section [{section}] given twice"
                )
            }
            BenchFileError::Value {
                line,
                key,
                expected,
            } => write!(f, "line {line}: `{key}` must be {expected}"),
            BenchFileError::Missing { field } => write!(f, "missing key {field}"),
            BenchFileError::Param(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for BenchFileError<'_> {}

/// The drive's treatment of a torque command (CiA 402 CST, Elmo Gold): the command is sent as an
/// INT16 in per mille of rated torque (rounded to `resolution_per_mille`) and clipped to the
/// joint torque limit. `Copy` configuration only; there is no state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive {
    step: f64,
    limit: f64,
}

impl Drive {
    /// A drive from validated parameters; `quantise` / `limit` select the two effects.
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

/// A bench: its parameters and which of its effects are active.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchSetup {
    /// The bench parameters (e.g. from the committed file).
    pub params: BenchParams,
    /// The active effects.
    pub effects: Effects,
}

impl BenchSetup {
    /// The run options the bench imposes on the controller: the observer starts from the
    /// measurement; the delay and the torque limit are known to the controller when active
    /// (so its observer uses the right τa and its anti-windup acts).
    pub fn run_options(&self) -> RunOptions {
        RunOptions {
            observer_init: ObserverInit::Measured,
            delay_periods: if self.effects.delay {
                self.params.delay_periods
            } else {
                0
            },
            tau_max: if self.effects.torque {
                Some([self.params.drive.joint_torque_limit(); 3])
            } else {
                None
            },
        }
    }
}

/// Replace a scenario that names the committed bench ([`BenchModel::PaperExperiment`]) by one
/// carrying the parsed parameters, and impose a bench's run options; other scenarios are
/// returned unchanged.
pub fn resolve_scenario(scenario: &Scenario) -> Result<Scenario, SimError> {
    let mut s = *scenario;
    if let BenchModel::PaperExperiment(effects) = s.bench {
        let params = BenchParams::paper_experiment().map_err(|_| SimError::Config {
            field: "scenarios/paper-experiment.bench.toml",
            allowed: "a valid bench file (checked by the bench tests)",
            value: f64::NAN,
        })?;
        s.bench = BenchModel::Bench(BenchSetup { params, effects });
    }
    if let BenchModel::Bench(setup) = s.bench {
        s.run_options = setup.run_options();
    }
    Ok(s)
}

/// The `paper-sim-uw` arm of [`sim::run_scenario`]: the rigid plant with the paper's conditions
/// plus the true underwater terms (added mass in the plant and in Mn, no rotor inertia, the
/// default nominal split, 1000 m and 2 °C); the controller compensates the nominal terms.
pub fn run_underwater<F: FnMut(&StepRecord)>(
    conditions: PaperConditions,
    params: &AnyParams,
    cfg: &LoopConfig,
    delay_periods: u8,
    record: &mut F,
) -> Result<(), SimError> {
    let leg = LegParams::paper();
    let uw = UnderwaterParams::DEFAULT;
    let env = Environment::DEPTH_1000M;
    let bad = |e: ParamError| SimError::Config {
        field: e.field,
        allowed: e.allowed,
        value: e.value,
    };
    let plant = UnderwaterPlant::new(
        RigidPlant { leg, conditions },
        uw,
        Terms::ALL,
        [0.0; 3],
        env,
    )
    .map_err(bad)?;
    let nominal =
        UnderwaterNominal::new(leg, uw, NominalSplit::DEFAULT, Terms::ALL, env).map_err(bad)?;
    let mut ctrl = params.build(nominal).map_err(SimError::Params)?;
    let mut actuator = sim::IdealActuator::new(delay_periods);
    run_closed_loop(
        &mut ctrl,
        &plant,
        &mut sim::IdealSensor,
        &mut actuator,
        &Gait::paper(),
        &leg,
        cfg,
        record,
    )?;
    Ok(())
}

/// The bench arm of [`sim::run_scenario`] (`paper-experiment` and custom benches): builds the true
/// plant, the controller's nominal model, the sensors (seeded by `seed`) and the drives from
/// `setup`, then runs the loop.
pub fn run_bench<F: FnMut(&StepRecord)>(
    setup: &BenchSetup,
    params: &AnyParams,
    cfg: &LoopConfig,
    seed: u64,
    record: &mut F,
) -> Result<(), SimError> {
    let b = &setup.params;
    let e = setup.effects;
    let bad = |e: ParamError| SimError::Config {
        field: e.field,
        allowed: e.allowed,
        value: e.value,
    };
    b.validate().map_err(bad)?;
    let leg = LegParams::paper();
    let true_leg = if e.mass_mismatch {
        scaled_leg(&leg, b.link_mass_factor)
    } else {
        leg
    };
    let uw = UnderwaterParams::DEFAULT;
    let env = b.underwater.env;
    let (plant_terms, nominal_terms) = if e.underwater {
        (
            Terms::ALL,
            Terms {
                added_mass: b.underwater.added_mass_in_mn,
                ..Terms::ALL
            },
        )
    } else {
        (Terms::NONE, Terms::NONE)
    };
    let rotor = if e.rotor_inertia {
        [b.reflected_rotor_inertia(); 3]
    } else {
        [0.0; 3]
    };
    let plant = UnderwaterPlant::new(
        RigidPlant {
            leg: true_leg,
            conditions: PaperConditions::none(),
        },
        uw,
        plant_terms,
        rotor,
        env,
    )
    .map_err(bad)?;
    let nominal =
        UnderwaterNominal::new(leg, uw, b.underwater.split, nominal_terms, env).map_err(bad)?;
    let mut ctrl = params.build(nominal).map_err(SimError::Params)?;
    let mut sensor = JointSensors::new(
        &b.sensor,
        b.drive.gear_ratio,
        e.quantisation,
        e.velocity_noise,
        seed,
    );
    let drive = Drive::new(&b.drive, e.torque, e.torque);
    let mut actuator = BenchActuator::new(drive, if e.delay { b.delay_periods } else { 0 });
    run_closed_loop(
        &mut ctrl,
        &plant,
        &mut sensor,
        &mut actuator,
        &Gait::paper(),
        &leg,
        cfg,
        record,
    )?;
    Ok(())
}

/// A bench scenario from the `paper-experiment` template with the given setup (used for the
/// ablation and for custom bench files): start on the path, 40 s, metrics over 8–40 s.
pub fn bench_scenario(setup: BenchSetup) -> Scenario {
    let mut s = crate::scenario::PAPER_EXPERIMENT;
    s.bench = BenchModel::Bench(setup);
    s.run_options = setup.run_options();
    s
}
