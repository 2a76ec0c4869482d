"""Plot and markdown helpers for ``uwml reproduce`` and ``uwml compare``.

Plots use matplotlib's non-interactive Agg backend and are written as PNG; long traces are
decimated for drawing only (every figure states its decimation-free source arrays in the report).
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any, Protocol

import numpy as np

AXES = ("x", "y", "z")
JOINTS = ("joint 1", "joint 2", "joint 3")


class Run(Protocol):
    """A recorded run: a ``uwml.SimResult`` (or a dict with the same keys)."""

    def __getitem__(self, key: str, /) -> Any: ...
    def get(self, key: str, default: Any = None, /) -> Any: ...


def _plt() -> ModuleType:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def sha256_file(path: Path) -> str:
    """SHA-256 of a file's bytes, hex."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def decimate(n: int, max_points: int = 8000) -> slice:
    """A slice keeping at most ``max_points`` of ``n`` samples, evenly strided."""
    step = max(1, n // max_points)
    return slice(0, n, step)


def envelope(t: np.ndarray, y: np.ndarray, max_points: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """Decimate a spiky signal for drawing without losing its peaks: per bucket, the minimum and
    the maximum (in time order). ``y`` is 1-D."""
    n = len(t)
    if n <= 2 * max_points:
        return t, y
    b = n // max_points
    m = (n // b) * b
    tb = t[:m].reshape(-1, b)
    yb = y[:m].reshape(-1, b)
    i_min = np.argmin(yb, axis=1)
    i_max = np.argmax(yb, axis=1)
    rows = np.arange(len(yb))
    first = np.minimum(i_min, i_max)
    second = np.maximum(i_min, i_max)
    tt = np.column_stack([tb[rows, first], tb[rows, second]]).ravel()
    yy = np.column_stack([yb[rows, first], yb[rows, second]]).ravel()
    return tt, yy


def fmt(x: float, digits: int = 3) -> str:
    """Compact scientific/fixed formatting for tables."""
    if x != x:  # NaN
        return "–"
    if x == 0.0:
        return "0"
    if abs(x) >= 1e-2 and abs(x) < 1e4:
        return f"{x:.{digits}g}"
    return f"{x:.{digits - 1}e}"


def vec(v: Iterable[float], digits: int = 3) -> str:
    """A 3-vector as ``[a, b, c]`` with :func:`fmt`."""
    return "[" + ", ".join(fmt(float(x), digits) for x in v) + "]"


def md_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A GitHub-markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(lines)


def plot_foot(run: Run, path: Path, title: str) -> None:
    """Fig. 7 analogue: the foot path (x–z plane, reference and actual) and the foot error."""
    plt = _plt()
    t, foot, ref = run["t"], run["foot"], run["foot_ref"]
    s = decimate(len(t))
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    ax[0].plot(ref[s, 0], ref[s, 2], "k--", lw=1, label="reference")
    ax[0].plot(foot[s, 0], foot[s, 2], lw=0.8, label="foot (true plant)")
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("z [m]")
    ax[0].set_title("(a) foot trajectory")
    ax[0].legend(loc="best", fontsize=8)
    # The error panel shows the metrics window (the approach transient would hide the rest).
    t_from = run.get("metrics_window", (t[0], t[-1]))[0]
    keep = t >= min(t_from, t[-1])
    err = ((ref - foot) * 1e3)[keep]
    tk = t[keep]
    for i, a in enumerate(AXES):
        ax[1].plot(*envelope(tk, err[:, i]), lw=0.7, label=f"e_{a}")
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("foot error [mm]")
    ax[1].set_title(f"(b) foot trajectory tracking error, t ≥ {t_from:g} s")
    legend_outside(ax[1], fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_joints(run: Run, path: Path, title: str) -> None:
    """Fig. 8 analogue: joint positions (reference and actual) and joint errors."""
    plt = _plt()
    t, q, qr = run["t"], run["q"], run["q_ref"]
    s = decimate(len(t))
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    t_from = run.get("metrics_window", (t[0], t[-1]))[0]
    keep = t >= min(t_from, t[-1])
    tk, ek = t[keep], (qr - q)[keep]
    for i in range(3):
        ax[0].plot(t[s], qr[s, i], "k--", lw=0.8)
        ax[0].plot(t[s], q[s, i], lw=0.8, label=f"q{i + 1}")
        ax[1].plot(*envelope(tk, ek[:, i]), lw=0.7, label=f"e{i + 1}")
    ax[0].set_title("(a) joint position (dashed: reference)")
    ax[0].set_xlabel("t [s]")
    ax[0].set_ylabel("[rad]")
    legend_outside(ax[0], fontsize=8)
    ax[1].set_title(f"(b) joint position tracking error, t ≥ {t_from:g} s")
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("[rad]")
    legend_outside(ax[1], fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_uncertainty_torque(run: Run, path: Path, title: str) -> None:
    """Fig. 9 analogue: x̂3 against the true injected uncertainty, per joint, and the torques."""
    plt = _plt()
    t, x3, x3t, tau = run["t"], run["x3_hat"], run["x3_true"], run["tau"]
    s = decimate(len(t))
    fig, ax = plt.subplots(2, 2, figsize=(12, 7))
    for i in range(3):
        a = ax.flat[i]
        a.plot(t[s], x3t[s, i], "k", lw=1.2, alpha=0.6, label="true −Mn⁻¹Δ")
        a.plot(t[s], x3[s, i], lw=0.7, label="ESO x̂3")
        # The start transient (x̂ = 0 against the true state) would flatten the rest: scale
        # the axis to t ≥ 1 s, as the paper's figure does.
        late = t >= min(1.0, t[-1] / 2)
        vals = np.concatenate([x3t[late, i], x3[late, i]])
        vals = vals[np.isfinite(vals)]
        if vals.size:
            lo, hi = float(vals.min()), float(vals.max())
            pad = 0.1 * max(hi - lo, 1e-9)
            a.set_ylim(lo - pad, hi + pad)
        a.set_title(f"(a{i + 1}) uncertainty, joint {i + 1} [rad/s²]")
        a.set_xlabel("t [s]")
        legend_outside(a, fontsize=8)
    a = ax.flat[3]
    for i in range(3):
        a.plot(t[s], tau[s, i], lw=0.7, label=f"τ{i + 1}")
    a.set_title("(b) joint control torque [N·m]")
    a.set_xlabel("t [s]")
    a.set_yscale("symlog", linthresh=100.0)
    legend_outside(a, fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_l(run: Run, path: Path, title: str) -> None:
    """Fig. 10 analogue: the adaptive function L_i(t)."""
    plt = _plt()
    t, big_l = run["t"], run["L"]
    s = decimate(len(t))
    fig, ax = plt.subplots(figsize=(8, 4))
    for i in range(3):
        ax.plot(t[s], big_l[s, i], lw=0.8, label=f"L{i + 1}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("L [1]")
    ax.set_title(title)
    legend_outside(ax, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_metric_bars(
    table: dict[str, dict[str, list[float]]],
    path: Path,
    title: str,
    reference: dict[str, dict[str, list[float]]] | None = None,
) -> None:
    """Grouped bars of Me, μe, σe per axis and controller (log scale); ``reference`` (Table 7)
    drawn as black ticks where given."""
    plt = _plt()
    names = list(table)
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    width = 0.8 / max(1, len(names))
    for m, key in enumerate(("Me", "mu_e", "sigma_e")):
        a = ax[m]
        for c, name in enumerate(names):
            vals = table[name][key]
            xs = np.arange(3) + c * width
            a.bar(xs, vals, width, label=name)
            if reference and name in reference:
                a.scatter(xs, reference[name][key], marker="_", s=200, color="k", zorder=3)
        a.set_xticks(np.arange(3) + 0.4 - width / 2)
        a.set_xticklabels(AXES)
        a.set_yscale("log")
        a.set_title({"Me": "Me [mm]", "mu_e": "μe [mm]", "sigma_e": "σe [mm]"}[key])
    legend_outside(ax[-1], fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def hist_bulk(
    ax: Any, values: np.ndarray, label: str | None = None, quantile: float = 0.999, **kw: Any
) -> None:
    """A histogram that shows the bulk of a long-tailed sample as well as its tail.

    Positive samples spanning more than a factor of 20 get logarithmic bins on a log axis (a
    bulk near 100 µs and a tail at 5 ms are then both visible); otherwise linear bins up to the
    ``quantile``, with the rest folded into one overflow bar (its count and the maximum in the
    legend). Counts are on a log axis either way, so rare bins stay visible.
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        ax.text(0.5, 0.5, "no samples", ha="center", va="center", transform=ax.transAxes)
        return
    lo, top = float(v.min()), float(v.max())
    if lo > 0 and top / lo > 20:
        ax.hist(v, bins=np.geomspace(lo, top, 81), log=True, label=label, **kw)
        ax.set_xscale("log")
        return
    hi = float(np.quantile(v, quantile))
    if hi <= lo:
        hi = lo + max(abs(lo) * 1e-3, 1e-9)
    over = v > hi
    bins = np.linspace(lo, hi, 81)
    width = bins[1] - bins[0]
    shown = np.where(over, hi + 0.5 * width, v)
    text = label or ""
    if over.any():
        text += f"{'; ' if text else ''}{int(over.sum())} above {fmt(hi)} (max {fmt(top)})"
    ax.hist(shown, bins=np.append(bins, hi + width), log=True, label=text or None, **kw)
    if over.any():
        ax.axvline(hi, color="k", lw=0.6, ls=":")


def log_if_wide(ax: Any, values: np.ndarray) -> None:
    """A log y axis for a positive signal spanning more than a factor of 20 (bulk and spikes)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size and float(v.min()) > 0 and float(v.max()) / float(v.min()) > 20:
        ax.set_yscale("log")


def legend_outside(ax: Any, **kw: Any) -> None:
    """A legend to the right of the axes, where it cannot hide data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def plot_foot_errors(runs: dict[str, Run], path: Path, title: str, t0: float) -> None:
    """Foot error per axis over time (Fig. 12b analogue), from ``t0``: one panel per controller.

    One panel each, with its own scale, because the controllers' errors differ by orders of
    magnitude (SMC-ESO's switching chatter of about ±2 mm would flatten the others' traces to a
    line); each panel's title gives its largest error, so the scales can be compared.
    """
    plt = _plt()
    names = list(runs)
    fig, ax = plt.subplots(len(names), 1, figsize=(11, 2.3 * len(names) + 1.0), sharex=True)
    axes = np.atleast_1d(ax)
    for a, name in zip(axes, names, strict=True):
        run = runs[name]
        t = run["t"]
        keep = t >= t0
        err = (run["foot_ref"] - run["foot"])[keep] * 1e3
        for i, axis in enumerate(AXES):
            a.plot(*envelope(t[keep], err[:, i]), lw=0.6, label=f"e_{axis}")
        peak = float(np.max(np.abs(err))) if err.size else float("nan")
        a.set_title(f"{name}: max |e| {fmt(peak)} mm", fontsize=10, loc="left")
        a.set_ylabel("[mm]")
        a.grid(True, alpha=0.3)
    legend_outside(axes[0], fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_ablation(
    ablation: dict[str, dict[str, dict[str, list[float]]]], path: Path, title: str
) -> None:
    """μe (mean over axes) per bench effect alone and controller, log scale."""
    plt = _plt()
    effects = list(ablation)
    names = list(next(iter(ablation.values())))
    fig, ax = plt.subplots(figsize=(12, 4.5))
    width = 0.8 / max(1, len(names))
    for c, name in enumerate(names):
        vals = [float(np.mean(ablation[e][name]["mu_e"])) for e in effects]
        ax.bar(np.arange(len(effects)) + c * width, vals, width, label=name)
    ax.set_xticks(np.arange(len(effects)) + 0.4 - width / 2)
    ax.set_xticklabels(effects, rotation=20)
    ax.set_yscale("log")
    ax.set_ylabel("mean over axes of μe [mm]")
    ax.set_title(title)
    legend_outside(ax, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
