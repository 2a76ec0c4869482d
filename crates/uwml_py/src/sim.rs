//! `uwml.simulate(controller, scenario="paper-sim", duration=None, seed=0) -> SimResult`
//! (docs/api.md): the closed loop runs in Rust with the GIL released; one row per control step.
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use uwml_core::control::AnyParams;
use uwml_sim::metrics::WindowMetrics;
use uwml_sim::scenario::{self, Scenario};
use uwml_sim::sim::{run_scenario, steps_for, with_run_options, ScenarioSummary};

use crate::control::{any_params, controller_name};
use crate::errors::{rows_to_py, vec3_to_py};

/// The rows a run produces, preallocated so the loop itself does not allocate.
struct Rows {
    t: Vec<f64>,
    q: Vec<[f64; 3]>,
    dq: Vec<[f64; 3]>,
    q_ref: Vec<[f64; 3]>,
    tau: Vec<[f64; 3]>,
    foot: Vec<[f64; 3]>,
    foot_ref: Vec<[f64; 3]>,
    x3_hat: Vec<[f64; 3]>,
    l_gain: Vec<[f64; 3]>,
}

impl Rows {
    fn with_capacity(n: usize) -> Self {
        Rows {
            t: Vec::with_capacity(n),
            q: Vec::with_capacity(n),
            dq: Vec::with_capacity(n),
            q_ref: Vec::with_capacity(n),
            tau: Vec::with_capacity(n),
            foot: Vec::with_capacity(n),
            foot_ref: Vec::with_capacity(n),
            x3_hat: Vec::with_capacity(n),
            l_gain: Vec::with_capacity(n),
        }
    }
}

/// The result of `uwml.simulate`: arrays with one row per control step k (t_k = k h) and the
/// scenario's metrics.
#[pyclass(frozen, module = "uwml._uwml")]
pub struct SimResult {
    /// Scenario name.
    #[pyo3(get)]
    scenario: String,
    /// Controller class name.
    #[pyo3(get)]
    controller: String,
    /// Control period h [s].
    #[pyo3(get)]
    h: f64,
    /// The metrics window (t0, t1) [s].
    #[pyo3(get)]
    window: (f64, f64),
    t: Py<PyArray1<f64>>,
    q: Py<PyArray2<f64>>,
    dq: Py<PyArray2<f64>>,
    q_ref: Py<PyArray2<f64>>,
    tau: Py<PyArray2<f64>>,
    foot: Py<PyArray2<f64>>,
    foot_ref: Py<PyArray2<f64>>,
    x3_hat: Py<PyArray2<f64>>,
    l_gain: Py<PyArray2<f64>>,
    summary: ScenarioSummary,
}

fn window_dict<'py>(py: Python<'py>, w: &WindowMetrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let f = w.foot();
    d.set_item("t0", w.window.t0)?;
    d.set_item("t1", w.window.t1)?;
    d.set_item("Me", vec3_to_py(py, &f.me))?;
    d.set_item("mu_e", vec3_to_py(py, &f.mu_e))?;
    d.set_item("sigma_e", vec3_to_py(py, &f.sigma_e))?;
    d.set_item("joint_err_max", vec3_to_py(py, &w.joint_err_max))?;
    d.set_item("tau_peak", vec3_to_py(py, &w.tau_peak))?;
    Ok(d)
}

