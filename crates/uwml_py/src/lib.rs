//! Python bindings: the private module `uwml._uwml`, re-exported by `python/uwml/__init__.py`.
//! This is the only crate that depends on pyo3/numpy. Each area registers its classes and
//! functions from its own file.
//!
//! Unsafe code is denied except in `stepargs`: the step methods' fast path reads numpy's array
//! struct and calls a few CPython C-API functions directly (docs/architecture.md, "One
//! controller step from Python"); every unsafe block there carries its SAFETY comment.
#![deny(unsafe_code)]
use pyo3::prelude::*;

mod batch;
mod control;
mod errors;
mod model;
mod names;
mod programs;
mod sim;
#[allow(unsafe_code)]
mod stepargs;
mod underwater;
mod watch;

/// The private extension module `uwml._uwml`.
#[pymodule]
fn _uwml(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    programs::register(m)?;
    model::register(m)?;
    control::register(m)?;
    sim::register(m)?;
    batch::register(m)?;
    underwater::register(m)?;
    names::register(m)?;
    Ok(())
}
