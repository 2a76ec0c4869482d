//! One lock-step test per fault kind: the runtime and the simulated drives (paper-experiment
//! bench) over mem://, a fault injected during the gait. Each asserts the reaction (the kind the
//! supervisor names and the quick stop / brakes), its latency counted from the injection against
//! the bound of docs/canopen.md, and that the leg is held: every joint within 0.01 rad over 2 s of
//! plant time after the safe state (from the plant's true trajectory, not the measurement).
mod common;
use common::*;

/// Plant cycle of every injection: well inside the gait (boot ≈ 100 SYNCs + 3.5 s approach).
const C: u64 = 4500;

struct Outcome {
    kind: String,
    latency: f64,
    bound: f64,
    safe_cycle: Option<f64>,
    detected: f64,
    max_dev_rad: f64,
    brakes_locked_at_end: bool,
    detail: f64,
}

fn field(rep: &str, key: &str) -> Option<String> {
    let pat = format!("\"{key}\": \"");
    let i = rep.find(&pat)? + pat.len();
    Some(rep[i..].split('"').next()?.to_string())
}

/// Max joint excursion of the true state over [from, from + 2 s] and whether all brakes are
/// locked at the end of that window.
fn hold(truth: &str, from: u64) -> (f64, bool) {
    let rows: Vec<Vec<String>> = truth
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let at = |r: &Vec<String>| r[0].parse::<u64>().unwrap();
    let win: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| at(r) >= from && at(r) <= from + 2000)
        .collect();
    assert!(
        win.len() >= 1990,
        "truth has only {} rows after cycle {from}",
        win.len()
    );
    let q0: Vec<f64> = (2..5).map(|c| win[0][c].parse().unwrap()).collect();
    let mut dev: f64 = 0.0;
    for r in &win {
        for j in 0..3 {
            let q: f64 = r[2 + j].parse().unwrap();
            dev = dev.max((q - q0[j]).abs());
        }
    }
    let last = win[win.len() - 1];
    let locked = (14..17).all(|c| last[c] == "1");
    (dev, locked)
}

fn run_fault(name: &str, plant: &[&str], rt: &[&str]) -> Outcome {
    let dir = tmpdir(name);
    let bus = format!("mem://fault_{name}");
    let mut rt_args = vec!["--duration", "4"];
    rt_args.extend_from_slice(rt);
    let (code, rep, truth) = run_pair(&bus, &dir, plant, &rt_args);
    eprintln!("{name}: exit {code}\n{rep}");
    assert_eq!(code, 3, "a fault run exits with 3: {rep}");
    let kind = field(&rep, "kind").expect("a fault in the report");
    let latency = json_num(&rep, "latency_cycles").expect("latency");
    let bound = json_num(&rep, "bound_cycles").unwrap();
    let detected = json_num(&rep, "detected_cycle").unwrap();
    let safe_cycle = json_num(&rep, "safe_cycle");
    let detail = json_num(&rep, "detail").unwrap();
    let from = safe_cycle.unwrap_or(detected) as u64;
    let (max_dev_rad, brakes_locked_at_end) = hold(&truth, from);
    eprintln!(
        "{name}: kind {kind}, latency {latency} cycles (bound {bound}), hold over 2 s: {max_dev_rad:.2e} rad, brakes locked {brakes_locked_at_end}"
    );
    Outcome {
        kind,
        latency,
        bound,
        safe_cycle,
        detected,
        max_dev_rad,
        brakes_locked_at_end,
        detail,
    }
}

fn check(o: &Outcome, kind: &str) {
    assert_eq!(o.kind, kind);
    assert!(
        o.latency <= o.bound,
        "latency {} > bound {}",
        o.latency,
        o.bound
    );
    assert!(
        o.detected >= C as f64 - 1.0,
        "detected before the injection"
    );
    assert!(
        o.max_dev_rad <= 0.01,
        "leg moved {} rad after the safe state",
        o.max_dev_rad
    );
    assert!(o.brakes_locked_at_end, "brakes not locked");
}

#[test]
fn drive_fault_emcy() {
    let c = C.to_string();
    let f = format!("kind=drive_fault,node=2,cycle={c},code=0x2310");
    let o = run_fault(
        "drive_fault",
        &["--fault", &f],
        &["--expect-fault", &format!("drive_fault@{c}")],
    );
    check(&o, "drive_fault");
    assert!(o.safe_cycle.is_some());
}

#[test]
fn lost_feedback() {
    let c = C.to_string();
    let f = format!("kind=drop_tpdo,node=3,cycle={c}");
    let o = run_fault(
        "lost_feedback",
        &["--fault", &f],
        &["--expect-fault", &format!("lost_feedback@{c}")],
    );
    check(&o, "lost_feedback");
}

#[test]
fn lost_drive_heartbeat() {
    let c = C.to_string();
    let f = format!("kind=stop_heartbeat,node=1,cycle={c}");
    let o = run_fault(
        "lost_drive_hb",
        &["--fault", &f],
        &["--expect-fault", &format!("lost_drive_heartbeat@{c}")],
    );
    check(&o, "lost_drive_heartbeat");
}

#[test]
fn lost_master_heartbeat_at_the_drive() {
    let c = C.to_string();
    let o = run_fault("lost_master_hb", &[], &["--stop-master-heartbeat", &c]);
    check(&o, "lost_master_heartbeat");
}

#[test]
fn non_finite_measurement() {
    let c = C.to_string();
    let o = run_fault("non_finite", &[], &["--inject-nan", &format!("{c}:2")]);
    check(&o, "non_finite");
    // Detected in the very cycle of the injection.
    assert_eq!(o.detected, C as f64);
    // The report names the joint of the injection (docs/deployment.md, "Reading the report").
    assert_eq!(o.detail, 2.0);
}

#[test]
fn disconnect_of_the_drives() {
    let c = C.to_string();
    let f = format!("kind=disconnect,cycle={c}");
    let o = run_fault(
        "disconnect",
        &["--fault", &f],
        &["--expect-fault", &format!("disconnect@{c}")],
    );
    check(&o, "disconnect");
}

#[test]
fn joint_limit() {
    // A joint range the gait leaves: q2's upper limit just above the gait start (q2(0) ≈ 0.367).
    let dir = tmpdir("limit");
    let text = std::fs::read_to_string(repo().join("configs/demo.toml")).unwrap();
    let text = text.replace(
        "q_max_rad = [1.2, 1.2, 0.6]",
        "q_max_rad = [1.2, 0.40, 0.6]",
    );
    assert!(text.contains("0.40, 0.6]"));
    let cfg = dir.join("limit.toml");
    std::fs::write(&cfg, text).unwrap();
    let (code, rep, truth) =
        run_pair_cfg("mem://fault_limit", &dir, &cfg, &[], &["--duration", "8"]);
    eprintln!("{rep}");
    assert_eq!(code, 3);
    assert_eq!(field(&rep, "kind").as_deref(), Some("limit"));
    assert_eq!(json_num(&rep, "detail"), Some(2.0), "joint 2");
    // The measured q2 crossed the limit in the detection cycle: the reaction is that cycle's.
    let detected = json_num(&rep, "detected_cycle").unwrap() as u64;
    let safe = json_num(&rep, "safe_cycle").unwrap() as u64;
    assert!(safe - detected <= 2, "safe {safe} detected {detected}");
    let (dev, locked) = hold(&truth, safe);
    eprintln!("limit: detected at {detected}, safe at {safe}, hold over 2 s {dev:.2e} rad");
    assert!(dev <= 0.01 && locked);
}
