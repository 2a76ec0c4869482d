"""Cross-check of the leg model against an independent rigid-body library (Pinocchio, PyPI `pin`).

The Pinocchio model is built from docs/conventions.md only — the standard D-H table with offsets
θ = q + (π/2, 0, −π/2), a = (L1, L2, L3), α = (π/2, 0, 0), d = 0, and the links of Table 2 in
frames {i} — never from uwml's own kinematics. M (crba), C (computeCoriolisMatrix), G
(computeGeneralizedGravity), the foot position and Jacobian, and the inverse dynamics (rnea) are
compared at ≥ 1000 random states in the norm of docs/conventions.md:
‖Δ‖∞ ≤ 1e-9 · max(1, ‖ref‖∞).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pytest

import uwml

# Optional test dependencies: skipped when missing, fully typed for mypy.
if TYPE_CHECKING:
    import pinocchio as pin
else:
    pin = pytest.importorskip("pinocchio")

# docs/conventions.md (written out here on purpose, independent of the Rust constants).
LENGTHS = (0.0, 0.66, 0.85)
THETA_OFFSET = (math.pi / 2, 0.0, -math.pi / 2)
ALPHA = (math.pi / 2, 0.0, 0.0)
LINKS = (
    (10.758, (0.0, 0.001, -0.017), (0.044, 0.039, 0.032)),
    (19.261, (-0.154, 0.0, -0.014), (0.135, 1.455, 1.375)),
    (10.375, (-0.391, 0.0, -0.045), (0.138, 2.437, 2.327)),
)
G = 9.81
N_STATES = 2000
TOL = 1e-9


def _rz(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _dh_tail(i: int) -> pin.SE3:
    """X_i = Tx(a_i) Rx(α_i): from the rotated joint frame to D-H frame {i}."""
    c, s = math.cos(ALPHA[i]), math.sin(ALPHA[i])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return pin.SE3(rx, np.array([LENGTHS[i], 0.0, 0.0]))


def build_model() -> tuple[pin.Model, int]:
    """Joint i turns about z of frame {i−1} rotated by the offset: its placement in joint i−1's
    frame is X_{i−1} Rz(offset_i); link i's inertia is given in frame {i} = joint_i · X_i."""
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, 0.0, -G]), np.zeros(3))
    parent = 0
    prev_tail = pin.SE3.Identity()
    for i in range(3):
        placement = prev_tail * pin.SE3(_rz(THETA_OFFSET[i]), np.zeros(3))
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        mass, com, diag = LINKS[i]
        inertia_fi = pin.Inertia(mass, np.array(com), np.diag(diag))
        tail = _dh_tail(i)
        model.appendBodyToJoint(jid, tail.act(inertia_fi), pin.SE3.Identity())
        parent = jid
        prev_tail = tail
    foot = model.addFrame(pin.Frame("foot", parent, 0, prev_tail, pin.FrameType.OP_FRAME))
    return model, foot


def _rel(a: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(a - ref)) / max(1.0, float(np.max(np.abs(ref)))))


def test_against_pinocchio_at_random_states() -> None:
    model, foot = build_model()
    data = model.createData()
    leg = uwml.LegModel()
    rng = np.random.default_rng(20231)
    worst = {k: 0.0 for k in ("M", "C", "G", "FK", "J", "rnea", "nle")}
    where = {}
    for _ in range(N_STATES):
        q = rng.uniform(-math.pi, math.pi, 3)
        dq = rng.uniform(-5.0, 5.0, 3)
        ddq = rng.uniform(-20.0, 20.0, 3)

        m_ref = pin.crba(model, data, q).copy()
        m_ref = np.triu(m_ref) + np.triu(m_ref, 1).T  # crba fills the upper triangle
        c_ref = pin.computeCoriolisMatrix(model, data, q, dq).copy()
        g_ref = pin.computeGeneralizedGravity(model, data, q).copy()
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        p_ref = data.oMf[foot].translation.copy()
        j_ref = pin.computeFrameJacobian(model, data, q, foot, pin.LOCAL_WORLD_ALIGNED)[:3].copy()
        tau_ref = pin.rnea(model, data, q, dq, ddq).copy()
        nle_ref = pin.nonLinearEffects(model, data, q, dq).copy()

        got = {
            "M": (leg.mass_matrix(q), m_ref),
            "C": (leg.coriolis_matrix(q, dq), c_ref),
            "G": (leg.gravity(q), g_ref),
            "FK": (leg.fk(q), p_ref),
            "J": (leg.jacobian(q), j_ref),
            "rnea": (leg.inverse_dynamics(q, dq, ddq), tau_ref),
            "nle": (leg.coriolis_vector(q, dq) + leg.gravity(q), nle_ref),
        }
        for k, (a, ref) in got.items():
            e = _rel(a, ref)
            if e > worst[k]:
                worst[k] = e
                where[k] = (q, dq)
    print(f"\nPinocchio {pin.__version__}, {N_STATES} random states, worst ‖Δ‖∞/max(1,‖ref‖∞):")
    for k, v in worst.items():
        print(f"  {k:5s} {v:.3e}")
    for k, v in worst.items():
        assert v <= TOL, f"{k}: {v:.3e} at q, dq = {where[k]}"


def test_pinocchio_model_reproduces_spec_reference_values() -> None:
    """Guards the Pinocchio construction itself against the reference numbers of docs/conventions.md."""
    model, _ = build_model()
    data = model.createData()
    q = np.array([0.294, 0.158, -0.105])
    m = pin.crba(model, data, q)
    g = pin.computeGeneralizedGravity(model, data, q)
    assert abs(g[0]) < 1e-12
    assert g[1] == pytest.approx(163.230, abs=5e-4)
    assert g[2] == pytest.approx(2.4748, abs=5e-5)
    assert m[0, 0] == pytest.approx(11.1855, abs=5e-5)
    assert m[1, 1] == pytest.approx(14.6799, abs=5e-5)
    assert m[2, 2] == pytest.approx(4.5128, abs=5e-5)
    assert m[1, 2] == pytest.approx(4.1834, abs=5e-5)


def test_pinocchio_coriolis_is_christoffel() -> None:
    """Ṁ − 2C skew in Pinocchio too (so comparing C is comparing the Christoffel matrix)."""
    model, _ = build_model()
    data = model.createData()
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, 3)
        dq = rng.uniform(-3.0, 3.0, 3)
        c = pin.computeCoriolisMatrix(model, data, q, dq).copy()
        h = 1e-6

        def msym(x: np.ndarray) -> np.ndarray:
            m = pin.crba(model, data, x).copy()
            return np.triu(m) + np.triu(m, 1).T

        mdot = (msym(q + h * dq) - msym(q - h * dq)) / (2 * h)
        n = mdot - 2 * c
        assert np.max(np.abs(n + n.T)) < 1e-6
