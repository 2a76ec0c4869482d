"""``uwml reproduce --out DIR``: the paper's Section 5 in one command.

Runs ASTSMC-ESO with Table 3 on ``paper-sim`` and ``paper-sim-uw`` (docs/scenarios.md) in parallel, writes
PNG figures analogous to the paper's Figs. 7–10 for each, and ``DIR/report.md`` with the figures
per condition window and the acceptance check (max joint error ≤ 1e-5 rad, max foot error
≤ 1e-2 mm per axis over the metrics window).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..cli import Command, command, is_quiet, log

SCENARIOS = ("paper-sim", "paper-sim-uw")
CONDITIONS = {
    (2.0, 20.0): "condition 1 (nominal)",
    (20.0, 40.0): "condition 2: M, C, G × (1 + 0.5 sin 0.25πt), eq. (38)",
    (40.0, 60.0): "condition 1 (nominal)",
    (60.0, 80.0): "condition 3: d = 50 sin 0.25πt N·m, eq. (39)",
    (80.0, 100.0): "condition 1 (nominal)",
}
JOINT_LIMIT_RAD = 1e-5
FOOT_LIMIT_MM = 1e-2


def run_reproduce(
    out: Path, duration: float | None = None, progress: bool = True
) -> dict[str, Any]:
    """Run both scenarios, write the figures and the report; return the summary dict."""
    from .. import report as rp
    from .. import simulate_batch

    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    runs = simulate_batch(
        [
            {"controller": "ASTSMC-ESO", "gains": "table3", "scenario": s, "duration": duration}
            for s in SCENARIOS
        ],
        progress=progress,
        record=True,
    )
    sim_wall = time.perf_counter() - start
    lines = [
        "# uwml reproduce — the paper's Section 5",
        "",
        'ASTSMC-ESO with Table 3 (ω0 = 60, observer_init = "zero"), fixed step h = 1 ms, RK4 plant '
        "with 10 sub-steps (docs/discretisation.md). `paper-sim`: the rigid leg with conditions (38) on [20, 40] s "
        "and (39) on [60, 80] s. `paper-sim-uw`: the same plus the underwater terms of "
        "docs/disturbances.md (1000 m, 2 °C; added mass in the plant and in Mn; the controller "
        "compensates τfn = 0.9 τf, τsn = 0.9 τs, τwn = drag + buoyancy).",
        "",
    ]
    try:
        import matplotlib  # noqa: F401

        have_plt = True
    except ImportError:
        log.warning('reproduce: matplotlib is not installed, no figures (pip install "uwml[plot]")')
        have_plt = False
    n_figs, drawn = 4 * len(runs), 0
    summary: dict[str, Any] = {
        "scenarios": {},
        "limits": {"joint_rad": JOINT_LIMIT_RAD, "foot_mm": FOOT_LIMIT_MM},
    }
    for run in runs:
        name = run["scenario"]
        t0, t1 = run["metrics_window"]
        if duration is not None:
            t1 = min(t1, duration)
        figs = {
            "fig7_foot": rp.plot_foot,
            "fig8_joints": rp.plot_joints,
            "fig9_uncertainty_torque": rp.plot_uncertainty_torque,
            "fig10_L": rp.plot_l,
        }
        files = []
        if have_plt:
            for stem, fn in figs.items():
                f = out / f"{name}_{stem}.png"
                drawn += 1
                log.info("reproduce: figure %d of %d: %s", drawn, n_figs, f.name)
                fn(run, f, f"{name}: ASTSMC-ESO, Table 3")
                files.append(f.name)
        jmax = np.asarray(run["joint_err_max"])
        me = np.asarray(run["metrics"]["Me"])
        ok = bool(np.all(jmax <= JOINT_LIMIT_RAD) and np.all(me <= FOOT_LIMIT_MM))
        # A window cut short by --duration is computed over what was simulated, and says so.
        cut = bool(run.window_truncated)
        verdict = ("met" if ok else "NOT met") + (
            f" (over the simulated {t0:g}–{t1:g} s only: the window was cut short by the duration)"
            if cut
            else ""
        )
        # Estimation quality of the ESO (Fig. 9): RMS of x̂3 − x3_true after the first 2 s.
        keep = (run["t"] >= 2.0) & np.all(np.isfinite(run["x3_true"]), axis=1)
        est_rms = (
            np.sqrt(np.mean((run["x3_hat"][keep] - run["x3_true"][keep]) ** 2, axis=0))
            if keep.any()
            else np.full(3, np.nan)
        )
        true_rms = (
            np.sqrt(np.mean(run["x3_true"][keep] ** 2, axis=0))
            if keep.any()
            else np.full(3, np.nan)
        )
        lines += [
            f"## `{name}`",
            "",
            f"Metrics window {t0:g}–{t1:g} s: max joint error {rp.vec(jmax)} rad "
            f"(limit {JOINT_LIMIT_RAD:g}), foot Me {rp.vec(me)} mm (limit {FOOT_LIMIT_MM:g}), "
            f"μe {rp.vec(run['metrics']['mu_e'])} mm, σe {rp.vec(run['metrics']['sigma_e'])} mm, "
            f"peak |τ| {rp.vec(run['tau_peak'])} N·m. **Acceptance: {verdict}.**",
            "",
            f"ESO (Fig. 9): RMS of x̂3 − x3_true over t ≥ 2 s {rp.vec(est_rms)} rad/s² against an "
            f"RMS true uncertainty of {rp.vec(true_rms)} rad/s² (x3_true = q̈ − Mn⁻¹(τa − Fn), "
            "q̈ the mean true acceleration over each period).",
            "",
            "Per condition window:",
            "",
        ]
        rows = []
        for w in run["windows"]:
            if w["n"] == 0:
                continue
            rows.append(
                [
                    f"{w['t0']:g}–{w['t1']:g} s",
                    CONDITIONS.get((w["t0"], w["t1"]), ""),
                    rp.vec(w["joint_err_max"]),
                    rp.vec(w["Me"]),
                    rp.vec(w["mu_e"]),
                    rp.vec(w["sigma_e"]),
                    rp.vec(w["tau_peak"], 4),
                ]
            )
        lines.append(
            rp.md_table(
                [
                    "window",
                    "condition",
                    "max joint error [rad]",
                    "Me [mm]",
                    "μe [mm]",
                    "σe [mm]",
                    "peak τ [N·m]",
                ],
                rows,
            )
        )
        lines += ["", "Figures (analogues of the paper's Figs. 7–10):", ""]
        lines += [f"![{f}]({f})" for f in files]
        lines.append("")
        summary["scenarios"][name] = {
            "metrics_window": [t0, t1],
            "joint_err_max_rad": jmax.tolist(),
            "Me_mm": me.tolist(),
            "mu_e_mm": np.asarray(run["metrics"]["mu_e"]).tolist(),
            "sigma_e_mm": np.asarray(run["metrics"]["sigma_e"]).tolist(),
            "acceptance_met": ok,
            "window_truncated": cut,
            "figures": files,
        }
    wall = time.perf_counter() - start
    lines += [
        f"Wall time: {wall:.1f} s in total ({sim_wall:.1f} s simulating, both scenarios in "
        "parallel).",
        "",
    ]
    summary["wall_s"] = wall
    (out / "report.md").write_text("\n".join(lines))
    (out / "reproduce.json").write_text(json.dumps(summary, indent=2))
    return summary


@command(
    "reproduce",
    "reproduce the paper's Section 5 (paper-sim, paper-sim-uw): PNG figures and DIR/report.md",
)
def configure(parser: argparse.ArgumentParser) -> Command:
    parser.add_argument("--out", required=True, type=Path, help="output directory")
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated duration [s] instead of the scenarios' 100 s (for quick looks; the "
        "acceptance figures need the full run)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")

    def run(args: argparse.Namespace) -> int:
        if args.out.exists() and not args.out.is_dir():
            parser.error(f"--out {args.out}: exists and is not a directory")
        if args.duration is not None and not (0 < args.duration <= 3600):  # also false for nan
            parser.error(f"--duration {args.duration}: allowed (0, 3600] s")
        quiet = is_quiet(args)
        try:
            s = run_reproduce(args.out, args.duration, progress=not (args.no_progress or quiet))
        except (ValueError, RuntimeError, OSError) as e:
            print(f"uwml reproduce: error: {e}", file=sys.stderr)
            return 2
        from .. import report as rp

        lines = [
            f"{name}: max joint error {rp.vec(r['joint_err_max_rad'])} rad, foot Me "
            f"{rp.vec(r['Me_mm'])} mm, acceptance {'met' if r['acceptance_met'] else 'NOT met'}"
            + (" (window cut short by --duration)" if r["window_truncated"] else "")
            for name, r in s["scenarios"].items()
        ]
        lines.append(f"wrote {args.out / 'report.md'} in {s['wall_s']:.1f} s")
        log.info("reproduce:\n%s", "\n".join(lines))
        return (
            0 if all(r["acceptance_met"] for r in s["scenarios"].values()) or args.duration else 1
        )

    return run
