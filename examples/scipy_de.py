"""scipy's differential evolution with vectorized=True: each generation is ONE simulate_batch
(population × runs rollouts over every core). Tunes ASTSMC-ESO's log10(k10) per joint.
Usage: python examples/scipy_de.py [GENERATIONS] [RUNS] (docs/tuning.md)."""

import os
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution

import uwml

# The emulated rig with model uncertainty: each seed draws one true plant (perturb=True).
SCENARIO = str(
    Path(__file__).resolve().parents[1] / "scenarios" / "paper-experiment-uncertain.toml"
)

GENS, RUNS = (int(a) for a in (sys.argv[1:] + ["10", "4"])[:2])
DURATION = float(os.environ.get("UWML_EXAMPLE_DURATION", "16"))  # [s]
base = uwml.AstSmcEsoParams.table6()


def p95(x: np.ndarray) -> np.ndarray:
    """x: shape (3, S) of log10 k10 per joint (vectorized=True) -> p95 μe [mm] per candidate."""
    cands = [base.replace(k10=list(10.0 ** x[:, i])) for i in range(x.shape[1])]
    runs = [
        {
            "params": p,
            "scenario": SCENARIO,
            "seed": s,
            "perturb": True,
            "duration": DURATION,
        }
        for p in cands
        for s in range(RUNS)
    ]
    res = uwml.simulate_batch(runs, record=False, progress=False, on_error="nan")
    mu = np.array([np.max(r.metrics()["mu_e"]) if r.error is None else 1e4 for r in res])
    return np.percentile(mu.reshape(len(cands), RUNS), 95, axis=1)


r = differential_evolution(
    p95,
    bounds=[(0.3, 1.6)] * 3,
    maxiter=GENS,
    popsize=3,
    seed=0,
    vectorized=True,
    updating="deferred",
    polish=False,
)
print(f"best p95 {r.fun:.4g} mm with k10 = {np.round(10.0**r.x, 3).tolist()}")
