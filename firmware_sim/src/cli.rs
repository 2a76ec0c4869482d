//! `uwml plant --bus URI [--nodes 1,2,3] [--scenario NAME|FILE] [--faults FILE] [--truth FILE]
//! [--lockstep]` and its extra options ([`PlantArgs`], `uwml plant --help`).

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use clap::error::ErrorKind;
use uwml_can::cli::{self, Verbosity};
use uwml_can::exit;

use uwml_sim::scenario::{by_name, Scenario, SCENARIOS};
use uwml_sim::scenario_file::read_scenario_file;

use crate::bus_sim::{run, DriveBusOptions, DriveBusSim, Truth};
use crate::faults::{self, Fault};

/// What `uwml plant --help` says before the options.
const ABOUT: &str = "\
Simulated Elmo Gold Twitter drives (CiA 301/402, CST) on the bus, one per joint, with the leg
physics of the scenario behind them. Diagnostics (the start line, injected faults, how it ended)
go to stderr (docs/api.md, \"Command-line conventions\").";

/// The command line of `uwml plant` (clap; `--opt=value` or `--opt value`). Each value is
/// checked as it is parsed; [`parse_args`] gives the [`Args`] the program runs with.
#[derive(clap::Parser, Clone, Debug)]
#[command(name = "uwml plant", version, about = ABOUT, args_override_self = true,
          allow_negative_numbers = true)]
pub struct PlantArgs {
    /// socketcand://HOST:PORT/CHANNEL, socketcan://IFACE or mem://NAME (required)
    #[arg(long, value_name = "URI")]
    pub bus: Option<String>,
    /// Node ids in joint order, each 1–127
    #[arg(long, value_name = "LIST", default_value = "1,2,3", value_parser = nodes_arg)]
    pub nodes: NodeList,
    /// A scenario name, a scenario file ([scenario] base = …, effects, bench_file, seed;
    /// docs/scenarios.md) or a bench file (all bench effects on)
    #[arg(long, value_name = "NAME|FILE", default_value = "paper-experiment",
          value_parser = scenario_arg)]
    pub scenario: ScenarioArg,
    /// Fault file ([[fault]] tables, see docs/firmware_sim.md); repeatable
    #[arg(long = "faults", value_name = "FILE", action = clap::ArgAction::Append,
          value_parser = fault_file_arg)]
    pub fault_files: Vec<FaultList>,
    /// One fault: kind=K,node=N,cycle=C[,duration=D][,code=X][,delay_us=U]; repeatable
    #[arg(long = "fault", value_name = "SPEC", action = clap::ArgAction::Append,
          value_parser = fault_arg)]
    pub fault_specs: Vec<Fault>,
    /// CSV of the true joint and foot trajectory, one row per cycle
    #[arg(long, value_name = "FILE")]
    pub truth: Option<PathBuf>,
    /// Physics and drive clock advance one period per SYNC only
    #[arg(long)]
    pub lockstep: bool,
    /// Seed of the bench's sensor noise, 0–2^64−1 [default: 1, or the scenario file's seed]
    #[arg(long, value_name = "N", allow_hyphen_values = true, value_parser = seed_arg)]
    pub seed: Option<u64>,
    /// Stop after S seconds of plant time [s], > 0 and ≤ 1e6 (default: until stopped)
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = duration_arg)]
    pub duration: Option<f64>,
    /// Lock-step: after a disconnect fault, run the drives' own clock S more seconds of plant
    /// time [s], 0–3600
    #[arg(long, value_name = "S", default_value_t = 2.0, allow_hyphen_values = true, value_parser = hold_arg)]
    pub hold: f64,
    /// Brake engage delay 0x2F90 [ms], 0–65535 (default: the drive's own, 20)
    #[arg(long, value_name = "MS", allow_hyphen_values = true, value_parser = brake_arg)]
    pub brake_engage_ms: Option<u16>,
    /// SYNC periods without SYNC before the drives' communication error reaction [SYNC
    /// periods], 1–10000; wider only for timing measurements on a host that stalls
    /// (configs/bench-timing.toml)
    #[arg(long, value_name = "N", default_value_t = crate::drive::DEFAULT_SYNC_TIMEOUT_PERIODS,
          allow_hyphen_values = true, value_parser = sync_timeout_arg)]
    pub sync_timeout_periods: u32,
    /// `-v`/`-q`.
    #[command(flatten)]
    pub verbosity: Verbosity,
}

/// `--nodes`: node ids in joint order.
#[derive(Clone, Debug)]
pub struct NodeList(pub Vec<u8>);

/// `--scenario`: the scenario and the seed its file names, if any.
#[derive(Clone, Copy, Debug)]
pub struct ScenarioArg(pub Scenario, pub Option<u64>);

