//! The one scenario-file reader (used by the Python bindings and by `uwml plant`): what it
//! accepts, and one test per case where the two former readers disagreed (bare bench files,
//! metrics windows, duplicate keys) or were lax (fractional counts, unknown top-level keys).

use std::path::{Path, PathBuf};

use uwml_sim::rig::{resolve_scenario, BenchParams, Effects, PAPER_EXPERIMENT_TOML};
use uwml_sim::scenario::BenchModel;
use uwml_sim::scenario::{by_name, PAPER_EXPERIMENT};
use uwml_sim::scenario_file::{
    parse_scenario_file, read_bench_file, read_scenario_file, with_bench, ScenarioFileError,
};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "uwml_sim_scenario_file_{}_{name}",
        std::process::id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn parse(text: &str) -> Result<uwml_sim::scenario_file::ScenarioSpec, ScenarioFileError> {
    parse_scenario_file(text, Path::new("/nowhere/s.toml"))
}

fn err(text: &str) -> String {
    parse(text).unwrap_err().to_string()
}

#[test]
fn a_full_file_sets_every_key() {
    let d = dir("full");
    std::fs::write(
        d.join("b.bench.toml"),
        PAPER_EXPERIMENT_TOML.replace("delay_periods = 1", "delay_periods = 0"),
    )
    .unwrap();
    let f = d.join("s.toml");
    std::fs::write(
        &f,
        "[scenario]\nbase = \"paper-experiment\"\nduration_s = 20\nmetrics_window_s = [8, 20.0]\n\
         effects = [\"torque\", \"delay\"]\nbench_file = \"b.bench.toml\"\nseed = 4\n",
    )
    .unwrap();
    let spec = read_scenario_file(&f).unwrap();
    assert_eq!(spec.seed, Some(4));
    let s = spec.scenario;
    assert_eq!((s.name, s.duration), ("paper-experiment", 20.0));
    assert_eq!((s.metrics_window.t0, s.metrics_window.t1), (8.0, 20.0));
    let BenchModel::Bench(setup) = s.bench else {
        panic!("a bench scenario")
    };
    assert_eq!(setup.params.delay_periods, 0);
    assert_eq!(
        setup.effects,
        Effects::from_names(["torque", "delay"]).unwrap()
    );
}

#[test]
fn a_bare_bench_file_is_paper_experiment_on_that_bench_with_every_effect() {
    let spec = parse(PAPER_EXPERIMENT_TOML).unwrap();
    assert_eq!(spec.seed, None);
    assert_eq!(spec.scenario, resolve_scenario(&PAPER_EXPERIMENT).unwrap());
    // ... and a file that is neither says what a scenario file needs and why it is no bench.
    let msg = err("[other]\nx = 1\n");
    assert!(
        msg.contains("needs a [scenario] table") && msg.contains("unknown key"),
        "{msg}"
    );
}

#[test]
fn metrics_windows_are_validated_against_the_duration() {
    let base = "[scenario]\nbase = \"paper-experiment\"\nduration_s = 9.0\n";
    let ok = parse(&format!("{base}metrics_window_s = [8.0, 9.0]\n")).unwrap();
    assert_eq!(ok.scenario.metrics_window.t1, 9.0);
    for w in [
        "[8.0, 9.5]",
        "[9.0, 8.0]",
        "[-1.0, 5.0]",
        "[1.0]",
        "[1.0, 2.0, 3.0]",
        "[\"a\", 2.0]",
        "3.0",
    ] {
        let msg = err(&format!("{base}metrics_window_s = {w}\n"));
        assert!(
            msg.contains("[scenario] metrics_window_s")
                && msg.contains("[s]")
                && msg.contains("≤ duration (9 s)"),
            "{w}: {msg}"
        );
    }
    // Without a window, the base's must start within the shortened run.
    let msg = err("[scenario]\nbase = \"paper-experiment\"\nduration_s = 5.0\n");
    assert!(
        msg.contains("duration_s") && msg.contains("metrics window [8, 40]"),
        "{msg}"
    );
}

#[test]
fn duplicate_keys_are_rejected_in_scenario_and_bench_files() {
    let msg = err("[scenario]\nbase = \"paper-sim\"\nduration_s = 1.0\nduration_s = 2.0\n");
    assert!(
        msg.contains("not valid TOML") && msg.contains("duplicate"),
        "{msg}"
    );
    let twice =
        PAPER_EXPERIMENT_TOML.replace("efficiency = 0.80", "efficiency = 0.80\nefficiency = 0.70");
    let msg = BenchParams::from_toml_str(&twice).unwrap_err().to_string();
    assert!(
        msg.contains("`efficiency`") && msg.contains("[drive]") && msg.contains("twice"),
        "{msg}"
    );
}

