//! `uwml plant --bus URI [--nodes 1,2,3] [--scenario NAME|FILE] [--faults FILE] [--truth FILE]
//! [--lockstep]` and its extra options.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use uwml_can::exit;

use uwml_sim::scenario::{by_name, Scenario, SCENARIOS};
use uwml_sim::scenario_file::read_scenario_file;

use crate::bus_sim::{run, DriveBusOptions, DriveBusSim, Truth};
use crate::faults::{self, Fault};

const USAGE: &str =
    "usage: uwml plant --bus URI [--nodes 1,2,3] [--scenario NAME|FILE] [--faults FILE]
                  [--fault kind=K,node=N,cycle=C[,duration=D][,code=X][,delay_us=U]]...
                  [--truth FILE] [--lockstep] [--seed N] [--duration S] [--hold S]
                  [--brake-engage-ms MS] [--sync-timeout-periods N]

Simulated Elmo Gold Twitter drives (CiA 301/402, CST) on the bus, one per joint, with the leg
physics of the scenario behind them (default paper-experiment).

  --bus URI            socketcand://HOST:PORT/CHANNEL, socketcan://IFACE or mem://NAME
  --nodes LIST         node ids in joint order (default 1,2,3)
  --scenario NAME|FILE a scenario name, a scenario file ([scenario] base = …, effects, bench_file,
                       seed; docs/scenarios.md) or a bench file (all bench effects on)
  --faults FILE        fault file ([[fault]] tables, see docs/firmware_sim.md)
  --fault SPEC         one fault on the command line (repeatable)
  --truth FILE         CSV of the true joint and foot trajectory, one row per cycle
  --lockstep           physics and drive clock advance one period per SYNC only
  --seed N             seed of the bench's sensor noise (default 1)
  --duration S         stop after S seconds of plant time
  --hold S             lock-step: after a disconnect fault, run the drives' own clock S more
                       seconds of plant time (default 2)
  --brake-engage-ms MS brake engage delay 0x2F90 (default 20)
  --sync-timeout-periods N
                       SYNC periods without SYNC before the drives' communication error
                       reaction, 1–10000 (default 3; wider only for timing measurements on a
                       host that stalls, configs/bench-timing.toml)";

/// Parsed command line.
#[derive(Clone, Debug)]
pub struct Args {
    /// Bus URI.
    pub bus: String,
    /// Plant options.
    pub plant: DriveBusOptions,
    /// Truth file.
    pub truth: Option<PathBuf>,
    /// Lock-step.
    pub lockstep: bool,
    /// Plant-time limit [s].
    pub duration: Option<f64>,
    /// Hold after a disconnect in lock-step [s].
    pub hold: f64,
    /// The drives' SYNC-loss timeout [SYNC periods].
    pub sync_timeout_periods: u32,
}

/// A scenario file (or a bare bench file) through the one reader the Python bindings use too
/// (`uwml_sim::scenario_file`, docs/scenarios.md): strict, errors name the file, key and range.
fn scenario_file(path: &std::path::Path) -> Result<(Scenario, Option<u64>), String> {
    let spec = read_scenario_file(path).map_err(|e| format!("--scenario: {e}"))?;
    Ok((spec.scenario, spec.seed))
}

fn scenario_arg(s: &str) -> Result<(Scenario, Option<u64>), String> {
    if let Some(sc) = by_name(s) {
        return Ok((*sc, None));
    }
    let path = std::path::Path::new(s);
    if !path.exists() {
        let names: Vec<&str> = SCENARIOS.iter().map(|s| s.name).collect();
        return Err(format!(
            "--scenario {s:?}: neither a scenario name ({}) nor an existing file",
            names.join(", ")
        ));
    }
    scenario_file(path)
}

