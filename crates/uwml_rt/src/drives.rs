//! The `[drives]` section is `uwml_canopen`'s drive configuration (`[drives.master]`,
//! `[drives.defaults]`, `[[drives.drive]]`, `[drives.pdo.*]`: nodes, PDO layout, scaling,
//! heartbeats, reactions, N), parsed and validated by `uwml_canopen::config`; this module only
//! prefixes its error keys with `drives.` and the file name, ties the SYNC period to
//! `run.period_us`, and checks that the torque limit is representable in the RPDO.
//!
//! The drives' velocity 0x606C comes from the motor sensor through the gear, a different count
//! than the joint position sensor's 0x6064 (the bench file: 65536 counts per joint revolution
//! for position, 16384 × 160 for velocity): `velocity_counts_per_rev` / `velocity_encoder_on`.

use toml::Value;

use uwml_canopen::cob::NodeId;
use uwml_canopen::config::CanopenToml;
use uwml_canopen::drive::{DriveConfig, MasterConfig, Scaling, TorqueBasis};
use uwml_core::drivetrain::DriveTrain;

use crate::config::{ConfigError, RtConfig};

/// The master configuration from `cfg.drives`.
pub fn master_config(cfg: &RtConfig) -> Result<MasterConfig, ConfigError> {
    let raw: CanopenToml =
        Value::Table(cfg.drives.clone())
            .try_into()
            .map_err(|e: toml::de::Error| {
                cfg.error("drives", e.to_string().trim().replace('\n', " "))
            })?;
    let loaded = raw
        .validate()
        .map_err(|e| cfg.error(&format!("drives.{}", e.key), e.message))?;
    let mut mc = loaded.master;
    if mc.n_drives() != 3 {
        return Err(cfg.error(
            "drives.drive",
            format!(
                "{} drives configured; the leg has 3 joints (allowed exactly 3 [[drives.drive]])",
                mc.n_drives()
            ),
        ));
    }
    if let Some(Value::Table(m)) = cfg.drives.get("master") {
        if let Some(v) = m.get("sync_period_us").and_then(Value::as_integer) {
            if v != i64::from(cfg.run.period_us) {
                return Err(cfg.error(
                    "drives.master.sync_period_us",
                    format!("{v} µs differs from run.period_us = {} µs (the SYNC period is the control period)", cfg.run.period_us),
                ));
            }
        }
    }
    mc.sync_period_us = cfg.run.period_us;

    // The configured torque limit must be representable in the RPDO of every joint.
    for (j, d) in mc.drives().enumerate() {
        let per_pm = d.scaling.nm_per_permille().abs();
        let max_nm = f64::from(d.scaling.max_torque_permille) * per_pm;
        if cfg.limits.tau_max_nm[j] > max_nm * (1.0 + 1e-9) {
            return Err(cfg.error(
                &format!("limits.tau_max_nm[{j}]"),
                format!(
                    "joint {}: {} N·m exceeds what max_torque_permille = {} ‰ can command ({max_nm:.1} N·m at {per_pm:.4} N·m/‰)",
                    j + 1,
                    cfg.limits.tau_max_nm[j],
                    d.scaling.max_torque_permille
                ),
            ));
        }
    }
    Ok(mc)
}

/// The master's scaling of one joint from the core's drive-train description (the conversion
/// lives here because `uwml_canopen` does not depend on the core): ‰ of the rated current
/// (Elmo Gold, docs/canopen.md "Elmo particulars"), the rated current in whole mA, the position
/// counts of the joint sensor; direction +1, offset 0, torque limit `max_torque_permille` [‰].
pub fn scaling_from_drive_train(t: &DriveTrain, max_torque_permille: u16) -> Scaling {
    Scaling {
        gear_ratio: t.gear_ratio,
        efficiency: t.efficiency,
        kt_nm_per_a: t.kt_nm_per_a,
        rated_current_ma: (t.rated_current_a * 1000.0).round() as u32,
        // Unused with the rated-current basis; 1000 mN·m as the Gold's 0x6076 default.
        rated_torque_mnm: 1000,
        basis: TorqueBasis::RatedCurrent,
        counts_per_joint_rev: t.position_counts_per_joint_rev,
        direction: 1.0,
        offset_rad: 0.0,
        max_torque_permille,
    }
}

