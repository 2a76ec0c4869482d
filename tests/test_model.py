"""Python API of the leg model and trajectories (docs/api.md): shapes and dtypes, identities seen
from Python, array-like inputs, and the error paths (ValueError naming the argument)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import uwml

Q0 = np.array([0.294, 0.158, -0.105])
angles = st.lists(st.floats(-3.2, 3.2), min_size=3, max_size=3).map(np.array)
rates = st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3).map(np.array)


@pytest.fixture(scope="module")
def leg() -> uwml.LegModel:
    return uwml.LegModel()


def test_reference_values_and_types(leg: uwml.LegModel) -> None:
    m = leg.mass_matrix(Q0)
    g = leg.gravity(Q0)
    assert m.shape == (3, 3) and m.dtype == np.float64
    assert g.shape == (3,) and g.dtype == np.float64
    np.testing.assert_allclose(g, [0.0, 163.230, 2.4748], atol=5e-4)
    np.testing.assert_allclose(
        [m[0, 0], m[1, 1], m[2, 2], m[1, 2]], [11.1855, 14.6799, 4.5128, 4.1834], atol=5e-5
    )
    assert leg.jacobian(Q0).shape == (3, 3)
    assert leg.coriolis_matrix(Q0, np.ones(3)).shape == (3, 3)
    assert leg.fk(Q0).shape == (3,)
    np.testing.assert_allclose(leg.lengths, [0.0, 0.66, 0.85])
    np.testing.assert_allclose(leg.masses, [10.758, 19.261, 10.375])
    assert leg.g == 9.81
    assert "LegModel" in repr(leg)


def test_array_likes_are_accepted(leg: uwml.LegModel) -> None:
    want = leg.fk(np.array([0.1, 0.2, 0.3]))
    np.testing.assert_array_equal(leg.fk([0.1, 0.2, 0.3]), want)
    np.testing.assert_array_equal(leg.fk((0.1, 0.2, 0.3)), want)
    q32 = np.array([0.1, 0.2, 0.3], dtype=np.float32)
    np.testing.assert_array_equal(leg.fk(q32), leg.fk(q32.astype(np.float64)))
    np.testing.assert_array_equal(leg.fk([0, 0, 0]), leg.fk(np.zeros(3)))
    np.testing.assert_array_equal(leg.fk(np.zeros(3, dtype=np.int64)), leg.fk(np.zeros(3)))
    # Non-contiguous views work too.
    np.testing.assert_array_equal(leg.fk(np.array([0.1, 9, 0.2, 9, 0.3, 9])[::2]), want)


class _Sub(np.ndarray):
    """An ndarray subclass: never on the bindings' direct-read path, always the generic one."""


def test_direct_and_generic_argument_paths_agree_on_every_method(leg: uwml.LegModel) -> None:
    # Exact tuples, lists and float64 arrays are read directly (crates/uwml_py/src/stepargs.rs);
    # a subclass or another dtype goes through numpy.asarray. Same bits either way.
    q, dq, ddq = [0.31, -0.42, 0.27], [0.5, -0.25, 0.125], [1.5, 0.75, -2.0]

    def forms(v: list) -> list:
        return [
            np.array(v),
            tuple(v),
            list(v),
            np.array(v).view(_Sub),
            np.array(v).repeat(2)[::2],
            np.array(v, dtype=np.longdouble),
        ]

    calls = {
        "fk": lambda a, b, c: leg.fk(a),
        "jacobian": lambda a, b, c: leg.jacobian(a),
        "jacobian_dot_qdot": lambda a, b, c: leg.jacobian_dot_qdot(a, b),
        "mass_matrix": lambda a, b, c: leg.mass_matrix(a),
        "coriolis_matrix": lambda a, b, c: leg.coriolis_matrix(a, b),
        "coriolis_vector": lambda a, b, c: leg.coriolis_vector(a, b),
        "gravity": lambda a, b, c: leg.gravity(a),
        "inverse_dynamics": leg.inverse_dynamics,
    }
    for name, f in calls.items():
        want = f(np.array(q), np.array(dq), np.array(ddq))
        for a, b, c in zip(forms(q), forms(dq), forms(ddq), strict=True):
            np.testing.assert_array_equal(
                f(a, b, c), want, err_msg=f"{name} with {type(a).__name__}"
            )
    # An ik round trip through a tuple.
    np.testing.assert_array_equal(leg.ik(tuple(leg.fk(q))), leg.ik(leg.fk(np.array(q))))


