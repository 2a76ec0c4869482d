//! `uwml.simulate_batch`: many closed-loop runs in parallel (rayon), with the GIL released and a
//! progress bar on stderr; plus custom scenarios from TOML and the bench-file reader.
//!
//! Each run is a dict (all keys optional): `controller` ("ASTSMC-ESO", "SMC-ESO", "SMC",
//! "AFSMC", or a controller / parameter object such as `uwml.AstSmcEsoParams.table6()
//! .replace(...)` — parameter sets sweep this way), `gains` ("table3" | "table6"; default Table 3 for ASTSMC-ESO, Table 6 for the
//! others, as docs/api.md), `scenario` (a name of docs/scenarios.md or a path to a scenario TOML file),
//! `duration` [s], `seed`, `effects` (bench scenarios: a list of effect names, "all" or "none"),
//! `bench_file` (a bench TOML file replacing the committed one), `label` (echoed back),
//! `record` (overrides the call's `record` for this run).
//! Runs are independent and deterministic, so the results do not depend on the thread count.
use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use std::path::Path;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;

use uwml_core::control::{
    AfsmcParams, AnyParams, AstSmcEsoParams, ControllerKind, SmcEsoParams, SmcParams,
};
use uwml_core::dynamics::NominalDynamics;
use uwml_core::leg::LegParams;
use uwml_core::math::{solve_spd, sub, Vec3};
use uwml_core::underwater::{
    Environment, NominalSplit, Terms, UnderwaterNominal, UnderwaterParams,
};
use uwml_sim::rig::{BenchParams, Effects};
use uwml_sim::scenario::{self, BenchModel, PlantModel, Scenario};
use uwml_sim::scenario_file::{self, ScenarioFileError};
use uwml_sim::sim::{run_scenario, ScenarioSummary};

use crate::errors::value_error;

/// One run, parsed and validated while holding the GIL.
struct RunSpec {
    controller: String,
    params: AnyParams,
    scenario: Scenario,
    duration: Option<f64>,
    seed: u64,
    label: Option<Py<PyAny>>,
    record: Option<bool>,
}

/// The recorded arrays of one run (one row per control step).
#[derive(Default)]
struct Trace {
    t: Vec<f64>,
    q: Vec<[f64; 3]>,
    dq: Vec<[f64; 3]>,
    q_ref: Vec<[f64; 3]>,
    tau: Vec<[f64; 3]>,
    tau_applied: Vec<[f64; 3]>,
    foot: Vec<[f64; 3]>,
    foot_ref: Vec<[f64; 3]>,
    x3_hat: Vec<[f64; 3]>,
    l_gain: Vec<[f64; 3]>,
}

struct RunOut {
    summary: Result<ScenarioSummary, String>,
    trace: Trace,
    x3_true: Vec<[f64; 3]>,
    wall_s: f64,
}

/// Controller parameters from a name and a gain table.
fn params_for(controller: &str, gains: Option<&str>) -> PyResult<(String, AnyParams)> {
    // The one name table (uwml_core::control::ControllerKind); `_` for `-` as before.
    let kind = ControllerKind::from_name(&controller.replace('_', "-"));
    let table = gains.map(|g| g.to_ascii_lowercase());
    let bad_table = |t: &str| {
        value_error(format!(
            "gains = {t:?}: expected \"table3\" (ASTSMC-ESO only) or \"table6\""
        ))
    };
    let p = match kind {
        Some(ControllerKind::AstSmcEso) => match table.as_deref() {
            None | Some("table3") => AnyParams::AstSmcEso(AstSmcEsoParams::table3()),
            Some("table6") => AnyParams::AstSmcEso(AstSmcEsoParams::table6()),
            Some(t) => return Err(bad_table(t)),
        },
        Some(ControllerKind::SmcEso) => match table.as_deref() {
            None | Some("table6") => AnyParams::SmcEso(SmcEsoParams::table6()),
            Some(t) => return Err(bad_table(t)),
        },
        Some(ControllerKind::Smc) => match table.as_deref() {
            None | Some("table6") => AnyParams::Smc(SmcParams::table6()),
            Some(t) => return Err(bad_table(t)),
        },
        Some(ControllerKind::Afsmc) => match table.as_deref() {
            None | Some("table6") => AnyParams::Afsmc(AfsmcParams::table6()),
            Some(t) => return Err(bad_table(t)),
        },
        None => {
            let labels: Vec<&str> = ControllerKind::ALL.iter().map(|k| k.label()).collect();
            return Err(value_error(format!(
                "controller = {controller:?}: expected one of {}",
                labels.join(", ")
            )));
        }
    };
    Ok((canonical_name(&p).to_string(), p))
}

