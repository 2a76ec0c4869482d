"""Plain-numpy baseline: the ASTSMC-ESO controller (docs/control.md, docs/discretisation.md, Table 3) and the `paper-sim`
closed loop (docs/scenarios.md, rigid plant, RK4 with torque held), written as a user would write them with
numpy — no uwml, no Pinocchio.

Why it exists: BENCHMARKS.md compares uwml with what a careful user gets without it. It is not
tuned to lose: the dynamics are closed-form link Jacobians for M and G and one world-frame
Newton–Euler pass for C(q, dq) dq (what a roboticist writes), vectorised with numpy where numpy
helps. It is also an independent implementation of docs/control.md: `--compare` checks its joint
trajectory against `uwml.simulate` (same scenario), so the two time the same computation.

Usage:
    python bench/numpy_baseline.py [--duration S] [--substeps N] [--json] [--compare]

A 100 s run takes minutes here, so by default it simulates `--duration` seconds (2 s) and
extrapolates linearly to 100 s; the JSON says so (`extrapolated_from_s`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_ns, quick  # noqa: E402

# ---- the leg (docs/conventions.md) ----------------------------------------------------------------
L2, L3 = 0.66, 0.85
DH_A = np.array([0.0, L2, L3])
DH_ALPHA = np.array([math.pi / 2, 0.0, 0.0])
DH_OFFSET = np.array([math.pi / 2, 0.0, -math.pi / 2])
MASS = np.array([10.758, 19.261, 10.375])
COM = np.array([[0.0, 0.001, -0.017], [-0.154, 0.0, -0.014], [-0.391, 0.0, -0.045]])
INERTIA = np.array(
    [np.diag([0.044, 0.039, 0.032]), np.diag([0.135, 1.455, 1.375]), np.diag([0.138, 2.437, 2.327])]
)
GRAV = 9.81


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-vector cross product: np.cross costs ~10x more on 3-vectors (generic broadcasting)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def frames(q: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """World rotation and origin of frames {0}..{3} (standard distal D-H)."""
    rots = [np.eye(3)]
    origins = [np.zeros(3)]
    for i in range(3):
        th = q[i] + DH_OFFSET[i]
        ct, st = math.cos(th), math.sin(th)
        ca, sa = math.cos(DH_ALPHA[i]), math.sin(DH_ALPHA[i])
        r = np.array([[ct, -st * ca, st * sa], [st, ct * ca, -ct * sa], [0.0, sa, ca]])
        p = np.array([DH_A[i] * ct, DH_A[i] * st, 0.0])
        origins.append(origins[-1] + rots[-1] @ p)
        rots.append(rots[-1] @ r)
    return rots, origins


def dynamics(q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M(q) (from link Jacobians), C(q, dq) dq (Newton–Euler, g = 0) and G(q)."""
    rots, origins = frames(q)
    z = [r[:, 2] for r in rots[:3]]  # joint i turns about z_{i-1}
    m = np.zeros((3, 3))
    g = np.zeros(3)
    pc = []
    iw = []
    for i in range(3):
        c = origins[i + 1] + rots[i + 1] @ COM[i]
        pc.append(c)
        iw.append(rots[i + 1] @ INERTIA[i] @ rots[i + 1].T)
        jv = np.zeros((3, 3))
        jw = np.zeros((3, 3))
        for j in range(i + 1):
            jv[:, j] = cross(z[j], c - origins[j])
            jw[:, j] = z[j]
        m += MASS[i] * jv.T @ jv + jw.T @ iw[i] @ jw
        g += MASS[i] * GRAV * jv[2, :]
    # Forward pass (ddq = 0, no gravity): velocities and accelerations of each link.
    w = np.zeros(3)
    dw = np.zeros(3)
    a_o = np.zeros(3)
    forces, moments = [], []
    for i in range(3):
        w_new = w + dq[i] * z[i]
        dw = dw + cross(w, dq[i] * z[i])
        w = w_new
        rc = pc[i] - origins[i]
        a_c = a_o + cross(dw, rc) + cross(w, cross(w, rc))
        ro = origins[i + 1] - origins[i]
        a_o = a_o + cross(dw, ro) + cross(w, cross(w, ro))
        forces.append(MASS[i] * a_c)
        moments.append(iw[i] @ dw + cross(w, iw[i] @ w))
    # Backward pass: moments about each joint's axis point.
    f_next = np.zeros(3)
    n_next = np.zeros(3)
    cdq = np.zeros(3)
    for i in (2, 1, 0):
        f = forces[i] + f_next
        n = (
            moments[i]
            + n_next
            + cross(pc[i] - origins[i], forces[i])
            + cross(origins[i + 1] - origins[i], f_next)
        )
        cdq[i] = z[i] @ n
        f_next, n_next = f, n
    return m, cdq, g


