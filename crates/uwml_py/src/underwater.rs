//! Python access to the underwater disturbance models and the bench drive (for analysis, plots and
//! the property tests): `uwml.underwater_terms`, `uwml.bench_drive_apply`.
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use uwml_core::underwater::{
    hydro_terms, joint_resistance, Environment, Quadrature, Terms, UnderwaterParams,
};
use uwml_sim::rig::{BenchParams, Drive};

use crate::errors::{value_error, vec3};

/// The true underwater terms at `(q, dq)` [rad, rad/s] with the default parameters of
/// docs/disturbances.md at `pressure_mpa` [MPa] and `temperature_c` [°C]: a dict with `drag`,
/// `buoyancy` (parts of τw, N·m), `added_mass` (MA, 3×3 kg·m²), `seal` (τf) and `oil` (τs) [N·m].
/// `strips` = 0 uses 8-point Gauss–Legendre, otherwise that many midpoint strips per link.
#[pyfunction]
#[pyo3(signature = (q, dq, pressure_mpa = 10.1, temperature_c = 2.0, strips = 0))]
fn underwater_terms<'py>(
    py: Python<'py>,
    q: &Bound<'py, PyAny>,
    dq: &Bound<'py, PyAny>,
    pressure_mpa: f64,
    temperature_c: f64,
    strips: u16,
) -> PyResult<Bound<'py, PyDict>> {
    let q = vec3("q", q)?;
    let dq = vec3("dq", dq)?;
    let env = Environment {
        pressure_mpa,
        temperature_c,
    };
    env.validate().map_err(|e| value_error(e.to_string()))?;
    let p = UnderwaterParams::DEFAULT;
    let quad = if strips == 0 {
        Quadrature::GaussLegendre8
    } else {
        Quadrature::Strips(strips)
    };
    let h = hydro_terms(&p.hydro, &q, &dq, quad, Terms::ALL);
    let (tf, ts) = joint_resistance(&p, &dq, &env);
    let d = PyDict::new(py);
    d.set_item("drag", PyArray1::from_slice(py, &h.drag))?;
    d.set_item("buoyancy", PyArray1::from_slice(py, &h.buoyancy))?;
    let ma: Vec<Vec<f64>> = h.added_mass.iter().map(|r| r.to_vec()).collect();
    d.set_item(
        "added_mass",
        PyArray2::from_vec2(py, &ma).map_err(|e| value_error(e.to_string()))?,
    )?;
    d.set_item("seal", PyArray1::from_slice(py, &tf))?;
    d.set_item("oil", PyArray1::from_slice(py, &ts))?;
    Ok(d)
}

/// The torque [N·m] the committed bench's drives produce for the command `tau` [N·m]: rounded to
/// 1 ‰ of rated torque and clipped to the joint torque limit (non-finite commands give 0).
#[pyfunction]
fn bench_drive_apply<'py>(
    py: Python<'py>,
    tau: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    // Non-finite values are part of what the drive must handle, so read them unchecked.
    let arr: Vec<f64> = tau
        .extract()
        .map_err(|_| value_error("tau: expected a sequence of 3 floats"))?;
    if arr.len() != 3 {
        return Err(value_error(format!(
            "tau: expected 3 values, got {}",
            arr.len()
        )));
    }
    let b = BenchParams::paper_experiment().map_err(|e| value_error(e.to_string()))?;
    let d = Drive::new(&b.drive, true, true);
    Ok(PyArray1::from_slice(
        py,
        &d.apply(&[arr[0], arr[1], arr[2]]),
    ))
}

/// Register this area's functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(underwater_terms, m)?)?;
    m.add_function(wrap_pyfunction!(bench_drive_apply, m)?)?;
    Ok(())
}