@pytest.mark.parametrize(
    "bad, fragment",
    [
        ([1.0, 2.0], "shape (2,)"),
        ([[1.0, 2.0, 3.0]], "shape (1, 3)"),
        (1.0, "shape ()"),
        ("abc", "array-like"),
        ([1.0, float("nan"), 2.0], "q[1] = NaN is not finite"),
        ([1.0, 2.0, float("inf")], "q[2] = inf is not finite"),
        (None, "q"),
    ],
)
def test_bad_joint_vectors_name_the_argument(
    leg: uwml.LegModel, bad: object, fragment: str
) -> None:
    with pytest.raises(ValueError) as e:
        leg.fk(bad)  # type: ignore[arg-type]  # the refusal under test
    assert str(e.value).startswith("q"), str(e.value)
    assert fragment in str(e.value)


def test_each_argument_is_named(leg: uwml.LegModel) -> None:
    with pytest.raises(ValueError, match=r"^dq"):
        leg.coriolis_matrix(Q0, [1.0, 2.0])
    with pytest.raises(ValueError, match=r"^ddq"):
        leg.inverse_dynamics(Q0, np.zeros(3), [np.nan, 0, 0])
    with pytest.raises(ValueError, match=r"^p"):
        leg.ik([0.0, 0.5])
    with pytest.raises(ValueError, match=r"^i"):
        leg.link_pose(Q0, 4)


@pytest.mark.parametrize(
    "p, fragment",
    [
        ([0.0, 1.6, -0.2], "out of reach"),
        ([0.0, 0.1, -0.05], "out of reach"),
        ([0.0, 0.0, -1.0], "yaw axis"),
        ([0.0, 0.6, float("nan")], "p[2] = NaN is not finite"),
    ],
)
def test_ik_outside_the_workspace_is_a_value_error(
    leg: uwml.LegModel, p: list, fragment: str
) -> None:
    with pytest.raises(ValueError) as e:
        leg.ik(p)
    assert fragment in str(e.value)