#[pymethods]
impl SimResult {
    /// Times t_k [s], shape (n,).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.t.bind(py).clone()
    }
    /// True joint positions [rad], (n, 3).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.q.bind(py).clone()
    }
    /// True joint velocities [rad/s], (n, 3).
    #[getter]
    fn dq<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.dq.bind(py).clone()
    }
    /// Joint reference [rad], (n, 3).
    #[getter]
    fn q_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.q_ref.bind(py).clone()
    }
    /// Torque command (after the controller's limit) [N·m], (n, 3).
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.tau.bind(py).clone()
    }
    /// True plant foot position [m], (n, 3).
    #[getter]
    fn foot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.foot.bind(py).clone()
    }
    /// Reference foot position [m], (n, 3).
    #[getter]
    fn foot_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.foot_ref.bind(py).clone()
    }
    /// Observer's x̂3 (lumped uncertainty) [rad/s²], (n, 3); NaN without an observer.
    #[getter]
    fn x3_hat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.x3_hat.bind(py).clone()
    }
    /// Adaptive function L used at each step [1], (n, 3); NaN except for ASTSMC-ESO.
    #[getter(L)]
    fn l_gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.l_gain.bind(py).clone()
    }
    /// Number of steps.
    fn __len__(&self) -> usize {
        self.summary.n_steps as usize
    }
    /// Table 7's metrics of the true foot error over the scenario's window, per axis [mm]:
    /// {"Me": max |e|, "mu_e": mean |e|, "sigma_e": std |e|}, each shape (3,).
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let f = self.summary.metrics.overall.foot();
        d.set_item("Me", vec3_to_py(py, &f.me))?;
        d.set_item("mu_e", vec3_to_py(py, &f.mu_e))?;
        d.set_item("sigma_e", vec3_to_py(py, &f.sigma_e))?;
        Ok(d)
    }
    /// Per-condition windows of the scenario (paper-sim: 2–20, 20–40, 40–60, 60–80, 80–100 s),
    /// each a dict with t0, t1 [s], Me, mu_e, sigma_e [mm], joint_err_max [rad] and tau_peak
    /// [N·m]; the first entry is the metrics window itself.
    fn window_metrics<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let m = &self.summary.metrics;
        let mut out = vec![window_dict(py, &m.overall)?];
        for w in m.windows() {
            out.push(window_dict(py, w)?);
        }
        Ok(out)
    }
    fn __repr__(&self) -> String {
        let f = self.summary.metrics.overall.foot();
        format!(
            "SimResult(scenario={:?}, controller={}, n={}, Me_mm=[{:.3e}, {:.3e}, {:.3e}])",
            self.scenario, self.controller, self.summary.n_steps, f.me[0], f.me[1], f.me[2]
        )
    }
}

fn lookup(name: &str) -> PyResult<Scenario> {
    // A path ending in .toml is a custom scenario file (docs/scenarios.md).
    if name.ends_with(".toml") {
        return crate::batch::scenario_file(name);
    }
    scenario::by_name(name).copied().ok_or_else(|| {
        let known: Vec<&str> = scenario::SCENARIOS.iter().map(|s| s.name).collect();
        PyValueError::new_err(format!(
            "scenario: unknown {name:?}; known: {}",
            known.join(", ")
        ))
    })
}

/// Run `controller` (its gains; the scenario fixes observer_init, delay_periods, tau_max, the
/// plant, the initial state and the duration) through `scenario`. The loop runs in Rust with
/// the GIL released.
#[pyfunction]
#[pyo3(signature = (controller, scenario="paper-sim", duration=None, seed=0))]
fn simulate(
    py: Python<'_>,
    controller: &Bound<'_, PyAny>,
    scenario: &str,
    duration: Option<f64>,
    seed: u64,
) -> PyResult<SimResult> {
    let params: AnyParams = any_params(controller)?;
    let sc_owned = lookup(scenario)?;
    let sc = &sc_owned;
    if let Some(d) = duration {
        if !(d.is_finite() && d > 0.0 && d <= 1e6) {
            return Err(PyValueError::new_err(format!(
                "duration = {d} [s]: must be finite, > 0 and <= 1e6 (or None for the scenario's)"
            )));
        }
    }
    let effective =
        with_run_options(&params, sc).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let n = steps_for(duration.unwrap_or(sc.duration), effective.h()) as usize;
    let (rows, summary) = py
        .detach(move || {
            let mut rows = Rows::with_capacity(n);
            let summary = run_scenario(sc, &params, duration, seed, |r| {
                rows.t.push(r.t);
                rows.q.push(r.q);
                rows.dq.push(r.dq);
                rows.q_ref.push(r.reference.q);
                rows.tau.push(r.out.tau);
                rows.foot.push(r.foot);
                rows.foot_ref.push(r.foot_ref);
                rows.x3_hat.push(r.out.x_hat[2]);
                rows.l_gain.push(r.out.l_gain);
            })?;
            Ok::<_, uwml_sim::sim::SimError>((rows, summary))
        })
        .map_err(|e| PyValueError::new_err(format!("simulate({scenario:?}): {e}")))?;
    Ok(SimResult {
        scenario: sc.name.to_string(),
        controller: controller_name(&params).to_string(),
        h: summary.h,
        window: (sc.metrics_window.t0, sc.metrics_window.t1),
        t: PyArray1::from_vec(py, rows.t).unbind(),
        q: rows_to_py(py, &rows.q).unbind(),
        dq: rows_to_py(py, &rows.dq).unbind(),
        q_ref: rows_to_py(py, &rows.q_ref).unbind(),
        tau: rows_to_py(py, &rows.tau).unbind(),
        foot: rows_to_py(py, &rows.foot).unbind(),
        foot_ref: rows_to_py(py, &rows.foot_ref).unbind(),
        x3_hat: rows_to_py(py, &rows.x3_hat).unbind(),
        l_gain: rows_to_py(py, &rows.l_gain).unbind(),
        summary,
    })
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
