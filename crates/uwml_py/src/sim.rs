//! `uwml.simulate(controller, scenario="paper-sim", duration=None, seed=0, *, perturb=False,
//! record=True) -> SimResult` (docs/api.md): the closed loop runs in Rust with the GIL released;
//! one row per control step. `SimResult` is also what `uwml.simulate_batch` returns, one per run.
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyKeyError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use uwml_sim::metrics::WindowMetrics;
use uwml_sim::scenario;
use uwml_sim::sim::ScenarioSummary;

use crate::batch::{RunOut, RunSpec};
use crate::errors::{rows_to_py, vec3_to_py};
use crate::watch::run_watched;

/// The per-step arrays of a recorded run, as numpy arrays.
struct Arrays {
    t: Py<PyArray1<f64>>,
    q: Py<PyArray2<f64>>,
    dq: Py<PyArray2<f64>>,
    q_ref: Py<PyArray2<f64>>,
    tau: Py<PyArray2<f64>>,
    tau_applied: Py<PyArray2<f64>>,
    foot: Py<PyArray2<f64>>,
    foot_ref: Py<PyArray2<f64>>,
    x3_hat: Py<PyArray2<f64>>,
    l_gain: Py<PyArray2<f64>>,
    x3_true: Py<PyArray2<f64>>,
}

/// The result of one closed-loop run (`uwml.simulate`, each entry of `uwml.simulate_batch`):
/// the per-step arrays (one row per control step k, t_k = k h; `None` when the run was not
/// recorded) and the scenario's metrics.
#[pyclass(frozen, module = "uwml._uwml")]
pub struct SimResult {
    /// Scenario name.
    #[pyo3(get)]
    scenario: String,
    /// Controller class name (`AstSmcEso`, `SmcEso`, `Smc`, `Afsmc`).
    #[pyo3(get)]
    controller: String,
    /// The paper's name of the controller (`ASTSMC-ESO`, ...).
    label_name: &'static str,
    /// Control period h [s] (NaN if the run failed before its first step).
    #[pyo3(get)]
    h: f64,
    /// The metrics window (t0, t1) [s] of the scenario.
    #[pyo3(get)]
    window: (f64, f64),
    /// The seed of the run (noise and, with `perturb`, the drawn model).
    #[pyo3(get)]
    seed: u64,
    /// True when the model was drawn from the scenario's `[uncertainty]` table.
    #[pyo3(get)]
    perturbed: bool,
    /// `None` on success; the error message of a failed run (`on_error="nan"`).
    #[pyo3(get)]
    error: Option<String>,
    /// The active bench effects (names of `uwml.bench_effects()`); empty without a bench.
    #[pyo3(get)]
    effects: Vec<&'static str>,
    /// Share of the steps in the metrics window where any joint's torque command reached the
    /// controller's limit `tau_max` [1]; 0.0 without a limit, NaN for a failed run.
    #[pyo3(get)]
    tau_saturated_fraction: f64,
    /// RMS over the steps of the metrics window and the 3 joints of Δτ(k) = τ(k) − τ(k−1), the
    /// change of the torque command per period [N·m]; NaN for a failed run.
    #[pyo3(get)]
    chattering_rms: f64,
    /// True when the run ended before the metrics window's end: the metrics cover
    /// [t0, last step] only.
    #[pyo3(get)]
    window_truncated: bool,
    /// Wall-clock time of the run [s].
    #[pyo3(get)]
    wall_s: f64,
    label: Option<Py<PyAny>>,
    arrays: Option<Arrays>,
    summary: Option<ScenarioSummary>,
}

fn window_dict<'py>(py: Python<'py>, w: &WindowMetrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    // A window without a sample (a report window after the end of a short run) has no figures.
    let empty = w.foot_mm.n == 0;
    let v = |x: &[f64; 3]| if empty { [f64::NAN; 3] } else { *x };
    let f = w.foot();
    d.set_item("t0", w.window.t0)?;
    d.set_item("t1", w.window.t1)?;
    d.set_item("Me", vec3_to_py(py, &v(&f.me)))?;
    d.set_item("mu_e", vec3_to_py(py, &v(&f.mu_e)))?;
    d.set_item("sigma_e", vec3_to_py(py, &v(&f.sigma_e)))?;
    d.set_item("joint_err_max", vec3_to_py(py, &v(&w.joint_err_max)))?;
    d.set_item("tau_peak", vec3_to_py(py, &v(&w.tau_peak)))?;
    d.set_item("n", w.foot_mm.n)?;
    Ok(d)
}

