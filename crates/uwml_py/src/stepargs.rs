//! The controllers' step arguments on the hot path (Python `step()` ≤ 1 µs, the
//! low-overhead variants ≤ 300 ns, around a core step of ~100 ns).
//!
//! Reading fifteen numbers and writing three is most of a Python step call. The generic
//! conversion (`errors::vec3`: `numpy.asarray`, a view, formatted errors) costs about a
//! microsecond. pyo3's and rust-numpy's safe accessors under the stable ABI cost a non-inlined
//! call and a `Result` per item, and for an array a dtype object fetched from numpy's C-API
//! table and compared; rust-numpy's borrow tracking of a writeable array builds a hash map per
//! call (≈ 800 instructions, more than a third of the whole binding overhead). Here the forms a
//! control loop passes are read with a few C-API calls and direct reads of the ndarray struct:
//!
//! - an exact `tuple` or `list` of 3 numbers: exact `float` items read directly, `float`
//!   subclasses (`numpy.float64`) and `int`s through pyo3's `f64` extraction (`float(x)`);
//! - an exact `numpy.ndarray` of shape (3,), dtype float64 in native byte order, any stride.
//!
//! Anything else (other dtypes, ndarray subclasses, other shapes, other sequences) and any
//! non-finite value gives `None`, and the caller takes the generic path, whose errors name the
//! argument, the expected shape and the offending element. The fast path never decides an
//! error, so the errors are the same text whichever form the value came in.
//!
//! `unsafe` is confined to C-API calls on objects whose exact type was just checked, and to
//! reading or writing the three elements of an ndarray whose type, shape, dtype (and, to
//! write, WRITEABLE flag) were checked just before, with the GIL held throughout.
use std::ffi::c_int;
use std::marker::PhantomData;

use numpy::npyffi::{self, PyArrayObject, NPY_ARRAY_WRITEABLE, NPY_BYTEORDER_CHAR, NPY_TYPES};
use numpy::PyUntypedArray;
use pyo3::ffi;
use pyo3::prelude::*;
use pyo3::type_object::PyTypeInfo;

/// The type object of `numpy.ndarray`, fetched once per step call (a lookup in numpy's C-API
/// table) and compared by pointer with each argument's type.
#[derive(Clone, Copy)]
pub struct Ndarray(*mut ffi::PyTypeObject);

impl Ndarray {
    #[inline(always)]
    pub fn get(py: Python<'_>) -> Self {
        Ndarray(PyUntypedArray::type_object_raw(py))
    }
}

/// The data pointer and stride [bytes] of `obj` if it is an exact ndarray of shape (3,) and
/// dtype float64 in native byte order; with `writeable`, also only if its WRITEABLE flag is
/// set.
#[inline(always)]
fn f64_vector3(obj: &Bound<'_, PyAny>, nd: Ndarray, writeable: bool) -> Option<(*mut u8, isize)> {
    if obj.get_type_ptr() != nd.0 {
        return None;
    }
    // SAFETY: `obj` is an exact `numpy.ndarray` (checked above), so its C layout is
    // `PyArrayObject`; `descr` of an ndarray is never null. The GIL is held and no Python code
    // runs here, so the struct cannot change while it is read.
    unsafe {
        let f = &*npyffi::_PyArray_GET_ITEM_DATA(obj.as_ptr().cast::<PyArrayObject>());
        if f.nd != 1 || *f.dimensions != 3 {
            return None;
        }
        if writeable && f.flags & NPY_ARRAY_WRITEABLE == 0 {
            return None;
        }
        let d = &*npyffi::_PyDataType_GET_ITEM_DATA(f.descr.cast_const());
        let native =
            d.byteorder as u8 == b'=' || d.byteorder as u8 == NPY_BYTEORDER_CHAR::NPY_NATBYTE as u8;
        if d.type_num != NPY_TYPES::NPY_DOUBLE as c_int || !native {
            return None;
        }
        Some((f.data.cast::<u8>(), *f.strides))
    }
}

/// One item of a tuple or list (a borrowed reference, valid for this call): an exact `float`
/// directly; a `float` subclass (`numpy.float64`) or an `int` (`bool`) through pyo3's `f64`
/// extraction, i.e. `float(x)`, which is what `numpy.asarray(..., float64)` does with them. Any
/// other item (a numpy array, a string, a `Fraction`, ...) gives NaN, so the caller takes the
/// generic path and `numpy.asarray` decides — the fast path accepts nothing it would refuse.
///
/// # Safety
/// `item` is a valid borrowed reference while this runs, and the GIL is held.
#[inline(always)]
unsafe fn number(py: Python<'_>, item: *mut ffi::PyObject) -> f64 {
    unsafe {
        if ffi::Py_TYPE(item) == &raw mut ffi::PyFloat_Type {
            // An exact float: PyFloat_AsDouble cannot fail and runs no Python code.
            return ffi::PyFloat_AsDouble(item);
        }
        if ffi::PyFloat_Check(item) == 0 && ffi::PyLong_Check(item) == 0 {
            return f64::NAN;
        }
        // Take our own reference first: a subclass's `__float__` may run Python code that
        // changes a list.
        Bound::from_borrowed_ptr(py, item)
            .extract::<f64>()
            .unwrap_or(f64::NAN)
    }
}

