"""`uwml tune-compare`: Table 6 against tuned gains, in simulation and over the bus (lock-step).

Split from `tune.py` (the study itself); this module only evaluates a finished gains file, with
the same runs and figures as the study (docs/tuning.md).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..cli import Command, command
from .tune import (
    HELDOUT_SEED0,
    Pool,
    TuneConfig,
    _figures,
    _runs,
    uncertainty_of,
)


def compare_deployed(
    gains: Path,
    out: Path,
    scenario: str = "paper-experiment",
    runs: int = 16,
    duration: float = 16.0,
    bus_duration: float = 16.0,
    lockstep: bool = True,
) -> dict[str, Any]:
    """Table 6 and the gains file `gains` on the same scenario: in simulation (``runs`` perturbed
    runs on held-out seeds, p95 of the max-axis μe) and over the bus (``uwml demo`` in
    lock-step: hub, simulated drives, the 1 kHz runtime; the true plant's mean foot error over
    the gait), with the improvement ratios Table 6 / tuned of both (docs/tuning.md). Writes
    ``out/compare.json`` and ``out/compare.md``."""
    import uwml

    from .demo import default_config, run_demo

    out.mkdir(parents=True, exist_ok=True)
    tuned = uwml.AstSmcEsoParams.from_toml(gains)
    base = uwml.AstSmcEsoParams.table6()
    cfg = TuneConfig(scenario=scenario, duration=duration)
    seeds = [HELDOUT_SEED0 + 7919 + i for i in range(runs)]
    pool = Pool()
    perturb = bool(uncertainty_of(scenario))
    sim = {
        "table6": _figures(pool.evaluate(_runs(cfg, base, seeds, perturb))),
        "tuned": _figures(pool.evaluate(_runs(cfg, tuned, seeds, perturb))),
    }
    sim_ratio = sim["table6"]["p95_mm"] / sim["tuned"]["p95_mm"]
    bus: dict[str, Any] = {}
    for name, g in (("table6", None), ("tuned", gains)):
        d = out / f"bus-{name}"
        code = run_demo(
            d,
            default_config(),
            bus_duration,
            600.0,
            lockstep,
            gains=g,
            scenario=None if scenario == "paper-experiment" else scenario,
        )
        rep = json.loads((d / "report.json").read_text()) if (d / "report.json").exists() else {}
        fe = rep.get("foot_error_mm", {})
        bus[name] = {
            "exit": code,
            "foot_error_mean_mm": fe.get("mean"),
            "foot_error_max_mm": fe.get("max"),
            "mean_max_axis_mm": max(fe["mean"]) if fe.get("mean") else None,
            "faults": rep.get("faults"),
        }
    b6, bt = bus["table6"]["mean_max_axis_mm"], bus["tuned"]["mean_max_axis_mm"]
    bus_ratio = b6 / bt if b6 and bt else None
    result = {
        "gains": str(gains),
        "scenario": scenario,
        "perturb": perturb,
        "simulation": {"runs": runs, "duration_s": duration, **sim, "ratio_p95": sim_ratio},
        "bus": {"lockstep": lockstep, "gait_s": bus_duration, **bus, "ratio_mean": bus_ratio},
        "bus_over_sim": (bus_ratio / sim_ratio) if bus_ratio else None,
    }
    (out / "compare.json").write_text(json.dumps(result, indent=2) + "\n")
    lines = [
        f"# Table 6 against {gains} on {scenario}",
        "",
        f"Simulation: {runs} runs (perturb={perturb}), {duration} s, held-out seeds.",
        "",
        "| | p95 μe [mm] | mean μe [mm] | max saturated share | mean RMS Δτ [N·m] |",
        "|---|---|---|---|---|",
    ]
    for k in ("table6", "tuned"):
        f = sim[k]
        lines.append(
            f"| {k} | {f['p95_mm']:.5g} | {f['mean_mm']:.5g} | {f['tau_saturated_max']} | "
            f"{f['chattering_rms_mean']} |"
        )
    lines += [
        "",
        f"Improvement ratio (Table 6 / tuned), simulation p95: {sim_ratio:.3g}",
        "",
        f"Over the bus ({'lock-step' if lockstep else 'real time'}, gait {bus_duration} s): true "
        "mean foot error, max over axes [mm]: "
        f"Table 6 {b6}, tuned {bt}; ratio {bus_ratio if bus_ratio is None else f'{bus_ratio:.3g}'}"
        + (f"; bus / simulation = {result['bus_over_sim']:.3g}" if result["bus_over_sim"] else ""),
        "",
    ]
    (out / "compare.md").write_text("\n".join(lines))
    return result


@command("tune-compare", "Table 6 against a gains file in simulation and over the bus (lock-step)")
def configure_compare(p: argparse.ArgumentParser) -> Command:
    p.add_argument("--gains", type=Path, required=True, help="the ASTSMC-ESO gains file")
    p.add_argument(
        "--scenario", default="paper-experiment", help="scenario (default paper-experiment)"
    )
    p.add_argument("--runs", type=int, default=16, help="simulated perturbed runs (default 16)")
    p.add_argument("--duration", type=float, default=16.0, help="simulated run length [s]")
    p.add_argument("--bus-duration", type=float, default=16.0, help="gait over the bus [s]")
    p.add_argument(
        "--real-time", action="store_true", help="over the bus in real time, not lock-step"
    )
    p.add_argument("--out", type=Path, default=Path("out/tune-compare"), help="output folder")

    def run(a: argparse.Namespace) -> int:
        r = compare_deployed(
            a.gains, a.out, a.scenario, a.runs, a.duration, a.bus_duration, not a.real_time
        )
        print((a.out / "compare.md").read_text())
        return 0 if r["bus"]["table6"]["exit"] == 0 and r["bus"]["tuned"]["exit"] == 0 else 1

    return run
