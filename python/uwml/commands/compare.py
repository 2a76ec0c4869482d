"""``uwml compare --out DIR``: SMC, AFSMC, SMC-ESO and ASTSMC-ESO on the emulated experiment.

Runs the four controllers with the Table 6 gains on ``paper-experiment`` (docs/scenarios.md; the bench of
``scenarios/paper-experiment.bench.toml``) for seeds 1–3, plus an ablation — each bench effect
alone — and writes ``DIR/compare.md``, ``DIR/compare.json`` and PNG plots. For each of Table 7's
nine numbers (Me, μe, σe × x, y, z) it states whether the paper's ranking
SMC > AFSMC > ASTSMC-ESO (errors) holds in the emulation and, where it does not, what the
ablation says about why. The bench file is never tuned here: its SHA-256 is printed with the
results.

Every run is deterministic for its seed, so a rerun writes the same numbers (the wall times are
kept apart, under ``timing``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _uwml
from ..cli import Command, command, is_quiet, log

if TYPE_CHECKING:
    from .. import report as rp

# Labels from the core's one table of controller names; the order is Table 7's (worst first),
# with SMC-ESO (not in Table 7) before ASTSMC-ESO.
_LABEL = dict(_uwml.controller_kinds())
CONTROLLERS = tuple(_LABEL[n] for n in ("smc", "afsmc", "smc-eso", "astsmc-eso"))
RANKED = tuple(_LABEL[n] for n in ("smc", "afsmc", "astsmc-eso"))
METRICS = ("Me", "mu_e", "sigma_e")
METRIC_NAMES = {"Me": "Me", "mu_e": "μe", "sigma_e": "σe"}
AXES = ("x", "y", "z")
# Table 7 of the paper [mm].
TABLE7 = {
    "SMC": {"Me": [17.90, 22.76, 21.15], "mu_e": [6.42, 6.52, 6.17], "sigma_e": [4.25, 6.05, 5.78]},
    "AFSMC": {
        "Me": [8.94, 14.67, 13.73],
        "mu_e": [2.79, 4.32, 3.44],
        "sigma_e": [2.01, 3.91, 3.04],
    },
    "ASTSMC-ESO": {
        "Me": [5.92, 8.28, 6.26],
        "mu_e": [1.42, 1.96, 1.54],
        "sigma_e": [0.91, 1.49, 1.28],
    },
}
EFFECT_WORDS = {
    "torque": "drive torque limit and 1 ‰ command resolution",
    "delay": "one period of actuation delay",
    "quantisation": "position/velocity count quantisation",
    "velocity_noise": "velocity noise",
    "mass_mismatch": "link mass mismatch",
    "underwater": "underwater terms with nominal mismatch",
    "rotor_inertia": "unmodelled reflected rotor inertia",
    "none": "no effect (ideal bench)",
}


BENCH_FILE = "scenarios/paper-experiment.bench.toml"


def _bench_path() -> Path | None:
    """The bench file of a source checkout this package runs from (``make dev``), if any: only
    to report whether it still equals the compiled-in text. Installed from a wheel there is none,
    and nothing depends on it."""
    p = Path(__file__).resolve().parents[3] / BENCH_FILE
    return p if p.is_file() else None


def derived_bench() -> dict[str, Any]:
    """The figures derived from the compiled-in bench file (the one the runs use), whatever the
    working directory: the reader takes a path, so the text goes through a temporary file."""
    import tempfile

    from .. import paper_experiment_bench_toml, read_bench

    with tempfile.TemporaryDirectory(prefix="uwml-bench-") as d:
        f = Path(d) / "paper-experiment.bench.toml"
        f.write_text(paper_experiment_bench_toml(), encoding="utf-8")
        return dict(read_bench(str(f)))


def _git_commit_of(path: Path) -> str | None:
    try:
        r = subprocess.run(
            ["git", "log", "-1", "--format=%H %cI", "--", path.name],
            cwd=path.parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
        return r.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def _mean_metrics(runs: Sequence[rp.Run]) -> dict[str, list[float]]:
    return {m: np.mean([r["metrics"][m] for r in runs], axis=0).tolist() for m in METRICS}


def _spread(runs: Sequence[rp.Run]) -> dict[str, list[float]]:
    return {m: np.std([r["metrics"][m] for r in runs], axis=0).tolist() for m in METRICS}


def _order_holds(vals: dict[str, float]) -> bool:
    return vals["SMC"] > vals["AFSMC"] > vals["ASTSMC-ESO"]


def _order_str(vals: dict[str, float]) -> str:
    names = sorted(RANKED, key=lambda n: -vals[n])
    return " > ".join(names)


def explain(
    metric: str,
    axis: int,
    main: dict[str, dict[str, list[float]]],
    ablation: dict[str, dict[str, dict[str, list[float]]]],
) -> str:
    """Why Table 7's order fails (or holds) for one number, from the ablation."""
    vals = {c: main[c][metric][axis] for c in RANKED}
    per_effect = {e: {c: ablation[e][c][metric][axis] for c in RANKED} for e in ablation}
    real = [e for e in per_effect if e != "none"]
    keep = [e for e in real if _order_holds(per_effect[e])]
    # The effect that, alone, produces the largest error for each controller: the dominant one.
    dominant = {c: max(real, key=lambda e: per_effect[e][c]) for c in RANKED}
    parts = []
    base = per_effect.get("none")
    if base is not None:
        parts.append(
            f"ideal bench: {_order_str(base)} "
            f"({', '.join(f'{c} {base[c]:.3g}' for c in RANKED)} mm)"
        )
    doms = sorted(set(dominant.values()), key=lambda e: real.index(e))
    for e in doms:
        who = [c for c in RANKED if dominant[c] == e]
        pe = per_effect[e]
        parts.append(
            f"dominant for {', '.join(who)}: {e} ({EFFECT_WORDS[e]}) alone gives "
            f"{', '.join(f'{c} {pe[c]:.3g}' for c in RANKED)} mm, order {_order_str(pe)}"
        )
    parts.append(
        "effects that alone keep Table 7's order: " + (", ".join(keep) if keep else "none")
    )
    if not _order_holds(vals):
        # Which pair breaks, and which effects alone break it the same way.
        pairs = [("SMC", "AFSMC"), ("AFSMC", "ASTSMC-ESO")]
        for hi, lo in pairs:
            if not vals[hi] > vals[lo]:
                same = [e for e in real if not per_effect[e][hi] > per_effect[e][lo]]
                parts.append(
                    f"{hi} ≤ {lo} here; alone, {', '.join(same) if same else 'no effect'} "
                    f"also give{'s' if len(same) == 1 else ''} {hi} ≤ {lo}"
                )
    return "; ".join(parts)


