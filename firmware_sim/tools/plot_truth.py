"""Plot a `uwml plant --truth` CSV: joint angles, motor torques, brakes and 402 states per cycle.

    python firmware_sim/tools/plot_truth.py truth.csv out.png [--title TEXT]
"""
from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path
from typing import List, Optional

STATES = [  # (mask, value, name) as CiA 402 decodes the statusword
    (0x6F, 0x27, "OE"),
    (0x6F, 0x07, "QS"),
    (0x6F, 0x23, "SO"),
    (0x6F, 0x21, "RTSO"),
    (0x4F, 0x0F, "FRA"),
    (0x4F, 0x08, "FAULT"),
    (0x4F, 0x40, "SOD"),
    (0x4F, 0x00, "NRTSO"),
]


def state_index(sw: int) -> int:
    for i, (mask, value, _) in enumerate(STATES):
        if sw & mask == value:
            return i
    return len(STATES)


def plot(truth: Path, out: Path, title: Optional[str] = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(truth, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{truth}: no rows")
    t = [float(r["t_s"]) for r in rows]
    fig, ax = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for j in (1, 2, 3):
        ax[0].plot(t, [float(r[f"q{j}_rad"]) for r in rows], label=f"q{j}")
        ax[1].plot(t, [float(r[f"tau{j}_nm"]) for r in rows], label=f"τ{j}")
        ax[2].step(t, [int(r[f"brake{j}"]) + 0.02 * j for r in rows], where="post", label=f"brake {j}")
        ax[3].step(t, [state_index(int(r[f"sw{j}"], 16)) for r in rows], where="post", label=f"node {j}")
    # Shade each run of cycles stepped by the drives' own clock (no SYNC alive).
    start = None
    for i, r in enumerate(rows + [{"clock": "sync"}]):
        if r["clock"] == "own" and start is None:
            start = t[i]
        elif r["clock"] != "own" and start is not None:
            for a in ax:
                a.axvspan(start, t[i - 1], color="0.9", zorder=0)
            start = None
    ax[0].set_ylabel("joint angle [rad]")
    ax[1].set_ylabel("motor torque at joint [N·m]")
    ax[2].set_ylabel("brake locked")
    ax[3].set_ylabel("CiA 402 state")
    ax[3].set_yticks(range(len(STATES)), [s[2] for s in STATES])
    ax[3].set_xlabel("plant time [s] (grey: stepped by the drives' own clock)")
    for a in ax:
        a.legend(loc="upper right", fontsize=8)
        a.grid(True, alpha=0.3)
    fig.suptitle(title or f"uwml plant truth: {truth.name}")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("truth", type=Path)
    p.add_argument("out", type=Path)
    p.add_argument("--title")
    a = p.parse_args(argv)
    plot(a.truth, a.out, a.title)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