/// `--faults FILE`: the faults of one file, in its order.
#[derive(Clone, Debug)]
pub struct FaultList(pub Vec<Fault>);

fn nodes_arg(v: &str) -> Result<NodeList, String> {
    v.split(',')
        .map(|n| {
            n.trim()
                .parse::<u8>()
                .ok()
                .filter(|n| (1..=127).contains(n))
        })
        .collect::<Option<Vec<u8>>>()
        .map(NodeList)
        .ok_or_else(|| format!("--nodes {v:?}: a comma-separated list of node ids 1–127"))
}

fn fault_file_arg(p: &str) -> Result<FaultList, String> {
    let text = faults::read_fault_file(p)?;
    faults::parse_toml(&text, p)
        .map(FaultList)
        .map_err(|e| e.to_string())
}

fn fault_arg(v: &str) -> Result<Fault, String> {
    faults::parse_arg(v).map_err(|e| e.to_string())
}

fn seed_arg(v: &str) -> Result<u64, String> {
    v.parse()
        .map_err(|_| format!("--seed {v:?}: an integer 0–2^64−1"))
}

fn duration_arg(v: &str) -> Result<f64, String> {
    v.parse()
        .ok()
        .filter(|d: &f64| d.is_finite() && *d > 0.0 && *d <= 1e6)
        .ok_or_else(|| format!("--duration {v:?}: seconds of plant time, > 0 and ≤ 1e6"))
}

fn hold_arg(v: &str) -> Result<f64, String> {
    v.parse()
        .ok()
        .filter(|d: &f64| d.is_finite() && *d >= 0.0 && *d <= 3600.0)
        .ok_or_else(|| format!("--hold {v:?}: seconds, 0–3600"))
}

fn brake_arg(v: &str) -> Result<u16, String> {
    v.parse::<u16>()
        .map_err(|_| format!("--brake-engage-ms {v:?}: milliseconds, 0–65535"))
}

fn sync_timeout_arg(v: &str) -> Result<u32, String> {
    let max = crate::drive::MAX_SYNC_TIMEOUT_PERIODS;
    v.parse::<u32>()
        .ok()
        .filter(|n| (1..=max).contains(n))
        .ok_or_else(|| format!("--sync-timeout-periods {v:?}: SYNC periods, 1–{max}"))
}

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

fn scenario_arg(s: &str) -> Result<ScenarioArg, String> {
    if let Some(sc) = by_name(s) {
        return Ok(ScenarioArg(*sc, None));
    }
    let path = std::path::Path::new(s);
    if !path.exists() {
        let names: Vec<&str> = SCENARIOS.iter().map(|s| s.name).collect();
        return Err(format!(
            "--scenario {s:?}: neither a scenario name ({}) nor an existing file",
            names.join(", ")
        ));
    }
    scenario_file(path).map(|(sc, seed)| ScenarioArg(sc, seed))
}

/// Parse the arguments (without the program name). `Ok(None)` for `--help` (and `--version`);
/// the error is the message clap prints (it names the option, unit and range).
pub fn parse_args(args: &[String]) -> Result<Option<Args>, String> {
    match parse_cli(args) {
        Ok((a, _)) => Ok(Some(a)),
        Err(e) if !e.use_stderr() => Ok(None),
        Err(e) => Err(e.to_string()),
    }
}

fn parse_cli(args: &[String]) -> Result<(Args, Verbosity), clap::Error> {
    let (p, m) = cli::parse_matches::<PlantArgs>(args)?;
    let usage = |msg: String| cli::usage_error::<PlantArgs>(ErrorKind::ValueValidation, msg);
    let bus = p.bus.ok_or_else(|| {
        cli::usage_error::<PlantArgs>(ErrorKind::MissingRequiredArgument, "--bus URI is required")
    })?;
    let nodes = p.nodes.0;
    let ScenarioArg(scenario, file_seed) = p.scenario;
    // An explicit --seed wins over the scenario file's.
    let seed = p.seed.or(file_seed).unwrap_or(1);
    // The faults in command-line order, `--faults` files and `--fault` specs interleaved as
    // given (faults of one cycle are applied in this order).
    let mut ordered: Vec<(usize, Vec<Fault>)> = Vec::new();
    if let Some(ix) = m.indices_of("fault_files") {
        ordered.extend(ix.zip(p.fault_files).map(|(i, f)| (i, f.0)));
    }
    if let Some(ix) = m.indices_of("fault_specs") {
        ordered.extend(ix.zip(p.fault_specs).map(|(i, f)| (i, vec![f])));
    }
    ordered.sort_by_key(|(i, _)| *i);
    let fault_list: Vec<Fault> = ordered.into_iter().flat_map(|(_, f)| f).collect();
    for f in &fault_list {
        if let Some(n) = f.node {
            if !nodes.contains(&n) {
                return Err(usage(format!(
                    "fault {} at cycle {}: node {n} is not in --nodes {nodes:?}",
                    f.kind_name(),
                    f.cycle
                )));
            }
        }
    }
    Ok((
        Args {
            bus,
            plant: DriveBusOptions {
                nodes,
                scenario,
                seed,
                faults: fault_list,
                brake_engage_ms: p.brake_engage_ms,
            },
            truth: p.truth,
            lockstep: p.lockstep,
            duration: p.duration,
            hold: p.hold,
            sync_timeout_periods: p.sync_timeout_periods,
        },
        p.verbosity,
    ))
}

