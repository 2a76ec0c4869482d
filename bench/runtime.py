"""Runtime timing on the virtual bus (issue 9 item 4), with the host's own share measured apart.

Three measurements, one JSON object on stdout (progress on stderr):

1. `host_wakeup`: bench/cpp/wakeup.c sleeping to absolute 1 ms deadlines, no runtime at all —
   how late this host wakes a thread (the floor under the runtime's period error).
2. `realtime`: `uwml-vcan` + `uwml-plant --scenario paper-experiment` + `uwml-rt --config
   configs/demo.toml` over socketcand on loopback, wall-clock paced for ≥ 10^5 cycles; the report's
   period error, SYNC→TPDO, the runtime's own per-cycle work (`compute_us`: last TPDO in → RPDOs
   out: conversion, supervisor, controller, send) and missed cycles.
3. `lockstep`: the same chain with `--lockstep` on both ends: no pacing, so wall time / cycles is
   the whole lock-step cycle cost (bus round trip through the hub + plant physics + runtime).

    .venv/bin/python bench/runtime.py [--cycles N] [--json]

Conditions (load average, scheduling, kernel) are recorded beside the figures: on a shared VM
without PREEMPT_RT the tails are the host's, which is why (1) is measured separately.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
REL = ROOT / "target" / "release"
OUT = ROOT / "target" / "bench" / "runtime"


def log(msg: str) -> None:
    print(f"[runtime {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def build() -> None:
    subprocess.run(
        ["cargo", "build", "--release", "-p", "uwml_can", "-p", "uwml_firmware_sim", "-p", "uwml_rt", "--bins"],
        cwd=ROOT, check=True, capture_output=True, text=True,
    )
    wake = OUT / "wakeup"
    src = ROOT / "bench" / "cpp" / "wakeup.c"
    if not wake.exists() or wake.stat().st_mtime < src.stat().st_mtime:
        subprocess.run(["cc", "-O2", "-o", str(wake), str(src), "-lm"], check=True)


def host_wakeup(cycles: int) -> dict[str, Any]:
    """Lateness of a bare 1 ms absolute-deadline loop, as a normal thread and (where permitted) at
    the runtime's SCHED_FIFO priority 80: SCHED_FIFO has no timer slack, a normal thread has
    50 µs, so only the FIFO figure is the floor under the runtime's own period error."""
    out: dict[str, Any] = {}
    for tag, prefix in (("sched_other", []), ("sched_fifo_80", ["chrt", "-f", "80"])):
        log(f"host wake-up lateness ({tag}), {cycles} cycles of 1 ms (no runtime)")
        load = os.getloadavg()
        p = subprocess.run([*prefix, str(OUT / "wakeup"), str(cycles), "1000"], capture_output=True, text=True)
        if p.returncode != 0:
            out[tag] = {"skipped": p.stderr.strip()[:200] or f"exit {p.returncode}"}
            continue
        d = json.loads(p.stdout)
        d["load_before"] = load
        out[tag] = d
    return out


def tolerant_config(n: int) -> Path:
    """configs/demo.toml with missed-cycle tolerance N = `n` on both sides (runtime [safety] and the
    drives' 0x2F75 via [drives]): on a loaded shared VM without PREEMPT_RT, N = 3 trips the
    safe stop within seconds, and a 10^5-cycle timing run needs the loop to keep going. The
    figures are the same loop's; only the fault threshold differs (stated in the results)."""
    text = (ROOT / "configs" / "demo.toml").read_text()
    lines = []
    section = ""
    for line in text.splitlines():
        st = line.strip()
        if st.startswith("[") and st.endswith("]"):
            section = st
            lines.append(line)
            if section == "[drives]":
                lines.append(f"missed_cycle_tolerance = {n}   # bench: see bench/runtime.py")
            continue
        if section in ("[safety]", "[drives]") and st.startswith("missed_cycle_tolerance"):
            if section == "[safety]":
                lines.append(f"missed_cycle_tolerance = {n}   # bench: see bench/runtime.py")
            continue
        lines.append(line)
    out = OUT / f"rt_bench_N{n}.toml"
    out.write_text("\n".join(lines) + "\n")
    return out


def stand_in_realtime(p: subprocess.Popen[bytes], name: str, prio: int = 70) -> str:
    """As `uwml demo` does: the hub (the wire) and the plant (the drives) stand in for hardware,
    so they run at SCHED_FIFO 70 on CPU 0 while the runtime pins itself to CPU 1 at FIFO 80
    (configs/demo.toml); without this a busy host delays the simulated drives, not the runtime."""
    try:
        pinned = ""
        if (os.cpu_count() or 1) >= 2:
            os.sched_setaffinity(p.pid, {0})
            pinned = ", CPU 0"
        os.sched_setscheduler(p.pid, os.SCHED_FIFO, os.sched_param(prio))
        return f"{name}: SCHED_FIFO {prio}{pinned}"
    except (OSError, AttributeError) as e:
        return f"{name}: normal scheduling ({e})"