class PinocchioDynamics:
    """M, C q̇, G from Pinocchio's Python bindings (crba, nonLinearEffects,
    computeGeneralizedGravity) on the same leg: what a roboticist who already has Pinocchio
    would call instead of writing the dynamics (`--dynamics pinocchio`)."""

    def __init__(self) -> None:
        import pinocchio as pin

        from pin_leg import build_model

        self.pin = pin
        self.model = build_model()
        self.data = self.model.createData()

    def __call__(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pin, model, data = self.pin, self.model, self.data
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T  # crba fills the upper triangle only
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        nle = pin.nonLinearEffects(model, data, q, dq)
        return m, nle - g, g


# The dynamics the controller and the plant call (numpy closed form unless --dynamics pinocchio).
DYNAMICS = dynamics


# ---- eqs. (1), (2) and (37): kinematics and the reference (docs/conventions.md, docs/scenarios.md)
def jacobian_terms(q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Foot Jacobian J(q) and Jdot(q, dq) dq of eq. (1) (analytic)."""
    s1, c1 = math.sin(q[0]), math.cos(q[0])
    s2, c2 = math.sin(q[1]), math.cos(q[1])
    s23, c23 = math.sin(q[1] + q[2]), math.cos(q[1] + q[2])
    r = L2 * c2 + L3 * s23
    r2 = -L2 * s2 + L3 * c23
    r3 = L3 * c23
    jac = np.array([[-c1 * r, -s1 * r2, -s1 * r3], [-s1 * r, c1 * r2, c1 * r3], [0.0, r, L3 * s23]])
    r22, r23, r33 = -r, -L3 * s23, -L3 * s23
    hx = np.array(
        [
            [s1 * r, -c1 * r2, -c1 * r3],
            [-c1 * r2, -s1 * r22, -s1 * r23],
            [-c1 * r3, -s1 * r23, -s1 * r33],
        ]
    )
    hy = np.array(
        [
            [-c1 * r, -s1 * r2, -s1 * r3],
            [-s1 * r2, c1 * r22, c1 * r23],
            [-s1 * r3, c1 * r23, c1 * r33],
        ]
    )
    hz = np.array([[0.0, 0.0, 0.0], [0.0, r2, L3 * c23], [0.0, L3 * c23, L3 * c23]])
    jdq = np.array([dq @ hx @ dq, dq @ hy @ dq, dq @ hz @ dq])
    return jac, jdq


def ik(p: np.ndarray) -> np.ndarray:
    """Eq. (2) with the branch of docs/conventions.md."""
    x, y, zz = p
    q1 = math.atan2(-x, y)
    a = -x * math.sin(q1) + y * math.cos(q1)
    q3 = math.asin((a * a + zz * zz - L2 * L2 - L3 * L3) / (2 * L2 * L3))
    mm, nn = L2 + L3 * math.sin(q3), L3 * math.cos(q3)
    q2 = math.acos(-zz / math.hypot(mm, nn)) - math.atan2(mm, nn)
    return np.array([q1, q2, q3])


S0, H0, T_GAIT, TM, Z0 = 0.4, 0.2, 8.0, 4.0, -0.61


def foot_ref(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (37) with the return phase in (t - Tm) (docs/scenarios.md): position, velocity, acceleration."""
    tau = math.fmod(t, T_GAIT)
    w = 2 * math.pi / TM
    k = S0 / (2 * math.pi)
    if tau <= TM:
        x, dx, ddx = (
            k * (w * tau - math.sin(w * tau)) - S0 / 2,
            k * w * (1 - math.cos(w * tau)),
            k * w * w * math.sin(w * tau),
        )
    else:
        u = tau - TM
        x, dx, ddx = (
            S0 - k * (w * u - math.sin(w * u)) - S0 / 2,
            -k * w * (1 - math.cos(w * u)),
            -k * w * w * math.sin(w * u),
        )
    if tau <= TM / 2:
        sgn, base = 1.0, Z0
    elif tau <= TM:
        sgn, base = -1.0, 2 * H0 + Z0
    else:
        sgn = 0.0
        base = Z0
    zz = sgn * 2 * H0 * (tau / TM - math.sin(2 * w * tau) / (4 * math.pi)) + base
    dz = sgn * 2 * H0 / TM * (1 - math.cos(2 * w * tau))
    ddz = sgn * 2 * H0 / TM * 2 * w * math.sin(2 * w * tau)
    return np.array([x, L2, zz]), np.array([dx, 0.0, dz]), np.array([ddx, 0.0, ddz])


def joint_ref(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_ref = IK(p), dq_ref = J^-1 p', ddq_ref = J^-1 (p'' - Jdot dq_ref)."""
    p, dp, ddp = foot_ref(t)
    q = ik(p)
    jac, _ = jacobian_terms(q, np.zeros(3))
    dq = np.linalg.solve(jac, dp)
    _, jdq = jacobian_terms(q, dq)
    return q, dq, np.linalg.solve(jac, ddp - jdq)


# ---- ASTSMC-ESO, Table 3 (docs/control.md, docs/discretisation.md) ---------------------------
class AstSmcEso:
    """ASTSMC-ESO with Table 3's gains, element-wise per joint; no torque limit, no delay."""

    def __init__(self, h: float = 1e-3, omega0: float = 60.0, observer_init: str = "zero") -> None:
        self.h, self.w0, self.observer_init = h, omega0, observer_init
        self.lam = np.array([400.0, 800.0, 800.0])
        self.k10 = np.array([12.0, 20.0, 4.0])
        self.k20 = np.array([200.0, 200.0, 200.0])
        self.alpha0 = np.array([6.32, 6.32, 8.94])
        self.beta0 = np.array([5.0, 5.0, 10.0])
        self.tlp = np.full(3, 0.01)
        self.a = np.full(3, 0.86)
        self.l0 = np.full(3, 0.5)
        self.rho0 = np.full(3, 0.5)
        self.gamma = np.full(3, 0.002)
        self.delta0 = np.full(3, 50.0)
        self.eps = np.full(3, 0.1)
        self.reset()

    def reset(self) -> None:
        self.xh = np.zeros((3, 3))
        self.first = True
        self.tau_a = np.zeros(3)
        self.xi = np.zeros(3)
        self.ueq = np.zeros(3)
        self.l = np.zeros(3)
        self.rho = np.zeros(3)

    def step(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        q_ref: np.ndarray,
        dq_ref: np.ndarray,
        ddq_ref: np.ndarray,
    ) -> np.ndarray:
        h, w0 = self.h, self.w0
        mn, cdq, gn = DYNAMICS(q, dq)
        f = cdq + gn
        # 1. Observer (eqs. 7-12), forward Euler with the current sample.
        if self.first:
            self.first = False
            if self.observer_init == "measured":
                self.xh = np.array([q, dq, np.zeros(3)])
        else:
            e = q - self.xh[0]
            x1, x2, x3 = self.xh
            self.xh = np.array(
                [
                    x1 + h * (x2 + 3 * w0 * e),
                    x2 + h * (np.linalg.solve(mn, self.tau_a - f) + x3 + 3 * w0 * w0 * e),
                    x3 + h * w0**3 * e,
                ]
            )
        # 2. Control (eqs. 13-36).
        e1 = q_ref - q
        e2 = dq_ref - dq
        s = e2 + self.lam * e1
        sg = np.sign(s)
        big_l = np.maximum(self.l0 + self.l, self.eps)
        delta = big_l - np.abs(self.ueq) / (self.a * self.beta0) - self.eps
        l_dot = -(self.rho0 + self.rho) * np.sign(delta)
        alpha = np.sqrt(big_l) * self.alpha0
        beta = big_l * self.beta0
        k1 = big_l * self.k10
        k2 = big_l * big_l * self.k20
        phi = -l_dot * s / big_l
        tau_eq = mn @ (ddq_ref + self.lam * e2 - self.xh[2]) + f
        tau_sw = mn @ (alpha * np.sqrt(np.abs(s)) * sg + k1 * s - self.xi - phi)
        tau = tau_eq + tau_sw
        # 3. Advance the adaptive states (order ueq, rho, l, xi; none reads another's new value).
        self.ueq = self.ueq + h * (beta * sg - self.ueq) / self.tlp
        self.rho = self.rho + h * np.where(
            np.abs(delta) > self.delta0, self.gamma * np.abs(delta), 0.0
        )
        self.l = self.l + h * l_dot
        self.xi = self.xi + h * (-beta * sg - k2 * s)
        self.tau_a = tau
        return tau


# ---- the paper-sim plant and loop (docs/scenarios.md) ----------------------------------------
def plant_accel(t: float, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """True rigid plant: conditions 2 (eq. 38, [20, 40] s) and 3 (eq. 39, [60, 80] s)."""
    m, cdq, g = DYNAMICS(q, dq)
    d = np.zeros(3)
    if 20.0 <= t <= 40.0:
        fac = 1.0 + 0.5 * math.sin(0.25 * math.pi * t)
        m, cdq, g = m * fac, cdq * fac, g * fac
    if 60.0 <= t <= 80.0:
        d = np.full(3, 50.0 * math.sin(0.25 * math.pi * t))
    return np.linalg.solve(m, tau - cdq - g - d)


def rk4_period(
    t: float, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, h: float, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate one control period with `n` RK4 sub-steps, torque held."""
    dt = h / n
    for j in range(n):
        ts = t + j * dt
        k1q, k1v = dq, plant_accel(ts, q, dq, tau)
        k2q, k2v = (
            dq + 0.5 * dt * k1v,
            plant_accel(ts + 0.5 * dt, q + 0.5 * dt * k1q, dq + 0.5 * dt * k1v, tau),
        )
        k3q, k3v = (
            dq + 0.5 * dt * k2v,
            plant_accel(ts + 0.5 * dt, q + 0.5 * dt * k2q, dq + 0.5 * dt * k2v, tau),
        )
        k4q, k4v = dq + dt * k3v, plant_accel(ts + dt, q + dt * k3q, dq + dt * k3v, tau)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        dq = dq + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return q, dq


def paper_sim(duration: float, substeps: int = 10, h: float = 1e-3) -> dict[str, np.ndarray]:
    """`paper-sim` for `duration` s; one row per control step k (t_k = k h), like uwml.simulate."""
    n = int(round(duration / h))
    ctrl = AstSmcEso(h=h, observer_init="zero")
    q = np.array([0.294, 0.158, -0.105])
    dq = np.zeros(3)
    qs = np.empty((n, 3))
    qrs = np.empty((n, 3))
    taus = np.empty((n, 3))
    for k in range(n):
        t = k * h
        qr, dqr, ddqr = joint_ref(t)
        tau = ctrl.step(q, dq, qr, dqr, ddqr)
        qs[k], qrs[k], taus[k] = q, qr, tau
        q, dq = rk4_period(t, q, dq, tau, h, substeps)
    return {"t": np.arange(n) * h, "q": qs, "q_ref": qrs, "tau": taus}


def self_check() -> None:
    """The model against the reference values of docs/conventions.md (and Pinocchio's C dq, when `pin` is there)."""
    q = np.array([0.294, 0.158, -0.105])
    m, _, g = dynamics(q, np.zeros(3))
    assert np.allclose(g, [0.0, 163.230, 2.4748], atol=2e-3), g
    assert abs(m[0, 0] - 11.1855) < 2e-4 and abs(m[1, 2] - 4.1834) < 2e-4, m
    assert np.allclose(ik(np.array([-0.2, L2, -0.61])), [0.2942, 0.3670, -0.2803], atol=1e-4)
    try:
        import pinocchio as pin

        from pin_leg import build_model
    except ImportError:
        return
    model = build_model()
    data = model.createData()
    dq = np.array([0.7, -1.1, 0.4])
    _, cdq, _ = dynamics(q, dq)
    want = pin.nonLinearEffects(model, data, q, dq) - pin.computeGeneralizedGravity(model, data, q)
    assert np.allclose(cdq, want, atol=1e-10), (cdq, want)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--duration",
        type=float,
        default=0.5 if quick() else 2.0,
        help="simulated seconds (default 2; extrapolated to 100 s)",
    )
    ap.add_argument(
        "--substeps", type=int, default=10, help="RK4 sub-steps per 1 ms period (default 10)"
    )
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument(
        "--compare",
        action="store_true",
        help="compare q(t) with uwml.simulate over the same duration",
    )
    ap.add_argument(
        "--dynamics",
        choices=("numpy", "pinocchio"),
        default="numpy",
        help="M, C q̇, G in numpy (default) or from Pinocchio's Python bindings",
    )
    args = ap.parse_args()
    self_check()
    global DYNAMICS
    if args.dynamics == "pinocchio":
        DYNAMICS = PinocchioDynamics()
        q, dq = np.array([0.3, 0.35, -0.25]), np.array([0.4, -0.8, 1.1])
        for a, b in zip(dynamics(q, dq), DYNAMICS(q, dq), strict=True):
            assert np.allclose(a, b, atol=1e-10), (a, b)

    ctrl = AstSmcEso(observer_init="measured")
    rng = np.random.default_rng(7)
    inputs = [
        (np.array([0.3, 0.3, -0.2]) + 0.01 * rng.uniform(-1, 1, 3), 0.1 * rng.uniform(-1, 1, 3))
        for _ in range(64)
    ]
    qr, dqr, ddqr = joint_ref(0.5)
    state = {"k": 0}

    def one_step() -> None:
        k = state["k"] = (state["k"] + 1) & 63
        ctrl.step(inputs[k][0], inputs[k][1], qr, dqr, ddqr)

    reps, batch = (11, 200) if quick() else (41, 1000)
    step = median_ns(one_step, batch=batch, repeats=reps)
    qq, dd = inputs[0]
    tau = np.zeros(3)
    plant = median_ns(
        lambda: rk4_period(1.0, qq, dd, tau, 1e-3, args.substeps),
        batch=max(10, batch // 20),
        repeats=reps,
    )

    t0 = time.perf_counter()
    res = paper_sim(args.duration, args.substeps)
    wall = time.perf_counter() - t0
    out = {
        "library": f"numpy {np.__version__}"
        + (" + Pinocchio Python bindings for M, C q̇, G" if args.dynamics == "pinocchio" else ""),
        "dynamics": args.dynamics,
        "controller_step": step,
        "plant_period": dict(plant, substeps=args.substeps),
        "paper_sim": {
            "substeps": args.substeps,
            "simulated_s": args.duration,
            "wall_s": wall,
            "wall_100s_extrapolated_s": wall * 100.0 / args.duration,
            "extrapolated_from_s": args.duration,
        },
    }
    if args.compare:
        import uwml

        ref = uwml.simulate(uwml.AstSmcEso(), scenario="paper-sim", duration=args.duration)
        assert ref.q is not None  # recorded (simulate's default)
        n = min(len(ref.q), len(res["q"]))
        out["compare_uwml_max_abs_q_diff_rad"] = float(
            np.max(np.abs(np.asarray(ref.q)[:n] - res["q"][:n]))
        )
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for key, val in out.items():
            print(f"{key}: {val}")


if __name__ == "__main__":
    main()