/// The paper's name of a controller.
fn canonical_name(p: &AnyParams) -> &'static str {
    p.kind().label()
}

/// A scenario-file, bench-file or effect-list error as a Python `ValueError` (the message names
/// the file, the key, the unit and what is allowed).
fn file_error(e: ScenarioFileError) -> PyErr {
    value_error(e.to_string())
}

/// Parse a list of effect names ("all", "none", or names of `Effects::NAMES`).
/// `origin` says where the list came from (a scenario file, a run of the batch).
fn effects_from(names: &[String], origin: &str) -> PyResult<Effects> {
    scenario_file::effects_from(names.iter().map(String::as_str), origin).map_err(file_error)
}

/// Read and validate a bench file; errors name the file, the line and the key.
fn read_bench_file(path: &str) -> PyResult<BenchParams> {
    scenario_file::read_bench_file(Path::new(path)).map_err(file_error)
}

/// The bench of a scenario (committed file unless replaced), with `effects` if given.
fn with_bench(
    base: &Scenario,
    bench_file: Option<&str>,
    effects: Option<Effects>,
) -> PyResult<Scenario> {
    let bench = bench_file.map(read_bench_file).transpose()?;
    scenario_file::with_bench(base, bench, effects, "run").map_err(file_error)
}

/// A custom scenario from a TOML file (the reader of `uwml_sim::scenario_file`, shared with
/// `uwml plant`), with the file's default seed.
fn scenario_from_file(path: &str) -> PyResult<(Scenario, Option<u64>)> {
    let spec = scenario_file::read_scenario_file(Path::new(path)).map_err(file_error)?;
    Ok((spec.scenario, spec.seed))
}

/// A custom scenario from a TOML file, for `uwml.simulate` (its `seed` key is ignored there: the
/// seed is `simulate`'s argument).
pub fn scenario_file(path: &str) -> PyResult<Scenario> {
    scenario_from_file(path).map(|(s, _)| s)
}

fn scenario_names() -> Vec<&'static str> {
    scenario::SCENARIOS.iter().map(|s| s.name).collect()
}

/// Parse one run dict.
fn parse_run(run: &Bound<'_, PyDict>) -> PyResult<RunSpec> {
    for (k, _) in run.iter() {
        let k: String = k.extract()?;
        if ![
            "controller",
            "gains",
            "scenario",
            "duration",
            "seed",
            "effects",
            "bench_file",
            "label",
            "record",
        ]
        .contains(&k.as_str())
        {
            return Err(value_error(format!("run: unknown key {k:?}")));
        }
    }
    let get_str = |k: &str| -> PyResult<Option<String>> {
        match run.get_item(k)? {
            None => Ok(None),
            Some(v) if v.is_none() => Ok(None),
            Some(v) => v
                .extract::<String>()
                .map(Some)
                .map_err(|_| value_error(format!("run[{k:?}] must be a string"))),
        }
    };
    // A controller name (with `gains`), or any controller / parameter object of uwml (its own
    // gains: parameter sets sweep this way).
    let (controller, params) = match run.get_item("controller")? {
        Some(obj) if !obj.is_none() && obj.extract::<String>().is_err() => {
            if run.get_item("gains")?.is_some() {
                return Err(value_error(
                    "run: `gains` applies to a controller given by name, not to a controller or \
                     parameter object",
                ));
            }
            let p = crate::control::any_params(&obj)?;
            (canonical_name(&p).to_string(), p)
        }
        _ => {
            let name = get_str("controller")?.unwrap_or_else(|| "ASTSMC-ESO".into());
            params_for(&name, get_str("gains")?.as_deref())?
        }
    };
    let scen = get_str("scenario")?.unwrap_or_else(|| "paper-sim".into());
    let (base, file_seed) = if scen.ends_with(".toml") {
        scenario_from_file(&scen)?
    } else {
        (
            *scenario::by_name(&scen).ok_or_else(|| {
                value_error(format!(
                    "scenario = {scen:?}: expected one of {:?} or a path to a .toml file",
                    scenario_names()
                ))
            })?,
            None,
        )
    };
    let effects = match run.get_item("effects")? {
        None => None,
        Some(v) if v.is_none() => None,
        Some(v) => {
            let names: Vec<String> = if let Ok(s) = v.extract::<String>() {
                vec![s]
            } else {
                v.extract()
                    .map_err(|_| value_error("run[\"effects\"] must be a list of effect names"))?
            };
            Some(effects_from(&names, "run")?)
        }
    };
    let scenario = with_bench(&base, get_str("bench_file")?.as_deref(), effects)?;
    let duration = match run.get_item("duration")? {
        None => None,
        Some(v) if v.is_none() => None,
        Some(v) => {
            let d: f64 = v
                .extract()
                .map_err(|_| value_error("run[\"duration\"] must be a number of seconds"))?;
            if !(d.is_finite() && d > 0.0 && d <= 1e6) {
                return Err(value_error(format!(
                    "duration = {d} s: must be finite, > 0 and <= 1e6"
                )));
            }
            Some(d)
        }
    };
    let seed = match run.get_item("seed")? {
        None => file_seed.unwrap_or(0),
        Some(v) => v
            .extract::<u64>()
            .map_err(|_| value_error("run[\"seed\"] must be a non-negative integer"))?,
    };
    let label = run.get_item("label")?.map(|v| v.unbind());
    let record = match run.get_item("record")? {
        None => None,
        Some(v) => Some(
            v.extract::<bool>()
                .map_err(|_| value_error("run[\"record\"] must be a bool"))?,
        ),
    };
    Ok(RunSpec {
        record,
        controller,
        params,
        scenario,
        duration,
        seed,
        label,
    })
}

