"""MuJoCo baseline for plant stepping: the leg of docs/conventions.md (bench/leg.xml), one 1 ms control period
= 10 RK4 steps of 0.1 ms with the torque held (qfrc_applied), as uwml's plant does by default.

Before timing, the model is checked against the reference M and G of docs/conventions.md, and one period from a
moving state is checked against the numpy baseline's RK4 (same ODE, same scheme): the two must
agree, or the timing compares different work. Prints one JSON object.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import mujoco
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _timing import median_ns, quick  # noqa: E402


def load() -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(HERE / "leg.xml"))
    return model, mujoco.MjData(model)


def check(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    data.qpos[:] = [0.294, 0.158, -0.105]
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    m = np.zeros((3, 3))
    mujoco.mj_fullM(model, data, m)
    assert np.allclose(data.qfrc_bias, [0.0, 163.230, 2.4748], atol=2e-3), data.qfrc_bias
    assert abs(m[0, 0] - 11.1855) < 2e-4 and abs(m[1, 2] - 4.1834) < 2e-4, m
    # One period from a moving state against the numpy RK4 of the same rigid plant.
    import numpy_baseline as nb

    q0, dq0, tau = (
        np.array([0.3, 0.35, -0.25]),
        np.array([0.4, -0.8, 1.1]),
        np.array([5.0, 180.0, 10.0]),
    )
    mujoco.mj_resetData(model, data)
    data.qpos[:], data.qvel[:], data.qfrc_applied[:] = q0, dq0, tau
    mujoco.mj_step(model, data, nstep=10)
    q1, dq1 = nb.rk4_period(0.0, q0, dq0, tau, 1e-3, 10)
    diff = float(max(np.max(np.abs(data.qpos - q1)), np.max(np.abs(data.qvel - dq1))))
    assert diff < 1e-9, diff
    return diff


def main() -> None:
    model, data = load()
    diff = check(model, data)
    mujoco.mj_resetData(model, data)
    data.qpos[:] = [0.294, 0.158, -0.105]
    data.qfrc_applied[:] = [0.0, 163.23, 2.47]  # about gravity: the leg stays near the pose

    def period() -> None:
        mujoco.mj_step(model, data, nstep=10)

    def substep() -> None:
        mujoco.mj_step(model, data)

    reps, batch = (11, 200) if quick() else (101, 1000)
    fig_period = median_ns(period, batch=batch, repeats=reps)
    fig_sub = median_ns(substep, batch=batch, repeats=reps)
    out = {
        "library": f"mujoco {mujoco.__version__}",
        "integrator": "RK4, timestep 1e-4 s, mj_step(nstep=10) per 1 ms period, torque held in qfrc_applied",
        "check_vs_numpy_rk4_max_abs": diff,
        "figures": {
            "plant_period_10_substeps": fig_period,
            "plant_substep": fig_sub,
        },
        "plant_100s_10_substeps_s": fig_period["median_ns"] * 1e5 * 1e-9,
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
