"""Optuna on the Python API: tune ASTSMC-ESO's k10 and lambda1 for the p95 foot error over
perturbed models (docs/tuning.md). Usage: python examples/optuna_tune.py [TRIALS] [RUNS]."""

import os
import sys
from pathlib import Path

import numpy as np
import optuna

import uwml

# The emulated rig with model uncertainty: each seed draws one true plant (perturb=True).
SCENARIO = str(
    Path(__file__).resolve().parents[1] / "scenarios" / "paper-experiment-uncertain.toml"
)

TRIALS, RUNS = (int(a) for a in (sys.argv[1:] + ["30", "8"])[:2])
DURATION = float(os.environ.get("UWML_EXAMPLE_DURATION", "16"))  # [s]; metrics from 8 s
base = uwml.AstSmcEsoParams.table6()


def objective(trial: optuna.Trial) -> float:
    k10 = [trial.suggest_float(f"k10_{j}", 2.0, 40.0, log=True) for j in range(3)]
    lam = [trial.suggest_float(f"lambda1_{j}", 200.0, 1200.0, log=True) for j in range(3)]
    p = base.replace(k10=k10, lambda1=lam)
    runs = [
        {
            "params": p,
            "scenario": SCENARIO,
            "seed": s,
            "perturb": True,
            "duration": DURATION,
        }
        for s in range(RUNS)
    ]
    res = uwml.simulate_batch(runs, record=False, progress=False, on_error="nan")
    mu = [np.max(r.metrics()["mu_e"]) if r.error is None else 1e4 for r in res]
    return float(np.percentile(mu, 95))  # [mm]


optuna.logging.set_verbosity(optuna.logging.WARNING)
study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=0))
study.optimize(objective, n_trials=TRIALS)
print(f"best p95 {study.best_value:.4g} mm with {study.best_params}")
