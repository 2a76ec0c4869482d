"""Scale-out of `uwml tune --ray`: the same trial batch on the local pool and on local Ray clusters.

What a trial of `uwml tune` evaluates — one gains candidate on N perturbed rollouts of
`scenarios/paper-experiment-uncertain.toml` — run through the tuner's own `Pool`:

- `local x1`, `local x2`: the local pool (`simulate_batch`, GIL released) on 1 and 2 threads;
- `ray 1 node`: a Ray cluster of one node with 1 CPU (`ray.cluster_utils.Cluster`, loopback,
  no dashboard); `ray 2 nodes`: the same with a second 1-CPU node — each trial's batch is split
  into one chunk per CPU and gathered in run order.

Each configuration runs one warm-up batch (worker start-up, imports), then `--reps` timed batches;
the table gives the median wall time, rollouts/s, the per-run results' agreement with the local
pool (bit for bit) and the ratios: Ray 2 nodes / 1 node (the scale-out), Ray against the local
pool on the same CPUs (the overhead). On a 2-core machine the two "nodes" are two processes on the
same host, so the scale-out is bounded by the host's two cores; figures on a shared machine are
only meaningful beside the load average printed with them.

    .venv/bin/python bench/ray_scaling.py [--runs 16] [--duration 16] [--reps 5] [--out DIR]

Writes DIR/ray_scaling.json and DIR/ray_scaling.png (default out/ray-scaling); `make ray-bench`.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
SCENARIO = str(REPO / "scenarios" / "paper-experiment-uncertain.toml")

# Ray reads these at import: no usage reports, no dashboard, nothing beyond loopback.
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
# Without this Ray maps 127.0.0.1 to the host's routable address and the driver then connects
# there; with it everything stays on loopback (as in tests/test_tune.py).
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
os.environ.setdefault("RAY_DISABLE_IMPORT_WARNING", "1")


def _runs(n: int, duration: float) -> list[dict[str, Any]]:
    import uwml

    p = uwml.AstSmcEsoParams.table6()
    return [
        {
            "params": p,
            "scenario": SCENARIO,
            "seed": 10_000 + s,
            "perturb": True,
            "duration": duration,
        }
        for s in range(n)
    ]


def _time(pool: Any, runs: list[dict[str, Any]], reps: int, label: str) -> dict[str, Any]:
    import numpy as np

    pool.evaluate(runs)  # warm-up: workers start, import uwml, fault in the code
    walls: list[float] = []
    mu = None
    for i in range(reps):
        t0 = time.perf_counter()
        st = pool.evaluate(runs)
        walls.append(time.perf_counter() - t0)
        mu = st.mu
        print(
            f"  {label}: batch {i + 1}/{reps} {walls[-1]:.2f} s (load {os.getloadavg()[0]:.2f})",
            file=sys.stderr,
            flush=True,
        )
    med = statistics.median(walls)
    return {
        "label": label,
        "walls_s": walls,
        "median_s": med,
        "rollouts_per_s": len(runs) / med,
        "mu": [float(x) for x in np.asarray(mu)],
    }


def _ray_cluster(nodes: int) -> Any:
    from ray.cluster_utils import Cluster

    c = Cluster(
        initialize_head=True,
        head_node_args={"num_cpus": 1, "include_dashboard": False, "node_ip_address": "127.0.0.1"},
    )
    for _ in range(nodes - 1):
        c.add_node(num_cpus=1, node_ip_address="127.0.0.1")
    c.wait_for_nodes()
    return c


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=16, help="rollouts per batch (default 16)")
    ap.add_argument(
        "--duration",
        type=float,
        default=16.0,
        help="rollout length [s], past the 8-s start of the metrics window (default 16)",
    )
    ap.add_argument("--reps", type=int, default=5, help="timed batches per configuration")
    ap.add_argument("--out", type=Path, default=REPO / "out" / "ray-scaling")
    a = ap.parse_args(argv)
    if a.runs < 2 or a.reps < 1 or not (9.0 <= a.duration <= 40.0):
        ap.error(
            "--runs >= 2, --reps >= 1, --duration in [9, 40] s (the metrics window starts at 8 s)"
        )

    sys.path.insert(0, str(REPO / "python"))
    import ray

    from uwml.commands import tune as T

    runs = _runs(a.runs, a.duration)
    load0 = os.getloadavg()
    rows: list[dict[str, Any]] = []
    for threads in (1, 2):
        print(f"local pool, {threads} thread(s)", file=sys.stderr)
        rows.append(_time(T.Pool(None, threads), runs, a.reps, f"local x{threads}"))
    for nodes in (1, 2):
        print(f"ray, {nodes} node(s) of 1 CPU", file=sys.stderr)
        cluster = _ray_cluster(nodes)
        pool = T.Pool(cluster.address)
        try:
            rows.append(_time(pool, runs, a.reps, f"ray {nodes} node{'s' if nodes > 1 else ''}"))
        finally:
            pool.close()
            if ray.is_initialized():
                ray.shutdown()
            cluster.shutdown()
    by = {r["label"]: r for r in rows}
    ref = by["local x1"]["mu"]
    for r in rows:
        r["same_as_local"] = r["mu"] == ref
    res = {
        "runs": a.runs,
        "duration_s": a.duration,
        "reps": a.reps,
        "cpus": os.cpu_count(),
        "loadavg_before": load0,
        "loadavg_after": os.getloadavg(),
        "rows": rows,
        "scale_out_ray_2_vs_1": by["ray 1 node"]["median_s"] / by["ray 2 nodes"]["median_s"],
        "local_2_vs_1": by["local x1"]["median_s"] / by["local x2"]["median_s"],
        "ray_overhead_1cpu": by["ray 1 node"]["median_s"] / by["local x1"]["median_s"] - 1.0,
        "ray_overhead_2cpu": by["ray 2 nodes"]["median_s"] / by["local x2"]["median_s"] - 1.0,
    }
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "ray_scaling.json").write_text(json.dumps(res, indent=1))
    print(
        f"{a.runs} rollouts of {a.duration:g} s, median of {a.reps} batches, "
        f"load {load0[0]:.2f} -> {res['loadavg_after'][0]:.2f}"
    )
    print(f"{'configuration':<14} {'median [s]':>10} {'rollouts/s':>11} {'same results':>13}")
    for r in rows:
        print(
            f"{r['label']:<14} {r['median_s']:>10.3f} {r['rollouts_per_s']:>11.2f} "
            f"{'yes' if r['same_as_local'] else 'NO':>13}"
        )
    print(
        f"ray 2 nodes vs 1: {res['scale_out_ray_2_vs_1']:.2f}x   local 2 threads vs 1: "
        f"{res['local_2_vs_1']:.2f}x   ray overhead vs local pool: "
        f"{100 * res['ray_overhead_1cpu']:+.1f} % (1 CPU), {100 * res['ray_overhead_2cpu']:+.1f} % "
        "(2 CPUs)"
    )
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 3.2))
        labels = [r["label"] for r in rows]
        ax.bar(labels, [r["rollouts_per_s"] for r in rows], color="tab:blue")
        for i, r in enumerate(rows):
            ax.plot([i] * len(r["walls_s"]), [a.runs / w for w in r["walls_s"]], "k.", ms=4)
        ax.set_ylabel("rollouts / s")
        ax.set_title(f"one trial's batch: {a.runs} × {a.duration:g} s rollouts (dots: each batch)")
        fig.tight_layout()
        fig.savefig(a.out / "ray_scaling.png", dpi=120)
        plt.close(fig)
    except ImportError:
        pass
    return 0 if all(r["same_as_local"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
