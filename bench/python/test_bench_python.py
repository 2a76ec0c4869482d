"""Timing of the uwml Python API: `step()` with numpy in/out, the low-overhead step variant if the
binding has one, `simulate` (paper-sim 100 s) and `simulate_batch` on 1 and 2 threads.

These are benchmarks, not tests: nothing asserts a time. bench/run_all.py reads the medians from
pytest-benchmark's JSON and compares them with the issue's targets in BENCHMARKS.md. Inputs are
fixed numpy arrays built once, as in a user's loop (building them per call would time numpy).
"""

from __future__ import annotations

import os
import resource
import time

import numpy as np
import pytest

uwml = pytest.importorskip("uwml")

Q = np.array([0.2942, 0.3670, -0.2803])
DQ = np.array([0.01, 0.12, -0.05])
Q_REF = Q + 1e-4
DQ_REF = DQ + 1e-3
DDQ_REF = np.array([0.3, -0.2, 0.4])

QUICK = os.environ.get("UWML_BENCH_QUICK", "") not in ("", "0")


def _note_load(benchmark) -> None:
    """The 1/5/15-minute load beside a nanosecond timing: on a shared machine it says how far
    the median is from a quiet one."""
    benchmark.extra_info["load_before"] = [round(x, 2) for x in os.getloadavg()]


def _controller():
    if not hasattr(uwml, "AstSmcEso"):
        pytest.skip("uwml.AstSmcEso not in this build of the extension")
    return uwml.AstSmcEso()


def test_step_numpy(benchmark):
    ctrl = _controller()
    tau = ctrl.step(Q, DQ, Q_REF, DQ_REF, DDQ_REF)
    assert tau.shape == (3,) and np.all(np.isfinite(tau))
    benchmark.extra_info["call"] = "AstSmcEso().step(q, dq, q_ref, dq_ref, ddq_ref) -> ndarray (3,)"
    _note_load(benchmark)
    benchmark(ctrl.step, Q, DQ, Q_REF, DQ_REF, DDQ_REF)


def test_step_into(benchmark):
    """Low-overhead variant 1: the torque written into a caller's array (no allocation)."""
    ctrl = _controller()
    if not hasattr(ctrl, "step_into"):
        pytest.skip("no step_into in this build")
    out = np.empty(3)
    ctrl.step_into(out, Q, DQ, Q_REF, DQ_REF, DDQ_REF)
    assert np.all(np.isfinite(out))
    benchmark.extra_info["call"] = "step_into(out, q, dq, q_ref, dq_ref, ddq_ref), float64 arrays"
    _note_load(benchmark)
    benchmark(ctrl.step_into, out, Q, DQ, Q_REF, DQ_REF, DDQ_REF)


def test_step_tuple(benchmark):
    """Low-overhead variant 2: tuples of floats in, a tuple out (no numpy at all)."""
    ctrl = _controller()
    if not hasattr(ctrl, "step_tuple"):
        pytest.skip("no step_tuple in this build")
    args = tuple(tuple(float(x) for x in v) for v in (Q, DQ, Q_REF, DQ_REF, DDQ_REF))
    tau = ctrl.step_tuple(*args)
    assert len(tau) == 3 and all(np.isfinite(tau))
    benchmark.extra_info["call"] = "step_tuple(q, dq, q_ref, dq_ref, ddq_ref), tuples of 3 floats"
    _note_load(benchmark)
    benchmark(ctrl.step_tuple, *args)


def test_simulate_paper_sim(benchmark):
    if not hasattr(uwml, "simulate"):
        pytest.skip("uwml.simulate not in this build")
    duration = 20.0 if QUICK else 100.0
    benchmark.extra_info["duration_s"] = duration
    res = benchmark.pedantic(
        uwml.simulate,
        args=(uwml.AstSmcEso(), "paper-sim"),
        kwargs={"duration": duration},
        rounds=1 if QUICK else 3,
        iterations=1,
    )
    assert len(res.t) == round(duration / 1e-3)


def _batch(threads: int, benchmark) -> None:
    if not hasattr(uwml, "simulate_batch"):
        pytest.skip("uwml.simulate_batch not in this build")
    n_runs, duration = (4, 5.0) if QUICK else (4, 25.0)
    runs = [{"scenario": "paper-sim", "duration": duration, "seed": i} for i in range(n_runs)]
    benchmark.extra_info.update({"runs": n_runs, "duration_s": duration, "threads": threads})
    out = benchmark.pedantic(
        uwml.simulate_batch,
        args=(runs,),
        kwargs={"record": False, "progress": False, "threads": threads},
        rounds=1 if QUICK else 3,
        iterations=1,
    )
    assert len(out) == n_runs
    # CPU seconds per wall second of one more batch: ≈ the thread count when the threads really
    # run in parallel, whatever the other processes on the machine do to the wall time.
    r0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
    uwml.simulate_batch(runs, record=False, progress=False, threads=threads)
    r1, t1 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    benchmark.extra_info["cpu_per_wall"] = round(cpu / (t1 - t0), 2)
    benchmark.extra_info["load_before"] = [round(x, 2) for x in os.getloadavg()]


def test_simulate_batch_1_thread(benchmark):
    _batch(1, benchmark)


def test_simulate_batch_2_threads(benchmark):
    _batch(2, benchmark)
