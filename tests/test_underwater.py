"""Fitting the parametric seal/oil models to bench CSVs; batch determinism; bench file access."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uwml import fit

DEFAULT_SEAL = dict(
    tc0=2.0, kp=0.3, ts_ratio=1.5, w_stribeck=0.02, w_eps=0.01, bf0=1.0, alpha_p=0.017
)


def _grid():
    v = np.concatenate([-np.geomspace(1e-3, 0.6, 30)[::-1], np.geomspace(1e-3, 0.6, 30)])
    p = np.array([0.1, 5.0, 10.0, 15.0, 20.0])
    vv, pp = np.meshgrid(v, p)
    return vv.ravel(), pp.ravel()


def test_fit_seal_recovers_the_defaults_from_noisy_synthetic_bench(tmp_path):
    v, p = _grid()
    rng = np.random.default_rng(1)
    tau = fit.seal_torque(v, p, **DEFAULT_SEAL) + rng.normal(0, 0.02, v.shape)
    csv = tmp_path / "seal.csv"
    np.savetxt(
        csv,
        np.column_stack([v, p, tau]),
        delimiter=",",
        header="speed_rad_s,pressure_mpa,torque_nm",
        comments="",
    )
    r = fit.fit_bench_csv(csv, "seal")
    assert r["rms_nm"] < 0.03
    assert r["tc0"] == pytest.approx(2.0, rel=0.05)
    assert r["kp"] == pytest.approx(0.3, rel=0.05)
    assert r["bf0"] == pytest.approx(1.0, rel=0.1)
    assert r["ts_ratio"] == pytest.approx(1.5, abs=0.15)
    assert r["alpha_p"] == pytest.approx(0.017, abs=0.005)


def test_fit_oil_recovers_pressure_and_temperature_dependence(tmp_path):
    v, p = _grid()
    t = np.where(np.arange(v.size) % 2 == 0, 2.0, 20.0)
    k = 160.0**2 * 1.8e-2 * 0.12
    rng = np.random.default_rng(2)
    tau = fit.oil_torque(v, p, t, k, 0.017, 0.077) * (1 + rng.normal(0, 0.01, v.shape))
    csv = tmp_path / "oil.csv"
    np.savetxt(
        csv,
        np.column_stack([v, p, t, tau]),
        delimiter=",",
        header="speed_rad_s,pressure_mpa,temperature_c,torque_nm",
        comments="",
    )
    r = fit.fit_bench_csv(csv, "oil")
    assert r["mu_ref"] == pytest.approx(0.12, rel=0.02)
    assert r["alpha_p"] == pytest.approx(0.017, abs=1e-3)
    assert r["b_temp"] == pytest.approx(0.077, abs=2e-3)


def test_bad_csv_is_reported_with_line_and_column(tmp_path):
    csv = tmp_path / "bad.csv"
    csv.write_text("speed_rad_s,pressure_mpa,torque_nm\n0.1,10,abc\n")
    with pytest.raises(ValueError, match="line 2, column 'torque_nm'"):
        fit.read_bench_csv(csv)
    csv.write_text("speed,pressure_mpa,torque_nm\n0.1,10,1\n")
    with pytest.raises(ValueError, match="missing column"):
        fit.read_bench_csv(csv)
    with pytest.raises(ValueError, match="model"):
        fit.fit_bench_csv(tmp_path / "bad.csv", "gear")


@settings(max_examples=25, deadline=None)
@given(scale=st.floats(0.5, 2.0), alpha=st.floats(0.0, 0.04))
def test_fit_oil_is_exact_on_noise_free_data(scale, alpha):
    v, p = _grid()
    k = 66.0 * scale
    tau = fit.oil_torque(v, p, np.full_like(v, 2.0), k, alpha, 0.0)
    r = fit.fit_oil(v, p, tau)
    assert r["coefficient_nms_per_rad"] == pytest.approx(k, rel=1e-9)
    assert r["alpha_p"] == pytest.approx(alpha, abs=1e-9)
    assert r["rms_nm"] < 1e-9


def _batch():
    import uwml

    return uwml.simulate_batch


def test_simulate_batch_same_seed_same_numbers_and_errors_named():
    simulate_batch = _batch()
    runs = [
        {
            "controller": "SMC",
            "scenario": "paper-experiment",
            "duration": 9.0,
            "seed": s,
            "label": s,
        }
        for s in (1, 1, 2)
    ]
    out = simulate_batch(runs, progress=False, record=False)
    assert [o["label"] for o in out] == [1, 1, 2]
    a, b, c = (o["metrics"]["Me"] for o in out)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    with pytest.raises(ValueError, match="controller"):
        simulate_batch([{"controller": "PID"}], progress=False)
    with pytest.raises(ValueError, match="effects"):
        simulate_batch([{"scenario": "paper-experiment", "effects": ["gremlins"]}], progress=False)
    with pytest.raises(ValueError, match="no bench"):
        simulate_batch([{"scenario": "paper-sim", "effects": ["delay"]}], progress=False)


def test_custom_scenario_from_toml(tmp_path):
    simulate_batch = _batch()
    f = tmp_path / "s.toml"
    f.write_text(
        '[scenario]\nbase = "paper-experiment"\nduration_s = 9.0\n'
        'metrics_window_s = [8.0, 9.0]\neffects = ["delay"]\n'
    )
    (o,) = simulate_batch([{"controller": "SMC", "scenario": str(f)}], progress=False, record=True)
    assert o["metrics_window"] == (8.0, 9.0)
    assert o["t"].shape == (9000,)
    # One period of delay only: the applied torque is the previous command.
    assert np.array_equal(o["tau_applied"][1:], o["tau"][:-1])
    f.write_text('[scenario]\nbase = "paper-sim"\nbogus = 1\n')
    with pytest.raises(ValueError, match="unknown key"):
        simulate_batch([{"scenario": str(f)}], progress=False)


def test_committed_bench_file_is_the_compiled_one():
    from pathlib import Path

    import uwml

    root = Path(__file__).resolve().parents[1]
    text = (root / "scenarios" / "paper-experiment.bench.toml").read_text()
    assert uwml.paper_experiment_bench_toml() == text
    b = uwml.read_bench(str(root / "scenarios" / "paper-experiment.bench.toml"))
    assert b["joint_torque_limit_nm"] == pytest.approx(384.0)


_finite = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    q=st.lists(st.floats(-3.2, 3.2), min_size=3, max_size=3),
    dq=st.lists(_finite, min_size=3, max_size=3),
    p=st.floats(0.0, 120.0),
    t=st.floats(-5.0, 80.0),
)
def test_bounded_inputs_give_finite_bounded_torques(q, dq, p, t):
    import uwml

    r = uwml.underwater_terms(np.array(q), np.array(dq), p, t)
    for k in ("drag", "buoyancy", "seal", "oil"):
        assert r[k].shape == (3,) and np.all(np.isfinite(r[k]))
    dq = np.array(dq)
    # Buoyancy ≤ total buoyant force × reach; seal ≤ breakaway + viscous; both dissipative.
    assert np.max(np.abs(r["buoyancy"])) <= 118.1 * 1.51
    tc = 2.0 + 0.3 * p
    assert np.all(np.abs(r["seal"]) <= 1.5 * tc + np.exp(0.017 * p) * np.abs(dq) + 1e-9)
    assert np.all(r["seal"] * dq >= 0) and np.all(r["oil"] * dq >= 0)
    ma = r["added_mass"]
    assert np.allclose(ma, ma.T) and np.min(np.linalg.eigvalsh(ma)) >= -1e-9


@settings(max_examples=200, deadline=None)
@given(tau=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=3, max_size=3))
def test_drive_output_is_finite_on_the_grid_and_within_the_limit(tau):
    import uwml

    out = uwml.bench_drive_apply(tau)
    assert np.all(np.isfinite(out)) and np.all(np.abs(out) <= 384.0)
    steps = out / 0.192
    assert np.allclose(steps, np.round(steps), atol=1e-6)


@settings(max_examples=5, deadline=None)
@given(seed=st.integers(0, 2**63 - 1))
def test_same_seed_gives_identical_runs(seed):
    simulate_batch = _batch()
    run = {
        "controller": "ASTSMC-ESO",
        "gains": "table6",
        "scenario": "paper-experiment",
        "duration": 8.3,
        "seed": seed,
    }
    a, b = simulate_batch([run, run], progress=False, record=True)
    for k in ("q", "dq", "tau", "tau_applied", "x3_hat"):
        assert np.array_equal(a[k], b[k])


def test_simulate_accepts_a_scenario_file(tmp_path):
    import uwml

    f = tmp_path / "uw.toml"
    f.write_text('[scenario]\nbase = "paper-sim-uw"\nduration_s = 2.5\n')
    r = uwml.simulate(uwml.AstSmcEso(), str(f))
    assert len(r) == 2500
    with pytest.raises(ValueError, match="scenario file"):
        uwml.simulate(uwml.AstSmcEso(), str(tmp_path / "missing.toml"))


def test_simulate_batch_sweeps_parameter_sets_and_matches_simulate():
    import uwml

    base = uwml.AstSmcEsoParams.table3()
    sets = [base, base.replace(omega0=40.0)]
    out = uwml.simulate_batch(
        [{"controller": p, "scenario": "paper-sim-uw", "duration": 2.5} for p in sets],
        progress=False,
        record=True,
    )
    assert out[0]["controller"] == "ASTSMC-ESO"
    assert not np.array_equal(out[0]["x3_hat"], out[1]["x3_hat"])
    single = uwml.simulate(uwml.AstSmcEso(base), "paper-sim-uw", duration=2.5)
    assert single.q is not None and np.array_equal(single.q, out[0]["q"])
    assert np.array_equal(single.metrics()["Me"], out[0]["metrics"]["Me"])
    with pytest.raises(ValueError, match="gains"):
        uwml.simulate_batch([{"controller": base, "gains": "table6"}], progress=False)