const NAN3: [f64; 3] = [f64::NAN; 3];

impl SimResult {
    /// The result of `spec` run as `out` (`record`: whether the arrays were kept).
    pub(crate) fn from_run(py: Python<'_>, spec: &RunSpec, out: RunOut, record: bool) -> Self {
        let arrays = (record && out.summary.is_ok()).then(|| {
            let tr = &out.trace;
            Arrays {
                t: PyArray1::from_slice(py, &tr.t).unbind(),
                q: rows_to_py(py, &tr.q).unbind(),
                dq: rows_to_py(py, &tr.dq).unbind(),
                q_ref: rows_to_py(py, &tr.q_ref).unbind(),
                tau: rows_to_py(py, &tr.tau).unbind(),
                tau_applied: rows_to_py(py, &tr.tau_applied).unbind(),
                foot: rows_to_py(py, &tr.foot).unbind(),
                foot_ref: rows_to_py(py, &tr.foot_ref).unbind(),
                x3_hat: rows_to_py(py, &tr.x3_hat).unbind(),
                l_gain: rows_to_py(py, &tr.l_gain).unbind(),
                x3_true: rows_to_py(py, &out.x3_true).unbind(),
            }
        });
        let (summary, error) = match out.summary {
            Ok(s) => (Some(s), None),
            Err(e) => (None, Some(e)),
        };
        let ok = summary.is_some();
        SimResult {
            scenario: spec.scenario.name.to_string(),
            controller: crate::control::controller_name(&spec.params).to_string(),
            label_name: spec.params.kind().label(),
            h: summary.map_or(f64::NAN, |s| s.h),
            window: (
                spec.scenario.metrics_window.t0,
                spec.scenario.metrics_window.t1,
            ),
            seed: spec.seed,
            perturbed: spec.perturb,
            error,
            effects: spec.effect_names(),
            tau_saturated_fraction: if ok {
                out.torque.saturated_fraction()
            } else {
                f64::NAN
            },
            chattering_rms: if ok {
                out.torque.chattering_rms()
            } else {
                f64::NAN
            },
            window_truncated: summary.is_some_and(|s| s.metrics_truncated),
            wall_s: out.wall_s,
            label: spec.label.as_ref().map(|l| l.clone_ref(py)),
            arrays,
            summary,
        }
    }

    fn array<'py, T>(
        &self,
        py: Python<'py>,
        f: impl Fn(&Arrays) -> &Py<T>,
    ) -> Option<Bound<'py, T>> {
        self.arrays.as_ref().map(|a| f(a).bind(py).clone())
    }

    fn foot_metrics(&self) -> ([f64; 3], [f64; 3], [f64; 3]) {
        match &self.summary {
            Some(s) => {
                let f = s.metrics.overall.foot();
                (f.me, f.mu_e, f.sigma_e)
            }
            None => (NAN3, NAN3, NAN3),
        }
    }
}

