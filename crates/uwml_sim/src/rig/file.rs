//! The reader of bench files: the `no_std`, allocation-free TOML subset of
//! `scenarios/paper-experiment.bench.toml`, strict about unknown, missing and duplicate keys.

use super::*;
use crate::toml_subset::{boolean, entries, number, FileError, Seen, BENCH};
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
            let e = entry?;
            let (section, key, value) = (e.section, e.key, e.value);
            let bad = |expected| e.wrong_value(expected);
            // A key given twice is an error (the second would silently win otherwise).
            if let Some(i) = BENCH_KEYS.iter().position(|k| *k == (section, key)) {
                if !seen.first(i) {
                    return Err(e.duplicate());
                }
            }
            let num =
                || -> Result<f64, BenchFileError<'_>> { number(value).ok_or(bad("a number")) };
            // Sensor counts are whole numbers: a fractional count is a typo, not a sensor.
            let count = || -> Result<f64, BenchFileError<'_>> {
                let x = num()?;
                if x.is_finite() && x != libm::trunc(x) {
                    return Err(bad("a whole number of counts"));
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
                    p.underwater.added_mass_in_mn = boolean(value).ok_or(bad("true or false"))?;
                    seen_added_mass = true;
                }
                ("timing", "h_s") => p.h_s = num()?,
                ("timing", "delay_periods") => {
                    p.delay_periods = match value {
                        "0" => 0,
                        "1" => 1,
                        _ => return Err(bad("0 or 1")),
                    }
                }
                _ => return Err(e.unknown_key()),
            }
        }
        if !seen_added_mass {
            return Err(BenchFileError::Missing {
                field: "underwater.added_mass_in_mn",
            });
        }
        p.validate().map_err(BenchFileError::from_validation)?;
        Ok(p)
    }
}

/// Why a bench file was rejected (line numbers are 1-based); keys are written
/// `` `key` in section [section] ``.
pub type BenchFileError<'a> = FileError<'a, BENCH>;
