//! The drive train of one joint: motor, reducer and the drive's command and feedback scaling,
//! described once (docs/canopen.md, "Scaling"; paper Table 4).
//!
//! Every consumer is built from a [`DriveTrain`]: the emulated test rig of the simulation (torque
//! resolution and limit, sensor counts), the simulated drives of `uwml plant` and the master's
//! conversion between joint units and drive units. The torque command travels in per mille of
//! the rated torque (CiA 402 0x6071), so `rated_current_a` is the per-mille basis:
//! 1000 ‰ = `N η Kt I_rated` at the joint.
//!
//! The same hardware is on every joint.

use crate::error::{check_pos as pos, check_range as range, ParamError};

/// Motor, reducer and drive scaling of one joint.
///
/// Units are in the field names; the ranges are checked by [`DriveTrain::validate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveTrain {
    /// Reducer ratio N \[1\]. Allowed [1, 1000].
    pub gear_ratio: f64,
    /// Reducer efficiency η \[1\]. Allowed (0, 1].
    pub efficiency: f64,
    /// Motor torque constant Kt \[N·m/A\]. Allowed (0, 10].
    pub kt_nm_per_a: f64,
    /// Rated current, the per-mille basis of the torque command \[A\]. Allowed (0, 1000].
    pub rated_current_a: f64,
    /// Peak current of the drive \[A\]. Allowed [rated_current_a, 2000].
    pub peak_current_a: f64,
    /// Repeated peak torque of the reducer \[N·m\]. Allowed (0, 1e5].
    pub gear_peak_torque_nm: f64,
    /// Command resolution \[‰ of rated torque\]. Allowed [0, 100]; 0 = continuous.
    pub resolution_per_mille: f64,
    /// Counts of the position feedback (0x6064) per joint revolution \[count\].
    /// Allowed [16, 2^31].
    pub position_counts_per_joint_rev: f64,
    /// Counts of the velocity feedback (0x606C, counts/s) per joint revolution \[count\]: the
    /// motor-side sensor's counts per motor revolution times the gear ratio.
    /// Allowed [16, 2^31 × 1000].
    pub velocity_counts_per_joint_rev: f64,
}

/// Largest position counts per revolution accepted (2^31) \[count\].
const MAX_POSITION_COUNTS: f64 = 2_147_483_648.0;
/// Largest velocity counts per joint revolution accepted (2^31 × the largest gear) \[count\].
const MAX_VELOCITY_COUNTS: f64 = 2_147_483_648.0 * 1000.0;

impl DriveTrain {
    /// Joint torque at rated current, `N η Kt I_rated` \[N·m\]: the 1000 ‰ of the command.
    pub fn rated_joint_torque_nm(&self) -> f64 {
        self.gear_ratio * self.efficiency * self.kt_nm_per_a * self.rated_current_a
    }

    /// Joint torque of one per mille of the command \[N·m/‰\].
    pub fn nm_per_permille(&self) -> f64 {
        self.rated_joint_torque_nm() / 1000.0
    }

    /// The joint torque limit: min(motor peak through the gear `N η Kt I_peak`, reducer peak)
    /// \[N·m\].
    pub fn joint_torque_limit_nm(&self) -> f64 {
        let motor = self.gear_ratio * self.efficiency * self.kt_nm_per_a * self.peak_current_a;
        motor.min(self.gear_peak_torque_nm)
    }

    /// One command step at the joint, `rated × resolution / 1000` \[N·m\] (0 = continuous).
    pub fn torque_step_nm(&self) -> f64 {
        self.rated_joint_torque_nm() * self.resolution_per_mille / 1000.0
    }

    /// Check the ranges documented on the fields; the error names the field (as in the bench
    /// file, `drive.*` / `sensor.*`), its unit and the allowed range.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.validate_torque()?;
        range(
            "sensor.position_counts_per_joint_rev",
            "count",
            "[16, 2^31]",
            self.position_counts_per_joint_rev,
            16.0,
            MAX_POSITION_COUNTS,
        )?;
        range(
            "velocity_counts_per_joint_rev",
            "count",
            "[16, 2^31 × 1000]",
            self.velocity_counts_per_joint_rev,
            16.0,
            MAX_VELOCITY_COUNTS,
        )
    }

    /// Check the motor, reducer and command fields only (everything but the counts), in the
    /// order of the fields: what a bench file's `[drive]` section holds.
    pub fn validate_torque(&self) -> Result<(), ParamError> {
        range(
            "drive.gear_ratio",
            "1",
            "[1, 1000]",
            self.gear_ratio,
            1.0,
            1000.0,
        )?;
        pos("drive.efficiency", "1", "(0, 1]", self.efficiency, 1.0)?;
        pos(
            "drive.motor_kt_nm_per_a",
            "N*m/A",
            "(0, 10]",
            self.kt_nm_per_a,
            10.0,
        )?;
        pos(
            "drive.rated_current_a",
            "A",
            "(0, 1000]",
            self.rated_current_a,
            1000.0,
        )?;
        range(
            "drive.peak_current_a",
            "A",
            "[rated_current_a, 2000]",
            self.peak_current_a,
            self.rated_current_a,
            2000.0,
        )?;
        range(
            "drive.resolution_per_mille",
            "per mille",
            "[0, 100]",
            self.resolution_per_mille,
            0.0,
            100.0,
        )?;
        pos(
            "drive.gear_peak_torque_nm",
            "N*m",
            "(0, 1e5]",
            self.gear_peak_torque_nm,
            1e5,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bhs32() -> DriveTrain {
        DriveTrain {
            gear_ratio: 160.0,
            efficiency: 0.8,
            kt_nm_per_a: 0.1,
            rated_current_a: 15.0,
            peak_current_a: 30.0,
            gear_peak_torque_nm: 500.0,
            resolution_per_mille: 1.0,
            position_counts_per_joint_rev: 65_536.0,
            velocity_counts_per_joint_rev: 16_384.0 * 160.0,
        }
    }

    #[test]
    fn torques_follow_from_the_drive_train() {
        let d = bhs32();
        assert!(d.validate().is_ok());
        assert_eq!(d.rated_joint_torque_nm(), 160.0 * 0.8 * 0.1 * 15.0);
        assert_eq!(d.nm_per_permille(), d.rated_joint_torque_nm() / 1000.0);
        assert_eq!(d.torque_step_nm(), d.rated_joint_torque_nm() * 1.0 / 1000.0);
        assert_eq!(
            d.joint_torque_limit_nm(),
            (160.0 * 0.8 * 0.1 * 30.0f64).min(500.0)
        );
    }

    #[test]
    fn validate_names_the_field() {
        let mut d = bhs32();
        d.peak_current_a = 10.0;
        assert_eq!(d.validate().unwrap_err().field, "drive.peak_current_a");
        let mut d = bhs32();
        d.velocity_counts_per_joint_rev = f64::NAN;
        assert_eq!(
            d.validate().unwrap_err().field,
            "velocity_counts_per_joint_rev"
        );
    }
}
