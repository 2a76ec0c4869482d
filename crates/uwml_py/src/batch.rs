//! `uwml.simulate_batch`: many closed-loop runs in parallel (rayon), with the GIL released and a
//! progress bar on stderr; plus custom scenarios from TOML and the bench-file reader.
//!
//! Each run is a dict (all keys optional): `controller` ("ASTSMC-ESO", "SMC-ESO", "SMC",
//! "AFSMC", or a controller / parameter object such as `uwml.AstSmcEsoParams.table6()
//! .replace(...)` — parameter sets sweep this way), `gains` ("table3" | "table6"; default Table 3 for ASTSMC-ESO, Table 6 for the
//! others, as docs/api.md), `scenario` (a name of docs/scenarios.md or a path to a scenario TOML file),
//! `duration` [s], `seed`, `effects` (bench scenarios: a list of effect names, "all" or "none"),
//! `bench_file` (a bench TOML file replacing the committed one), `label` (echoed back),
//! `record` (overrides the call's `record` for this run), `params` (a parameter object, instead
//! of `controller`), `perturb` (draw the true plant from the scenario file's `[uncertainty]`
//! table by `seed`, docs/scenarios.md).
//! Runs are independent and deterministic, so the results do not depend on the thread count.
//! Each run is checked before any starts (docs/api.md, "Limits") and runs under
//! `catch_unwind`, so no panic reaches Python; the results are `SimResult`s (crate::sim).
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use std::path::Path;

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
use uwml_sim::sim::{
    plan_run, run_scenario_perturbed, with_run_options, CancelScope, ScenarioSummary,
};
use uwml_sim::uncertainty::{Dist, Mode, Perturbation, Uncertainty};

use crate::sim::SimResult;
use crate::watch::{draw_progress, sim_us, PROGRESS_EVERY};

/// Longest run a call may ask for [s].
const MAX_DURATION_S: f64 = scenario_file::MAX_DURATION_S;

/// Most steps a call may record (the arrays of 10⁶ steps are 272 MB; paper-sim is 10⁵).
pub(crate) const MAX_RECORDED_STEPS: u64 = 1_000_000;

use crate::errors::value_error;

/// One run, parsed and validated while holding the GIL.
pub(crate) struct RunSpec {
    pub(crate) params: AnyParams,
    pub(crate) scenario: Scenario,
    pub(crate) duration: Option<f64>,
    pub(crate) seed: u64,
    pub(crate) perturb: bool,
    pub(crate) label: Option<Py<PyAny>>,
    record: Option<bool>,
    /// The scenario file's `[uncertainty]` table (empty for the named scenarios).
    pub(crate) uncertainty: Uncertainty,
}

impl RunSpec {
    /// The run of `uwml.simulate(controller, scenario, duration, seed, perturb=, record=)`.
    pub(crate) fn for_simulate(
        controller: &Bound<'_, PyAny>,
        scenario: &str,
        duration: Option<f64>,
        seed: u64,
        perturb: bool,
        record: bool,
    ) -> PyResult<RunSpec> {
        let params = crate::control::any_params(controller)?;
        let (base, uncertainty) = if scenario.ends_with(".toml") {
            let spec =
                scenario_file::read_scenario_file(Path::new(scenario)).map_err(file_error)?;
            (spec.scenario, spec.uncertainty)
        } else {
            (
                *scenario::by_name(scenario).ok_or_else(|| {
                    value_error(format!(
                        "scenario: unknown {scenario:?}; known: {}",
                        scenario_names().join(", ")
                    ))
                })?,
                Uncertainty::default(),
            )
        };
        if let Some(d) = duration {
            if !(d.is_finite() && d > 0.0 && d <= MAX_DURATION_S) {
                return Err(value_error(format!(
                    "duration = {} [s]: must be finite, > 0 and <= 1e6 (or None for the \
                     scenario's)",
                    fmt_g(d)
                )));
            }
        }
        let spec = RunSpec {
            params,
            scenario: base,
            duration,
            seed,
            perturb,
            label: None,
            record: Some(record),
            uncertainty,
        };
        spec.check(record)?;
        Ok(spec)
    }

