//! Lock-step end to end over mem://: plant (paper-experiment bench) and runtime in one process.
mod common;
use common::*;

#[test]
fn mem_lockstep_gait() {
    let dir = tmpdir("mem_gait");
    let (code, rep, truth) = run_pair(
        "mem://e2e_gait",
        &dir,
        &[],
        &[
            "--duration",
            "8",
            "--bus-log",
            dir.join("bus.log").to_str().unwrap(),
        ],
    );
    eprintln!("{rep}");
    assert_eq!(code, 0, "{rep}");
    assert!(json_num(&rep, "cycles").unwrap() >= 8000.0);
    assert_eq!(json_num(&rep, "missed_cycles"), Some(0.0));
    assert!(truth.lines().count() > 8000);
}