def run_compare(
    out: Path,
    seeds: Sequence[int] = (1, 2, 3),
    duration: float | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the comparison and the ablation; write compare.md, compare.json and the plots."""
    import hashlib

    from .. import bench_effects, paper_experiment_bench_toml, simulate_batch
    from .. import report as rp

    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    text = paper_experiment_bench_toml()
    sha = hashlib.sha256(text.encode()).hexdigest()
    path = _bench_path()
    on_disk = rp.sha256_file(path) if path else None
    derived = derived_bench()
    effects = list(bench_effects())
    base = {"scenario": "paper-experiment", "gains": "table6", "duration": duration}
    runs: list[dict[str, Any]] = []
    for c in CONTROLLERS:
        for s in seeds:
            runs.append(
                {
                    **base,
                    "controller": c,
                    "seed": s,
                    "label": ("main", c, s),
                    "record": s == seeds[0],
                }
            )
    # Effects without a random stage are seed-independent: run them once (first seed). Velocity
    # noise is the only random stage, so it runs on every seed.
    for e in effects + ["none"]:
        for c in CONTROLLERS:
            for s in seeds if e == "velocity_noise" else seeds[:1]:
                runs.append(
                    {
                        **base,
                        "controller": c,
                        "seed": s,
                        "effects": [e],
                        "label": ("ablation", e, c, s),
                        "record": False,
                    }
                )
    results = simulate_batch(runs, record=False, progress=progress)
    sim_wall = time.perf_counter() - start

    main: dict[str, dict[str, list[float]]] = {}
    spread: dict[str, dict[str, list[float]]] = {}
    per_seed: dict[str, dict[str, Any]] = {}
    traces: dict[str, rp.Run] = {}
    for c in CONTROLLERS:
        rs = [r for r in results if r["label"][0] == "main" and r["label"][1] == c]
        main[c] = _mean_metrics(rs)
        spread[c] = _spread(rs)
        per_seed[c] = {
            str(r["seed"]): {m: np.asarray(r["metrics"][m]).tolist() for m in METRICS} for r in rs
        }
        traces[c] = next(r for r in rs if r["seed"] == seeds[0])
    ablation: dict[str, dict[str, dict[str, list[float]]]] = {}
    for e in effects + ["none"]:
        ablation[e] = {}
        for c in CONTROLLERS:
            rs = [
                r
                for r in results
                if r["label"][0] == "ablation" and r["label"][1] == e and r["label"][2] == c
            ]
            ablation[e][c] = _mean_metrics(rs)

    window = traces[CONTROLLERS[0]]["metrics_window"]
    # Torque diagnostics of the first seed over the metrics window: how often the drive limit
    # clips the command, and the mean step-to-step torque change (a chattering measure).
    limit = derived["joint_torque_limit_nm"]
    torque_diag: dict[str, dict[str, list[float]]] = {}
    for c, tr in traces.items():
        keep = tr["t"] >= window[0]
        tau = tr["tau"][keep]
        ta = tr["tau_applied"][keep]
        torque_diag[c] = {
            "saturated_fraction": np.mean(np.abs(tau) >= limit - 1e-9, axis=0).tolist()
            if len(tau)
            else [float("nan")] * 3,
            "mean_abs_dtau_nm": np.mean(np.abs(np.diff(ta, axis=0)), axis=0).tolist()
            if len(ta) > 1
            else [float("nan")] * 3,
            "peak_abs_tau_nm": np.max(np.abs(tau), axis=0).tolist()
            if len(tau)
            else [float("nan")] * 3,
        }
    ranking: list[dict[str, Any]] = []
    for m in METRICS:
        for i, a in enumerate(AXES):
            vals = {c: main[c][m][i] for c in RANKED}
            holds = _order_holds(vals)
            ranking.append(
                {
                    "metric": m,
                    "axis": a,
                    "holds": holds,
                    "emulated_mm": vals,
                    "table7_mm": {c: TABLE7[c][m][i] for c in RANKED},
                    "emulated_order": _order_str(vals),
                    "explanation": explain(m, i, main, ablation),
                }
            )

    # Plots (matplotlib is the [plot] extra: without it, everything but the PNGs).
    figures = _plots(out, main, traces, ablation, seeds, window)
    wall = time.perf_counter() - start

    doc = {
        "scenario": "paper-experiment",
        "gains": "Table 6 (SMC-ESO: SMC's Table 6 gains with ω0 = 60, docs/control.md)",
        "seeds": list(seeds),
        "duration_s": duration if duration is not None else 40.0,
        "metrics_window_s": list(window),
        "bench_file": {
            "path": BENCH_FILE,
            "sha256_compiled_in": sha,
            "sha256_on_disk": on_disk,
            "last_commit": _git_commit_of(path) if path else None,
            "derived": derived,
        },
        "controllers": {
            c: {"mean": main[c], "std_over_seeds": spread[c], "per_seed": per_seed[c]}
            for c in CONTROLLERS
        },
        "table7": TABLE7,
        "ranking": ranking,
        "ranking_holds_count": int(sum(r["holds"] for r in ranking)),
        "ablation": ablation,
        "torque_diagnostics": torque_diag,
        "ablation_note": "effects without a random stage run on the first seed only (their "
        "result does not depend on the seed); velocity_noise on every seed",
        "figures": [f.name for f in figures],
        "timing": {"wall_s": wall, "simulation_wall_s": sim_wall, "runs": len(runs)},
    }
    md = _markdown(doc, main, spread, ablation, effects)  # adds the pairwise summary to doc
    (out / "compare.json").write_text(json.dumps(doc, indent=2))
    (out / "compare.md").write_text(md)
    return doc


def _plots(
    out: Path,
    main: dict[str, dict[str, list[float]]],
    traces: dict[str, rp.Run],
    ablation: dict[str, dict[str, dict[str, list[float]]]],
    seeds: Sequence[int],
    window: Sequence[float],
) -> list[Path]:
    from .. import report as rp

    try:
        import matplotlib  # noqa: F401
    except ImportError:
        log.warning('compare: matplotlib is not installed, no figures (pip install "uwml[plot]")')
        return []
    files = [
        out / n for n in ("compare_metrics.png", "compare_foot_error.png", "compare_ablation.png")
    ]
    for i, f in enumerate(files):
        log.info("compare: figure %d of %d: %s", i + 1, len(files), f.name)
        if i == 0:
            _plot_metrics(rp, main, f)
        elif i == 1:
            rp.plot_foot_errors(
                traces, f, f"paper-experiment foot error, seed {seeds[0]}", window[0]
            )
        else:
            rp.plot_ablation(
                ablation, f, "ablation: each bench effect alone (mean over seeds where random)"
            )
    return files


def _plot_metrics(rp: Any, main: dict[str, dict[str, list[float]]], f: Path) -> None:
    rp.plot_metric_bars(
        main,
        f,
        "paper-experiment (emulated), mean over seeds; black ticks: Table 7",
        reference=TABLE7,
    )


def _markdown(
    doc: dict[str, Any],
    main: dict[str, Any],
    spread: dict[str, Any],
    ablation: dict[str, Any],
    effects: list[str],
) -> str:
    from .. import report as rp

    b = doc["bench_file"]
    lines = [
        "# uwml compare — the paper's experiment (Section 6), emulated",
        "",
        f'Scenario `paper-experiment`: start on the path, observer_init = "measured", Table 6 '
        f"gains, {doc['duration_s']:g} s, metrics over {doc['metrics_window_s'][0]:g}–"
        f"{doc['metrics_window_s'][1]:g} s, seeds {doc['seeds']}.",
        "",
        f"Bench file `{b['path']}`: SHA-256 `{b['sha256_compiled_in']}` (compiled into the "
        f"extension){'' if b['sha256_on_disk'] in (None, b['sha256_compiled_in']) else ' — DIFFERS from the file on disk ' + str(b['sha256_on_disk']) + '; rebuild with make dev'}"
        f"{'; last commit ' + b['last_commit'] if b.get('last_commit') else ''}. Each value in it "
        "carries its source or the reason it is assumed; it was committed before any comparison "
        "was run and is not tuned to obtain a ranking.",
        "",
    ]
    if b.get("derived"):
        d = b["derived"]
        lines += [
            f"Derived bench figures: joint torque limit {d['joint_torque_limit_nm']:g} N·m, command "
            f"step {d['torque_step_nm']:g} N·m (1 ‰ of {d['rated_joint_torque_nm']:g} N·m), "
            f"position count {d['position_quantum_rad']:.3g} rad, velocity noise "
            f"{d['velocity_noise_std_rad_s']:g} rad/s, mass factor {d['link_mass_factor']:g}, "
            f"reflected rotor inertia {d['reflected_rotor_inertia_kgm2']:g} kg·m², "
            f"{d['pressure_mpa']:g} MPa, {d['temperature_c']:g} °C, delay {d['delay_periods']} period.",
            "",
        ]
    lines += ["## Table 7 style (mean over seeds; ± standard deviation over seeds) [mm]", ""]
    rows = []
    for c in CONTROLLERS:
        rows.append([c] + [rp.vec(main[c][m]) + " ± " + rp.vec(spread[c][m], 2) for m in METRICS])
    for c in RANKED:
        rows.append([f"{c} (paper, Table 7)"] + [rp.vec(TABLE7[c][m], 4) for m in METRICS])
    lines.append(rp.md_table(["controller", "Me [x, y, z]", "μe [x, y, z]", "σe [x, y, z]"], rows))
    lines += [
        "",
        "![metrics](compare_metrics.png)",
        "",
        "![foot error](compare_foot_error.png)",
        "",
        f"Torque over the metrics window (seed {doc['seeds'][0]}): fraction of steps at the drive "
        "limit, mean |Δτ| between consecutive periods (chattering), peak |τ|:",
        "",
        rp.md_table(
            [
                "controller",
                "at limit [joints 1, 2, 3]",
                "mean step change of τ [N·m]",
                "peak of abs τ [N·m]",
            ],
            [
                [
                    c,
                    rp.vec(d["saturated_fraction"]),
                    rp.vec(d["mean_abs_dtau_nm"]),
                    rp.vec(d["peak_abs_tau_nm"], 4),
                ]
                for c, d in doc["torque_diagnostics"].items()
            ],
        ),
        "",
        "SMC-ESO (docs/control.md: SMC's Table 6 gains, λr multiplying sign(s) without a boundary layer) "
        "chatters by design; where its switching torque exceeds the drive limit its error is set "
        "by the limit and the delay rather than by the observer (see the ablation rows `torque` "
        "and `delay`). It is not part of Table 7.",
        "",
        f"## Does Table 7's ranking (SMC > AFSMC > ASTSMC-ESO) hold? "
        f"{doc['ranking_holds_count']} of 9",
        "",
    ]
    # Pairwise summary over the nine numbers, and each controller's most frequent dominant effect.
    pairs = [("SMC", "AFSMC"), ("AFSMC", "ASTSMC-ESO"), ("SMC", "ASTSMC-ESO")]
    counts = {
        f"{a} > {b}": sum(r["emulated_mm"][a] > r["emulated_mm"][b] for r in doc["ranking"])
        for a, b in pairs
    }
    lines.append(
        "Pairwise, over the nine numbers: "
        + "; ".join(f"{k} on {v} of 9" for k, v in counts.items())
        + "."
    )
    dom = {}
    for c in RANKED:
        tally: dict[str, int] = {}
        for m in METRICS:
            for i in range(3):
                e = max(effects, key=lambda e: ablation[e][c][m][i])
                tally[e] = tally.get(e, 0) + 1
        dom[c] = max(tally, key=lambda e: tally[e])
    lines.append(
        "Largest single effect (most often over the nine numbers): "
        + "; ".join(f"{c}: {e} ({EFFECT_WORDS[e]})" for c, e in dom.items())
        + "."
    )
    lines.append("")
    doc["pairwise_counts"] = counts
    doc["dominant_effect"] = dom
    rows = []
    for r in doc["ranking"]:
        e = r["emulated_mm"]
        rows.append(
            [
                f"{METRIC_NAMES[r['metric']]},{r['axis']}",
                "yes" if r["holds"] else "**no**",
                r["emulated_order"],
                ", ".join(f"{c} {rp.fmt(e[c])}" for c in RANKED),
            ]
        )
    lines.append(
        rp.md_table(["number", "holds", "emulated order (worst first)", "emulated [mm]"], rows)
    )
    lines += [
        "",
        "Why, from the ablation (each effect alone; numbers are the same metric and axis):",
        "",
    ]
    for r in doc["ranking"]:
        lines.append(
            f"- **{METRIC_NAMES[r['metric']]},{r['axis']}** "
            f"({'holds' if r['holds'] else 'does not hold'}): {r['explanation']}."
        )
    lines += [
        "",
        "Magnitude: the emulated errors are far below Table 7's (see the table above). The "
        "emulation contains only the effects of the bench file; whatever made the real bench's "
        "errors millimetres — effects not in the file, such as reducer compliance and backlash, "
        "cable forces, encoder mounting errors, real bus timing jitter — is absent, and the file is "
        "not tuned to bring them in.",
        "",
        "## Ablation: each bench effect alone (mean over axes of μe [mm]; full vectors in compare.json)",
        "",
    ]
    # Effects do not add up: say where the full bench is better than its worst single effect.
    for c in CONTROLLERS:
        full = float(np.mean(main[c]["mu_e"]))
        worst = max(effects, key=lambda e: float(np.mean(ablation[e][c]["mu_e"])))
        w = float(np.mean(ablation[worst][c]["mu_e"]))
        if full < w:
            lines.append(
                f"- {c}: the full bench ({rp.fmt(full)} mm) is better than {worst} alone "
                f"({rp.fmt(w)} mm): the effects interact (e.g. the true inertia and damping that "
                "other effects add lower the loop's bandwidth and restore phase margin against "
                "the delay), so single-effect figures rank sensitivities and do not add up."
            )
    lines.append("")
    rows = []
    for e in effects + ["none"]:
        rows.append(
            [f"{e}", EFFECT_WORDS[e]]
            + [rp.fmt(float(np.mean(ablation[e][c]["mu_e"]))) for c in CONTROLLERS]
        )
    rows.append(
        ["all", "the full bench"] + [rp.fmt(float(np.mean(main[c]["mu_e"]))) for c in CONTROLLERS]
    )
    lines.append(rp.md_table(["effect", "what", *CONTROLLERS], rows))
    lines += [
        "",
        "![ablation](compare_ablation.png)",
        "",
        f"{doc['ablation_note'].capitalize()}.",
        "",
        f"Wall time {doc['timing']['wall_s']:.1f} s ({doc['timing']['runs']} runs).",
        "",
    ]
    return "\n".join(lines)


@command(
    "compare",
    "compare SMC, AFSMC, SMC-ESO, ASTSMC-ESO on paper-experiment: DIR/compare.md, compare.json, PNGs",
)
def configure(parser: argparse.ArgumentParser) -> Command:
    parser.add_argument("--out", required=True, type=Path, help="output directory")
    parser.add_argument("--seeds", default="1,2,3", help="comma-separated seeds")
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated duration [s] instead of the scenario's 40 s (quick looks only)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")

    def run(args: argparse.Namespace) -> int:
        try:
            seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
        except ValueError:
            parser.error(f"--seeds {args.seeds!r}: expected comma-separated integers")
        if not seeds or any(s < 0 for s in seeds):
            parser.error("--seeds: at least one non-negative integer")
        if args.out.exists() and not args.out.is_dir():
            parser.error(f"--out {args.out}: exists and is not a directory")
        if args.duration is not None and not (0 < args.duration <= 3600):  # also false for nan
            parser.error(f"--duration {args.duration}: allowed (0, 3600] s")
        quiet = is_quiet(args)
        try:
            doc = run_compare(
                args.out, seeds, args.duration, progress=not (args.no_progress or quiet)
            )
        except (ValueError, RuntimeError, OSError) as e:
            print(f"uwml compare: error: {e}", file=sys.stderr)
            return 2
        from .. import report as rp

        lines = []
        for c, v in doc["controllers"].items():
            m = v["mean"]
            lines.append(
                f"{c:>11}: Me {rp.vec(m['Me'])}  μe {rp.vec(m['mu_e'])}  "
                f"σe {rp.vec(m['sigma_e'])} mm"
            )
        lines.append(
            f"Table 7 ranking holds on {doc['ranking_holds_count']} of 9 numbers; bench sha256 "
            f"{doc['bench_file']['sha256_compiled_in'][:16]}…; wrote {args.out / 'compare.md'} "
            f"in {doc['timing']['wall_s']:.1f} s"
        )
        log.info("compare:\n%s", "\n".join(lines))
        return 0

    return run
