"""Controllers through the Python API: parameter sets, replace() validation, an independent
numpy re-implementation of ASTSMC-ESO (docs/control.md, docs/discretisation.md) stepped side by side with the Rust one,
the gain validator's findings for Tables 3 and 6, and hypothesis property tests."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Literal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import uwml

LEG = uwml.LegModel()


# ---------------------------------------------------------------- parameter sets
def test_table3_values() -> None:
    p = uwml.AstSmcEsoParams.table3()
    np.testing.assert_array_equal(p.lambda1, [400, 800, 800])
    np.testing.assert_array_equal(p.k10, [12, 20, 4])
    np.testing.assert_array_equal(p.k20, [200, 200, 200])
    np.testing.assert_array_equal(p.alpha0, [6.32, 6.32, 8.94])
    np.testing.assert_array_equal(p.beta0, [5, 5, 10])
    np.testing.assert_array_equal(p.a, [0.86] * 3)
    np.testing.assert_array_equal(p.delta0, [50] * 3)
    assert p.h == 1e-3 and p.omega0 == 60.0
    assert p.observer_init == "measured" and p.delay_periods == 0 and p.tau_max is None


def test_table6_values() -> None:
    p = uwml.AstSmcEsoParams.table6()
    np.testing.assert_array_equal(p.lambda1, [400, 600, 600])
    np.testing.assert_array_equal(p.k20, [100] * 3)
    np.testing.assert_array_equal(p.a, [0.19, 0.19, 0.38])
    np.testing.assert_array_equal(p.gamma, [0.005] * 3)
    s = uwml.SmcParams.table6()
    np.testing.assert_array_equal(s.lambda2, [10, 20, 8])
    np.testing.assert_array_equal(s.lambda_r, [150, 180, 100])
    np.testing.assert_array_equal(s.delta, [0.1] * 3)
    e = uwml.SmcEsoParams.table6()
    np.testing.assert_array_equal(e.lambda_r, s.lambda_r)
    assert e.omega0 == 60.0
    f = uwml.AfsmcParams.table6()
    np.testing.assert_array_equal(f.gamma, [1500] * 3)
    np.testing.assert_allclose(f.widths, [3 * math.pi / 48, 20 * math.pi / 48, 3 * math.pi / 48])


def test_replace_copies_and_validates() -> None:
    p = uwml.AstSmcEsoParams.table3()
    q = p.replace(observer_init="zero", tau_max=[100.0, 500.0, 200.0], delay_periods=1, k20=300)
    assert p.observer_init == "measured" and p.tau_max is None  # the original is unchanged
    assert q.observer_init == "zero" and q.delay_periods == 1
    np.testing.assert_array_equal(q.tau_max, [100, 500, 200])
    np.testing.assert_array_equal(q.k20, [300] * 3)
    assert q.replace(tau_max=None).tau_max is None
    assert q != p and p == uwml.AstSmcEsoParams.table3()


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"k20": [1.0, -2.0, 3.0]}, ["k20", "joint 2", "1/s²", "> 0"]),
        ({"h": 0.0}, ["h", "[s]", "> 0"]),
        ({"h": -1e-3}, ["h", "[s]"]),
        ({"omega0": float("nan")}, ["omega0"]),
        ({"alpha0": [1.0, float("inf"), 1.0]}, ["alpha0"]),
        ({"tau_max": [1.0, 0.0, 1.0]}, ["tau_max", "N·m"]),
        ({"delay_periods": 2}, ["delay_periods", "0 or 1"]),
        ({"observer_init": "warm"}, ["observer_init", "measured", "zero"]),
        ({"lambda1": [1.0, 2.0]}, ["lambda1", "(3,)"]),
    ],
)
def test_bad_values_name_field_and_unit(change: dict[str, object], words: list[str]) -> None:
    with pytest.raises(ValueError) as ei:
        # Wrong values on purpose: the check at run time is what is tested (the stub's types
        # would reject most of them statically).
        uwml.AstSmcEsoParams.table3().replace(**change)  # type: ignore[arg-type]
    for w in words:
        assert w in str(ei.value), (w, str(ei.value))


def test_unknown_field_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="lamda1"):
        uwml.SmcParams.table6().replace(lamda1=3.0)  # type: ignore[call-arg]
    with pytest.raises(TypeError, match="observer_init"):
        # SMC has no observer (mypy says so too: the stub has no such field).
        uwml.SmcParams.table6().replace(observer_init="zero")  # type: ignore[call-arg]
    with pytest.raises(ValueError, match="delta"):
        uwml.SmcParams.table6().replace(delta=0.0)


# ---------------------------------------------------------------- controllers
def test_defaults_and_accessors() -> None:
    assert uwml.AstSmcEso().params == uwml.AstSmcEsoParams.table3()
    assert uwml.Smc().params == uwml.SmcParams.table6()
    assert uwml.Afsmc().params == uwml.AfsmcParams.table6()
    assert uwml.SmcEso().params == uwml.SmcEsoParams.table6()
    c = uwml.AstSmcEso()
    np.testing.assert_array_equal(c.L, [0.5] * 3)
    q = np.array([0.3, 0.2, -0.3])
    tau = c.step(q, np.zeros(3), q + 1e-3, np.zeros(3), np.zeros(3))
    assert tau.shape == (3,) and np.all(np.isfinite(tau))
    assert c.x_hat.shape == (3, 3)
    np.testing.assert_array_equal(c.x_hat[0], q)  # measured init: x̂1 = q
    c.reset()
    np.testing.assert_array_equal(c.x_hat, np.zeros((3, 3)))


def test_step_rejects_bad_inputs_by_name() -> None:
    c = uwml.Smc()
    z = np.zeros(3)
    with pytest.raises(ValueError, match="dq_ref"):
        c.step(z, z, z, [0.0, float("nan"), 0.0], z)
    with pytest.raises(ValueError, match="q_ref"):
        c.step(z, z, np.zeros(4), z, z)


def _sign(x: np.ndarray) -> np.ndarray:
    return np.sign(x)


class NumpyAstSmcEso:
    """Independent re-implementation of docs/control.md and docs/discretisation.md on uwml.LegModel's M, C q̇, G."""

    def __init__(self, p: uwml.AstSmcEsoParams) -> None:
        self.p = p
        self.x = np.zeros((3, 3))
        self.init = False
        self.xi = np.zeros(3)
        self.ueq = np.zeros(3)
        self.l = np.zeros(3)
        self.rho = np.zeros(3)
        self.prev = [np.zeros(3), np.zeros(3)]

    def step(self, q, dq, qr, dqr, ddqr):
        p = self.p
        m = LEG.mass_matrix(q)
        f = LEG.coriolis_vector(q, dq) + LEG.gravity(q)
        tau_a = self.prev[0] if p.delay_periods == 0 else self.prev[1]
        if not self.init:
            self.x = (
                np.zeros((3, 3)) if p.observer_init == "zero" else np.array([q, dq, np.zeros(3)])
            )
            self.init = True
        else:
            w, h = p.omega0, p.h
            e = q - self.x[0]
            a = np.linalg.solve(m, tau_a - f)
            d = np.array([self.x[1] + 3 * w * e, a + self.x[2] + 3 * w * w * e, w**3 * e])
            self.x = self.x + h * d
        e1, e2 = qr - q, dqr - dq
        s = e2 + p.lambda1 * e1
        raw = p.l0 + self.l
        L = np.maximum(raw, p.epsilon)
        delta = L - np.abs(self.ueq) / (p.a * p.beta0) - p.epsilon
        ldot = -(p.rho0 + self.rho) * _sign(delta)
        Ldot = np.where((raw > p.epsilon) | ((raw == p.epsilon) & (ldot > 0)), ldot, 0.0)
        rhodot = np.where(np.abs(delta) > p.delta0, p.gamma * np.abs(delta), 0.0)
        alpha, beta, k1, k2 = np.sqrt(L) * p.alpha0, L * p.beta0, L * p.k10, L * L * p.k20
        v = alpha * np.sqrt(np.abs(s)) * _sign(s) + k1 * s - self.xi + Ldot / L * s
        tau = m @ (ddqr + p.lambda1 * e2 - self.x[2]) + f + m @ v
        self.ueq = self.ueq + p.h * (beta * _sign(s) - self.ueq) / p.t_lp
        self.rho = self.rho + p.h * rhodot
        self.l = self.l + p.h * ldot
        self.xi = self.xi + p.h * (-beta * _sign(s) - k2 * s)
        self.prev = [tau, self.prev[0]]
        return tau


