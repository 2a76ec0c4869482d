"""The UWML leg of docs/conventions.md built in Pinocchio (PyPI `pin`), for the baseline benchmarks.

Standard (distal) D-H with offsets: theta = q + (pi/2, 0, -pi/2), a = (0, 0.66, 0.85) m,
alpha = (pi/2, 0, 0), d = 0. Joint i turns about z_{i-1}; link i's inertia (Table 2) is given in
frame {i}, which sits at the distal end of link i: frame{i} = J_i * Tx(a_i) * Rx(alpha_i).
The C++ baseline (pinocchio_leg.cpp) builds the same model; both are checked against the
reference values of docs/conventions.md before timing (a benchmark of a wrong model proves nothing).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

A = (0.0, 0.66, 0.85)
ALPHA = (math.pi / 2, 0.0, 0.0)
OFFSET = (math.pi / 2, 0.0, -math.pi / 2)
MASS = (10.758, 19.261, 10.375)
COM = ((0.0, 0.001, -0.017), (-0.154, 0.0, -0.014), (-0.391, 0.0, -0.045))
INERTIA = ((0.044, 0.039, 0.032), (0.135, 1.455, 1.375), (0.138, 2.437, 2.327))


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=float)


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=float)


def build_model() -> pin.Model:
    """Three revolute-z joints; placement_i = Tx(a_{i-1}) Rx(alpha_{i-1}) Rz(offset_i)."""
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0, 0, -9.81, 0, 0, 0], dtype=float))
    parent = 0
    for i in range(3):
        if i == 0:
            rot, trans = _rz(OFFSET[0]), np.zeros(3)
        else:
            rot = _rx(ALPHA[i - 1]) @ _rz(OFFSET[i])
            trans = np.array([A[i - 1], 0.0, 0.0])
        jid = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(rot, trans), f"j{i + 1}")
        r = _rx(ALPHA[i])
        com = np.array([A[i], 0.0, 0.0]) + r @ np.array(COM[i])
        inertia = r @ np.diag(INERTIA[i]) @ r.T
        model.appendBodyToJoint(jid, pin.Inertia(MASS[i], com, inertia), pin.SE3.Identity())
        parent = jid
    return model


def check(model: pin.Model) -> None:
    """The reference values of docs/conventions.md at q = (0.294, 0.158, -0.105); raises if the model is wrong."""
    data = model.createData()
    q = np.array([0.294, 0.158, -0.105])
    g = pin.computeGeneralizedGravity(model, data, q)
    m = pin.crba(model, data, q)
    m = np.triu(m) + np.triu(m, 1).T
    want_g = np.array([0.0, 163.230, 2.4748])
    assert np.allclose(g, want_g, atol=2e-3), g
    for (i, j), v in {(0, 0): 11.1855, (1, 1): 14.6799, (2, 2): 4.5128, (1, 2): 4.1834}.items():
        assert abs(m[i, j] - v) < 2e-4, (i, j, m[i, j], v)


if __name__ == "__main__":
    mdl = build_model()
    check(mdl)
    d = mdl.createData()
    q = np.array([0.294, 0.158, -0.105])
    print("G", pin.computeGeneralizedGravity(mdl, d, q))
    print("M", pin.crba(mdl, d, q))