#[pymethods]
impl SimResult {
    /// Times t_k [s], shape (n,); None if not recorded.
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.array(py, |a| &a.t)
    }
    /// True joint positions [rad], (n, 3); None if not recorded.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.array(py, |a| &a.q)
    }
    /// True joint velocities [rad/s], (n, 3); None if not recorded.
    #[getter]
    fn dq<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.array(py, |a| &a.dq)
    }
    /// Joint reference [rad], (n, 3); None if not recorded.
    #[getter]
    fn q_ref<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.array(py, |a| &a.q_ref)
    }
    /// Torque command (after the controller's limit) [N·m], (n, 3); None if not recorded.
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.array(py, |a| &a.tau)
    }
    /// Torque the plant received over [t_k, t_k+1] (after delay and drive stages) [N·m],
    /// (n, 3); None if not recorded.
    #[getter]
    fn tau_applied<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.array(py, |a| &a.tau_applied)
    }
    /// True plant foot position [m], (n, 3); None if not recorded.
    #[getter]
    fn foot<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.array(py, |a| &a.foot)
    }
    /// Reference foot position [m], (n, 3); None if not recorded.
    #[getter]
    fn foot_ref<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.array(py, |a| &a.foot_ref)
    }
    /// Observer's x̂3 (lumped uncertainty) [rad/s²], (n, 3); NaN without an observer; None if
    /// not recorded.
    #[getter]
    fn x3_hat<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.array(py, |a| &a.x3_hat)
    }
    /// Adaptive function L used at each step [1], (n, 3); NaN except for ASTSMC-ESO; None if
    /// not recorded.
    #[getter(L)]
    fn l_gain<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.array(py, |a| &a.l_gain)
    }
    /// The true lumped uncertainty in the observer's units [rad/s²], (n, 3) (NaN on the last
    /// row); None if not recorded.
    #[getter]
    fn x3_true<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.array(py, |a| &a.x3_true)
    }
    /// The run's `label` (simulate_batch), else None.
    #[getter]
    fn label<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyAny>> {
        self.label.as_ref().map(|l| l.bind(py).clone())
    }
    /// Number of steps run (0 for a failed run).
    fn __len__(&self) -> usize {
        self.summary.map_or(0, |s| s.n_steps as usize)
    }
    /// Table 7's metrics of the true foot error over the scenario's window, per axis [mm]:
    /// {"Me": max |e|, "mu_e": mean |e|, "sigma_e": std |e|}, each shape (3,); NaN for a failed
    /// run.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let (me, mu, sigma) = self.foot_metrics();
        d.set_item("Me", vec3_to_py(py, &me))?;
        d.set_item("mu_e", vec3_to_py(py, &mu))?;
        d.set_item("sigma_e", vec3_to_py(py, &sigma))?;
        Ok(d)
    }
    /// Per-condition windows of the scenario (paper-sim: 2–20, 20–40, 40–60, 60–80, 80–100 s),
    /// each a dict with t0, t1 [s], Me, mu_e, sigma_e [mm], joint_err_max [rad], tau_peak
    /// [N·m] and n (samples; the figures are NaN when 0); the first entry is the metrics window
    /// itself. Empty for a failed run.
    fn window_metrics<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let Some(s) = &self.summary else {
            return Ok(Vec::new());
        };
        let m = &s.metrics;
        let mut out = vec![window_dict(py, &m.overall)?];
        for w in m.windows() {
            out.push(window_dict(py, w)?);
        }
        Ok(out)
    }
    /// The mapping view of the result (the keys of the dicts `simulate_batch` returned before it
    /// returned `SimResult`s): `controller` (the paper's name), `scenario`, `seed`, `label`,
    /// `wall_s`, `error`, `metrics`, `metrics_window`, `joint_err_max`, `tau_peak`, `windows`,
    /// `h`, `n_steps` and, if recorded, the arrays (`t`, `q`, ..., `L`, `x3_true`).
    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let not_recorded = || {
            PyKeyError::new_err(format!(
                "{key:?}: the run was not recorded (pass record=True)"
            ))
        };
        let arr = |f: fn(&Arrays) -> &Py<PyArray2<f64>>| -> PyResult<Bound<'py, PyAny>> {
            match &self.arrays {
                Some(a) => Ok(f(a).bind(py).clone().into_any()),
                None => Err(not_recorded()),
            }
        };
        let overall = self.summary.as_ref().map(|s| s.metrics.overall);
        Ok(match key {
            "controller" => self.label_name.into_pyobject(py)?.into_any(),
            "scenario" => self.scenario.clone().into_pyobject(py)?.into_any(),
            "seed" => self.seed.into_pyobject(py)?.into_any(),
            "label" => match &self.label {
                Some(l) => l.bind(py).clone(),
                None => py.None().into_bound(py),
            },
            "wall_s" => self.wall_s.into_pyobject(py)?.into_any(),
            "error" => self.error.clone().into_pyobject(py)?.into_any(),
            "metrics" => self.metrics(py)?.into_any(),
            "metrics_window" => self.window.into_pyobject(py)?.into_any(),
            "joint_err_max" => {
                vec3_to_py(py, &overall.map_or(NAN3, |m| m.joint_err_max)).into_any()
            }
            "tau_peak" => vec3_to_py(py, &overall.map_or(NAN3, |m| m.tau_peak)).into_any(),
            "windows" => {
                let ws = PyList::empty(py);
                if let Some(s) = &self.summary {
                    for w in s.metrics.windows() {
                        ws.append(window_dict(py, w)?)?;
                    }
                }
                ws.into_any()
            }
            "h" => self.h.into_pyobject(py)?.into_any(),
            "n_steps" => self
                .summary
                .map_or(0, |s| s.n_steps)
                .into_pyobject(py)?
                .into_any(),
            "t" => match &self.arrays {
                Some(a) => a.t.bind(py).clone().into_any(),
                None => return Err(not_recorded()),
            },
            "q" => arr(|a| &a.q)?,
            "dq" => arr(|a| &a.dq)?,
            "q_ref" => arr(|a| &a.q_ref)?,
            "tau" => arr(|a| &a.tau)?,
            "tau_applied" => arr(|a| &a.tau_applied)?,
            "foot" => arr(|a| &a.foot)?,
            "foot_ref" => arr(|a| &a.foot_ref)?,
            "x3_hat" => arr(|a| &a.x3_hat)?,
            "L" => arr(|a| &a.l_gain)?,
            "x3_true" => arr(|a| &a.x3_true)?,
            _ => return Err(PyKeyError::new_err(key.to_string())),
        })
    }
    /// `self[key]`, or `default` when the key is unknown or the arrays were not recorded.
    #[pyo3(signature = (key, default=None))]
    fn get<'py>(
        &self,
        py: Python<'py>,
        key: &str,
        default: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        match self.__getitem__(py, key) {
            Ok(v) => Ok(v),
            Err(e) if e.is_instance_of::<PyKeyError>(py) => {
                Ok(default.unwrap_or_else(|| py.None().into_bound(py)))
            }
            Err(e) => Err(e),
        }
    }
    fn __repr__(&self) -> String {
        let (me, _, _) = self.foot_metrics();
        match &self.error {
            None => format!(
                "SimResult(scenario={:?}, controller={}, seed={}, n={}, Me_mm=[{:.3e}, {:.3e}, {:.3e}])",
                self.scenario,
                self.controller,
                self.seed,
                self.__len__(),
                me[0],
                me[1],
                me[2]
            ),
            Some(e) => format!(
                "SimResult(scenario={:?}, controller={}, seed={}, error={e:?})",
                self.scenario, self.controller, self.seed
            ),
        }
    }
}

