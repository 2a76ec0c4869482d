"""Pinocchio Python-bindings baseline: M, C, G of the leg of docs/conventions.md from Python, as a user would call it.

Prints one JSON object; ns per call, medians. The inputs cycle through 64 configurations like
the C++ baseline and the uwml benches.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_ns, quick  # noqa: E402
from pin_leg import build_model, check  # noqa: E402


def main() -> None:
    model = build_model()
    check(model)
    data = model.createData()
    rng = np.random.default_rng(7)
    qs = [np.array([0.3, 0.3, -0.2]) + 0.3 * rng.uniform(-1, 1, 3) for _ in range(64)]
    dqs = [rng.uniform(-1, 1, 3) for _ in range(64)]
    state = {"k": 0}

    def nxt() -> tuple[np.ndarray, np.ndarray]:
        k = state["k"] = (state["k"] + 1) & 63
        return qs[k], dqs[k]

    def crba() -> None:
        q, _ = nxt()
        pin.crba(model, data, q)

    def cor() -> None:
        q, dq = nxt()
        pin.computeCoriolisMatrix(model, data, q, dq)

    def grav() -> None:
        q, _ = nxt()
        pin.computeGeneralizedGravity(model, data, q)

    def mcg() -> None:
        q, dq = nxt()
        pin.crba(model, data, q)
        pin.computeCoriolisMatrix(model, data, q, dq)
        pin.computeGeneralizedGravity(model, data, q)

    def m_nle() -> None:
        q, dq = nxt()
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, dq)

    reps, batch = (21, 500) if quick() else (101, 2000)
    figures = {
        name: median_ns(fn, batch=batch, repeats=reps)
        for name, fn in [
            ("crba", crba),
            ("coriolis_matrix", cor),
            ("gravity", grav),
            ("mcg", mcg),
            ("m_nle", m_nle),
        ]
    }
    print(
        json.dumps(
            {
                "library": "pinocchio (Python bindings)",
                "version": pin.__version__,
                "figures": figures,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
