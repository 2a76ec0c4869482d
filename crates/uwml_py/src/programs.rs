//! The Rust programs of uwml (`vcan`, `plant`, `rt`), linked into the extension module so the
//! `uwml` command reaches them without locating binaries (maturin cannot ship a binary and a
//! PyO3 module in one wheel). Each program is a library function
//! `cli_main(args: &[String]) -> i32` of its crate, also built as a standalone binary
//! (`uwml-vcan`, `uwml-plant`, `uwml-rt`) for deployment. See docs/architecture.md.
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Names of the programs `run_program` knows, in the order `uwml --help` lists them: the
/// deployment programs are Linux-only (feature `programs`, see Cargo.toml).
#[cfg(all(feature = "programs", target_os = "linux"))]
const PROGRAMS: &[&str] = &["vcan", "plant", "rt"];
#[cfg(not(all(feature = "programs", target_os = "linux")))]
const PROGRAMS: &[&str] = &[];

#[cfg(all(feature = "programs", target_os = "linux"))]
fn dispatch(name: &str, args: &[String]) -> Option<i32> {
    // Each program crate adds its arm here: `"vcan" => Some(uwml_vcan::hub::cli_main(args)),`
    match name {
        "vcan" => Some(uwml_vcan::hub::cli_main(args)),
        "plant" => Some(uwml_firmware_sim::cli_main(args)),
        "rt" => Some(uwml_rt::cli_main(args)),
        _ => None,
    }
}

#[cfg(not(all(feature = "programs", target_os = "linux")))]
fn dispatch(_name: &str, _args: &[String]) -> Option<i32> {
    None
}

/// Exit code of a program stopped by a signal before it started: 128 + SIGINT, as a shell
/// reports a process ended by Ctrl-C (nothing ran, so no report and no braked stop are due).
const EXIT_INTERRUPTED_BEFORE_START: i32 = 130;

/// Run the Rust program `name` with `args` (without the program name); returns its exit code.
/// The GIL is released while it runs; SIGINT/SIGTERM are handled by the program itself.
#[pyfunction]
fn run_program(py: Python<'_>, name: &str, args: Vec<String>) -> PyResult<i32> {
    // A SIGINT/SIGTERM that came while Python started up or parsed `uwml`'s arguments sits in
    // Python's pending signals (its handler only sets a flag): the program's own handler is not
    // installed yet and would never see it, so the leg would run the whole job. Honour it here,
    // before anything starts: exit as the shell reports a SIGINT (130).
    if let Err(e) = py.check_signals() {
        if e.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py) && !PROGRAMS.is_empty() {
            eprintln!("uwml {name}: interrupted before it started; nothing ran");
            return Ok(EXIT_INTERRUPTED_BEFORE_START);
        }
        return Err(e);
    }
    let name_owned = name.to_string();
    let code = py.detach(move || dispatch(&name_owned, &args));
    // The program handles SIGINT itself (clean stop, stats printed), but the signal also reached
    // Python's own handler, which queued a KeyboardInterrupt; drop that one so a clean stop exits
    // with the program's code instead of a traceback. Any other pending exception propagates.
    if let Err(e) = py.check_signals() {
        if !e.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py) {
            return Err(e);
        }
    }
    code.ok_or_else(|| {
        if PROGRAMS.is_empty() {
            PyValueError::new_err(format!(
                "program {name:?}: this build of uwml has no deployment programs (they need \
                 Linux and the extension's `programs` feature); the simulation API works"
            ))
        } else {
            PyValueError::new_err(format!(
                "program: unknown program {name:?}; known: {}",
                PROGRAMS.join(", ")
            ))
        }
    })
}

/// The names of the linked programs.
#[pyfunction]
fn programs() -> Vec<&'static str> {
    PROGRAMS.to_vec()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_program, m)?)?;
    m.add_function(wrap_pyfunction!(programs, m)?)?;
    Ok(())
}