/// Run `controller` (its gains; the scenario fixes observer_init, delay_periods, tau_max, the
/// plant, the initial state and the duration) through `scenario`. The loop runs in Rust with
/// the GIL released. `perturb`: draw the model from the scenario's `[uncertainty]` table by
/// `seed`. `record=False` keeps the metrics only (the arrays are None). Ctrl-C stops the run
/// (`KeyboardInterrupt`).
#[pyfunction]
#[pyo3(signature = (controller, scenario="paper-sim", duration=None, seed=0, *, perturb=false, record=true))]
fn simulate(
    py: Python<'_>,
    controller: &Bound<'_, PyAny>,
    scenario: &str,
    duration: Option<f64>,
    seed: u64,
    perturb: bool,
    record: bool,
) -> PyResult<SimResult> {
    let spec = RunSpec::for_simulate(controller, scenario, duration, seed, perturb, record)?;
    // Ctrl-C stops even a long run (within about 1000 steps) and raises KeyboardInterrupt.
    let out = py.detach(|| run_watched(&spec, record))?;
    if let Err(e) = &out.summary {
        return Err(PyValueError::new_err(format!(
            "simulate({scenario:?}): {e}"
        )));
    }
    Ok(SimResult::from_run(py, &spec, out, record))
}

/// The names of the scenarios `simulate` knows.
#[pyfunction]
fn scenarios() -> Vec<&'static str> {
    scenario::SCENARIOS.iter().map(|s| s.name).collect()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<SimResult>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(scenarios, m)?)?;
    Ok(())
}