    /// The names of the active bench effects (empty without a bench).
    pub(crate) fn effect_names(&self) -> Vec<&'static str> {
        let fx = match self.scenario.bench {
            BenchModel::Ideal => return Vec::new(),
            BenchModel::PaperExperiment(fx) => fx,
            BenchModel::Bench(b) => b.effects,
        };
        Effects::NAMES
            .iter()
            .copied()
            .filter(|n| Effects::only(n).is_some_and(|e| fx.union(e) == fx))
            .collect()
    }

    /// The bounds of one call, checked before the first step (docs/api.md, "Limits"): the
    /// parameters are valid for the scenario, the run has at most `MAX_STEPS` steps and, when
    /// recorded, at most `MAX_RECORDED_STEPS` rows.
    /// Validate the run before anything starts; returns the simulated time it will cover [µs]
    /// (for the batch's progress bar).
    fn check(&self, record: bool) -> PyResult<u64> {
        if self.perturb && self.uncertainty.is_empty() {
            return Err(value_error(format!(
                "perturb=True: scenario {:?} declares no [uncertainty] table (a scenario file \
                 may carry one, docs/scenarios.md)",
                self.scenario.name
            )));
        }
        let plan = plan_run(&self.scenario, &self.params, self.duration)
            .and_then(|p| p.require_metrics().map(|()| p))
            .map_err(|e| value_error(e.to_string()))?;
        if record && plan.n_steps > MAX_RECORDED_STEPS {
            return Err(value_error(format!(
                "duration = {} s at h = {} s is {} steps: recording more than {} steps ({} MB of \
                 arrays) is refused; pass record=False (the metrics are still computed) or run \
                 shorter chunks",
                fmt_g(plan.duration),
                fmt_g(plan.h),
                plan.n_steps,
                MAX_RECORDED_STEPS,
                MAX_RECORDED_STEPS * RECORDED_BYTES_PER_STEP / 1_000_000
            )));
        }
        Ok(sim_us(plan.n_steps, plan.h))
    }
}

/// Bytes of arrays one recorded step keeps (t and 11 rows of 3 floats).
const RECORDED_BYTES_PER_STEP: u64 = 8 * (1 + 11 * 3);

