"""uwml.simulate (docs/scenarios.md, docs/api.md): the paper-sim bounds, the SimResult arrays and
metrics (recomputed here from the arrays), scenario run options, errors, and the GIL release."""

from __future__ import annotations

import sys
import threading

import numpy as np
import pytest

import uwml


def _a(x: np.ndarray | None) -> np.ndarray:
    """A recorded array (simulate records by default; None only with record=False)."""
    assert x is not None
    return x


@pytest.fixture(scope="module")
def paper_sim() -> uwml.SimResult:
    c = uwml.AstSmcEso(uwml.AstSmcEsoParams.table3().replace(observer_init="zero"))
    return uwml.simulate(c, scenario="paper-sim")


def test_paper_sim_accuracy(paper_sim: uwml.SimResult) -> None:
    r = paper_sim
    w = (_a(r.t) >= 2.0) & (_a(r.t) <= 100.0)
    joint = np.abs(_a(r.q_ref) - _a(r.q))[w].max(axis=0)
    foot_mm = 1e3 * np.abs(_a(r.foot_ref) - _a(r.foot))[w].max(axis=0)
    assert np.all(joint <= 1e-5), joint
    assert np.all(foot_mm <= 1e-2), foot_mm
    # the independent reference figures of docs/scenarios.md: ≈ 6.6e-6 rad, ≈ 6.5e-3 mm, peak |τ2| ≈ 2.2e4 N·m at the start
    assert joint.max() == pytest.approx(6.6e-6, rel=0.1)
    assert foot_mm.max() == pytest.approx(6.5e-3, rel=0.1)
    assert np.abs(_a(r.tau)[:, 1]).max() == pytest.approx(2.2e4, rel=0.05)
    assert np.argmax(np.abs(_a(r.tau)[:, 1])) < 100


def test_result_arrays(paper_sim: uwml.SimResult) -> None:
    r = paper_sim
    n = 100_000
    assert len(r) == n and _a(r.t).shape == (n,)
    for name in ("q", "dq", "q_ref", "tau", "foot", "foot_ref", "x3_hat", "L"):
        assert getattr(r, name).shape == (n, 3), name
    np.testing.assert_allclose(_a(r.t)[:3], [0.0, 1e-3, 2e-3])
    np.testing.assert_allclose(_a(r.q)[0], [0.294, 0.158, -0.105])
    np.testing.assert_array_equal(_a(r.dq)[0], np.zeros(3))
    # observer_init="zero" (imposed by the scenario): x̂3 = 0 at k = 0
    np.testing.assert_array_equal(_a(r.x3_hat)[0], np.zeros(3))
    assert np.all(_a(r.L) >= 0.1)  # the floor ε
    leg = uwml.LegModel()
    np.testing.assert_allclose(_a(r.foot)[12345], leg.fk(_a(r.q)[12345]), atol=1e-15)
    # the path starts 135 mm above the initial foot position
    assert np.linalg.norm(_a(r.foot_ref)[0] - _a(r.foot)[0]) == pytest.approx(0.135, abs=2e-3)


def test_metrics_match_the_arrays(paper_sim: uwml.SimResult) -> None:
    r = paper_sim
    w = (_a(r.t) >= 2.0) & (_a(r.t) <= 100.0)
    e = 1e3 * np.abs(_a(r.foot_ref) - _a(r.foot))[w]
    m = r.metrics()
    assert set(m) == {"Me", "mu_e", "sigma_e"}
    np.testing.assert_allclose(m["Me"], e.max(axis=0), rtol=1e-12)
    np.testing.assert_allclose(m["mu_e"], e.mean(axis=0), rtol=1e-9)
    np.testing.assert_allclose(m["sigma_e"], e.std(axis=0), rtol=1e-7)
    wins = r.window_metrics()
    assert [(x["t0"], x["t1"]) for x in wins] == [
        (2, 100),
        (2, 20),
        (20, 40),
        (40, 60),
        (60, 80),
        (80, 100),
    ]
    for x in wins:
        sel = (_a(r.t) >= x["t0"]) & (_a(r.t) <= x["t1"])
        np.testing.assert_allclose(
            x["joint_err_max"], np.abs(_a(r.q_ref) - _a(r.q))[sel].max(axis=0), rtol=1e-12
        )
        np.testing.assert_allclose(x["tau_peak"], np.abs(_a(r.tau))[sel].max(axis=0), rtol=1e-12)


