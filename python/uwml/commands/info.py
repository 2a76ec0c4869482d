"""``uwml info``: the leg model at the paper's start pose and the trajectory's envelope."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..cli import Command, command

if TYPE_CHECKING:
    import uwml

#: The paper's initial state (Section 5.1, `paper-sim` of docs/scenarios.md).
START_Q = (0.294, 0.158, -0.105)
JOINTS = ("q1 hip yaw", "q2 hip pitch", "q3 knee pitch")


def _vec(v: Sequence[float] | np.ndarray, fmt: str = "{:+10.4f}") -> str:
    return " ".join(fmt.format(x) for x in v)


def _matrix(name: str, m: np.ndarray, unit: str, fmt: str = "{:+10.4f}") -> list[str]:
    # Aligned with the "  name     = [" rows around it; the name and unit on the middle row.
    lines = []
    for i, row in enumerate(m):
        head = f"  {name:<8s} = " if i == 1 else " " * 13
        lines.append(f"{head}[ {_vec(row, fmt)} ]" + (f"  {unit}" if i == 1 else ""))
    return lines


def envelope(gait: uwml.Gait, samples: int = 8001) -> dict[str, np.ndarray]:
    """min/max over one period of q_ref, dq_ref, ddq_ref (each shape (2, 3): rows min, max)."""
    t = np.linspace(0.0, gait.period, samples)
    q, dq, ddq = gait.sample(t)
    return {
        "t": t,
        "q": q,
        "dq": dq,
        "ddq": ddq,
        "q_env": np.stack([q.min(0), q.max(0)]),
        "dq_env": np.stack([dq.min(0), dq.max(0)]),
        "ddq_env": np.stack([ddq.min(0), ddq.max(0)]),
    }


def report(plot: str | None = None) -> str:
    import uwml

    leg = uwml.LegModel()
    gait = uwml.Gait()
    q = np.array(START_Q)
    out: list[str] = []
    out.append(
        f"uwml {uwml.__version__} — underwater mechanical leg (docs/conventions.md, Tables 1–2)"
    )
    out.append("")
    out.append(
        f"  D-H lengths L1, L2, L3 = {_vec(leg.lengths, '{:.3f}')} m; "
        f"masses = {_vec(leg.masses, '{:.3f}')} kg; g = {leg.g} m/s²"
    )
    out.append("")
    out.append("Paper start pose (Section 5.1)")
    out.append(f"  q        = [ {_vec(q)} ]  rad")
    out.append(f"  foot p   = [ {_vec(leg.fk(q))} ]  m (base frame, z up)")
    out.extend(_matrix("M(q)", leg.mass_matrix(q), "kg·m²"))
    out.append(f"  G(q)     = [ {_vec(leg.gravity(q), '{:+10.4f}')} ]  N·m")
    q0, _, _ = gait.joint_ref(0.0)
    p0, _, _ = gait.foot(0.0)
    out.append("")
    out.append(
        f"Reference gait (eq. 37 with the (t − Tm) fix): S0 = {gait.s0} m, H0 = {gait.h0} m, "
        f"T = {gait.period} s, Tm = {gait.t_m} s, z0 = {gait.z0} m, y = {gait.y0} m"
    )
    out.append(f"  q_ref(0) = [ {_vec(q0)} ]  rad   (foot [ {_vec(p0)} ] m)")
    dist = float(np.linalg.norm(leg.fk(q) - p0))
    out.append(f"  start pose → path start: {1e3 * dist:.1f} mm")
    env = envelope(gait)
    out.append("")
    out.append(f"Joint-space envelope over one period ({len(env['t'])} samples)")
    out.append(f"  {'':14s} {'q_ref [rad]':>23s} {'dq_ref [rad/s]':>23s} {'ddq_ref [rad/s²]':>23s}")
    for j, name in enumerate(JOINTS):
        cells = []
        for key in ("q_env", "dq_env", "ddq_env"):
            lo, hi = env[key][0, j], env[key][1, j]
            cells.append(f"[{lo:+9.4f}, {hi:+9.4f}]")
        out.append(f"  {name:14s} " + " ".join(f"{c:>23s}" for c in cells))
    if plot:
        _plot(env, plot)
        out.append("")
        out.append(f"plot: {plot}")
    return "\n".join(out)


def _plot(env: dict[str, np.ndarray], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, key, unit in zip(axes, ("q", "dq", "ddq"), ("rad", "rad/s", "rad/s²"), strict=True):
        for j in range(3):
            ax.plot(env["t"], env[key][:, j], label=f"joint {j + 1}")
        ax.set_ylabel(f"{key}_ref [{unit}]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Reference gait in joint space (eq. 37, one period)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


@command(
    "info", "print the leg model at the paper's start pose and the gait's joint-space envelope"
)
def configure(parser: argparse.ArgumentParser) -> Command:
    parser.add_argument(
        "--plot", metavar="PNG", help="also plot q_ref, dq_ref, ddq_ref over one period"
    )

    def run(args: argparse.Namespace) -> int:
        print(report(plot=args.plot))
        return 0

    return run