/// Parse the arguments (without the program name).
pub fn parse_args(args: &[String]) -> Result<Option<Args>, String> {
    let mut bus = None;
    let mut nodes = vec![1u8, 2, 3];
    let mut scenario =
        *by_name("paper-experiment").ok_or("the paper-experiment scenario is missing")?;
    let mut fault_list: Vec<Fault> = Vec::new();
    let mut truth = None;
    let mut lockstep = false;
    let mut seed = 1u64;
    let mut seed_given = false;
    let mut duration = None;
    let mut hold = 2.0;
    let mut brake = None;
    let mut sync_timeout = crate::drive::DEFAULT_SYNC_TIMEOUT_PERIODS;
    // `--opt=value` as well as `--opt value`.
    let args = uwml_can::args::split_equals(args);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut val = |name: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| format!("{name}: value missing\n{USAGE}"))
        };
        match a.as_str() {
            "-h" | "--help" => return Ok(None),
            "--bus" => bus = Some(val("--bus")?),
            "--nodes" => {
                let v = val("--nodes")?;
                nodes = v
                    .split(',')
                    .map(|n| {
                        n.trim()
                            .parse::<u8>()
                            .ok()
                            .filter(|n| (1..=127).contains(n))
                    })
                    .collect::<Option<Vec<u8>>>()
                    .ok_or_else(|| {
                        format!("--nodes {v:?}: a comma-separated list of node ids 1–127")
                    })?;
            }
            "--scenario" => {
                let (sc, file_seed) = scenario_arg(&val("--scenario")?)?;
                scenario = sc;
                if let (Some(fs), false) = (file_seed, seed_given) {
                    seed = fs;
                }
            }
            "--faults" => {
                let p = val("--faults")?;
                let text = faults::read_fault_file(&p)?;
                fault_list.extend(faults::parse_toml(&text, &p).map_err(|e| e.to_string())?);
            }
            "--fault" => {
                fault_list.push(faults::parse_arg(&val("--fault")?).map_err(|e| e.to_string())?)
            }
            "--truth" => truth = Some(PathBuf::from(val("--truth")?)),
            "--lockstep" => lockstep = true,
            "--seed" => {
                let v = val("--seed")?;
                seed = v
                    .parse()
                    .map_err(|_| format!("--seed {v:?}: an integer 0–2^64−1"))?;
                seed_given = true;
            }
            "--duration" => {
                let v = val("--duration")?;
                let d: f64 = v
                    .parse()
                    .ok()
                    .filter(|d: &f64| d.is_finite() && *d > 0.0 && *d <= 1e6)
                    .ok_or_else(|| {
                        format!("--duration {v:?}: seconds of plant time, > 0 and ≤ 1e6")
                    })?;
                duration = Some(d);
            }
            "--hold" => {
                let v = val("--hold")?;
                hold = v
                    .parse()
                    .ok()
                    .filter(|d: &f64| d.is_finite() && *d >= 0.0 && *d <= 3600.0)
                    .ok_or_else(|| format!("--hold {v:?}: seconds, 0–3600"))?;
            }
            "--brake-engage-ms" => {
                let v = val("--brake-engage-ms")?;
                brake = Some(
                    v.parse::<u16>()
                        .map_err(|_| format!("--brake-engage-ms {v:?}: milliseconds, 0–65535"))?,
                );
            }
            "--sync-timeout-periods" => {
                let v = val("--sync-timeout-periods")?;
                let max = crate::drive::MAX_SYNC_TIMEOUT_PERIODS;
                sync_timeout = v
                    .parse::<u32>()
                    .ok()
                    .filter(|n| (1..=max).contains(n))
                    .ok_or_else(|| {
                        format!("--sync-timeout-periods {v:?}: SYNC periods, 1–{max}")
                    })?;
            }
            other => return Err(format!("unknown argument {other:?}\n{USAGE}")),
        }
    }
    let bus = bus.ok_or_else(|| format!("--bus URI is required\n{USAGE}"))?;
    for f in &fault_list {
        if let Some(n) = f.node {
            if !nodes.contains(&n) {
                return Err(format!(
                    "fault {} at cycle {}: node {n} is not in --nodes {nodes:?}",
                    f.kind_name(),
                    f.cycle
                ));
            }
        }
    }
    Ok(Some(Args {
        bus,
        plant: DriveBusOptions {
            nodes,
            scenario,
            seed,
            faults: fault_list,
            brake_engage_ms: brake,
        },
        truth,
        lockstep,
        duration,
        hold,
        sync_timeout_periods: sync_timeout,
    }))
}