def test_scenario_imposes_run_options_but_keeps_gains() -> None:
    # a measured-init, limited, delayed controller still runs paper-sim as the scenario says
    p = uwml.AstSmcEsoParams.table3().replace(
        observer_init="measured", tau_max=[1.0, 1.0, 1.0], delay_periods=1
    )
    r = uwml.simulate(uwml.AstSmcEso(p), duration=2.5)
    assert np.abs(_a(r.tau)).max() > 1.0  # no limit in paper-sim
    np.testing.assert_array_equal(_a(r.x3_hat)[0], np.zeros(3))  # zero init
    # the caller's gains are kept: a different λ1 changes the run
    r2 = uwml.simulate(uwml.AstSmcEso(p.replace(lambda1=200.0)), duration=2.5)
    assert not np.allclose(_a(r.tau), _a(r2.tau))


@pytest.mark.parametrize("ctor", [uwml.Smc, uwml.Afsmc, uwml.SmcEso])
def test_baselines_and_nan_columns(ctor) -> None:
    r = uwml.simulate(ctor(), duration=3.0)
    assert r.controller == ctor.__name__
    assert np.all(np.isnan(_a(r.L)))
    if ctor is uwml.SmcEso:
        assert np.all(np.isfinite(_a(r.x3_hat)))
    else:
        assert np.all(np.isnan(_a(r.x3_hat)))
    assert np.all(np.isfinite(_a(r.tau)))
    assert np.abs(_a(r.q_ref) - _a(r.q))[_a(r.t) >= 2.0].max() < 1e-3


def test_params_objects_are_accepted_too() -> None:
    a = uwml.simulate(uwml.AstSmcEsoParams.table6(), duration=2.5)
    b = uwml.simulate(uwml.AstSmcEso(uwml.AstSmcEsoParams.table6()), duration=2.5)
    np.testing.assert_array_equal(_a(a.tau), _a(b.tau))
    assert "paper-sim" in uwml.scenarios()


def test_errors() -> None:
    with pytest.raises(ValueError, match="paper-sim"):
        uwml.simulate(uwml.AstSmcEso(), scenario="nope")
    with pytest.raises(ValueError, match="duration"):
        uwml.simulate(uwml.AstSmcEso(), duration=-1.0)
    with pytest.raises(TypeError, match="AstSmcEso"):
        uwml.simulate("not a controller")  # type: ignore[arg-type]


def test_gil_is_released_while_simulating() -> None:
    # With a huge switch interval the interpreter never hands the GIL over on its own, so the
    # main thread can only count while the worker sits in code that released it (the Rust loop).
    started = threading.Event()
    counts = {"ticks": 0, "before": -1, "after": -1}

    def run() -> None:
        started.set()
        counts["before"] = counts["ticks"]
        uwml.simulate(uwml.AstSmcEso(), duration=20.0)
        counts["after"] = counts["ticks"]

    old = sys.getswitchinterval()
    sys.setswitchinterval(100.0)
    try:
        th = threading.Thread(target=run)
        th.start()
        started.wait()
        for _ in range(100_000):
            counts["ticks"] += 1
        th.join()
    finally:
        sys.setswitchinterval(old)
    assert counts["after"] > counts["before"], counts


def test_unknown_effect_in_a_scenario_file_names_the_file_and_the_effect(tmp_path) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(
        '[scenario]\nbase = "paper-experiment"\neffects = ["delay", "bogus"]\nduration_s = 1.0\n'
    )
    with pytest.raises(ValueError) as e:
        uwml.simulate(uwml.AstSmcEso(uwml.AstSmcEsoParams.table6()), scenario=str(f))
    msg = str(e.value)
    assert str(f) in msg and '"bogus"' in msg and "rotor_inertia" in msg, msg