/// The nominal model the scenario's controller compensates, for the true lumped uncertainty.
// One per run, evaluated every step: the size difference costs nothing, a box would.
#[allow(clippy::large_enum_variant)]
enum Nominal {
    Rigid(LegParams),
    Underwater(UnderwaterNominal<LegParams>),
}

impl Nominal {
    fn for_scenario(s: &Scenario) -> Nominal {
        let leg = LegParams::paper();
        match (s.plant, s.bench) {
            (PlantModel::Underwater(_), _) => UnderwaterNominal::new(
                leg,
                UnderwaterParams::DEFAULT,
                NominalSplit::DEFAULT,
                Terms::ALL,
                Environment::DEPTH_1000M,
            )
            .map(Nominal::Underwater)
            .unwrap_or(Nominal::Rigid(leg)),
            (PlantModel::Bench, BenchModel::Bench(b)) if b.effects.underwater => {
                UnderwaterNominal::new(
                    leg,
                    UnderwaterParams::DEFAULT,
                    b.params.underwater.split,
                    Terms {
                        added_mass: b.params.underwater.added_mass_in_mn,
                        ..Terms::ALL
                    },
                    b.params.underwater.env,
                )
                .map(Nominal::Underwater)
                .unwrap_or(Nominal::Rigid(leg))
            }
            _ => Nominal::Rigid(leg),
        }
    }
    fn m_and_f(&self, q: &Vec3, dq: &Vec3) -> ([[f64; 3]; 3], Vec3) {
        match self {
            Nominal::Rigid(l) => (
                NominalDynamics::mass_matrix(l, q),
                NominalDynamics::bias(l, q, dq),
            ),
            Nominal::Underwater(n) => (n.mass_matrix(q), n.bias(q, dq)),
        }
    }
}

/// The true lumped uncertainty in the ESO's units (x3 = q̈ − Mn⁻¹(τa − Fn), rad/s²), with q̈ the
/// mean true acceleration over each period, (q̇(k+1) − q̇(k))/h; NaN on the last row.
fn true_uncertainty(trace: &Trace, nominal: &Nominal, h: f64) -> Vec<[f64; 3]> {
    let n = trace.t.len();
    let mut out = vec![[f64::NAN; 3]; n];
    for k in 0..n.saturating_sub(1) {
        let a = sub(&trace.dq[k + 1], &trace.dq[k]);
        let a = [a[0] / h, a[1] / h, a[2] / h];
        let (m, f) = nominal.m_and_f(&trace.q[k], &trace.dq[k]);
        if let Some(acc) = solve_spd(&m, &sub(&trace.tau_applied[k], &f)) {
            out[k] = sub(&a, &acc);
        }
    }
    out
}

