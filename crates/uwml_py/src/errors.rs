//! Conversions of numpy inputs with errors that name the argument.
#![allow(dead_code)]
use numpy::PyReadonlyArrayDyn;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Read a float64 array argument of shape (3,) with finite values; the error names `name`.
pub fn vec3(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    let arr: PyReadonlyArrayDyn<'_, f64> = obj
        .extract()
        .map_err(|_| PyValueError::new_err(format!("{name}: expected a float64 array of shape (3,)")))?;
    let view = arr.as_array();
    if view.shape() != [3] {
        return Err(PyValueError::new_err(format!(
            "{name}: expected shape (3,), got {:?}",
            view.shape()
        )));
    }
    let mut out = [0.0; 3];
    for (i, v) in view.iter().enumerate() {
        if !v.is_finite() {
            return Err(PyValueError::new_err(format!(
                "{name}[{i}] = {v} is not finite"
            )));
        }
        out[i] = *v;
    }
    Ok(out)
}
