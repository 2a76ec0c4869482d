//! The controller names, from the one table in the core (`uwml_core::control::ControllerKind`),
//! so the Python package never spells them itself.

use pyo3::prelude::*;
use uwml_core::control::ControllerKind;

/// `(name, label)` of every controller, in the core's order: the name is what configuration
/// files and `simulate_batch` run dicts use (`"astsmc-eso"`), the label what reports print
/// (`"ASTSMC-ESO"`).
#[pyfunction]
fn controller_kinds() -> Vec<(&'static str, &'static str)> {
    ControllerKind::ALL
        .iter()
        .map(|k| (k.name(), k.label()))
        .collect()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(controller_kinds, m)?)?;
    Ok(())
}
