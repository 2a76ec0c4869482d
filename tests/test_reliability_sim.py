"""Reliability of the simulation API (docs/api.md, "simulate and simulate_batch"): typed results
shared by simulate and simulate_batch, on_error, record=False, Ctrl-C, bounded work, empty and
cut-short metrics windows, the bench's control period, and clean CLI errors."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import uwml

ROOT = Path(__file__).resolve().parents[1]


def _diverging() -> uwml.AstSmcEsoParams:
    # A period far too long for ω0 = 60: the discrete observer is unstable and the loop
    # diverges within the run.
    return uwml.AstSmcEsoParams.table3().replace(h=0.05)


# --- typed results, record=False, on_error ----------------------------------------------------


def test_batch_returns_simresults_with_the_same_fields_as_simulate() -> None:
    run = {"controller": "SMC", "scenario": "paper-experiment", "duration": 9.0, "seed": 3}
    (b,) = uwml.simulate_batch([run], progress=False, record=True)
    s = uwml.simulate(uwml.Smc(), "paper-experiment", duration=9.0, seed=3)
    assert isinstance(b, uwml.SimResult) and isinstance(s, uwml.SimResult)
    for name in ("t", "q", "dq", "tau", "tau_applied", "x3_hat", "x3_true", "L"):
        assert np.array_equal(getattr(b, name), getattr(s, name), equal_nan=True), name
    assert b.effects == s.effects == list(uwml.bench_effects())
    assert b.error is None and s.error is None
    assert b.seed == s.seed == 3 and not b.perturbed
    assert b.tau_saturated_fraction == s.tau_saturated_fraction
    assert b.chattering_rms == s.chattering_rms
    assert np.array_equal(b.metrics()["Me"], s.metrics()["Me"])


def test_batch_default_records_metrics_only() -> None:
    run = {"controller": "SMC", "scenario": "paper-experiment", "duration": 9.0, "seed": 1}
    (lean,) = uwml.simulate_batch([run], progress=False)
    (full,) = uwml.simulate_batch([run], progress=False, record=True)
    assert lean.t is None and lean.tau_applied is None and lean.x3_true is None
    assert full.t is not None and full.t.shape == (9000,)
    for k in ("Me", "mu_e", "sigma_e"):
        assert np.array_equal(lean.metrics()[k], full.metrics()[k])
    assert lean.chattering_rms == full.chattering_rms
    assert lean.tau_saturated_fraction == full.tau_saturated_fraction
    lean_sim = uwml.simulate(uwml.Smc(), "paper-experiment", duration=9.0, seed=1, record=False)
    assert lean_sim.q is None
    assert np.array_equal(lean_sim.metrics()["Me"], full.metrics()["Me"])


def test_torque_figures_match_the_arrays() -> None:
    run = {"controller": "ASTSMC-ESO", "gains": "table6", "scenario": "paper-experiment"}
    (r,) = uwml.simulate_batch([{**run, "duration": 10.0}], progress=False, record=True)
    assert r.t is not None and r.tau is not None
    t0, t1 = r.window
    keep = (r.t >= t0) & (r.t <= t1)
    limit = uwml.read_bench(str(ROOT / "scenarios" / "paper-experiment.bench.toml"))[
        "joint_torque_limit_nm"
    ]
    sat = np.mean(np.any(np.abs(r.tau[keep]) >= limit * (1 - 1e-12), axis=1))
    assert r.tau_saturated_fraction == pytest.approx(sat, abs=1e-15)
    k = np.flatnonzero(keep)
    d = r.tau[k] - r.tau[k - 1]
    assert r.chattering_rms == pytest.approx(np.sqrt(np.mean(d**2)), rel=1e-9)
    # No limit in paper-sim: never saturated.
    s = uwml.simulate(uwml.Smc(), "paper-sim", duration=3.0, record=False)
    assert s.tau_saturated_fraction == 0.0


def test_on_error_nan_keeps_the_good_runs() -> None:
    runs = [
        {"controller": "SMC", "scenario": "paper-sim", "duration": 3.0},
        {"controller": _diverging(), "scenario": "paper-sim", "duration": 20.0},
        {"controller": "SMC", "scenario": "paper-sim", "duration": 3.0, "seed": 2},
    ]
    out = uwml.simulate_batch(runs, progress=False, on_error="nan")
    assert [r.error is None for r in out] == [True, False, True]
    assert isinstance(out[1].error, str) and "diverged" in out[1].error
    assert np.all(np.isnan(out[1].metrics()["mu_e"]))
    assert np.isnan(out[1].chattering_rms)
    assert np.all(np.isfinite(out[0].metrics()["mu_e"]))
    with pytest.raises(RuntimeError, match="diverged"):
        uwml.simulate_batch(runs, progress=False)
    with pytest.raises(ValueError, match="on_error"):
        uwml.simulate_batch(runs, progress=False, on_error="ignore")  # type: ignore[arg-type]


def test_params_key_and_threads_capped() -> None:
    base = {"scenario": "paper-sim", "duration": 2.5}
    runs = [{**base, "params": uwml.SmcParams.table6()}] * 3
    start = time.perf_counter()
    a = uwml.simulate_batch(runs, progress=False, threads=10**6)
    # Capped at the CPU count: no million OS threads (that took seconds and gigabytes).
    assert time.perf_counter() - start < 30
    b = uwml.simulate_batch(runs, progress=False, threads=1)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.metrics()["Me"], y.metrics()["Me"])


def _seconds_to_stop(call: str, wait_s: float) -> float:
    """Run ``call`` (Python statements using ``uwml``) in a fresh interpreter, send it SIGINT
    after ``wait_s`` seconds and return how long it took to reach ``except KeyboardInterrupt``
    (the child prints perf_counter there; CLOCK_MONOTONIC is shared between processes)."""
    script = (
        "import sys, time, uwml\n"
        'print("ready", flush=True)\n'
        "try:\n"
        + textwrap.indent(textwrap.dedent(call).strip(), "    ")
        + "\nexcept KeyboardInterrupt:\n"
        '    print("interrupted", time.perf_counter(), flush=True)\n'
        "    sys.exit(7)\n"
        'print("finished", flush=True)\n'
    )
    p = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert p.stdout is not None
    assert p.stdout.readline().strip() == "ready"
    time.sleep(wait_s)
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 7, (out, err)
    assert "PanicException" not in err
    return float(out.split()[1]) - sent


def test_ctrl_c_stops_a_batch_promptly() -> None:
    took = _seconds_to_stop(
        """
        runs = [{"controller": "SMC", "scenario": "paper-sim", "duration": 20.0}] * 400
        uwml.simulate_batch(runs, progress=False, threads=1)
        """,
        0.5,
    )
    # One paper-sim run of 20 s is ~0.05 s; the batch stops between runs at the latest.
    assert took < 0.5, took


@pytest.mark.parametrize(
    "call",
    [
        'uwml.simulate(uwml.AstSmcEso(), "paper-experiment", duration=1e4, record=False)',
        'uwml.simulate_batch([{"controller": uwml.AstSmcEso(), "scenario": "paper-experiment", '
        '"duration": 1e4}], progress=False)',
    ],
    ids=["simulate", "simulate_batch"],
)
def test_ctrl_c_stops_one_long_run(call: str) -> None:
    # One run of 10^4 s (~3 min of work on the bench scenario) stops within its next 1024
    # steps, not at its end, whether it came through simulate() or as a batch of one. The
    # signal is seen within 50 ms, the run within 1024 steps (~20 ms at ~5e4 steps/s);
    # generous for a loaded machine.
    took = _seconds_to_stop(call, 1.0)
    assert took < 1.0, took


# --- bounded work (no abort, no PanicException) -----------------------------------------------


@pytest.mark.parametrize(
    ("ctrl", "kwargs", "match"),
    [
        (uwml.AstSmcEso(), {"duration": 1e6}, "chunks"),
        (uwml.AstSmcEso(), {"duration": 1e6, "record": False}, "chunks"),
        (uwml.AstSmcEso(), {"duration": 2000.0}, "record=False"),
        (uwml.AstSmcEso(uwml.AstSmcEsoParams.table3().replace(h=1e-9)), {}, "chunks"),
        (uwml.AstSmcEso(uwml.AstSmcEsoParams.table3().replace(h=1e-300)), {}, "chunks"),
    ],
)
def test_work_is_bounded_before_the_first_step(
    ctrl: uwml.AstSmcEso, kwargs: dict[str, object], match: str
) -> None:
    start = time.perf_counter()
    with pytest.raises(ValueError, match=match) as e:
        uwml.simulate(ctrl, **kwargs)  # type: ignore[arg-type]
    assert time.perf_counter() - start < 2.0
    msg = str(e.value)
    # No 300-digit decimals.
    assert len(msg) < 400 and "0000000000" not in msg, msg


def test_scenario_file_duration_is_bounded(tmp_path: Path) -> None:
    f = tmp_path / "long.toml"
    f.write_text('[scenario]\nbase = "paper-sim"\nduration_s = 1e6\n')
    with pytest.raises(ValueError, match="chunks"):
        uwml.simulate(uwml.AstSmcEso(), str(f))
    f.write_text('[scenario]\nbase = "paper-sim"\nduration_s = 5000\n')
    with pytest.raises(ValueError, match="record=False"):
        uwml.simulate_batch([{"scenario": str(f)}], progress=False, record=True)


# --- metrics windows --------------------------------------------------------------------------


def test_empty_metrics_window_is_an_error() -> None:
    with pytest.raises(ValueError, match="no sample"):
        uwml.simulate(uwml.Smc(), "paper-sim", duration=1.0)
    with pytest.raises(ValueError, match="no sample"):
        uwml.simulate_batch([{"scenario": "paper-sim", "duration": 1.0}], progress=False)


def test_cut_short_window_is_computed_over_the_run_and_says_so() -> None:
    r = uwml.simulate(uwml.Smc(), "paper-sim", duration=3.0)
    assert r.window_truncated
    assert r.t is not None and r.foot is not None and r.foot_ref is not None
    keep = r.t >= 2.0
    e = 1e3 * np.abs(r.foot_ref - r.foot)[keep]
    np.testing.assert_allclose(r.metrics()["Me"], e.max(axis=0), rtol=1e-12)
    assert np.all(r.metrics()["Me"] > 0)
    # Report windows after the end have no sample: NaN figures, n = 0 (not a perfect 0.0 mm).
    late = [w for w in r.window_metrics() if w["t0"] >= 3.0]
    assert late and all(w["n"] == 0 and np.all(np.isnan(w["Me"])) for w in late)
    full = uwml.simulate(uwml.Smc(), "paper-sim", duration=3.0, record=False)
    assert full.window_truncated


def test_full_run_window_is_not_truncated() -> None:
    r = uwml.simulate(uwml.Smc(), "paper-experiment", record=False)
    assert not r.window_truncated


# --- the bench's period -----------------------------------------------------------------------


def test_bench_period_is_used(tmp_path: Path) -> None:
    text = (ROOT / "scenarios" / "paper-experiment.bench.toml").read_text()
    assert "h_s = 0.001" in text
    f = tmp_path / "slow.bench.toml"
    f.write_text(text.replace("h_s = 0.001", "h_s = 0.002"))
    run = {"controller": "SMC", "scenario": "paper-experiment", "duration": 9.0}
    (r,) = uwml.simulate_batch([{**run, "bench_file": str(f)}], progress=False, record=True)
    assert r.h == 0.002 and len(r) == 4500
    assert r.t is not None and r.t[1] == pytest.approx(0.002)


# --- CLI --------------------------------------------------------------------------------------


@pytest.mark.parametrize("cmd", ["reproduce", "compare"])
def test_out_on_an_existing_file_is_a_clear_error(tmp_path: Path, cmd: str) -> None:
    f = tmp_path / "taken"
    f.write_text("x")
    p = subprocess.run(
        [sys.executable, "-m", "uwml", cmd, "--out", str(f), "--no-progress"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2
    assert "not a directory" in p.stderr and "Traceback" not in p.stderr
    assert f.read_text() == "x"


def test_reproduce_short_duration_never_claims_acceptance_on_an_empty_window(
    tmp_path: Path,
) -> None:
    p = subprocess.run(
        [sys.executable, "-m", "uwml", "reproduce", "--out", str(tmp_path / "o")]
        + ["--duration", "1", "--no-progress"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2, p.stdout + p.stderr
    assert "no sample" in p.stderr and "Traceback" not in p.stderr
    report = tmp_path / "o" / "report.md"
    assert not report.exists() or "Acceptance: met." not in report.read_text()


# --- model uncertainty ------------------------------------------------------------------------

UNCERTAIN_SIM = """
[scenario]
base = "paper-sim"
duration_s = 3.0