/// A float in at most 6 significant digits (no 300-digit decimals in messages).
pub(crate) fn fmt_g(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
        let e = format!("{x:.5e}");
        let (m, ex) = e.split_once('e').unwrap_or((&e, "0"));
        let m = if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.')
        } else {
            m
        };
        format!("{m}e{ex}")
    } else {
        let s = format!("{x:.6}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    }
}

/// The recorded arrays of one run (one row per control step).
#[derive(Default)]
pub(crate) struct Trace {
    pub(crate) t: Vec<f64>,
    pub(crate) q: Vec<[f64; 3]>,
    pub(crate) dq: Vec<[f64; 3]>,
    pub(crate) q_ref: Vec<[f64; 3]>,
    pub(crate) tau: Vec<[f64; 3]>,
    pub(crate) tau_applied: Vec<[f64; 3]>,
    pub(crate) foot: Vec<[f64; 3]>,
    pub(crate) foot_ref: Vec<[f64; 3]>,
    pub(crate) x3_hat: Vec<[f64; 3]>,
    pub(crate) l_gain: Vec<[f64; 3]>,
}

impl Trace {
    fn with_capacity(n: usize) -> Self {
        Trace {
            t: Vec::with_capacity(n),
            q: Vec::with_capacity(n),
            dq: Vec::with_capacity(n),
            q_ref: Vec::with_capacity(n),
            tau: Vec::with_capacity(n),
            tau_applied: Vec::with_capacity(n),
            foot: Vec::with_capacity(n),
            foot_ref: Vec::with_capacity(n),
            x3_hat: Vec::with_capacity(n),
            l_gain: Vec::with_capacity(n),
        }
    }
}

/// Torque figures over the metrics window, streamed: how often the command reached the limit
/// and the RMS of its change per period (chattering).
#[derive(Default)]
pub(crate) struct TorqueStats {
    n: u64,
    saturated: u64,
    dtau_sq: f64,
    n_dtau: u64,
    prev: Option<[f64; 3]>,
}

impl TorqueStats {
    fn push(&mut self, in_window: bool, tau: &[f64; 3], tau_max: Option<[f64; 3]>) {
        if in_window {
            self.n += 1;
            if let Some(m) = tau_max {
                // The controller clamps to exactly ±tau_max; the margin absorbs nothing else.
                if (0..3).any(|i| tau[i].abs() >= m[i] * (1.0 - 1e-12)) {
                    self.saturated += 1;
                }
            }
            if let Some(p) = self.prev {
                for i in 0..3 {
                    let d = tau[i] - p[i];
                    self.dtau_sq += d * d;
                }
                self.n_dtau += 1;
            }
        }
        self.prev = Some(*tau);
    }
    pub(crate) fn saturated_fraction(&self) -> f64 {
        if self.n == 0 {
            f64::NAN
        } else {
            self.saturated as f64 / self.n as f64
        }
    }
    pub(crate) fn chattering_rms(&self) -> f64 {
        if self.n_dtau == 0 {
            f64::NAN
        } else {
            (self.dtau_sq / (3.0 * self.n_dtau as f64)).sqrt()
        }
    }
}

pub(crate) struct RunOut {
    pub(crate) summary: Result<ScenarioSummary, String>,
    pub(crate) trace: Trace,
    pub(crate) x3_true: Vec<[f64; 3]>,
    pub(crate) torque: TorqueStats,
    pub(crate) wall_s: f64,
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
            "perturb",
            "params",
        ]
        .contains(&k.as_str())
        {
            return Err(value_error(format!(
                "run: unknown key {k:?}; allowed: controller (or params), gains, scenario, \
                 duration, seed, perturb, effects, bench_file, label, record"
            )));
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
    if run.get_item("controller")?.is_some() && run.get_item("params")?.is_some() {
        return Err(value_error("run: give `controller` or `params`, not both"));
    }
    let ctrl_item = match run.get_item("params")? {
        Some(p) => Some(p),
        None => run.get_item("controller")?,
    };
    let (_controller, params) = match ctrl_item {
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
    let (base, file_seed, uncertainty) = if scen.ends_with(".toml") {
        let spec = scenario_file::read_scenario_file(Path::new(&scen)).map_err(file_error)?;
        (spec.scenario, spec.seed, spec.uncertainty)
    } else {
        (
            *scenario::by_name(&scen).ok_or_else(|| {
                value_error(format!(
                    "scenario = {scen:?}: expected one of {:?} or a path to a .toml file",
                    scenario_names()
                ))
            })?,
            None,
            Uncertainty::default(),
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
                    "duration = {} s: must be finite, > 0 and <= 1e6",
                    fmt_g(d)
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
    let flag = |k: &str| -> PyResult<Option<bool>> {
        match run.get_item(k)? {
            None => Ok(None),
            Some(v) => {
                Ok(Some(v.extract::<bool>().map_err(|_| {
                    value_error(format!("run[{k:?}] must be a bool"))
                })?))
            }
        }
    };
    Ok(RunSpec {
        record: flag("record")?,
        perturb: flag("perturb")?.unwrap_or(false),
        uncertainty,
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

fn run_one(spec: &RunSpec, record: bool, sim_done: Option<&AtomicU64>) -> RunOut {
    let start = Instant::now();
    let plan = match plan_run(&spec.scenario, &spec.params, spec.duration) {
        Ok(p) => p,
        Err(e) => {
            return RunOut {
                summary: Err(e.to_string()),
                trace: Trace::default(),
                x3_true: Vec::new(),
                torque: TorqueStats::default(),
                wall_s: 0.0,
            }
        }
    };
    // Checked by RunSpec::check before the call; the capacity is bounded by it.
    let cap = if record {
        plan.n_steps.min(MAX_RECORDED_STEPS) as usize
    } else {
        0
    };
    let mut trace = Trace::with_capacity(cap);
    let mut torque = TorqueStats::default();
    let window = spec.scenario.metrics_window;
    let tau_max = run_tau_max(spec);
    let pert = if spec.perturb {
        spec.uncertainty.draw(spec.seed)
    } else {
        Perturbation::NONE
    };
    if let Some((name, v)) = pert.out_of_range() {
        let mut o = not_run("");
        o.summary = Err(format!(
            "perturb: seed {} draws {name} = {}: outside its physical range (factors > 0, \
             pressure_mpa >= 0, temperature_c in [-2, 40] °C); narrow the [uncertainty.{name}] \
             distribution",
            spec.seed,
            fmt_g(v)
        ));
        return o;
    }
    let mut steps: u64 = 0;
    let mut reported: u64 = 0;
    let summary = run_scenario_perturbed(
        &spec.scenario,
        &spec.params,
        spec.duration,
        spec.seed,
        &pert,
        |r| {
            steps += 1;
            if let Some(c) = sim_done {
                if steps - reported >= PROGRESS_EVERY {
                    c.fetch_add(
                        sim_us(steps, plan.h) - sim_us(reported, plan.h),
                        Ordering::Relaxed,
                    );
                    reported = steps;
                }
            }
            torque.push(window.contains(r.t), &r.out.tau, tau_max);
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
    if let Some(c) = sim_done {
        // The rest of the run's planned time, also for a run that ended early on an error, so
        // the bar reaches 100 % when every run is done.
        c.fetch_add(
            sim_us(plan.n_steps, plan.h).saturating_sub(sim_us(reported, plan.h)),
            Ordering::Relaxed,
        );
    }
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
        torque,
        wall_s: start.elapsed().as_secs_f64(),
    }
}

/// The torque limit the controller runs with (the scenario's run options replace the
/// caller's).
fn run_tau_max(spec: &RunSpec) -> Option<[f64; 3]> {
    let resolved = uwml_sim::rig::resolve_scenario(&spec.scenario).ok()?;
    match with_run_options(&spec.params, &resolved).ok()? {
        AnyParams::AstSmcEso(p) => p.tau_max,
        AnyParams::SmcEso(p) => p.tau_max,
        AnyParams::Smc(p) => p.tau_max,
        AnyParams::Afsmc(p) => p.tau_max,
    }
}

/// [`run_one`] with every panic caught: a panic becomes the run's error (so none crosses into
/// Python as `PanicException`, and one failed run of a batch does not take the others down).
///
/// `sim_done`: a counter of simulated time [µs] the run adds to as it goes (a batch's progress).
pub(crate) fn run_guarded(spec: &RunSpec, record: bool, sim_done: Option<&AtomicU64>) -> RunOut {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run_one(spec, record, sim_done)
    }))
    .unwrap_or_else(|payload| {
        let what = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown".into());
        RunOut {
            summary: Err(format!("internal error (a bug, please report it): {what}")),
            trace: Trace::default(),
            x3_true: Vec::new(),
            torque: TorqueStats::default(),
            wall_s: 0.0,
        }
    })
}

/// A run not started because the batch was interrupted or stopped at a failure.
fn not_run(why: &str) -> RunOut {
    RunOut {
        summary: Err(why.to_string()),
        trace: Trace::default(),
        x3_true: Vec::new(),
        torque: TorqueStats::default(),
        wall_s: 0.0,
    }
}

/// Run many closed-loop simulations in parallel.
///
/// `runs`: a list of run dicts (see the module doc). `record`: keep the per-step arrays (else
/// they are None; the metrics are computed either way). `progress`: a progress bar on stderr.
/// `threads`: worker threads (default and cap: the machine's CPU count). `on_error`: "raise"
/// (the first failed run raises `RuntimeError` naming it; the remaining runs are not started)
/// or "nan" (a failed run gives a `SimResult` whose `error` is the message and whose metrics
/// are NaN; the others are kept). Returns one `SimResult` per run, in order. Ctrl-C stops the
/// batch between runs and raises `KeyboardInterrupt`.
#[pyfunction]
#[pyo3(signature = (runs, *, record = false, progress = true, threads = None, on_error = "raise"))]
fn simulate_batch<'py>(
    py: Python<'py>,
    runs: &Bound<'py, PyAny>,
    record: bool,
    progress: bool,
    threads: Option<usize>,
    on_error: &str,
) -> PyResult<Bound<'py, PyList>> {
    let keep_going = match on_error {
        "raise" => false,
        "nan" => true,
        other => {
            return Err(value_error(format!(
                "on_error = {other:?}: expected \"raise\" or \"nan\""
            )))
        }
    };
    let list: Vec<Bound<'py, PyAny>> = runs
        .try_iter()
        .map_err(|_| value_error("runs: expected a list of dicts"))?
        .collect::<PyResult<_>>()?;
    let mut specs = Vec::with_capacity(list.len());
    let mut planned_us: Vec<u64> = Vec::with_capacity(list.len());
    for (i, item) in list.iter().enumerate() {
        let d = item
            .cast::<PyDict>()
            .map_err(|_| value_error(format!("runs[{i}]: expected a dict")))?;
        let spec = parse_run(d).map_err(|e| value_error(format!("runs[{i}]: {}", e.value(py))))?;
        let us = spec
            .check(spec.record.unwrap_or(record))
            .map_err(|e| value_error(format!("runs[{i}]: {}", e.value(py))))?;
        planned_us.push(us);
        specs.push(spec);
    }
    if threads == Some(0) {
        return Err(value_error(
            "threads = 0: must be >= 1 (or None for all cores)",
        ));
    }
    // Never more workers than cores: more only adds OS threads and memory.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = threads.unwrap_or(cores).clamp(1, cores);
    let n = specs.len();
    let done = AtomicUsize::new(0);
    // Simulated time done [µs] of the batch's total: what the progress bar counts.
    let sim_done = AtomicU64::new(0);
    let total_us: u64 = planned_us.iter().sum();
    // Set on Ctrl-C (or, with on_error="raise", at the first failure): runs not yet started
    // are skipped.
    let stop = AtomicBool::new(false);
    let failed = AtomicBool::new(false);
    // Set on Ctrl-C only: the runs under way stop within CANCEL_EVERY steps (CancelScope).
    let cancel = Arc::new(AtomicBool::new(false));
    let (outs, interrupted): (Vec<RunOut>, Option<PyErr>) = py.detach(|| {
        let work = || -> Vec<RunOut> {
            specs
                .par_iter()
                .enumerate()
                .map(|(i, s)| {
                    if stop.load(Ordering::Relaxed) {
                        sim_done.fetch_add(planned_us[i], Ordering::Relaxed);
                        done.fetch_add(1, Ordering::Relaxed);
                        return not_run(if failed.load(Ordering::Relaxed) {
                            "not run: an earlier run failed (on_error=\"raise\")"
                        } else {
                            "not run: interrupted"
                        });
                    }
                    let _scope = CancelScope::enter(cancel.clone());
                    let o = run_guarded(s, s.record.unwrap_or(record), Some(&sim_done));
                    if o.summary.is_err() && !keep_going {
                        failed.store(true, Ordering::Relaxed);
                        stop.store(true, Ordering::Relaxed);
                    }
                    done.fetch_add(1, Ordering::Relaxed);
                    o
                })
                .collect()
        };
        std::thread::scope(|scope| {
            let handle = scope.spawn(|| {
                // A pool of our own (not rayon's global one): its size is the call's.
                match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
                    Ok(pool) => pool.install(work),
                    Err(_) => work(),
                }
            });
            // The calling thread watches for Ctrl-C (Python's handler only sets a flag while
            // the GIL is released) and draws the progress bar.
            let tty = progress && std::io::stderr().is_terminal();
            let start = Instant::now();
            let mut shown = usize::MAX;
            let mut last_draw = Instant::now() - Duration::from_secs(1);
            let mut interrupted = None;
            loop {
                let d = done.load(Ordering::Relaxed);
                // On a terminal the bar redraws every 200 ms as simulated time advances;
                // into a file or pipe one line per finished run.
                if progress
                    && n > 0
                    && (d != shown || (tty && last_draw.elapsed() >= Duration::from_millis(200)))
                {
                    let us = sim_done.load(Ordering::Relaxed).min(total_us);
                    draw_progress(d, n, us, total_us, start.elapsed(), tty);
                    shown = d;
                    last_draw = Instant::now();
                }
                if handle.is_finished() {
                    break;
                }
                if interrupted.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        stop.store(true, Ordering::Relaxed);
                        cancel.store(true, Ordering::Relaxed);
                        interrupted = Some(e);
                    }
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            if tty && n > 0 {
                eprintln!();
            }
            let outs = handle.join().unwrap_or_else(|_| {
                (0..n)
                    .map(|_| not_run("internal error: the batch's worker thread panicked"))
                    .collect()
            });
            (outs, interrupted)
        })
    });
    if let Some(e) = interrupted {
        return Err(e);
    }
    let out = PyList::empty(py);
    let mut first_failure = None;
    for (spec, o) in specs.iter().zip(outs) {
        if let Err(e) = &o.summary {
            if first_failure.is_none() && !e.starts_with("not run:") {
                first_failure = Some(format!(
                    "{} on {} seed {}: {e}",
                    canonical_name(&spec.params),
                    spec.scenario.name,
                    spec.seed
                ));
            }
        }
        let rec = spec.record.unwrap_or(record);
        out.append(Py::new(py, SimResult::from_run(py, spec, o, rec))?)?;
    }
    if !keep_going {
        if let Some(f) = first_failure {
            return Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
                "a run of the batch of {n} failed: {f}"
            )));
        }
    }
    Ok(out)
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