/// One drive of the master from the drive train: [`scaling_from_drive_train`] plus the
/// velocity sensor's counts per joint revolution, the rest the defaults of [`DriveConfig::new`].
pub fn drive_config_from_drive_train(
    node: NodeId,
    t: &DriveTrain,
    max_torque_permille: u16,
) -> DriveConfig {
    let mut d = DriveConfig::new(node, scaling_from_drive_train(t, max_torque_permille));
    d.velocity_counts_per_joint_rev = Some(t.velocity_counts_per_joint_rev);
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn drive_train_gives_the_configured_bench_scaling() {
        // The bench's drive train and the [drives] section of the same hardware agree.
        let t = uwml_sim::rig::BenchParams::paper_experiment()
            .unwrap()
            .drive_train();
        let m = master_config(&cfg(DRIVES).unwrap()).unwrap();
        let toml = m.drives[0].unwrap();
        let node = toml.node;
        let d = drive_config_from_drive_train(node, &t, toml.scaling.max_torque_permille);
        assert_eq!(d.scaling.nm_per_permille(), toml.scaling.nm_per_permille());
        assert_eq!(d.scaling.nm_per_permille(), t.nm_per_permille());
        assert_eq!(
            d.scaling.counts_per_joint_rev,
            toml.scaling.counts_per_joint_rev
        );
        assert_eq!(
            d.velocity_rad_s(16_384 * 160),
            toml.velocity_rad_s(16_384 * 160)
        );
    }

    const DRIVES: &str = r#"
[drives.master]
node = 127
[drives.defaults]
gear_ratio = 160
efficiency = 0.8
kt_nm_per_a = 0.1
rated_current_ma = 15000
torque_basis = "rated_current"
encoder_counts_per_rev = 65536
encoder_on = "joint"
velocity_counts_per_rev = 16384
velocity_encoder_on = "motor"
max_torque_permille = 2000
[[drives.drive]]
node = 1
[[drives.drive]]
node = 2
[[drives.drive]]
node = 3
"#;

    fn cfg(drives: &str) -> Result<RtConfig, ConfigError> {
        let text = format!(
            "[controller]\nkind = \"astsmc-eso\"\n[limits]\ntau_max_nm = [384, 384, 384]\nq_min_rad = [-1, -1, -1]\nq_max_rad = [1, 1, 1]\ndq_max_rad_s = [3, 3, 3]\n{drives}"
        );
        RtConfig::parse(&text, Path::new("d.toml"))
    }

    #[test]
    fn the_bench_scaling() {
        let m = master_config(&cfg(DRIVES).unwrap()).unwrap();
        assert_eq!(m.n_drives(), 3);
        let s = m.drives[1].unwrap().scaling;
        // 15 A × 0.1 N·m/A × 160 × 0.8 per 1000 ‰ = 0.192 N·m/‰.
        assert!((s.nm_per_permille() - 0.192).abs() < 1e-12);
        assert_eq!(s.counts_per_joint_rev, 65_536.0);
        // 16384 motor counts per revolution through the 160:1 gear, at the joint.
        let one_rev_per_s = m.drives[0].unwrap().velocity_rad_s(16_384 * 160);
        assert!(
            (one_rev_per_s - std::f64::consts::TAU).abs() < 1e-9,
            "{one_rev_per_s}"
        );
        assert_eq!(m.missed_cycle_tolerance, 3);
        assert_eq!(m.sync_period_us, 1000);
    }

    #[test]
    fn errors_name_the_key() {
        for (from, to, key, needle) in [
            (
                "efficiency = 0.8",
                "efficiency = 1.5",
                "drives.drive[0].efficiency",
                "allowed (0, 1]",
            ),
            (
                "max_torque_permille = 2000",
                "max_torque_permille = 1000",
                "limits.tau_max_nm[0]",
                "exceeds",
            ),
            (
                "[[drives.drive]]\nnode = 3\n",
                "",
                "drives.drive",
                "exactly 3",
            ),
            (
                "node = 127",
                "node = 127\nsync_period_us = 2000",
                "drives.master.sync_period_us",
                "differs",
            ),
            ("node = 127", "node = 127\nbogus = 1", "drives", "bogus"),
        ] {
            assert!(DRIVES.contains(from), "{from}");
            let e = master_config(&cfg(&DRIVES.replacen(from, to, 1)).unwrap()).unwrap_err();
            assert_eq!(e.key, key, "{e}");
            assert!(e.to_string().contains(needle), "{e}");
            assert!(e.to_string().starts_with("d.toml: "), "{e}");
        }
    }
}
