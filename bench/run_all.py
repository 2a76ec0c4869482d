#!/usr/bin/env python3
"""Run uwml's benchmarks and the baselines side by side in ONE run; write bench/results.json and
regenerate BENCHMARKS.md (every claim there can be checked by rerunning this script).

    .venv/bin/python bench/run_all.py            # everything (~10–15 min on 2 shared cores)
    .venv/bin/python bench/run_all.py --quick    # shorter repeats: a smoke run, not for the table
    .venv/bin/python bench/run_all.py --only rust,pinocchio_cpp   # some sections
    .venv/bin/python bench/run_all.py --render   # BENCHMARKS.md from the existing results.json

Sections (each records `uptime`'s load before it runs, because the machine is shared):
  rust           criterion medians (crates/uwml_core/benches/core.rs)
  icount         callgrind instruction counts per call, uwml and Pinocchio C++ (stable figures)
  paired         M+C+G (and M, C q̇ + G): uwml and Pinocchio C++ timed by the same loop, alternately
  paper_sim      100 s paper-sim at 10 and 1 RK4 sub-steps + their agreement
  master         the CANopen master's per-cycle PDO work (bench/master, outside the workspace)
  pinocchio_cpp  Pinocchio C++ (header-only, -O3) M, C, G
  pinocchio_py   Pinocchio Python bindings M, C, G
  numpy          plain-numpy ASTSMC-ESO step and paper-sim loop (extrapolated to 100 s)
  numpy_pin      the same with M, C q̇, G from Pinocchio's Python bindings (the stronger baseline)
  mujoco         MuJoCo RK4 plant period
  python         pytest-benchmark of the uwml Python API (bench/python/)
  runtime        uwml rt on the virtual bus + the host's own wake-up lateness (bench/runtime.py)

Nothing here asserts a timing: the table reports medians and says, per headline figure,
whether the measured value meets its target. The work is split by concern beside this entry
point: _run_common.py (paths, logging, subprocesses), _run_sections.py (one runner per section),
_run_tables.py (the tables' rows), _run_plot.py (benchmarks.png), _run_page.py (the page).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys
import time
from typing import Any

from _run_common import BENCH, OUT_JSON, OUT_MD, SECTIONS, load_avg, log, machine
from _run_page import notes, render
from _run_plot import plot
from _run_sections import RUNNERS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--quick", action="store_true", help="short repeats (smoke run; not for the table)"
    )
    ap.add_argument("--only", default="", help=f"comma-separated sections of {','.join(SECTIONS)}")
    ap.add_argument(
        "--render", action="store_true", help="only regenerate BENCHMARKS.md from results.json"
    )
    args = ap.parse_args()
    if args.render:
        plot(json.loads(OUT_JSON.read_text()), BENCH / "benchmarks.png")
        OUT_MD.write_text(render(json.loads(OUT_JSON.read_text())))
        log(f"wrote {OUT_MD}")
        return
    only = [s for s in args.only.split(",") if s] or SECTIONS
    bad = [s for s in only if s not in SECTIONS]
    if bad:
        sys.exit(f"run_all.py: unknown section(s) {bad}; known: {SECTIONS}")
    # A partial run updates the sections it ran and keeps the others from the last full run.
    results: dict[str, Any] = (
        json.loads(OUT_JSON.read_text()) if (OUT_JSON.exists() and args.only) else {}
    )
    results["date"] = dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    this = ("bench/run_all.py " + " ".join(sys.argv[1:])).strip()
    # A partial run keeps the record of the run(s) whose other sections it keeps.
    results["command"] = (
        f"{results['command']}; then {this}" if (args.only and results.get("command")) else this
    )
    results["machine"] = machine()
    results.setdefault("load", {})
    results.setdefault("section_wall_s", {})
    for sec in only:
        results["load"][sec] = load_avg()
        log(f"section {sec} (load {results['load'][sec]})")
        t0 = time.time()
        try:
            results[sec] = RUNNERS[sec](args.quick)
        except Exception as err:  # one failed section must not lose the others' figures
            log(f"section {sec} failed: {err}")
            results[sec] = {"skipped": f"failed: {str(err).splitlines()[0][:300]}"}
        results["section_wall_s"][sec] = round(time.time() - t0, 1)
        OUT_JSON.write_text(json.dumps(results, indent=2, default=float))
    results["notes"] = notes(results)
    OUT_JSON.write_text(json.dumps(results, indent=2, default=float))
    plot(results, BENCH / "benchmarks.png")
    OUT_MD.write_text(render(results))
    log(f"wrote {OUT_JSON}, {OUT_MD} and bench/benchmarks.png")


if __name__ == "__main__":
    main()
