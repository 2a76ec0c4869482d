"""The success rate of `uwml demo` in real time: N runs on the host as it is ("quiet") and N under
a defined background load ("loaded": one CPU-bound `python -c 'while 1: pass'` per CPU at normal
priority, started and stopped by this script), for each variant:

- ``before``: the demo as it was — the hub over TCP loopback, no host probe
  (``--transport tcp --skip-probe``);
- ``after``: the demo's defaults — the hub's Unix-domain socket, the wake-up probe first.

Prints and writes (``OUT/study.md``, ``OUT/study.json``) a table variant × load × runs ×
completed × faulted (with the fault kinds) × other failures, and one row per run: exit code,
outcome, gait cycles, missed cycles, fault, the probe's verdict, the load average. Exit codes of
`uwml demo`: 0 completed, 3 a fault (the designed braked stop), anything else is counted as an
other failure. Not part of `make test` (20 real-time runs per variant take ~8 min); `make
demo-study RUNS=10` runs the full protocol (docs/deployment.md, section 6).

    .venv/bin/python bench/demo_success.py [--runs 10] [--variants before,after]
        [--loads quiet,loaded] [--out out/demo-study] [--duration 8] [--lockstep]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
VARIANTS: dict[str, list[str]] = {
    "before": ["--transport", "tcp", "--skip-probe"],
    "after": [],
}
LOADS = ("quiet", "loaded")


def start_load() -> list[subprocess.Popen[bytes]]:
    """One CPU-bound busy loop per CPU at normal priority (SCHED_OTHER, nice 0)."""
    n = os.cpu_count() or 1
    return [
        subprocess.Popen([sys.executable, "-c", "while 1: pass"], stdin=subprocess.DEVNULL)
        for _ in range(n)
    ]


def stop_load(procs: list[subprocess.Popen[bytes]]) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


def classify(rc: int) -> str:
    """completed (0), faulted (3, the braked stop) or other (any other exit code)."""
    return {0: "completed", 3: "faulted"}.get(rc, "other")


def read_json(path: Path) -> dict[str, Any]:
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return d if isinstance(d, dict) else {}


def one_run(
    variant: str,
    load: str,
    i: int,
    out: Path,
    config: Path,
    duration: float,
    lockstep: bool,
    timeout: float,
) -> dict[str, Any]:
    """One `uwml demo` run; its row of the table."""
    d = out / f"{variant}-{load}-{i}"
    cmd = [
        sys.executable,
        "-m",
        "uwml",
        "demo",
        "-q",
        "--config",
        str(config),
        "--out",
        str(d),
        "--duration",
        str(duration),
        *VARIANTS[variant],
        *(["--lockstep"] if lockstep else []),
    ]
    load_avg = os.getloadavg()[0]
    t0 = time.monotonic()
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        rc, text = r.returncode, r.stdout + r.stderr
    except subprocess.TimeoutExpired as e:
        rc, text = -1, f"timeout after {timeout} s: {e}"
    wall = time.monotonic() - t0
    d.mkdir(parents=True, exist_ok=True)
    (d / "demo.log").write_text(text)
    rep = read_json(d / "report.json")
    probe = read_json(d / "host_probe.json")
    faults = rep.get("faults") or []
    return {
        "variant": variant,
        "load": load,
        "run": i,
        "rc": rc,
        "result": classify(rc),
        "outcome": rep.get("outcome"),
        "gait_cycles": rep.get("cycles"),
        "missed_cycles": rep.get("missed_cycles"),
        "total_cycles": rep.get("total_cycles"),
        "fault_kinds": [str(f.get("kind")) for f in faults if isinstance(f, dict)],
        "fault_cycle": next((f.get("detected_cycle") for f in faults if isinstance(f, dict)), None),
        "probe": probe.get("level"),
        "probe_max_us": probe.get("max_us"),
        "probe_p999_us": probe.get("p999_us"),
        "loadavg_1min": round(load_avg, 2),
        "wall_s": round(wall, 1),
        "dir": str(d),
    }


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The table: one row per (variant, load) in the order run."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["variant"], r["load"]), []).append(r)
    out = []
    for (variant, load), rs in groups.items():
        kinds: dict[str, int] = {}
        for r in rs:
            if r["result"] == "faulted":
                for k in r["fault_kinds"] or ["?"]:
                    kinds[k] = kinds.get(k, 0) + 1
        loads = [r["loadavg_1min"] for r in rs]
        out.append(
            {
                "variant": variant,
                "load": load,
                "runs": len(rs),
                "completed": sum(r["result"] == "completed" for r in rs),
                "faulted": sum(r["result"] == "faulted" for r in rs),
                "fault_kinds": kinds,
                "other": sum(r["result"] == "other" for r in rs),
                "other_rcs": sorted({r["rc"] for r in rs if r["result"] == "other"}),
                "loadavg_1min": [min(loads), max(loads)],
            }
        )
    return out


def markdown(table: list[dict[str, Any]], rows: list[dict[str, Any]], note: str) -> str:
    lines = [
        note,
        "",
        "| variant | load | runs | completed | faulted (kinds) | other failures | load avg |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for t in table:
        kinds = ", ".join(f"{k} {n}" for k, n in sorted(t["fault_kinds"].items()))
        other = f"{t['other']}" + (f" (exit {t['other_rcs']})" if t["other"] else "")
        lines.append(
            f"| {t['variant']} | {t['load']} | {t['runs']} | {t['completed']} | "
            f"{t['faulted']}{f' ({kinds})' if kinds else ''} | {other} | "
            f"{t['loadavg_1min'][0]:.2f}–{t['loadavg_1min'][1]:.2f} |"
        )
    lines += [
        "",
        "| variant | load | run | exit | outcome | gait cycles | missed / total | fault "
        "(cycle) | probe (max [µs]) | load avg |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        fault = ", ".join(r["fault_kinds"]) or "—"
        if r["fault_cycle"] is not None:
            fault += f" ({r['fault_cycle']})"
        probe = "—"
        if r["probe"]:
            mx = r["probe_max_us"]
            probe = r["probe"] + (f" ({mx:.0f})" if isinstance(mx, int | float) else "")
        lines.append(
            f"| {r['variant']} | {r['load']} | {r['run']} | {r['rc']} | {r['outcome']} | "
            f"{r['gait_cycles']} | {r['missed_cycles']} / {r['total_cycles']} | {fault} | "
            f"{probe} | {r['loadavg_1min']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=10, help="runs per variant and load, ≥ 1")
    ap.add_argument("--variants", default="before,after", help="comma list of before, after")
    ap.add_argument("--loads", default="quiet,loaded", help="comma list of quiet, loaded")
    ap.add_argument("--out", type=Path, default=REPO / "out" / "demo-study")
    ap.add_argument("--config", type=Path, default=REPO / "configs" / "demo.toml")
    ap.add_argument("--duration", type=float, default=8.0, help="gait duration per run [s]")
    ap.add_argument("--timeout", type=float, default=180.0, help="per run [s]")
    ap.add_argument(
        "--lockstep", action="store_true", help="lock-step runs (only to test this script)"
    )
    a = ap.parse_args(argv)
    variants = [v for v in a.variants.split(",") if v]
    loads = [x for x in a.loads.split(",") if x]
    bad = [v for v in variants if v not in VARIANTS] + [x for x in loads if x not in LOADS]
    if bad or a.runs < 1:
        ap.error(f"unknown variant/load {bad} (variants {list(VARIANTS)}, loads {list(LOADS)})")
    a.out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    started = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    # The variants alternate run by run under the same load, so a background that drifts (other
    # work on the host) weighs on both alike.
    for load in loads:
        procs = start_load() if load == "loaded" else []
        try:
            time.sleep(1.0 if procs else 0.0)  # the load running before the first run
            for i in range(1, a.runs + 1):
                for variant in variants:
                    row = one_run(
                        variant, load, i, a.out, a.config, a.duration, a.lockstep, a.timeout
                    )
                    rows.append(row)
                    print(
                        f"{variant:<6} {load:<6} {i:>2}: exit {row['rc']} {row['result']:<9} "
                        f"missed {row['missed_cycles']} of {row['total_cycles']} "
                        f"faults {','.join(row['fault_kinds']) or '-'} probe {row['probe']} "
                        f"load {row['loadavg_1min']}",
                        flush=True,
                    )
        finally:
            stop_load(procs)
    rows.sort(key=lambda r: (variants.index(r["variant"]), loads.index(r["load"]), r["run"]))
    table = summarise(rows)
    note = (
        f"`uwml demo` success study, {started}, {os.cpu_count()} CPUs, "
        f"{a.runs} run(s) per row, gait {a.duration:g} s"
        + (", lock-step (a test of the script, not a real-time figure)" if a.lockstep else "")
        + "; loaded = one `python -c 'while 1: pass'` per CPU at normal priority."
    )
    md = markdown(table, rows, note)
    (a.out / "study.md").write_text(md)
    (a.out / "study.json").write_text(json.dumps({"table": table, "runs": rows}, indent=2) + "\n")
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
