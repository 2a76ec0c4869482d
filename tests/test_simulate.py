"""uwml.simulate (docs/scenarios.md, docs/api.md): the paper-sim bounds, the SimResult arrays and
metrics (recomputed here from the arrays), scenario run options, errors, and the GIL release."""

from __future__ import annotations

import sys
import threading

import numpy as np
import pytest

import uwml


@pytest.fixture(scope="module")
def paper_sim() -> uwml.SimResult:
    c = uwml.AstSmcEso(uwml.AstSmcEsoParams.table3().replace(observer_init="zero"))
    return uwml.simulate(c, scenario="paper-sim")


def test_paper_sim_accuracy(paper_sim: uwml.SimResult) -> None:
    r = paper_sim
    w = (r.t >= 2.0) & (r.t <= 100.0)
    joint = np.abs(r.q_ref - r.q)[w].max(axis=0)
    foot_mm = 1e3 * np.abs(r.foot_ref - r.foot)[w].max(axis=0)
    assert np.all(joint <= 1e-5), joint
    assert np.all(foot_mm <= 1e-2), foot_mm
    # the independent reference figures of docs/scenarios.md: ≈ 6.6e-6 rad, ≈ 6.5e-3 mm, peak |τ2| ≈ 2.2e4 N·m at the start
    assert joint.max() == pytest.approx(6.6e-6, rel=0.1)
    assert foot_mm.max() == pytest.approx(6.5e-3, rel=0.1)
    assert np.abs(r.tau[:, 1]).max() == pytest.approx(2.2e4, rel=0.05)
    assert np.argmax(np.abs(r.tau[:, 1])) < 100


def test_result_arrays(paper_sim: uwml.SimResult) -> None:
    r = paper_sim
    n = 100_000
    assert len(r) == n and r.t.shape == (n,)
    for name in ("q", "dq", "q_ref", "tau", "foot", "foot_ref", "x3_hat", "L"):
        assert getattr(r, name).shape == (n, 3), name
    np.testing.assert_allclose(r.t[:3], [0.0, 1e-3, 2e-3])
    np.testing.assert_allclose(r.q[0], [0.294, 0.158, -0.105])
    np.testing.assert_array_equal(r.dq[0], np.zeros(3))
    # observer_init="zero" (imposed by the scenario): x̂3 = 0 at k = 0
    np.testing.assert_array_equal(r.x3_hat[0], np.zeros(3))
    assert np.all(r.L >= 0.1)  # the floor ε
    leg = uwml.LegModel()
    np.testing.assert_allclose(r.foot[12345], leg.fk(r.q[12345]), atol=1e-15)
    # the path starts 135 mm above the initial foot position
    assert np.linalg.norm(r.foot_ref[0] - r.foot[0]) == pytest.approx(0.135, abs=2e-3)


def test_metrics_match_the_arrays(paper_sim: uwml.SimResult) -> None:
    r = paper_sim
    w = (r.t >= 2.0) & (r.t <= 100.0)
    e = 1e3 * np.abs(r.foot_ref - r.foot)[w]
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
        sel = (r.t >= x["t0"]) & (r.t <= x["t1"])
        np.testing.assert_allclose(
            x["joint_err_max"], np.abs(r.q_ref - r.q)[sel].max(axis=0), rtol=1e-12
        )
        np.testing.assert_allclose(x["tau_peak"], np.abs(r.tau)[sel].max(axis=0), rtol=1e-12)


def test_scenario_imposes_run_options_but_keeps_gains() -> None:
    # a measured-init, limited, delayed controller still runs paper-sim as the scenario says
    p = uwml.AstSmcEsoParams.table3().replace(
        observer_init="measured", tau_max=[1.0, 1.0, 1.0], delay_periods=1
    )
    r = uwml.simulate(uwml.AstSmcEso(p), duration=1.0)
    assert np.abs(r.tau).max() > 1.0  # no limit in paper-sim
    np.testing.assert_array_equal(r.x3_hat[0], np.zeros(3))  # zero init
    # the caller's gains are kept: a different λ1 changes the run
    r2 = uwml.simulate(uwml.AstSmcEso(p.replace(lambda1=200.0)), duration=1.0)
    assert not np.allclose(r.tau, r2.tau)


@pytest.mark.parametrize("ctor", [uwml.Smc, uwml.Afsmc, uwml.SmcEso])
def test_baselines_and_nan_columns(ctor) -> None:
    r = uwml.simulate(ctor(), duration=3.0)
    assert r.controller == ctor.__name__
    assert np.all(np.isnan(r.L))
    if ctor is uwml.SmcEso:
        assert np.all(np.isfinite(r.x3_hat))
    else:
        assert np.all(np.isnan(r.x3_hat))
    assert np.all(np.isfinite(r.tau))
    assert np.abs(r.q_ref - r.q)[r.t >= 2.0].max() < 1e-3


def test_params_objects_are_accepted_too() -> None:
    a = uwml.simulate(uwml.AstSmcEsoParams.table6(), duration=0.5)
    b = uwml.simulate(uwml.AstSmcEso(uwml.AstSmcEsoParams.table6()), duration=0.5)
    np.testing.assert_array_equal(a.tau, b.tau)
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
