//! The reader of bench files: the `no_std`, allocation-free TOML subset of
//! `scenarios/paper-experiment.bench.toml`, strict about unknown, missing and duplicate keys.

use super::*;
use crate::toml_subset::{boolean, entries, number, Entry, Seen};
use core::fmt;
use uwml_core::error::ParamError;
use uwml_core::underwater::{Environment, NominalSplit};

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
        let mut seen = Seen::default();
        for entry in entries(text, &[]) {
            let Entry {
                line: line_no,
                section,
                key,
                value,
            } = entry.map_err(|e| BenchFileError::Syntax {
                line: e.line,
                message: e.message,
            })?;
            // A key given twice is an error (the second would silently win otherwise).
            if let Some(i) = BENCH_KEYS.iter().position(|k| *k == (section, key)) {
                if !seen.first(i) {
                    return Err(BenchFileError::Duplicate {
                        line: line_no,
                        section,
                        key,
                    });
                }
            }
            let num = || -> Result<f64, BenchFileError<'_>> {
                number(value).ok_or(BenchFileError::Value {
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
                    p.underwater.added_mass_in_mn =
                        boolean(value).ok_or(BenchFileError::Value {
                            line: line_no,
                            key,
                            expected: "true or false",
                        })?;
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
