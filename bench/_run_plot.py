"""bench/benchmarks.png from a results dict (matplotlib)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from _run_tables import fmt_ns, g


def plot(r: dict[str, Any], path: Path) -> bool:
    """bench/benchmarks.png: uwml beside each baseline (log scale), and the runtime's latencies."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    rust = r.get("rust", {})
    crit = lambda n: g(rust, n, "median_ns")  # noqa: E731
    groups = [
        (
            "ASTSMC-ESO step",
            [
                ("uwml (Rust)", crit("controller_step/astsmc_eso")),
                ("uwml from Python", g(r, "python", "test_step_numpy", "median_ns")),
                ("numpy", g(r, "numpy", "controller_step", "median_ns")),
                ("numpy + Pinocchio", g(r, "numpy_pin", "controller_step", "median_ns")),
            ],
        ),
        (
            "M + C + G",
            [
                ("uwml", g(r, "paired", "mcg", "uwml_median_ns")),
                ("Pinocchio C++", g(r, "paired", "mcg", "pinocchio_median_ns")),
                ("Pinocchio Python", g(r, "pinocchio_py", "figures", "mcg", "median_ns")),
            ],
        ),
        (
            "plant, 1 ms, 10 RK4",
            [
                ("uwml", crit("plant/plant_period_10")),
                ("MuJoCo", g(r, "mujoco", "figures", "plant_period_10_substeps", "median_ns")),
                ("numpy", g(r, "numpy", "plant_period", "median_ns")),
                ("numpy + Pinocchio", g(r, "numpy_pin", "plant_period", "median_ns")),
            ],
        ),
        (
            "paper-sim 100 s",
            [
                (
                    "uwml 10 sub-steps",
                    (g(r, "paper_sim", "wall_s_10_substeps", "median") or 0) * 1e9 or None,
                ),
                (
                    "uwml 1 sub-step",
                    (g(r, "paper_sim", "wall_s_1_substep", "median") or 0) * 1e9 or None,
                ),
                (
                    "numpy (extrap.)",
                    (g(r, "numpy", "paper_sim", "wall_100s_extrapolated_s") or 0) * 1e9 or None,
                ),
                (
                    "numpy + Pinocchio (extrap.)",
                    (g(r, "numpy_pin", "paper_sim", "wall_100s_extrapolated_s") or 0) * 1e9 or None,
                ),
            ],
        ),
    ]
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 5.5), gridspec_kw={"width_ratios": [3, 2]})
    labels, vals, colors = [], [], []
    y = 0.0
    yt = []
    for title, items in groups:
        for name, v in items:
            if v:
                labels.append(f"{title}: {name}")
                vals.append(v)
                colors.append("tab:blue" if name.startswith("uwml") else "tab:gray")
                yt.append(y)
                y += 1
        y += 0.6
    ax.barh(yt, vals, color=colors)
    ax.set_yticks(yt, labels, fontsize=8)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel("time per call [ns] (log; blue = uwml, grey = baseline)")
    for yy, v in zip(yt, vals, strict=True):
        ax.text(v, yy, " " + fmt_ns(v), va="center", fontsize=7)
    ax.set_title("uwml beside its baselines (medians)")
    series = []
    rc = g(r, "master", "runtime_cycle", "work_us")
    if rc:
        series.append(("runtime work, no I/O", rc))
    for tag, lab in (
        ("realtime", "rt compute_us (real time)"),
        ("lockstep", "rt compute_us (lock-step)"),
    ):
        pc_ = g(r, "runtime", tag, "report", "compute_us")
        if pc_ and pc_.get("count"):
            series.append((lab, pc_))
    pc_ = g(r, "runtime", "realtime", "report", "period_error_us")
    if pc_ and pc_.get("count"):
        series.append(("rt period error", pc_))
    hw = g(r, "runtime", "host_wakeup", "sched_fifo_80", "period_error_us")
    if hw:
        series.append(("host alone: period error (FIFO)", hw))
    qs = ("p50", "p99", "p999", "max")
    for lab, pc_ in series:
        ax2.plot(
            range(4),
            [max(float(pc_.get(q, float("nan"))), 1e-2) for q in qs],
            marker="o",
            label=lab,
        )
    ax2.axhline(20, color="tab:red", ls="--", lw=1, label="target: work p99 ≤ 20 µs")
    ax2.set_xticks(range(4), ["p50", "p99", "p99.9", "max"])
    ax2.set_yscale("log")
    ax2.set_ylabel("µs (log)")
    ax2.set_title("1 kHz runtime on the virtual bus")
    ax2.legend(fontsize=7)
    fig.suptitle(
        f"{r.get('date', '')} · {g(r, 'machine', 'Model name')}, 2 vCPUs · load averages per section in BENCHMARKS.md",
        fontsize=8,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True
