//! The committed bench file parses into the documented values; the parser rejects bad files with
//! the line and key named; sensors and drives behave as documented.

use uwml_sim::rig::*;

#[test]
fn committed_file_parses_to_the_documented_values() {
    let b = BenchParams::paper_experiment().expect("the committed bench file parses");
    assert_eq!(b.drive.gear_ratio, 160.0);
    assert_eq!(b.drive.resolution_per_mille, 1.0);
    assert_eq!(b.delay_periods, 1);
    assert_eq!(b.h_s, 0.001);
    assert!((b.reflected_rotor_inertia() - 2.56).abs() < 1e-12);
    assert!((b.drive.rated_joint_torque() - 192.0).abs() < 1e-9);
    assert_eq!(b.sensor.position_counts_per_joint_rev, 65536.0);
    assert!(!b.underwater.added_mass_in_mn);
    assert_eq!(b.underwater.split.seal_factor, 0.9);
}

/// The compiled-in copy is the repository's canonical `scenarios/paper-experiment.bench.toml`
/// (skipped where the crate is built outside the repository, e.g. from its `cargo package`).
#[test]
fn compiled_in_copy_is_the_canonical_file() {
    let canonical = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/paper-experiment.bench.toml");
    if let Ok(text) = std::fs::read_to_string(&canonical) {
        assert!(
            text == PAPER_EXPERIMENT_TOML,
            "crates/uwml_sim/data/paper-experiment.bench.toml differs from the canonical \
             scenarios/paper-experiment.bench.toml: copy the canonical file over it"
        );
    }
}

/// The error message for a modified copy of the committed file.
fn error_of(text: String) -> String {
    format!("{}", BenchParams::from_toml_str(&text).unwrap_err())
}

#[test]
fn parser_names_line_and_key() {
    let good = PAPER_EXPERIMENT_TOML;
    let msg = error_of(good.replace("efficiency = 0.80", "efficiency = high"));
    assert!(msg.contains("efficiency") && msg.contains("line"), "{msg}");
    let msg = error_of(good.replace("efficiency = 0.80", "efficiency = 1.5"));
    assert!(
        msg.contains("drive.efficiency") && msg.contains("(0, 1]"),
        "{msg}"
    );
    let msg = error_of(good.replace("efficiency = 0.80", ""));
    assert_eq!(msg, "missing key drive.efficiency");
    let msg = error_of(format!("{good}\nbogus = 1\n"));
    assert!(
        msg.contains("unknown key `bogus` in section [timing]"),
        "{msg}"
    );
    let msg = error_of(good.replace("delay_periods = 1", "delay_periods = 2"));
    assert!(msg.contains("0 or 1"), "{msg}");
}

#[test]
fn drive_rounds_to_per_mille_and_limits() {
    let b = BenchParams::paper_experiment().unwrap();
    let d = Drive::new(&b.drive, true, true);
    let out = d.apply(&[0.1, 0.3, 1000.0]);
    assert_eq!(out[0], 0.192); // 0.1 rounds up to one step of 0.192 N·m
    assert!((out[1] - 0.384).abs() < 1e-12);
    assert_eq!(out[2], 384.0);
    assert_eq!(
        d.apply(&[f64::NAN, f64::INFINITY, -1e9]),
        [0.0, 0.0, -384.0]
    );
    let ideal = Drive::new(&b.drive, false, false);
    assert_eq!(ideal.apply(&[0.1, -7.3, 1e4]), [0.1, -7.3, 1e4]);
}

#[test]
fn sensors_quantise_and_add_seeded_noise() {
    let b = BenchParams::paper_experiment().unwrap();
    let quantum = b.sensor.position_quantum();
    let mut s = JointSensors::new(&b.sensor, 160.0, true, true, 3);
    let mut s2 = JointSensors::new(&b.sensor, 160.0, true, true, 3);
    let (mut sum, mut sum2, n) = (0.0, 0.0, 20_000);
    for k in 0..n {
        let q = [0.3 + 1e-7 * k as f64, -0.2, 0.1];
        let (qm, dqm) = s.measure(&q, &[0.5, 0.0, 0.0]);
        assert_eq!((qm, dqm), s2.measure(&q, &[0.5, 0.0, 0.0]));
        for j in 0..3 {
            assert!((qm[j] - q[j]).abs() <= 0.5 * quantum + 1e-15);
            let c = qm[j] / quantum;
            assert!((c - c.round()).abs() < 1e-6);
        }
        sum += dqm[0] - 0.5;
        sum2 += (dqm[0] - 0.5).powi(2);
    }
    let std = (sum2 / n as f64 - (sum / n as f64).powi(2)).sqrt();
    assert!((std - 1e-3).abs() < 5e-5, "velocity noise std {std}");
    let mut clean = JointSensors::new(&b.sensor, 160.0, false, false, 3);
    assert_eq!(
        clean.measure(&[0.1, 0.2, 0.3], &[1.0, 2.0, 3.0]),
        ([0.1, 0.2, 0.3], [1.0, 2.0, 3.0])
    );
}

#[test]
fn mass_mismatch_scales_mass_matrix_and_gravity() {
    let leg = uwml_core::leg::LegParams::paper();
    let t = scaled_leg(&leg, 1.05);
    let q = [0.294, 0.158, -0.105];
    let (m0, m1) = (leg.mass_matrix(&q), t.mass_matrix(&q));
    let (g0, g1) = (leg.gravity(&q), t.gravity(&q));
    for a in 0..3 {
        assert!((g1[a] - 1.05 * g0[a]).abs() < 1e-9);
        for b in 0..3 {
            assert!((m1[a][b] - 1.05 * m0[a][b]).abs() < 1e-9);
        }
    }
}

#[test]
fn effects_only_switches_exactly_one() {
    for name in Effects::NAMES {
        let e = Effects::only(name).unwrap();
        let on = [
            e.torque,
            e.delay,
            e.quantisation,
            e.velocity_noise,
            e.mass_mismatch,
            e.underwater,
            e.rotor_inertia,
        ];
        assert_eq!(on.iter().filter(|x| **x).count(), 1, "{name}");
    }
    assert!(Effects::only("bogus").is_none());
}

#[test]
fn effects_from_names_is_the_union_of_the_names() {
    assert_eq!(Effects::from_names([]), Ok(Effects::NONE));
    assert_eq!(Effects::from_names(["none"]), Ok(Effects::NONE));
    assert_eq!(Effects::from_names(["all"]), Ok(Effects::ALL));
    assert_eq!(Effects::from_names(Effects::NAMES), Ok(Effects::ALL));
    let two = Effects::from_names(["delay", "underwater", "delay"]).unwrap();
    assert_eq!(
        two,
        Effects::only("delay")
            .unwrap()
            .union(Effects::only("underwater").unwrap())
    );
    assert!(two.delay && two.underwater && !two.torque && !two.rotor_inertia);
    // "all" then more stays all; the first unknown name is the error.
    assert_eq!(Effects::from_names(["all", "delay"]), Ok(Effects::ALL));
    assert_eq!(
        Effects::from_names(["delay", "bogus", "worse"]),
        Err("bogus")
    );
}