/// What a scenario's `[uncertainty]` table declares: {name: {"dist", "low"/"high" or
/// "mean"/"std", "mode"}} (empty for the named scenarios, which declare none).
#[pyfunction]
fn scenario_uncertainty<'py>(py: Python<'py>, scenario: &str) -> PyResult<Bound<'py, PyDict>> {
    let u = if scenario.ends_with(".toml") {
        scenario_file::read_scenario_file(Path::new(scenario))
            .map_err(file_error)?
            .uncertainty
    } else if scenario::by_name(scenario).is_some() {
        Uncertainty::default()
    } else {
        return Err(value_error(format!(
            "scenario = {scenario:?}: expected one of {:?} or a path to a .toml file",
            scenario_names()
        )));
    };
    let d = PyDict::new(py);
    for (i, e) in u.entries.iter().enumerate() {
        let Some(e) = e else { continue };
        let x = PyDict::new(py);
        match e.dist {
            Dist::Uniform { low, high } => {
                x.set_item("dist", "uniform")?;
                x.set_item("low", low)?;
                x.set_item("high", high)?;
            }
            Dist::Normal { mean, std } => {
                x.set_item("dist", "normal")?;
                x.set_item("mean", mean)?;
                x.set_item("std", std)?;
            }
            Dist::LogNormal { mean, std } => {
                x.set_item("dist", "lognormal")?;
                x.set_item("mean", mean)?;
                x.set_item("std", std)?;
            }
        }
        x.set_item(
            "mode",
            match e.mode {
                Mode::Factor => "factor",
                Mode::Absolute => "absolute",
            },
        )?;
        d.set_item(uwml_sim::uncertainty::NAMES[i], x)?;
    }
    Ok(d)
}

/// The names an `[uncertainty]` table may carry.
#[pyfunction]
fn uncertainty_names() -> Vec<&'static str> {
    uwml_sim::uncertainty::NAMES.to_vec()
}

/// Register this area's functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(scenario_uncertainty, m)?)?;
    m.add_function(wrap_pyfunction!(uncertainty_names, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(read_bench, m)?)?;
    m.add_function(wrap_pyfunction!(paper_experiment_bench_toml, m)?)?;
    m.add_function(wrap_pyfunction!(bench_effects, m)?)?;
    Ok(())
}