/// `uwml plant ARGS…`: returns the exit code of [`uwml_can::exit`] (0 ok, 2 usage or
/// configuration error, 1 run error).
pub fn cli_main(args: &[String]) -> i32 {
    // The stop handler first: a SIGINT/SIGTERM while the scenario is read or the physics built
    // is a stop request the run loop sees at once, not lost.
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        if let Err(e) = signal_hook::flag::register(sig, Arc::clone(&stop)) {
            // Before the subscriber (the level comes with the arguments): on stderr as it is.
            eprintln!("uwml plant: cannot handle signal {sig}: {e}");
        }
    }
    let a = match parse_cli(args) {
        Ok((a, v)) => {
            cli::init_logging(v);
            a
        }
        Err(e) => return cli::exit_code(&e),
    };
    let mut sim = match DriveBusSim::new(&a.plant) {
        Ok(s) => s,
        Err(e) => {
            tracing::error!("{e}");
            return exit::USAGE;
        }
    };
    if let Err(e) = sim.set_sync_timeout_periods(a.sync_timeout_periods) {
        tracing::error!("--sync-timeout-periods: {e}");
        return exit::USAGE;
    }
    if let Some(p) = &a.truth {
        match Truth::create(p) {
            Ok(t) => sim.set_truth(t),
            Err(e) => {
                tracing::error!("{e}");
                return exit::USAGE;
            }
        }
    }
    let bus = match uwml_can::open(&a.bus) {
        Ok(b) => b,
        Err(e) => {
            tracing::error!("--bus {}: {e}", a.bus);
            return exit::RUN_ERROR;
        }
    };
    tracing::info!(
        "scenario {}, nodes {:?}, {} mode, bus {}, SYNC timeout {} periods",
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
            tracing::info!(
                "{:?} after {} cycles ({} SYNCs, plant time {:.3} s); {}",
                end,
                sim.physics.k,
                sim.syncs,
                sim.physics.t(),
                states.join(", ")
            );
            exit::OK
        }
        Err(e) => {
            tracing::error!("{e}");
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
            (
                "--bus mem://x --frobnicate",
                "unexpected argument '--frobnicate'",
            ),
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

    #[test]
    fn equals_form_nan_repeats_and_defaults_in_help() {
        use clap::CommandFactory;
        let a = parse_args(&args(
            "--bus=mem://x --hold=0.5 --duration=3 --sync-timeout-periods=7 --seed=9 \
             --fault=kind=bus_off,node=2,cycle=9 --fault kind=drop_tpdo,node=1,cycle=3",
        ))
        .unwrap()
        .unwrap();
        assert_eq!(
            (a.hold, a.duration, a.sync_timeout_periods),
            (0.5, Some(3.0), 7)
        );
        assert_eq!(a.plant.seed, 9);
        // Repeatable, in command-line order.
        assert_eq!(a.plant.faults.len(), 2);
        assert_eq!((a.plant.faults[0].cycle, a.plant.faults[1].cycle), (9, 3));
        for (line, want) in [
            (
                "--bus mem://x --duration nan",
                "--duration \"nan\": seconds of plant time",
            ),
            ("--bus mem://x --duration=inf", "> 0 and ≤ 1e6"),
            ("--bus mem://x --hold -1", "--hold \"-1\": seconds, 0–3600"),
            (
                "--bus mem://x --hold=nan",
                "--hold \"nan\": seconds, 0–3600",
            ),
            (
                "--bus mem://x --brake-engage-ms=-3",
                "milliseconds, 0–65535",
            ),
            ("--bus mem://x --seed=-3", "--seed \"-3\": an integer"),
        ] {
            let e = parse_args(&args(line)).unwrap_err();
            assert!(e.contains(want), "{line}: {e}");
        }
        let help = PlantArgs::command().render_help().to_string();
        for want in [
            "[default: 2]",
            "[default: 3]",
            "[default: 1,2,3]",
            "[default: paper-experiment]",
            "[ms]",
            "[s]",
            "repeatable",
        ] {
            assert!(help.contains(want), "{want}: {help}");
        }
        assert_eq!(cli_main(&args("--duration=nan --bus mem://q")), 2);
        assert_eq!(cli_main(&args("--version")), 0);
    }
}