fn run_one(spec: &RunSpec, record: bool, simulated_us: &AtomicU64) -> RunOut {
    let start = Instant::now();
    let mut trace = Trace::default();
    // The run's simulated time for the progress bar, stored every 50 ms of it (a few hundred
    // stores per run, not one per step).
    let mut counted_us: u64 = 0;
    let summary = run_scenario(
        &spec.scenario,
        &spec.params,
        spec.duration,
        spec.seed,
        |r| {
            let t_us = (r.t * 1e6) as u64;
            if t_us >= counted_us + 50_000 {
                simulated_us.store(t_us, Ordering::Relaxed);
                counted_us = t_us;
            }
            if record {
                trace.t.push(r.t);
                trace.q.push(r.q);
                trace.dq.push(r.dq);
                trace.q_ref.push(r.reference.q);
                trace.tau.push(r.out.tau);
                trace.tau_applied.push(r.tau_applied);
                trace.foot.push(r.foot);
                trace.foot_ref.push(r.foot_ref);
                trace.x3_hat.push(r.out.x_hat[2]);
                trace.l_gain.push(r.out.l_gain);
            }
        },
    )
    .map_err(|e| e.to_string());
    let x3_true = match (&summary, record) {
        (Ok(s), true) => {
            let resolved = uwml_sim::rig::resolve_scenario(&spec.scenario).unwrap_or(spec.scenario);
            true_uncertainty(&trace, &Nominal::for_scenario(&resolved), s.h)
        }
        _ => Vec::new(),
    };
    RunOut {
        summary,
        trace,
        x3_true,
        wall_s: start.elapsed().as_secs_f64(),
    }
}

fn rows<'py>(py: Python<'py>, v: &[[f64; 3]]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = v.iter().flat_map(|r| r.iter().copied()).collect();
    numpy::ndarray::Array2::from_shape_vec((v.len(), 3), flat)
        .map(|a| PyArray2::from_owned_array(py, a))
        .expect("n×3 shape")
}

fn window_dict<'py>(
    py: Python<'py>,
    w: &uwml_sim::metrics::WindowMetrics,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let f = w.foot();
    d.set_item("t0", w.window.t0)?;
    d.set_item("t1", w.window.t1)?;
    d.set_item("Me", PyArray1::from_slice(py, &f.me))?;
    d.set_item("mu_e", PyArray1::from_slice(py, &f.mu_e))?;
    d.set_item("sigma_e", PyArray1::from_slice(py, &f.sigma_e))?;
    d.set_item("joint_err_max", PyArray1::from_slice(py, &w.joint_err_max))?;
    d.set_item("tau_peak", PyArray1::from_slice(py, &w.tau_peak))?;
    d.set_item("n", w.foot_mm.n)?;
    Ok(d)
}