/// `uwml plant ARGS…`: returns the exit code of [`uwml_can::exit`] (0 ok, 2 usage or
/// configuration error, 1 run error).
pub fn cli_main(args: &[String]) -> i32 {
    // The stop handler first: a SIGINT/SIGTERM while the scenario is read or the physics built
    // is a stop request the run loop sees at once, not lost.
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        if let Err(e) = signal_hook::flag::register(sig, Arc::clone(&stop)) {
            eprintln!("uwml plant: cannot handle signal {sig}: {e}");
        }
    }
    let a = match parse_args(args) {
        Ok(Some(a)) => a,
        Ok(None) => {
            println!("{USAGE}");
            return exit::OK;
        }
        Err(e) => {
            eprintln!("uwml plant: {e}");
            return exit::USAGE;
        }
    };
    let mut sim = match DriveBusSim::new(&a.plant) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("uwml plant: {e}");
            return exit::USAGE;
        }
    };
    if let Err(e) = sim.set_sync_timeout_periods(a.sync_timeout_periods) {
        eprintln!("uwml plant: --sync-timeout-periods: {e}");
        return exit::USAGE;
    }
    if let Some(p) = &a.truth {
        match Truth::create(p) {
            Ok(t) => sim.set_truth(t),
            Err(e) => {
                eprintln!("uwml plant: {e}");
                return exit::USAGE;
            }
        }
    }
    let bus = match uwml_can::open(&a.bus) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("uwml plant: --bus {}: {e}", a.bus);
            return exit::RUN_ERROR;
        }
    };
    eprintln!(
        "uwml plant: scenario {}, nodes {:?}, {} mode, bus {}, SYNC timeout {} periods",
        a.plant.scenario.name,
        a.plant.nodes,
        if a.lockstep { "lock-step" } else { "real-time" },
        a.bus,
        a.sync_timeout_periods
    );
    let end = run(bus, &mut sim, a.lockstep, a.duration, a.hold, &stop);
    let states: Vec<String> = sim
        .drives
        .iter()
        .map(|d| format!("node {}: {:?}", d.node_id(), d.state()))
        .collect();
    match end {
        Ok(end) => {
            eprintln!(
                "uwml plant: {:?} after {} cycles ({} SYNCs, plant time {:.3} s); {}",
                end,
                sim.physics.k,
                sim.syncs,
                sim.physics.t(),
                states.join(", ")
            );
            exit::OK
        }
        Err(e) => {
            eprintln!("uwml plant: {e}");
            exit::RUN_ERROR
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn parses_the_spec_form_and_extras() {
        let a = parse_args(&args(
            "--bus mem://x --nodes 4,5,6 --lockstep --seed 3 --fault kind=bus_off,node=5,cycle=9",
        ))
        .unwrap()
        .unwrap();
        assert_eq!(a.bus, "mem://x");
        assert_eq!(a.plant.nodes, vec![4, 5, 6]);
        assert!(a.lockstep);
        assert_eq!(a.plant.seed, 3);
        assert_eq!(a.plant.scenario.name, "paper-experiment");
        assert_eq!(a.plant.faults.len(), 1);
        assert_eq!(a.sync_timeout_periods, 3);
        let a = parse_args(&args("--bus mem://x --sync-timeout-periods 1000"))
            .unwrap()
            .unwrap();
        assert_eq!(a.sync_timeout_periods, 1000);
        assert!(parse_args(&args("--help")).unwrap().is_none());
    }

    #[test]
    fn example_fault_file_and_bench_file_scenario() {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
        let a = parse_args(&args(&format!(
            "--bus mem://y --faults {root}/firmware_sim/faults/example.toml --scenario {root}/scenarios/paper-experiment.bench.toml"
        )))
        .unwrap()
        .unwrap();
        assert_eq!(a.plant.faults.len(), 4);
        assert!(matches!(
            a.plant.scenario.bench,
            uwml_sim::scenario::BenchModel::Bench(_)
        ));
        assert!(DriveBusSim::new(&a.plant).is_ok());
        let dir = std::env::temp_dir().join(format!("uwml-plant-sc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("s.toml");
        std::fs::write(&f, "[scenario]\nbase = \"paper-experiment\"\neffects = [\"torque\", \"delay\"]\nseed = 7\n").unwrap();
        let a = parse_args(&args(&format!("--bus mem://y --scenario {}", f.display())))
            .unwrap()
            .unwrap();
        assert_eq!(a.plant.seed, 7);
        let uwml_sim::scenario::BenchModel::Bench(setup) = a.plant.scenario.bench else {
            panic!("bench")
        };
        assert!(setup.effects.torque && setup.effects.delay && !setup.effects.velocity_noise);
        std::fs::write(
            &f,
            "[scenario]\nbase = \"paper-sim\"\neffects = [\"torque\"]\n",
        )
        .unwrap();
        let e =
            parse_args(&args(&format!("--bus mem://y --scenario {}", f.display()))).unwrap_err();
        assert!(e.contains("no bench"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn errors_name_the_option_and_range() {
        for (line, want) in [
            ("--nodes 1,2", "--bus"),
            ("--bus mem://x --nodes 1,200", "1–127"),
            ("--bus mem://x --scenario nope", "paper-sim"),
            ("--bus mem://x --duration -1", "--duration"),
            ("--bus mem://x --frobnicate", "unknown argument"),
            (
                "--bus mem://x --sync-timeout-periods 0",
                "--sync-timeout-periods \"0\": SYNC periods, 1–10000",
            ),
            (
                "--bus mem://x --sync-timeout-periods 10001",
                "SYNC periods, 1–10000",
            ),
            (
                "--bus mem://x --sync-timeout-periods 2.5",
                "SYNC periods, 1–10000",
            ),
            (
                "--bus mem://x --nodes 1,2 --fault kind=drop_tpdo,node=3,cycle=1",
                "node 3",
            ),
        ] {
            let e = parse_args(&args(line)).unwrap_err();
            assert!(e.contains(want), "{line}: {e}");
        }
        assert_eq!(cli_main(&args("--bus mem://z --nodes 1,1")), 2);
        assert_eq!(cli_main(&args("--bus tcp://nowhere")), 1);
    }
}
