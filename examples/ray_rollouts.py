"""A Ray script: one candidate's perturbed rollouts split across a Ray cluster's nodes, gathered
in run order — what `uwml tune --ray` does per trial. Starts a local Ray when no cluster is
given. Usage: python examples/ray_rollouts.py [RUNS] [ADDRESS] (docs/tuning.md)."""

import os
import sys
from pathlib import Path

import numpy as np
import ray

import uwml

# The emulated rig with model uncertainty: each seed draws one true plant (perturb=True).
SCENARIO = str(
    Path(__file__).resolve().parents[1] / "scenarios" / "paper-experiment-uncertain.toml"
)

RUNS = int(sys.argv[1]) if len(sys.argv) > 1 else 16
DURATION = float(os.environ.get("UWML_EXAMPLE_DURATION", "16"))  # [s]


@ray.remote(num_cpus=1)
def rollouts(runs: list[dict[str, object]]) -> list[float]:
    res = uwml.simulate_batch(runs, record=False, progress=False, threads=1, on_error="nan")
    return [float(np.max(r.metrics()["mu_e"])) if r.error is None else float("nan") for r in res]


if len(sys.argv) > 2:
    ray.init(address=sys.argv[2])
else:
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
p = uwml.AstSmcEsoParams.table6()  # parameter objects pickle: they travel to the workers
runs = [
    {"params": p, "scenario": SCENARIO, "seed": s, "perturb": True, "duration": DURATION}
    for s in range(RUNS)
]
chunks = max(1, int(ray.cluster_resources().get("CPU", 1)))
cut = [round(i * RUNS / chunks) for i in range(chunks + 1)]
mu = [
    m
    for part in ray.get([rollouts.remote(runs[a:b]) for a, b in zip(cut, cut[1:], strict=False)])
    for m in part
]
print(f"Table 6 over {RUNS} perturbed runs: p95 {np.nanpercentile(mu, 95):.4g} mm")
ray.shutdown()