/// Run many closed-loop simulations in parallel.
///
/// `runs`: a list of run dicts (see the module doc). `record`: keep the per-step arrays
/// (`t`, `q`, `dq`, `q_ref`, `tau`, `tau_applied`, `foot`, `foot_ref`, `x3_hat`, `L`,
/// `x3_true`). `progress`: a progress bar on stderr. `threads`: worker threads (default: all
/// cores). Returns one dict per run, in order, with `metrics` ({"Me", "mu_e", "sigma_e"} in mm
/// over the scenario's window), `joint_err_max` [rad], `windows` (per-condition figures),
/// `controller`, `scenario`, `seed`, `label`, `wall_s` and, if recorded, the arrays. A run that
/// fails (e.g. diverges) raises `RuntimeError` naming it, after all runs finished.
#[pyfunction]
#[pyo3(signature = (runs, *, record = true, progress = true, threads = None))]
fn simulate_batch<'py>(
    py: Python<'py>,
    runs: &Bound<'py, PyAny>,
    record: bool,
    progress: bool,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyList>> {
    let list: Vec<Bound<'py, PyAny>> = runs
        .try_iter()
        .map_err(|_| value_error("runs: expected a list of dicts"))?
        .collect::<PyResult<_>>()?;
    let mut specs = Vec::with_capacity(list.len());
    for (i, item) in list.iter().enumerate() {
        let d = item
            .cast::<PyDict>()
            .map_err(|_| value_error(format!("runs[{i}]: expected a dict")))?;
        specs.push(parse_run(d).map_err(|e| value_error(format!("runs[{i}]: {}", e.value(py))))?);
    }
    if threads == Some(0) {
        return Err(value_error(
            "threads = 0: must be >= 1 (or None for all cores)",
        ));
    }
    let n = specs.len();
    let done = AtomicUsize::new(0);
    // The work is simulated time: the bar counts it (runs differ in length) and gives an ETA.
    let total_us: u64 = specs
        .iter()
        .map(|s| (s.duration.unwrap_or(s.scenario.duration) * 1e6) as u64)
        .sum();
    // Per run: its simulated time so far [µs] (its whole duration once it finished).
    let simulated_us: Vec<AtomicU64> = specs.iter().map(|_| AtomicU64::new(0)).collect();
    let outs: Vec<RunOut> = py.detach(|| {
        let work = || -> Vec<RunOut> {
            specs
                .par_iter()
                .zip(simulated_us.par_iter())
                .map(|(s, sim)| {
                    let o = run_one(s, s.record.unwrap_or(record), sim);
                    // Finished (or failed): all of its time is done.
                    sim.store(
                        (s.duration.unwrap_or(s.scenario.duration) * 1e6) as u64,
                        Ordering::Relaxed,
                    );
                    done.fetch_add(1, Ordering::Relaxed);
                    o
                })
                .collect()
        };
        std::thread::scope(|scope| {
            let handle = scope.spawn(|| match threads {
                Some(t) => rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .map(|pool| pool.install(work))
                    .unwrap_or_else(|_| work()),
                None => work(),
            });
            if progress && n > 0 {
                // A redrawn bar on a terminal; lines otherwise (logs, CI).
                let tty = std::io::stderr().is_terminal();
                let start = Instant::now();
                // Off a terminal: a line per finished run and per tenth of the work.
                let mut shown = (usize::MAX, u64::MAX);
                loop {
                    let d = done.load(Ordering::Relaxed);
                    let sim: u64 = simulated_us
                        .iter()
                        .map(|a| a.load(Ordering::Relaxed))
                        .sum::<u64>()
                        .min(total_us);
                    let tenth = (10 * sim).checked_div(total_us).unwrap_or(0);
                    if tty || (d, tenth) != shown {
                        draw_progress(d, n, sim, total_us, start.elapsed(), tty);
                        shown = (d, tenth);
                    }
                    if d >= n || handle.is_finished() {
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(200));
                }
                if tty {
                    eprintln!();
                }
            }
            handle.join().expect("simulation worker panicked")
        })
    });
    let out = PyList::empty(py);
    let mut failures = Vec::new();
    for (spec, o) in specs.iter().zip(outs) {
        let d = PyDict::new(py);
        d.set_item("controller", &spec.controller)?;
        d.set_item("scenario", spec.scenario.name)?;
        d.set_item("seed", spec.seed)?;
        d.set_item("label", spec.label.as_ref().map(|l| l.bind(py).clone()))?;
        d.set_item("wall_s", o.wall_s)?;
        match &o.summary {
            Ok(s) => {
                let m = s.metrics.overall;
                let f = m.foot();
                let md = PyDict::new(py);
                md.set_item("Me", PyArray1::from_slice(py, &f.me))?;
                md.set_item("mu_e", PyArray1::from_slice(py, &f.mu_e))?;
                md.set_item("sigma_e", PyArray1::from_slice(py, &f.sigma_e))?;
                d.set_item("metrics", md)?;
                d.set_item("metrics_window", (m.window.t0, m.window.t1))?;
                d.set_item("joint_err_max", PyArray1::from_slice(py, &m.joint_err_max))?;
                d.set_item("tau_peak", PyArray1::from_slice(py, &m.tau_peak))?;
                let ws = PyList::empty(py);
                for w in s.metrics.windows() {
                    ws.append(window_dict(py, w)?)?;
                }
                d.set_item("windows", ws)?;
                d.set_item("h", s.h)?;
                d.set_item("n_steps", s.n_steps)?;
            }
            Err(e) => failures.push(format!(
                "{} on {} seed {}: {e}",
                spec.controller, spec.scenario.name, spec.seed
            )),
        }
        if spec.record.unwrap_or(record) {
            let tr = &o.trace;
            d.set_item("t", PyArray1::from_slice(py, &tr.t))?;
            d.set_item("q", rows(py, &tr.q))?;
            d.set_item("dq", rows(py, &tr.dq))?;
            d.set_item("q_ref", rows(py, &tr.q_ref))?;
            d.set_item("tau", rows(py, &tr.tau))?;
            d.set_item("tau_applied", rows(py, &tr.tau_applied))?;
            d.set_item("foot", rows(py, &tr.foot))?;
            d.set_item("foot_ref", rows(py, &tr.foot_ref))?;
            d.set_item("x3_hat", rows(py, &tr.x3_hat))?;
            d.set_item("L", rows(py, &tr.l_gain))?;
            d.set_item("x3_true", rows(py, &o.x3_true))?;
        }
        out.append(d)?;
    }
    if !failures.is_empty() {
        return Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
            "{} of {n} runs failed: {}",
            failures.len(),
            failures.join("; ")
        )));
    }
    Ok(out)
}