@pytest.mark.parametrize("init", ["measured", "zero"])
@pytest.mark.parametrize("delay", [0, 1])
def test_rust_step_matches_numpy_reimplementation(
    init: Literal["measured", "zero"], delay: int
) -> None:
    p = uwml.AstSmcEsoParams.table3().replace(observer_init=init, delay_periods=delay, delta0=0.2)
    rust, ref = uwml.AstSmcEso(p), NumpyAstSmcEso(p)
    gait = uwml.Gait()
    rng = np.random.default_rng(3)
    for k in range(300):
        qr, dqr, ddqr = gait.joint_ref(k * 1e-3)
        q = qr + rng.normal(0, 1e-3, 3)
        dq = dqr + rng.normal(0, 1e-2, 3)
        a, b = rust.step(q, dq, qr, dqr, ddqr), ref.step(q, dq, qr, dqr, ddqr)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-8, err_msg=f"step {k}")
    np.testing.assert_allclose(rust.x_hat, ref.x, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(rust.L, np.maximum(p.l0 + ref.l, p.epsilon), rtol=1e-12)


def test_smc_matches_eq_40() -> None:
    p = uwml.SmcParams.table6()
    c = uwml.Smc(p)
    q, dq = np.array([0.3, 0.2, -0.3]), np.array([0.1, -0.1, 0.2])
    qr, dqr, ddqr = q + [1e-3, -2e-4, 5e-3], dq + [0.0, 0.01, -0.3], np.array([0.5, -1.0, 2.0])
    e1, e2 = qr - q, dqr - dq
    s = e2 + p.lambda1 * e1
    m = LEG.mass_matrix(q)
    expect = m @ (ddqr + p.lambda1 * e2) + LEG.coriolis_vector(q, dq) + LEG.gravity(q)
    expect += p.lambda2 * s + p.lambda_r * np.clip(s / p.delta, -1, 1)
    np.testing.assert_allclose(c.step(q, dq, qr, dqr, ddqr), expect, rtol=1e-12)


# ---------------------------------------------------------------- gain validator
def _ids(findings: list[uwml.Finding]) -> set[tuple[str, int]]:
    return {(f.condition, f.joint) for f in findings}


def test_validator_table3() -> None:
    f = uwml.validate_gains(uwml.AstSmcEsoParams.table3())
    assert _ids(f) == {(c, j) for c in ("A17", "Q>0", "a<1/beta0") for j in (1, 2, 3)}
    for x in f:
        assert x.condition in str(x) and x.detail
    a17 = {x.joint: x.detail for x in f if x.condition == "A17"}
    assert "3793" in a17[1] and "10537" in a17[2] and "365" in a17[3]


def test_validator_table6() -> None:
    f = uwml.validate_gains(uwml.AstSmcEsoParams.table6())
    assert _ids(f) == {(c, j) for c in ("A17", "Q>0") for j in (1, 2, 3)} | {("a<1/beta0", 3)}


def test_validator_other_conditions_and_other_controllers() -> None:
    p = uwml.AstSmcEsoParams.table3().replace(alpha0=1.2, beta0=0.9)
    ids = _ids(uwml.validate_gains(p))
    assert {("alpha0>5^0.25", j) for j in (1, 2, 3)} <= ids
    assert {("beta0>1", j) for j in (1, 2, 3)} <= ids
    assert uwml.validate_gains(uwml.SmcParams.table6()) == []
    assert _ids(uwml.validate_gains(uwml.AstSmcEso())) == _ids(
        uwml.validate_gains(uwml.AstSmcEsoParams.table3())
    )


# ---------------------------------------------------------------- properties
finite = st.floats(-3.0, 3.0, allow_nan=False)
rates = st.floats(-30.0, 30.0, allow_nan=False)
vec = lambda s: st.lists(s, min_size=3, max_size=3).map(np.array)  # noqa: E731


@settings(max_examples=60, deadline=None)
@given(
    kind=st.sampled_from(["ast3", "ast6", "smceso", "smc", "afsmc"]),
    limit=st.one_of(st.none(), vec(st.floats(0.5, 1000.0))),
    steps=st.lists(
        st.tuples(vec(finite), vec(rates), vec(finite), vec(rates), vec(rates)),
        min_size=1,
        max_size=25,
    ),
)
def test_finite_inputs_give_finite_torques_within_tau_max(kind, limit, steps) -> None:
    params_of: dict[str, Callable[[], Any]] = {
        "ast3": uwml.AstSmcEsoParams.table3,
        "ast6": uwml.AstSmcEsoParams.table6,
        "smceso": uwml.SmcEsoParams.table6,
        "smc": uwml.SmcParams.table6,
        "afsmc": uwml.AfsmcParams.table6,
    }
    params = params_of[kind]().replace(tau_max=limit)
    ctor = {
        "ast3": uwml.AstSmcEso,
        "ast6": uwml.AstSmcEso,
        "smceso": uwml.SmcEso,
        "smc": uwml.Smc,
        "afsmc": uwml.Afsmc,
    }[kind]
    c = ctor(params)
    for q, dq, qr, dqr, ddqr in steps:
        tau = c.step(q, dq, qr, dqr, ddqr)
        assert np.all(np.isfinite(tau))
        if limit is not None:
            assert np.all(np.abs(tau) <= limit)