/// A finite (3,) vector from an exact tuple or list of 3 numbers or an exact float64 ndarray
/// of shape (3,); `None` for every other form or value (the caller's generic path decides).
#[inline(always)]
pub fn vec3(obj: &Bound<'_, PyAny>, nd: Ndarray) -> Option<[f64; 3]> {
    let py = obj.py();
    let p = obj.as_ptr();
    let ty = obj.get_type_ptr();
    let v = if ty == &raw mut ffi::PyTuple_Type {
        // SAFETY: `p` is an exact tuple (checked), of length 3 (checked), so the three items
        // exist; a tuple cannot change, and the caller's reference keeps it alive.
        unsafe {
            if ffi::PyTuple_Size(p) != 3 {
                return None;
            }
            [
                number(py, ffi::PyTuple_GetItem(p, 0)),
                number(py, ffi::PyTuple_GetItem(p, 1)),
                number(py, ffi::PyTuple_GetItem(p, 2)),
            ]
        }
    } else if ty == &raw mut ffi::PyList_Type {
        // SAFETY: `p` is an exact list of length 3 (checked); each item is fetched just before
        // it is read, and `number` takes its own reference before running any Python code,
        // which is the only way the list could change. A list shortened by such code makes
        // `PyList_GetItem` return null (IndexError), handled below.
        unsafe {
            if ffi::PyList_Size(p) != 3 {
                return None;
            }
            let mut v = [0.0; 3];
            for (i, x) in v.iter_mut().enumerate() {
                let item = ffi::PyList_GetItem(p, i as ffi::Py_ssize_t);
                if item.is_null() {
                    ffi::PyErr_Clear();
                    return None;
                }
                *x = number(py, item);
            }
            v
        }
    } else {
        let (data, stride) = f64_vector3(obj, nd, false)?;
        // SAFETY: a float64 ndarray of shape (3,) with this data pointer and stride (checked by
        // `f64_vector3`): elements 0, 1, 2 are at data + i·stride. Unaligned reads, as numpy
        // allows unaligned arrays.
        unsafe {
            [
                data.cast::<f64>().read_unaligned(),
                data.offset(stride).cast::<f64>().read_unaligned(),
                data.offset(2 * stride).cast::<f64>().read_unaligned(),
            ]
        }
    };
    if v[0].is_finite() && v[1].is_finite() && v[2].is_finite() {
        Some(v)
    } else {
        None
    }
}

/// `step_into`'s `out`, checked before the step: an exact, writeable float64 ndarray of shape
/// (3,) in native byte order (any stride). Written with [`Out3::write`] after the step.
pub struct Out3<'a> {
    data: *mut u8,
    stride: isize,
    _array: PhantomData<&'a Bound<'a, PyAny>>,
}

impl<'a> Out3<'a> {
    /// `None` for any other `out` (the caller's checked path decides and explains).
    #[inline(always)]
    pub fn check(obj: &'a Bound<'a, PyAny>, nd: Ndarray) -> Option<Self> {
        let (data, stride) = f64_vector3(obj, nd, true)?;
        Some(Out3 {
            data,
            stride,
            _array: PhantomData,
        })
    }

    /// Write the three values. Without rust-numpy's borrow tracking, as any C extension writes
    /// an ndarray (`numpy.add(a, b, out=out)` does the same): the array is checked writeable,
    /// the inputs were copied out before the step (so `out` may alias one of them), and the
    /// GIL has been held since the check, so nothing can have resized or freed it.
    #[inline(always)]
    pub fn write(self, v: &[f64; 3]) {
        // SAFETY: see `check` (float64, shape (3,), WRITEABLE, this data pointer and stride)
        // and above; the borrow `'a` of the array object keeps it alive.
        unsafe {
            self.data.cast::<f64>().write_unaligned(v[0]);
            self.data
                .offset(self.stride)
                .cast::<f64>()
                .write_unaligned(v[1]);
            self.data
                .offset(2 * self.stride)
                .cast::<f64>()
                .write_unaligned(v[2]);
        }
    }
}
