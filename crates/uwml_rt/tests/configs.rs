//! The shipped configurations: configs/demo.toml (deployment) and configs/bench-timing.toml (the
//! timing-measurement profile) both validate, and the profile differs from the deployment only in
//! the fault thresholds its header lists — so a timing figure measured with it is the deployment
//! loop's, and the deployment keeps its strict thresholds.

use std::path::{Path, PathBuf};

use toml::Value;
use uwml_rt::config::RtConfig;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn load(name: &str) -> RtConfig {
    let p = repo().join("configs").join(name);
    RtConfig::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn set(t: &mut toml::Table, section: &str, key: &str, v: i64) {
    let Some(Value::Table(s)) = t.get_mut(section) else {
        panic!("[drives.{section}] missing")
    };
    assert!(s.contains_key(key), "[drives.{section}] {key} missing");
    s.insert(key.into(), Value::Integer(v));
}

#[test]
fn bench_profile_is_the_demo_with_wider_fault_thresholds_only() {
    let demo = load("demo.toml");
    let bench = load("bench-timing.toml");
    // The deployment's strict thresholds.
    assert_eq!(demo.safety.missed_cycle_tolerance, Some(3));
    let md = uwml_rt::drives::master_config(&demo).unwrap();
    assert_eq!(md.missed_cycle_tolerance, 3);
    // The profile's, as its header says.
    assert_eq!(bench.safety.missed_cycle_tolerance, Some(1000));
    let mb = uwml_rt::drives::master_config(&bench).unwrap();
    assert_eq!(mb.missed_cycle_tolerance, 1000);

    // Undo exactly the listed changes: the rest must be identical.
    let mut b = bench.clone();
    b.file = demo.file.clone();
    b.safety.missed_cycle_tolerance = Some(3);
    set(&mut b.drives, "master", "missed_cycle_tolerance", 3);
    set(&mut b.drives, "defaults", "heartbeat_consumer_ms", 300);
    set(
        &mut b.drives,
        "defaults",
        "master_heartbeat_consumer_ms",
        300,
    );
    assert_eq!(
        b, demo,
        "configs/bench-timing.toml differs from configs/demo.toml beyond its header's list"
    );
}