[uncertainty.link_mass_factor]
dist = "uniform"
low = 0.8
high = 1.2

[uncertainty.link_inertia_factor]
dist = "lognormal"
mean = 1.0
std = 0.1

[uncertainty.disturbance_amplitude_factor]
dist = "normal"
mean = 1.0
std = 0.2
"""


def test_scenario_uncertainty_lists_the_table(tmp_path: Path) -> None:
    f = tmp_path / "u.toml"
    f.write_text(UNCERTAIN_SIM)
    u = uwml.scenario_uncertainty(str(f))
    assert u == {
        "link_mass_factor": {"dist": "uniform", "low": 0.8, "high": 1.2, "mode": "factor"},
        "link_inertia_factor": {"dist": "lognormal", "mean": 1.0, "std": 0.1, "mode": "factor"},
        "disturbance_amplitude_factor": {
            "dist": "normal",
            "mean": 1.0,
            "std": 0.2,
            "mode": "factor",
        },
    }
    assert uwml.scenario_uncertainty("paper-sim") == {}
    assert "pressure_mpa" in uwml.uncertainty_names()


def test_perturb_draws_one_model_by_seed(tmp_path: Path) -> None:
    f = tmp_path / "u.toml"
    f.write_text(UNCERTAIN_SIM)
    c = uwml.AstSmcEso()
    plain = uwml.simulate(c, "paper-sim", duration=3.0, record=False)
    nominal = uwml.simulate(c, str(f), seed=1, record=False)
    # Without perturb, the table is ignored: the nominal model.
    assert np.array_equal(plain.metrics()["Me"], nominal.metrics()["Me"]) and not nominal.perturbed
    a = uwml.simulate(c, str(f), seed=1, perturb=True, record=False)
    a2 = uwml.simulate(c, str(f), seed=1, perturb=True, record=False)
    b = uwml.simulate(c, str(f), seed=2, perturb=True, record=False)
    assert a.perturbed and a.seed == 1
    assert np.array_equal(a.metrics()["Me"], a2.metrics()["Me"])
    assert not np.array_equal(a.metrics()["Me"], b.metrics()["Me"])
    assert not np.array_equal(a.metrics()["Me"], nominal.metrics()["Me"])
    (batch,) = uwml.simulate_batch(
        [{"controller": c, "scenario": str(f), "seed": 1, "perturb": True}], progress=False
    )
    assert batch.perturbed and np.array_equal(batch.metrics()["Me"], a.metrics()["Me"])


def test_perturb_on_a_bench(tmp_path: Path) -> None:
    f = tmp_path / "b.toml"
    f.write_text(
        '[scenario]\nbase = "paper-experiment"\nduration_s = 9.0\n'
        '[uncertainty.seal_friction_factor]\ndist = "uniform"\nlow = 0.5\nhigh = 1.5\n'
        '[uncertainty.pressure_mpa]\ndist = "uniform"\nlow = 5.0\nhigh = 12.0\n'
        'mode = "absolute"\n'
    )
    run = {"controller": "SMC", "scenario": str(f), "seed": 4}
    plain, pert = uwml.simulate_batch([run, {**run, "perturb": True}], progress=False)
    assert not np.array_equal(plain.metrics()["mu_e"], pert.metrics()["mu_e"])


def test_uncertainty_errors(tmp_path: Path) -> None:
    f = tmp_path / "u.toml"
    with pytest.raises(ValueError, match="no \\[uncertainty\\]"):
        uwml.simulate(uwml.Smc(), "paper-sim", duration=3.0, perturb=True)
    f.write_text('[scenario]\nbase = "paper-sim"\n[uncertainty.gravity]\ndist = "uniform"\n')
    with pytest.raises(ValueError, match="unknown name"):
        uwml.scenario_uncertainty(str(f))
    f.write_text(
        '[scenario]\nbase = "paper-sim"\n'
        '[uncertainty.link_mass_factor]\ndist = "uniform"\nlow = 1.2\nhigh = 0.8\n'
    )
    with pytest.raises(ValueError, match="must be > low"):
        uwml.scenario_uncertainty(str(f))
    f.write_text(
        '[scenario]\nbase = "paper-sim"\nduration_s = 3.0\n'
        '[uncertainty.pressure_mpa]\ndist = "uniform"\nlow = 1.0\nhigh = 2.0\n'
    )
    with pytest.raises(ValueError, match="pressure_mpa"):
        uwml.simulate(uwml.Smc(), str(f), perturb=True)
    (r,) = uwml.simulate_batch(
        [{"scenario": str(f), "perturb": True}], progress=False, on_error="nan"
    )
    assert r.error is not None and "pressure_mpa" in r.error
    f.write_text(
        '[scenario]\nbase = "paper-sim"\nduration_s = 3.0\n'
        '[uncertainty.link_mass_factor]\ndist = "normal"\nmean = -1.0\nstd = 0.01\n'
    )
    with pytest.raises(ValueError, match="physical range"):
        uwml.simulate(uwml.Smc(), str(f), seed=0, perturb=True)


# --- controller inputs outside the physical bounds --------------------------------------------


@pytest.mark.parametrize(
    "ctor", [uwml.AstSmcEso, uwml.SmcEso, uwml.Smc, uwml.Afsmc], ids=lambda c: c.__name__
)
def test_absurd_input_is_refused_and_does_not_poison(ctor: type) -> None:
    a, b = ctor(), ctor()
    q, z = [0.3, 0.2, -0.1], [0.0, 0.0, 0.0]
    qr = [0.31, 0.2, -0.1]
    for c in (a, b):
        c.step_tuple(q, z, qr, z, z)
    with pytest.raises(ValueError, match="dq: .*exceeds the input bound 1000 rad/s") as e:
        a.step_tuple(q, [1e308] * 3, qr, z, z)
    assert "0000000000" not in str(e.value)
    with pytest.raises(ValueError, match="ddq_ref"):
        a.step_tuple(q, z, qr, z, [1e7, 0, 0])
    for _ in range(1000):
        ta, tb = a.step_tuple(q, z, qr, z, z), b.step_tuple(q, z, qr, z, z)
        assert ta == tb and all(np.isfinite(ta))


# --- uwml.fit ---------------------------------------------------------------------------------


def _csv(tmp_path: Path, rows: list[str]) -> Path:
    f = tmp_path / "bench.csv"
    f.write_text("speed_rad_s,pressure_mpa,torque_nm\n" + "\n".join(rows) + "\n")
    return f


def test_fit_rejects_bad_files_and_arguments(tmp_path: Path) -> None:
    from uwml import fit

    good = [f"{0.1 * (k + 1)},10.0,{1.0 + 0.1 * k}" for k in range(10)]
    f = _csv(tmp_path, [*good[:5], good[5] + ",99", *good[6:]])
    with pytest.raises(ValueError, match="line 7: 4 fields, the header has 3"):
        fit.read_bench_csv(f)
    f.write_bytes(b"speed_rad_s,pressure_mpa,torque_nm\n\xff\xfe,1,2\n")
    with pytest.raises(ValueError, match="not UTF-8"):
        fit.read_bench_csv(f)
    f = _csv(tmp_path, [f"0.0,10.0,{k}" for k in range(10)])
    with pytest.raises(ValueError, match="every speed is 0"):
        fit.fit_bench_csv(f, "seal")
    v = np.linspace(0.1, 1.0, 10)
    with pytest.raises(ValueError, match="gear_ratio = 0"):
        fit.fit_oil(v, np.full(10, 10.0), v * 2.0, gear_ratio=0.0)


def test_messages_have_short_numbers() -> None:
    with pytest.raises(ValueError, match=r"duration = 1e300 \[s\]") as e:
        uwml.simulate(uwml.Smc(), duration=1e300)
    assert len(str(e.value)) < 200
    with pytest.raises(ValueError, match="duration = 1e300 s") as e:
        uwml.simulate_batch([{"duration": 1e300}], progress=False)
    assert "NaN" not in str(e.value)


def test_perturb_on_the_underwater_plant(tmp_path: Path) -> None:
    f = tmp_path / "uw.toml"
    f.write_text(
        '[scenario]\nbase = "paper-sim-uw"\nduration_s = 3.0\n'
        '[uncertainty.oil_viscosity_factor]\ndist = "lognormal"\nmean = 1.0\nstd = 0.3\n'
        '[uncertainty.hydro_drag_factor]\ndist = "uniform"\nlow = 0.5\nhigh = 2.0\n'
        '[uncertainty.temperature_c]\ndist = "uniform"\nlow = 0.0\nhigh = 10.0\n'
        'mode = "absolute"\n'
    )
    c = uwml.AstSmcEso()
    plain = uwml.simulate(c, "paper-sim-uw", duration=3.0, record=False)
    nominal = uwml.simulate(c, str(f), record=False)
    pert = uwml.simulate(c, str(f), seed=3, perturb=True, record=False)
    assert np.array_equal(plain.metrics()["Me"], nominal.metrics()["Me"])
    assert not np.array_equal(pert.metrics()["Me"], nominal.metrics()["Me"])
    assert np.all(np.isfinite(pert.metrics()["Me"]))


def test_batch_progress_counts_simulated_seconds(capfd: pytest.CaptureFixture[str]) -> None:
    # The bar counts simulated time (the work), not finished runs; a run that fails early still
    # completes its share, so the last line reads total/total.
    runs = [
        {"controller": "SMC", "scenario": "paper-sim", "seed": 1, "duration": 3.0},
        {"controller": _diverging(), "scenario": "paper-sim", "duration": 5.0},
        {"controller": "SMC", "scenario": "paper-sim", "seed": 2, "duration": 3.0},
    ]
    out = uwml.simulate_batch(runs, progress=True, threads=1, on_error="nan")
    assert out[1].error is not None
    lines = [ln for ln in capfd.readouterr().err.splitlines() if ln.startswith("simulate_batch")]
    assert lines, "no progress line on stderr"
    assert "0/11 s simulated, 0/3 runs" in lines[0]
    assert "11/11 s simulated, 3/3 runs" in lines[-1]