#[test]
fn fractional_counts_are_rejected() {
    for seed in ["1.5", "2.0", "-1", "\"3\""] {
        let msg = err(&format!(
            "[scenario]\nbase = \"paper-sim\"\nseed = {seed}\n"
        ));
        assert!(
            msg.contains("[scenario] seed") && msg.contains("whole number"),
            "{seed}: {msg}"
        );
    }
    let frac = PAPER_EXPERIMENT_TOML.replace(
        "position_counts_per_joint_rev = 65536",
        "position_counts_per_joint_rev = 65536.5",
    );
    let msg = BenchParams::from_toml_str(&frac).unwrap_err().to_string();
    assert!(
        msg.contains("position_counts_per_joint_rev") && msg.contains("whole number"),
        "{msg}"
    );
}

#[test]
fn unknown_keys_and_bad_values_name_file_key_and_range() {
    let msg = err("[scenario]\nbase = \"paper-sim\"\nbogus = 1\n");
    assert!(
        msg.contains("/nowhere/s.toml")
            && msg.contains("[scenario] bogus")
            && msg.contains("unknown key"),
        "{msg}"
    );
    let msg = err("[scenario]\nbase = \"paper-sim\"\n[extra]\nx = 1\n");
    assert!(
        msg.contains("extra") && msg.contains("unknown key"),
        "{msg}"
    );
    let msg = err("[scenario]\nduration_s = 1.0\n");
    assert!(
        msg.contains("[scenario] base") && msg.contains("paper-sim-uw"),
        "{msg}"
    );
    let msg = err("[scenario]\nbase = \"paper-simulation\"\n");
    assert!(msg.contains("not a scenario name"), "{msg}");
    let msg = err("[scenario]\nbase = \"paper-sim\"\nduration_s = 0\n");
    assert!(
        msg.contains("[scenario] duration_s") && msg.contains("(0, 1e6]") && msg.contains("[s]"),
        "{msg}"
    );
    let msg = err("[scenario]\nbase = \"paper-experiment\"\neffects = [\"delay\", \"bogus\"]\n");
    assert!(
        msg.contains("\"bogus\"") && msg.contains("rotor_inertia"),
        "{msg}"
    );
    let msg = err("[scenario]\nbase = \"paper-sim\"\neffects = [\"delay\"]\n");
    assert!(msg.contains("no bench"), "{msg}");
    let msg = err("[scenario]\nbase = \"paper-experiment\"\nbench_file = \"missing.bench.toml\"\n");
    assert!(
        msg.contains("/nowhere/s.toml") && msg.contains("missing.bench.toml"),
        "{msg}"
    );
    let e = read_scenario_file(Path::new("/nowhere/missing.toml")).unwrap_err();
    assert!(
        matches!(e, ScenarioFileError::Read { .. }) && e.to_string().starts_with("scenario file")
    );
}

#[test]
fn with_bench_keeps_the_base_and_refuses_benchless_scenarios() {
    let pe = by_name("paper-experiment").unwrap();
    let s = with_bench(pe, None, None, "run").unwrap();
    assert_eq!(s, resolve_scenario(pe).unwrap());
    let e = with_bench(
        by_name("paper-sim").unwrap(),
        None,
        Some(Effects::NONE),
        "run",
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "run: scenario \"paper-sim\" has no bench: `effects` and `bench_file` apply to bench scenarios (paper-experiment)"
    );
    assert!(read_bench_file(Path::new("/nowhere/x.bench.toml")).is_err());
}

#[test]
fn input_files_are_read_with_a_size_bound() {
    // /dev/zero (or a wrong path to a huge file) must not be read until memory runs out: the
    // scenario and bench readers stop after 1 MiB with an error that says so.
    let dev_zero = Path::new("/dev/zero");
    if dev_zero.exists() {
        let e = read_scenario_file(dev_zero).unwrap_err();
        assert!(e.to_string().contains("larger than 1 MiB"), "{e}");
        let e = read_bench_file(dev_zero).unwrap_err();
        assert!(e.to_string().contains("larger than 1 MiB"), "{e}");
    }
    let dir = std::env::temp_dir().join(format!("uwml_big_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let big = dir.join("big.toml");
    let mut text = String::from("[scenario]\nbase = \"paper-sim\"\n");
    text.push_str(&"# padding\n".repeat(110_000)); // > 1 MiB of valid TOML
    std::fs::write(&big, &text).unwrap();
    let e = read_scenario_file(&big).unwrap_err();
    assert!(e.to_string().contains("larger than 1 MiB"), "{e}");
    std::fs::write(&big, b"[scenario]\nbase = \"\xff\"\n").unwrap();
    let e = read_scenario_file(&big).unwrap_err();
    assert!(e.to_string().contains("not UTF-8"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