@settings(max_examples=300, deadline=None)
@given(q=angles, dq=rates, ddq=rates)
def test_identities_from_python(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> None:
    leg = uwml.LegModel()
    m = leg.mass_matrix(q)
    np.testing.assert_array_equal(m, m.T)
    assert np.all(np.linalg.eigvalsh(m) > 0)
    c = leg.coriolis_matrix(q, dq)
    np.testing.assert_allclose(
        c @ dq, leg.coriolis_vector(q, dq), atol=1e-12 * max(1.0, np.abs(c).max())
    )
    tau = leg.inverse_dynamics(q, dq, ddq)
    np.testing.assert_allclose(
        tau, m @ ddq + c @ dq + leg.gravity(q), rtol=0, atol=1e-11 * max(1.0, np.abs(tau).max())
    )
    h = 1e-6
    mdot = (leg.mass_matrix(q + h * dq) - leg.mass_matrix(q - h * dq)) / (2 * h)
    n = mdot - 2 * c
    assert np.abs(n + n.T).max() < 1e-6 * max(1.0, np.abs(c).max())
    # p̈ = J q̈ + J̇ q̇ against central differences of J.
    jd = (leg.jacobian(q + h * dq) - leg.jacobian(q - h * dq)) / (2 * h) @ dq
    np.testing.assert_allclose(
        leg.jacobian_dot_qdot(q, dq), jd, atol=1e-6 * max(1.0, np.abs(jd).max())
    )


@settings(max_examples=300, deadline=None)
@given(q1=st.floats(-3.1, 3.1), q3=st.floats(-1.5, 1.5), u=st.floats(0.02, 0.98))
def test_ik_inverts_fk_on_the_branch(q1: float, q3: float, u: float) -> None:
    leg = uwml.LegModel()
    l2, l3 = 0.66, 0.85
    phi = math.atan2(l2 + l3 * math.sin(q3), l3 * math.cos(q3))
    q = np.array([q1, u * math.pi - phi, q3])
    back = leg.ik(leg.fk(q))
    np.testing.assert_allclose(back, q, rtol=0, atol=1e-9)
    assert np.abs(leg.fk(back) - leg.fk(q)).max() < 1e-12


def test_link_pose(leg: uwml.LegModel) -> None:
    for i in range(4):
        r, o = leg.link_pose(Q0, i)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(leg.link_pose(Q0, 3)[1], leg.fk(Q0), atol=1e-15)


# --- trajectories -------------------------------------------------------------------------


def test_gait_defaults_and_start_pose() -> None:
    g = uwml.Gait()
    assert (g.s0, g.h0, g.period, g.t_m, g.z0, g.y0) == (0.4, 0.2, 8.0, 4.0, -0.61, 0.66)
    q, dq, ddq = g.joint_ref(0.0)
    np.testing.assert_allclose(q, [0.2942, 0.3670, -0.2803], atol=5e-5)
    np.testing.assert_allclose(dq, 0.0, atol=1e-12)
    p, v, a = g.foot(0)
    np.testing.assert_allclose(p, [-0.2, 0.66, -0.61], atol=1e-15)
    np.testing.assert_allclose(g.leg.fk(q), p, atol=1e-12)
    assert "Gait" in repr(g)


def test_gait_sample_matches_pointwise() -> None:
    g = uwml.Gait()
    t = np.linspace(-3.0, 17.0, 1001)
    q, dq, ddq = g.sample(t)
    assert q.shape == dq.shape == ddq.shape == (1001, 3)
    for k in (0, 137, 500, 1000):
        qk, dqk, ddqk = g.joint_ref(t[k])
        np.testing.assert_array_equal(q[k], qk)
        np.testing.assert_array_equal(dq[k], dqk)
        np.testing.assert_array_equal(ddq[k], ddqk)
    p, v, a = g.sample_foot(t)
    assert p.shape == (1001, 3)
    np.testing.assert_allclose(p[500], g.foot(t[500])[0])
    # Lists and scalars are array-likes too.
    assert g.sample([0.0, 1.0])[0].shape == (2, 3)
    assert g.sample(2.0)[0].shape == (1, 3)


def test_gait_continuity_and_derivatives_from_python() -> None:
    g = uwml.Gait()
    for tb in (0.0, 2.0, 4.0, 8.0):
        pl, vl, _ = g.foot(tb - 1e-8)
        pr, vr, _ = g.foot(tb + 1e-8)
        assert np.abs(pl - pr).max() < 1e-8 and np.abs(vl - vr).max() < 1e-7
    t = np.linspace(0.01, 7.99, 400)
    t = t[np.min(np.abs(t[:, None] - np.array([2.0, 4.0])[None, :]), axis=1) > 1e-3]
    h = 1e-5
    q, dq, ddq = g.sample(t)
    qp, dqp, _ = g.sample(t + h)
    qm, dqm, _ = g.sample(t - h)
    np.testing.assert_allclose(dq, (qp - qm) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(ddq, (dqp - dqm) / (2 * h), atol=1e-6)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"t_m": 9.0}, "t_m"),
        ({"period": -1.0}, "period"),
        ({"s0": float("nan")}, "s0"),
        ({"z0": -2.0}, "unreachable"),
    ],
)
def test_gait_bad_parameters(kwargs: dict, fragment: str) -> None:
    with pytest.raises(ValueError) as e:
        uwml.Gait(**kwargs)
    assert fragment in str(e.value)


