//! Watching runs from the calling thread: Ctrl-C (Python's signal flag, read with the GIL while
//! the runs hold none) stops them through `uwml_sim::sim::CancelScope`, and the progress bar of
//! `simulate_batch` counts the simulated seconds they report.
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

use pyo3::prelude::*;
use uwml_sim::sim::CancelScope;

use crate::batch::{run_guarded, RunOut, RunSpec};

/// Simulated time of `steps` periods of `h` seconds [µs].
pub(crate) fn sim_us(steps: u64, h: f64) -> u64 {
    (steps as f64 * h * 1e6).round() as u64
}

/// Steps between two updates of a batch's shared progress counter (a relaxed atomic add each
/// 1000 steps costs nothing against the 1000 closed-loop steps).
pub(crate) const PROGRESS_EVERY: u64 = 1000;

/// [`run_guarded`] on a worker thread while the calling thread (holding no GIL) watches for
/// Ctrl-C: a signal stops the run within `CANCEL_EVERY` steps and is returned as the error
/// (`KeyboardInterrupt`), so one long `simulate()` is as interruptible as a batch. The caller
/// must have released the GIL (`py.detach`).
pub(crate) fn run_watched(spec: &RunSpec, record: bool) -> Result<RunOut, PyErr> {
    let cancel = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel::<RunOut>();
    std::thread::scope(|scope| {
        let flag = cancel.clone();
        scope.spawn(move || {
            let _scope = CancelScope::enter(flag);
            // The receiver lives until the scope ends: a send cannot fail before that.
            let _ = tx.send(run_guarded(spec, record, None));
        });
        let mut interrupted = None;
        loop {
            // Returns as soon as the run ends; otherwise looks at the signals every 50 ms.
            match rx.recv_timeout(Duration::from_millis(50)) {
                Ok(out) => {
                    return match interrupted {
                        Some(e) => Err(e),
                        None => Ok(out),
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if interrupted.is_none() {
                        if let Err(e) = Python::attach(|py| py.check_signals()) {
                            cancel.store(true, Ordering::Relaxed);
                            interrupted = Some(e);
                        }
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(pyo3::exceptions::PyRuntimeError::new_err(
                        "internal error (a bug, please report it): the run's thread ended \
                         without a result",
                    ))
                }
            }
        }
    })
}

/// One line of progress: the share done (simulated seconds of the total when `total_us` > 0,
/// else finished runs), the wall time so far and the remaining time at the rate so far.
pub(crate) fn draw_progress(
    done: usize,
    n: usize,
    sim_us: u64,
    total_us: u64,
    elapsed: Duration,
    tty: bool,
) {
    let width = 30;
    let frac = if total_us == 0 {
        done as f64 / n.max(1) as f64
    } else {
        sim_us as f64 / total_us as f64
    };
    let filled = ((width as f64 * frac) as usize).min(width);
    let bar: String = "#".repeat(filled) + &"-".repeat(width - filled);
    let wall = elapsed.as_secs_f64();
    let eta = if done >= n {
        String::new()
    } else if frac > 0.0 {
        format!(", ETA {:.0} s", wall * (1.0 - frac) / frac)
    } else {
        ", ETA ?".to_string()
    };
    let mut err = std::io::stderr();
    let _ = write!(
        err,
        "{}simulate_batch [{bar}] {:.0}/{:.0} s simulated, {done}/{n} runs, {wall:.1} s{eta}{}",
        if tty { "\r" } else { "" },
        sim_us as f64 * 1e-6,
        total_us as f64 * 1e-6,
        if tty { "\x1b[K" } else { "\n" }
    );
    let _ = err.flush();
}
