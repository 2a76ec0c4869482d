//! Conversions between Python objects and the core's plain arrays, with errors that name the
//! argument. Inputs accept any array-like (numpy arrays of any numeric dtype, lists, tuples,
//! ints) through `numpy.asarray(x, dtype=float64)`; outputs are numpy float64 arrays.
//! Every failure is a `ValueError` (or `TypeError` for a wrong type) naming the argument, its
//! expected shape and, for non-finite values, the offending element.
#![allow(dead_code)]
use std::fmt::Display;

use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// A `ValueError` with `msg`.
pub fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// A `ValueError` "`name`: `err`" for an error of the core (its Display names field/unit/range).
pub fn core_error(name: &str, err: impl Display) -> PyErr {
    PyValueError::new_err(format!("{name}: {err}"))
}

/// Convert `obj` to a float64 numpy array (no copy when it already is one).
pub fn as_f64_array<'py>(
    name: &str,
    obj: &Bound<'py, PyAny>,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    if let Ok(arr) = obj.extract::<PyReadonlyArrayDyn<'py, f64>>() {
        return Ok(arr);
    }
    let py = obj.py();
    let np = py.import("numpy")?;
    let converted = np
        .getattr("asarray")?
        .call1((obj, np.getattr("float64")?))
        .map_err(|e| {
            value_error(format!(
                "{name}: expected an array-like of floats, got {} ({})",
                type_name(obj),
                e.value(py)
            ))
        })?;
    let arr = converted.cast_into::<PyArrayDyn<f64>>().map_err(|_| {
        value_error(format!(
            "{name}: could not convert {} to float64",
            type_name(obj)
        ))
    })?;
    Ok(arr.readonly())
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".to_string())
}

fn check_finite(name: &str, index: &str, v: f64) -> PyResult<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(value_error(format!("{name}{index} = {v} is not finite")))
    }
}

/// Read an array-like argument of shape (3,) with finite values; the error names `name`. The
/// forms a loop passes (an exact tuple or list of 3 numbers, an exact float64 (3,) ndarray) are
/// read directly ([`stepargs::vec3`](crate::stepargs::vec3)); every other form and every error
/// goes through [`vec3_generic`], so the result and the message do not depend on the path.
#[inline]
pub fn vec3(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    let nd = crate::stepargs::Ndarray::get(obj.py());
    match crate::stepargs::vec3(obj, nd) {
        Some(v) => Ok(v),
        None => vec3_generic(name, obj),
    }
}

/// [`vec3`] through `numpy.asarray`: any array-like, and the error that names the argument, the
/// expected shape and the offending element. Kept out of line so the fast path stays small.
#[cold]
#[inline(never)]
pub fn vec3_generic(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    let arr = as_f64_array(name, obj)?;
    let view = arr.as_array();
    if view.shape() != [3] {
        return Err(value_error(format!(
            "{name}: expected shape (3,), got {}",
            shape_str(view.shape())
        )));
    }
    let mut out = [0.0; 3];
    for (i, v) in view.iter().enumerate() {
        out[i] = check_finite(name, &format!("[{i}]"), *v)?;
    }
    Ok(out)
}

/// Read an array-like argument of shape (3, 3) with finite values (row-major result).
pub fn mat3(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<[[f64; 3]; 3]> {
    let arr = as_f64_array(name, obj)?;
    let view = arr.as_array();
    if view.shape() != [3, 3] {
        return Err(value_error(format!(
            "{name}: expected shape (3, 3), got {}",
            shape_str(view.shape())
        )));
    }
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = check_finite(name, &format!("[{i}, {j}]"), view[[i, j]])?;
        }
    }
    Ok(out)
}

/// Read a finite float argument (ints and numpy scalars accepted).
pub fn scalar(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    let v: f64 = obj.extract().map_err(|_| {
        value_error(format!(
            "{name}: expected a real number, got {}",
            type_name(obj)
        ))
    })?;
    check_finite(name, "", v)
}

/// Read a 1-D array-like (a scalar counts as one element) of finite values.
pub fn vec_f64(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let arr = as_f64_array(name, obj)?;
    let view = arr.as_array();
    if view.ndim() > 1 {
        return Err(value_error(format!(
            "{name}: expected a scalar or shape (n,), got {}",
            shape_str(view.shape())
        )));
    }
    view.iter()
        .enumerate()
        .map(|(i, v)| check_finite(name, &format!("[{i}]"), *v))
        .collect()
}

/// Read an array-like of shape (n, 3) with finite values.
pub fn vec3_rows(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 3]>> {
    let arr = as_f64_array(name, obj)?;
    let view = arr.as_array();
    if view.ndim() != 2 || view.shape()[1] != 3 {
        return Err(value_error(format!(
            "{name}: expected shape (n, 3), got {}",
            shape_str(view.shape())
        )));
    }
    let n = view.shape()[0];
    let mut out = Vec::with_capacity(n);
    for r in 0..n {
        let mut row = [0.0; 3];
        for c in 0..3 {
            row[c] = check_finite(name, &format!("[{r}, {c}]"), view[[r, c]])?;
        }
        out.push(row);
    }
    Ok(out)
}

fn shape_str(shape: &[usize]) -> String {
    match shape.len() {
        0 => "a scalar (shape ())".to_string(),
        1 => format!("shape ({},)", shape[0]),
        _ => format!(
            "shape ({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A (3,) float64 array.
pub fn vec3_to_py<'py>(py: Python<'py>, v: &[f64; 3]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A (3, 3) float64 array from a row-major matrix.
pub fn mat3_to_py<'py>(py: Python<'py>, m: &[[f64; 3]; 3]) -> Bound<'py, PyArray2<f64>> {
    let a = Array2::from_shape_fn((3, 3), |(i, j)| m[i][j]);
    PyArray2::from_owned_array(py, a)
}

/// An (n, 3) float64 array from rows.
pub fn rows_to_py<'py>(py: Python<'py>, rows: &[[f64; 3]]) -> Bound<'py, PyArray2<f64>> {
    let a = Array2::from_shape_fn((rows.len(), 3), |(i, j)| rows[i][j]);
    PyArray2::from_owned_array(py, a)
}