def test_gait_bad_times() -> None:
    g = uwml.Gait()
    with pytest.raises(ValueError, match=r"^t"):
        g.joint_ref(float("nan"))
    with pytest.raises(ValueError, match=r"^t\[1\] = inf"):
        g.sample([0.0, float("inf")])
    with pytest.raises(ValueError, match=r"^t: expected a scalar or shape \(n,\)"):
        g.sample(np.zeros((2, 2)))


def test_quintic_move() -> None:
    mv = uwml.QuinticMove([0, 0, 0], [0.2942, 0.3670, -0.2803], 2.0)
    np.testing.assert_array_equal(mv.start, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(mv.end, [0.2942, 0.3670, -0.2803])
    assert mv.duration == 2.0
    q, dq, ddq = mv.eval(2.0)
    np.testing.assert_allclose(q, mv.end)
    np.testing.assert_allclose(dq, 0.0, atol=1e-15)
    np.testing.assert_allclose(ddq, 0.0, atol=1e-12)
    q, dq, ddq = mv.eval(1.0)
    np.testing.assert_allclose(q, mv.end / 2)  # symmetric profile
    t = np.linspace(-1.0, 3.0, 401)
    qs, dqs, ddqs = mv.sample(t)
    assert qs.shape == (401, 3)
    np.testing.assert_array_equal(qs[0], mv.start)
    np.testing.assert_allclose(qs[-1], mv.end)
    assert "QuinticMove" in repr(mv)
    with pytest.raises(ValueError, match="duration"):
        uwml.QuinticMove([0, 0, 0], [1, 1, 1], 0.0)
    with pytest.raises(ValueError, match=r"^q1"):
        uwml.QuinticMove([0, 0, 0], [1, 1], 1.0)
    with pytest.raises(ValueError, match=r"^t"):
        mv.eval(float("nan"))


# --- custom legs -------------------------------------------------------------------------


def test_custom_leg_keywords() -> None:
    paper = uwml.LegModel()
    np.testing.assert_allclose(paper.coms[2], [-0.391, 0.0, -0.045])
    np.testing.assert_allclose(paper.inertias[1], np.diag([0.135, 1.455, 1.375]))
    heavy = uwml.LegModel(masses=paper.masses * 1.5, g=0.0)
    np.testing.assert_array_equal(heavy.gravity(Q0), np.zeros(3))
    # With (nearly) point-mass links, M is linear in the masses.
    tiny = np.zeros((3, 3, 3)) + 1e-9 * np.eye(3)
    point = uwml.LegModel(inertias=tiny)
    point_heavy = uwml.LegModel(inertias=tiny, masses=paper.masses * 1.5)
    np.testing.assert_allclose(
        point_heavy.mass_matrix(Q0), 1.5 * point.mass_matrix(Q0), rtol=1e-7, atol=1e-8
    )
    offset = uwml.LegModel(lengths=[0.1, 0.66, 0.85], coms=paper.coms + 0.01)
    q = offset.ik(offset.fk(Q0))
    np.testing.assert_allclose(q, Q0, atol=1e-12)
    assert not np.allclose(offset.mass_matrix(Q0), paper.mass_matrix(Q0))


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"masses": [1.0, -1.0, 1.0]}, "links[1].mass"),
        ({"lengths": [0.0, 0.0, 0.85]}, "lengths[1] (L2)"),
        ({"g": float("nan")}, "g = NaN is not finite"),
        ({"coms": np.zeros((2, 3))}, "coms: expected shape (3, 3)"),
        ({"inertias": np.zeros((3, 3))}, "inertias: expected shape (3, 3, 3)"),
        ({"inertias": np.zeros((3, 3, 3))}, "links[0].inertia"),
    ],
)
def test_custom_leg_errors(kwargs: dict, fragment: str) -> None:
    with pytest.raises(ValueError) as e:
        uwml.LegModel(**kwargs)
    assert fragment in str(e.value)