def chain(gait_s: float, lockstep: bool, tag: str, config: Path | None = None) -> dict[str, Any]:
    """vcan + plant + rt; returns the rt report plus wall time; every child ended by its pid."""
    port = free_port()
    bus = f"socketcand://127.0.0.1:{port}/vcan0"
    report = OUT / f"report_{tag}.json"
    if report.exists():
        report.unlink()
    procs: list[subprocess.Popen[bytes]] = []
    sched: list[str] = []
    logs = {n: open(OUT / f"{n}_{tag}.log", "wb") for n in ("vcan", "plant", "rt")}
    load = os.getloadavg()
    try:
        procs.append(subprocess.Popen([str(REL / "uwml-vcan"), "--port", str(port), "--quiet"], stdout=logs["vcan"], stderr=subprocess.STDOUT))
        sched = [stand_in_realtime(procs[-1], "hub")]
        time.sleep(0.5)
        plant = [str(REL / "uwml-plant"), "--bus", bus, "--scenario", "paper-experiment"]
        if lockstep:
            plant.append("--lockstep")
        procs.append(subprocess.Popen(plant, stdout=logs["plant"], stderr=subprocess.STDOUT))
        sched.append(stand_in_realtime(procs[-1], "plant"))
        time.sleep(0.5)
        cfg = config or (ROOT / "configs" / "demo.toml")
        rt = [str(REL / "uwml-rt"), "--config", str(cfg), "--bus", bus, "--duration", str(gait_s), "--report", str(report)]
        if lockstep:
            # A host stall of a few hundred ms (seen at load 5-6 on this 2-core VM) is not a lost
            # bus in lock-step: wait up to 2 s for a cycle's TPDOs before counting it missed.
            rt += ["--lockstep", "--lockstep-wait-ms", "2000"]
        log(f"{tag}: {' '.join(rt[1:])}")
        t0 = time.perf_counter()
        rc = subprocess.run(rt, stdout=logs["rt"], stderr=subprocess.STDOUT, timeout=gait_s * 20 + 120).returncode
        wall = time.perf_counter() - t0
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        for f in logs.values():
            f.close()
    out: dict[str, Any] = {"rt_exit_code": rc, "wall_s": wall, "load_before": load, "bus": "socketcand over loopback (uwml-vcan)", "config": str((config or ROOT / "configs" / "demo.toml").relative_to(ROOT)), "simulated_side": sched}
    if report.exists():
        rep = json.loads(report.read_text())
        out["report"] = {k: rep.get(k) for k in ("total_cycles", "cycles", "missed_cycles", "max_consecutive_missed", "sync_to_tpdo_us", "period_error_us", "compute_us", "bus_load_pct", "outcome", "host")}
        out["report"]["faults"] = [{k: f.get(k) for k in ("kind", "detected_cycle", "reaction")} for f in rep.get("faults", [])]
        n = rep.get("total_cycles") or 0
        if n:
            out["wall_per_cycle_us"] = wall * 1e6 / n
    else:
        out["report"] = None
        out["rt_log_tail"] = (OUT / f"rt_{tag}.log").read_text(errors="replace").splitlines()[-5:]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    quick = os.environ.get("UWML_BENCH_QUICK", "") not in ("", "0")
    ap.add_argument("--cycles", type=int, default=10_000 if quick else 100_000, help="cycles of each real-time measurement (default 100000)")
    ap.add_argument("--json", action="store_true", help="print the JSON object only")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    build()
    res: dict[str, Any] = {"conditions": {"kernel": os.uname().release, "cpus": os.cpu_count()}}
    res["host_wakeup"] = host_wakeup(args.cycles)
    # The gait duration that gives >= `cycles` cyclic-phase cycles after approach (3 s) + settle.
    gait_s = max(1.0, args.cycles / 1000.0)
    # The shipped configuration first, briefly (does N = 3 hold on this host?), then the timing
    # run with N = 50 for >= `cycles` cycles.
    res["realtime_demo_config"] = chain(min(gait_s, 10.0), lockstep=False, tag="realtime_demo")
    res["realtime"] = chain(gait_s, lockstep=False, tag="realtime", config=tolerant_config(50))
    res["lockstep"] = chain(gait_s, lockstep=True, tag="lockstep", config=tolerant_config(50))
    rep = res["realtime"].get("report") or {}
    res["runtime"] = {
        "work_us": rep.get("compute_us"),
        "sync_to_tpdo_us": rep.get("sync_to_tpdo_us"),
        "period_error_us": rep.get("period_error_us"),
        "missed_cycles": rep.get("missed_cycles"),
        "cycles": rep.get("total_cycles"),
        "host_wakeup_lateness_us": (res["host_wakeup"].get("sched_fifo_80") or {}).get("lateness_us"),
        "host_wakeup_lateness_us_sched_other": (res["host_wakeup"].get("sched_other") or {}).get("lateness_us"),
        "lockstep_cycle_cost_us": res["lockstep"].get("wall_per_cycle_us"),
        "outcome": rep.get("outcome"),
    }
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
