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

/// The leg's joints in the controller's order (joint 1–3), as `[[drives.drive]] joint = "..."`
/// names them (docs/conventions.md).
pub const JOINTS: [&str; 3] = ["hip_yaw", "hip_pitch", "knee_pitch"];

/// The mapping the master uses, one line per joint: `node N -> joint J NAME` (`uwml rt --check`
/// prints it, so a wrong label shows before anything moves).
pub fn mapping_lines(mc: &MasterConfig) -> Vec<String> {
    mc.drives()
        .enumerate()
        .map(|(j, d)| {
            format!(
                "node {} -> joint {} {}",
                d.node.get(),
                j + 1,
                JOINTS.get(j).copied().unwrap_or("?")
            )
        })
        .collect()
}

/// The master configuration from `cfg.drives`: the drives in joint order (by their `joint`
/// label, each of [`JOINTS`] exactly once), the SYNC period from `run.period_us`.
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
    // Joint j of the controller is drive j of the master: put each table where its label says
    // (the table order is not a mapping; a permuted one would command the wrong joints).
    let allowed = JOINTS.map(|n| format!("\"{n}\"")).join(", ");
    let mut by_joint = [None; 3];
    let mut table_of: [Option<usize>; 3] = [None; 3];
    for (i, d) in raw.drive.iter().enumerate() {
        let key = format!("drives.drive[{i}].joint");
        let Some(label) = d.joint.as_deref() else {
            return Err(cfg.error(
                &key,
                format!("missing: required, one of {allowed} (each exactly once)"),
            ));
        };
        let Some(j) = JOINTS.iter().position(|n| *n == label) else {
            return Err(cfg.error(
                &key,
                format!("{label:?} is not a joint of the leg: allowed {allowed}"),
            ));
        };
        if let Some(k) = table_of[j] {
            return Err(cfg.error(
                &key,
                format!("{label:?} is already the joint of drives.drive[{k}]: each of {allowed} exactly once"),
            ));
        }
        table_of[j] = Some(i);
        by_joint[j] = mc.drives[i];
    }
    // Three tables with three distinct labels out of three: every joint has its drive.
    mc.drives[..3].copy_from_slice(&by_joint);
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
joint = "hip_yaw"
node = 1
[[drives.drive]]
joint = "hip_pitch"
node = 2
[[drives.drive]]
joint = "knee_pitch"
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
                "[[drives.drive]]\njoint = \"knee_pitch\"\nnode = 3\n",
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

    /// The drive tables in another order: the joint labels, not the table order, say which
    /// node drives which joint (a permuted mapping would command the wrong joint).
    #[test]
    fn drives_map_to_joints_by_label() {
        let reordered = DRIVES
            .replace(
                "[[drives.drive]]\njoint = \"hip_yaw\"\nnode = 1\n",
                "",
            )
            .replace(
                "[[drives.drive]]\njoint = \"knee_pitch\"\nnode = 3\n",
                "[[drives.drive]]\njoint = \"knee_pitch\"\nnode = 3\n[[drives.drive]]\njoint = \"hip_yaw\"\nnode = 1\n",
            );
        assert_ne!(reordered, DRIVES);
        let a = master_config(&cfg(DRIVES).unwrap()).unwrap();
        let b = master_config(&cfg(&reordered).unwrap()).unwrap();
        assert_eq!(a, b);
        let nodes: Vec<u8> = b.drives().map(|d| d.node.get()).collect();
        assert_eq!(nodes, vec![1, 2, 3]);
        assert_eq!(
            mapping_lines(&b),
            vec![
                "node 1 -> joint 1 hip_yaw",
                "node 2 -> joint 2 hip_pitch",
                "node 3 -> joint 3 knee_pitch",
            ]
        );
        // Nodes and labels both permuted: node 3 drives the hip yaw.
        let swapped = DRIVES
            .replace(
                "joint = \"hip_yaw\"\nnode = 1",
                "joint = \"hip_yaw\"\nnode = 9",
            )
            .replace(
                "joint = \"knee_pitch\"\nnode = 3",
                "joint = \"knee_pitch\"\nnode = 1",
            )
            .replace(
                "joint = \"hip_yaw\"\nnode = 9",
                "joint = \"hip_yaw\"\nnode = 3",
            );
        let c = master_config(&cfg(&swapped).unwrap()).unwrap();
        assert_eq!(mapping_lines(&c)[0], "node 3 -> joint 1 hip_yaw");
        assert_eq!(mapping_lines(&c)[2], "node 1 -> joint 3 knee_pitch");
    }

    #[test]
    fn joint_labels_are_each_required_exactly_once() {
        for (from, to, key, needles) in [
            (
                "joint = \"knee_pitch\"",
                "joint = \"elbow\"",
                "drives.drive[2].joint",
                &["\"elbow\"", "\"hip_yaw\", \"hip_pitch\", \"knee_pitch\""][..],
            ),
            (
                "joint = \"knee_pitch\"",
                "joint = \"hip_yaw\"",
                "drives.drive[2].joint",
                &["\"hip_yaw\"", "drive[0]", "exactly once"][..],
            ),
            (
                "joint = \"hip_pitch\"\n",
                "",
                "drives.drive[1].joint",
                &["missing", "\"hip_pitch\""][..],
            ),
        ] {
            assert!(DRIVES.contains(from), "{from}");
            let e = master_config(&cfg(&DRIVES.replacen(from, to, 1)).unwrap()).unwrap_err();
            assert_eq!(e.key, key, "{e}");
            for n in needles {
                assert!(e.to_string().contains(n), "{n}: {e}");
            }
        }
    }
}
