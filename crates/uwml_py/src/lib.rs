//! Python bindings: the private module `uwml._uwml`, re-exported by `python/uwml/__init__.py`.
//! This is the only crate that depends on pyo3/numpy. Each area registers its classes and
//! functions from its own file.
use pyo3::prelude::*;

mod batch;
mod control;
mod errors;
mod model;
mod names;
mod programs;
mod sim;
mod stepargs;
mod underwater;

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