/// One line of progress: simulated seconds done of the total (the bar), finished runs, the
/// wall time so far and the remaining time at the rate so far.
fn draw_progress(done: usize, n: usize, sim_us: u64, total_us: u64, elapsed: Duration, tty: bool) {
    let width = 30;
    let frac = if total_us == 0 {
        done as f64 / n.max(1) as f64
    } else {
        sim_us as f64 / total_us as f64
    };
    let filled = ((width as f64 * frac) as usize).min(width);
    let bar: String = "#".repeat(filled) + &"-".repeat(width - filled);
    let wall = elapsed.as_secs_f64();
    let eta = if done >= n {
        String::new()
    } else if frac > 0.0 {
        format!(", ETA {:.0} s", wall * (1.0 - frac) / frac)
    } else {
        ", ETA ?".to_string()
    };
    let mut err = std::io::stderr();
    let _ = write!(
        err,
        "{}simulate_batch [{bar}] {:.0}/{:.0} s simulated, {done}/{n} runs, {wall:.1} s{eta}{}",
        if tty { "\r" } else { "" },
        sim_us as f64 * 1e-6,
        total_us as f64 * 1e-6,
        if tty { "\x1b[K" } else { "\n" }
    );
    let _ = err.flush();
}

/// Parse and validate a bench file; returns its parameters as a dict of sections (for reports).
#[pyfunction]
fn read_bench(py: Python<'_>, path: &str) -> PyResult<Py<PyDict>> {
    let b = read_bench_file(path)?;
    bench_dict(py, &b)
}

/// The committed `paper-experiment` bench file's text (compiled into the extension).
#[pyfunction]
fn paper_experiment_bench_toml() -> &'static str {
    uwml_sim::rig::PAPER_EXPERIMENT_TOML
}

fn bench_dict(py: Python<'_>, b: &BenchParams) -> PyResult<Py<PyDict>> {
    let d = PyDict::new(py);
    d.set_item("rated_joint_torque_nm", b.drive.rated_joint_torque())?;
    d.set_item("joint_torque_limit_nm", b.drive.joint_torque_limit())?;
    d.set_item("torque_step_nm", b.drive.torque_step())?;
    d.set_item("position_quantum_rad", b.sensor.position_quantum())?;
    d.set_item(
        "velocity_noise_std_rad_s",
        b.sensor.velocity_noise_std_rad_s,
    )?;
    d.set_item("link_mass_factor", b.link_mass_factor)?;
    d.set_item("reflected_rotor_inertia_kgm2", b.reflected_rotor_inertia())?;
    d.set_item("pressure_mpa", b.underwater.env.pressure_mpa)?;
    d.set_item("temperature_c", b.underwater.env.temperature_c)?;
    d.set_item("delay_periods", b.delay_periods)?;
    d.set_item("h_s", b.h_s)?;
    Ok(d.unbind())
}

/// Names of the bench effects, in ablation order.
#[pyfunction]
fn bench_effects() -> Vec<&'static str> {
    Effects::NAMES.to_vec()
}

/// Register this area's functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(read_bench, m)?)?;
    m.add_function(wrap_pyfunction!(paper_experiment_bench_toml, m)?)?;
    m.add_function(wrap_pyfunction!(bench_effects, m)?)?;
    Ok(())
}
