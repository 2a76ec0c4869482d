"""Runtime timing on the virtual bus, with the host's own share measured apart.

Three measurements, one JSON object on stdout (progress on stderr):

1. `host_wakeup`: bench/cpp/wakeup.c sleeping to absolute 1 ms deadlines, no runtime at all —
   how late this host wakes a thread (the floor under the runtime's period error): as a normal
   thread, at SCHED_FIFO 80, then also with the CPU idle latency held at 0 µs (PM QoS, what
   `[run] cpu_latency_us = 0` does) and with the hybrid wake-up (`[run] wake_spin_us`).
2. `realtime`: `uwml-vcan` + `uwml-plant --scenario paper-experiment` + `uwml-rt --config
   configs/bench-timing.toml` over socketcand on loopback, wall-clock paced for ≥ 10^5 cycles; the
   report's period error, SYNC→TPDO, the runtime's own per-cycle work (`compute_us`: last TPDO in
   → RPDOs handed to the bus: conversion, supervisor, controller, the send) and missed cycles.
   configs/bench-timing.toml is the deployment's configs/demo.toml with the fault thresholds
   widened (N = 1000, heartbeat consumers 2 s) and the drives' SYNC timeout widened
   (`uwml plant --sync-timeout-periods 1000`), so a host stall is counted as missed cycles
   instead of ending the run in the braked stop; `realtime_demo_config` runs the strict
   configs/demo.toml briefly beside it.
3. `lockstep`: the same chain with `--lockstep` on both ends: no pacing, so wall time / cycles is
   the whole lock-step cycle cost (bus round trip through the hub + plant physics + runtime).

Placement (as on a target: the runtime alone at the top priority on its core): the runtime pins
itself to CPU 1 at SCHED_FIFO 80 (configs: run.cpu, run.realtime_priority; in lock-step this
script applies the same with taskset/chrt); the plant (the drives) runs on CPU 0 at FIFO 70; the
hub (the wire) at FIFO 70 on CPU `--hub-cpu` (default 1, below the runtime: a frame the runtime
writes then wakes the hub without a cross-CPU interrupt inside the runtime's write, as a CAN
controller's driver on the runtime's core would take it).

    .venv/bin/python bench/runtime.py [--cycles N] [--hub-cpu 0|1] [--transport tcp|unix]
                                      [--skip-host] [--json]

Conditions (load average, scheduling, kernel) are recorded beside the figures: on a shared VM
without PREEMPT_RT the tails are the host's, which is why (1) is measured separately.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import struct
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
        [
            "cargo",
            "build",
            "--release",
            "-p",
            "uwml_vcan",
            "-p",
            "uwml_firmware_sim",
            "-p",
            "uwml_rt",
            "--bins",
        ],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    )
    wake = OUT / "wakeup"
    src = ROOT / "bench" / "cpp" / "wakeup.c"
    if not wake.exists() or wake.stat().st_mtime < src.stat().st_mtime:
        subprocess.run(["cc", "-O2", "-o", str(wake), str(src), "-lm"], check=True)


class CpuLatency:
    """Hold a PM QoS CPU latency request (/dev/cpu_dma_latency) while alive, as `uwml-rt` does
    with `[run] cpu_latency_us`; None when refused (then the figure says so)."""

    def __init__(self, us: int | None) -> None:
        self.fd: int | None = None
        self.note = "no request"
        if us is None:
            return
        try:
            self.fd = os.open("/dev/cpu_dma_latency", os.O_WRONLY)
            os.write(self.fd, struct.pack("i", us))
            self.note = f"CPU idle latency <= {us} us (PM QoS)"
        except OSError as e:
            self.note = f"CPU latency request refused: {e}"
            self.close()

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def host_wakeup(cycles: int) -> dict[str, Any]:
    """Lateness of a bare 1 ms absolute-deadline loop, as a normal thread and (where permitted) at
    the runtime's SCHED_FIFO priority 80 on the runtime's CPU 1: SCHED_FIFO has no timer slack, a
    normal thread has 50 µs, so only the FIFO figures are the floor under the runtime's own period
    error. Then the two host settings of the runtime's [run] section: the CPU idle latency held at
    0 µs (a CPU that polls instead of halting when idle wakes without a VM exit), and with it the
    hybrid wake-up (sleep to T − 100 µs, spin to T)."""
    out: dict[str, Any] = {}
    fifo = ["chrt", "-f", "80"]
    if (os.cpu_count() or 1) >= 2:
        fifo = ["taskset", "-c", "1", *fifo]
    variants: tuple[tuple[str, list[str], int | None, int], ...] = (
        ("sched_other", [], None, 0),
        ("sched_fifo_80", fifo, None, 0),
        ("sched_fifo_80_qos0", fifo, 0, 0),
        ("sched_fifo_80_qos0_spin100", fifo, 0, 100),
    )
    for tag, prefix, qos, spin in variants:
        log(
            f"host wake-up lateness ({tag}), {cycles} cycles of 1 ms (no runtime), ~{cycles // 1000} s"
        )
        load = os.getloadavg()
        lat = CpuLatency(qos)
        try:
            p = subprocess.run(
                [*prefix, str(OUT / "wakeup"), str(cycles), "1000", str(spin)],
                capture_output=True,
                text=True,
            )
        finally:
            lat.close()
        if p.returncode != 0:
            out[tag] = {"skipped": p.stderr.strip()[:200] or f"exit {p.returncode}"}
            continue
        d = json.loads(p.stdout)
        d["load_before"] = load
        d["conditions"] = f"{' '.join(prefix) or 'normal thread'}; {lat.note}; spin {spin} us"
        out[tag] = d
    return out


BENCH_CONFIG = ROOT / "configs" / "bench-timing.toml"
DEMO_CONFIG = ROOT / "configs" / "demo.toml"
# The drives' SYNC-loss timeout of the measurement profile (configs/bench-timing.toml's header).
BENCH_SYNC_TIMEOUT_PERIODS = 1000


def stand_in_realtime(p: subprocess.Popen[bytes], name: str, cpu: int, prio: int = 70) -> str:
    """The hub (the wire) and the plant (the drives) stand in for hardware, so they run at
    SCHED_FIFO 70, below the runtime's 80; without this a busy host delays the simulated drives,
    not the runtime. The plant goes on CPU 0, the hub on `cpu` (see the module docstring)."""
    try:
        pinned = ""
        if (os.cpu_count() or 1) >= 2:
            os.sched_setaffinity(p.pid, {cpu})
            pinned = f", CPU {cpu}"
        os.sched_setscheduler(p.pid, os.SCHED_FIFO, os.sched_param(prio))
        return f"{name}: SCHED_FIFO {prio}{pinned}"
    except (OSError, AttributeError) as e:
        return f"{name}: normal scheduling ({e})"


def chain(
    gait_s: float,
    lockstep: bool,
    tag: str,
    config: Path,
    hub_cpu: int,
    plant_extra: list[str] | None = None,
    transport: str = "tcp",
) -> dict[str, Any]:
    """vcan + plant + rt; returns the rt report plus wall time; every child ended by its pid.
    `transport`: the socketcand protocol over TCP loopback (python-can's, the default) or over
    the hub's Unix-domain socket (`uwml vcan --unix`, `socketcand:///PATH/vcan0`)."""
    port = free_port()
    bus = f"socketcand://127.0.0.1:{port}/vcan0"
    hub_extra: list[str] = []
    if transport == "unix":
        sock = OUT / f"vcan_{tag}.sock"
        hub_extra = ["--unix", str(sock)]
        bus = f"socketcand://{sock}/vcan0"
    report = OUT / f"report_{tag}.json"
    if report.exists():
        report.unlink()
    procs: list[subprocess.Popen[bytes]] = []
    sched: list[str] = []
    logs = {n: open(OUT / f"{n}_{tag}.log", "wb") for n in ("vcan", "plant", "rt")}
    load = os.getloadavg()
    rc: int | None = None
    wall = float("nan")
    two_cpus = (os.cpu_count() or 1) >= 2
    try:
        procs.append(
            subprocess.Popen(
                [str(REL / "uwml-vcan"), "--port", str(port), *hub_extra, "--quiet"],
                stdout=logs["vcan"],
                stderr=subprocess.STDOUT,
            )
        )
        sched = [stand_in_realtime(procs[-1], "hub", hub_cpu if two_cpus else 0)]
        time.sleep(0.5)
        plant = [
            str(REL / "uwml-plant"),
            "--bus",
            bus,
            "--scenario",
            "paper-experiment",
            *(plant_extra or []),
        ]
        if lockstep:
            plant.append("--lockstep")
        procs.append(subprocess.Popen(plant, stdout=logs["plant"], stderr=subprocess.STDOUT))
        sched.append(stand_in_realtime(procs[-1], "plant", 0))
        if plant_extra:
            sched.append(f"plant: {' '.join(plant_extra)}")
        time.sleep(0.5)
        rt = [
            str(REL / "uwml-rt"),
            "--config",
            str(config),
            "--bus",
            bus,
            "--duration",
            str(gait_s),
            "--report",
            str(report),
        ]
        if lockstep:
            # A host stall of a few hundred ms (seen at load 5-6 on this 2-core VM) is not a lost
            # bus in lock-step: wait up to 2 s for a cycle's TPDOs before counting it missed.
            rt += ["--lockstep", "--lockstep-wait-ms", "2000"]
            # uwml-rt asks for real-time scheduling only in real time; give the lock-step run the
            # same placement, so its compute_us is not the FIFO hub preempting a normal thread.
            prefix = ["chrt", "-f", "80"]
            if two_cpus:
                prefix = ["taskset", "-c", "1", *prefix]
            rt = prefix + rt
            sched.append(f"rt: {' '.join(prefix)} (lock-step)")
        else:
            sched.append(
                "rt: its [run] section (SCHED_FIFO, CPU, PM QoS, wake-up): see report host"
            )
        log(f"{tag}: {' '.join(rt)}")
        t0 = time.perf_counter()
        p = subprocess.Popen(rt, stdout=logs["rt"], stderr=subprocess.STDOUT)
        procs.append(p)
        # Approach 3 s + settle 0.5 s + gait + stop 2 s of cycles in real time.
        expect = gait_s + 6.0
        limit = gait_s * 20 + 120
        while True:
            try:
                rc = p.wait(timeout=10)
                break
            except subprocess.TimeoutExpired:
                el = time.perf_counter() - t0
                if el > limit:
                    p.kill()
                    p.wait()
                    rc = None
                    log(f"{tag}: killed after {el:.0f} s")
                    break
                if not lockstep:
                    log(f"{tag}: {el:.0f} s of ~{expect:.0f} s")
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
    out: dict[str, Any] = {
        "rt_exit_code": rc,
        "wall_s": wall,
        "load_before": load,
        "load_after": os.getloadavg(),
        "bus": "socketcand over loopback TCP (uwml-vcan)"
        if transport == "tcp"
        else "socketcand over the hub's Unix-domain socket (uwml-vcan --unix)",
        "config": str(config.relative_to(ROOT)),
        "simulated_side": sched,
    }
    if report.exists():
        rep = json.loads(report.read_text())
        out["report"] = {
            k: rep.get(k)
            for k in (
                "total_cycles",
                "cycles",
                "missed_cycles",
                "max_consecutive_missed",
                "missed_cycle_tolerance",
                "schedule_slips",
                "sync_to_tpdo_us",
                "period_error_us",
                "compute_us",
                "bus_load_pct",
                "outcome",
                "host",
            )
        }
        out["report"]["faults"] = [
            {k: f.get(k) for k in ("kind", "detected_cycle", "reaction")}
            for f in rep.get("faults", [])
        ]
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
    ap.add_argument(
        "--cycles",
        type=int,
        default=10_000 if quick else 100_000,
        help="cycles of each real-time measurement (default 100000)",
    )
    ap.add_argument(
        "--hub-cpu",
        type=int,
        choices=(0, 1),
        default=1,
        help="CPU of the hub (default 1: the runtime's, below its priority)",
    )
    ap.add_argument(
        "--transport",
        choices=("tcp", "unix"),
        default="tcp",
        help="socketcand over TCP loopback (default) or the hub's Unix-domain socket",
    )
    ap.add_argument("--skip-host", action="store_true", help="skip the host wake-up measurements")
    ap.add_argument("--json", action="store_true", help="print the JSON object only")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    build()
    res: dict[str, Any] = {
        "conditions": {
            "kernel": os.uname().release,
            "cpus": os.cpu_count(),
            "hub_cpu": args.hub_cpu,
            "transport": args.transport,
        }
    }
    res["host_wakeup"] = {} if args.skip_host else host_wakeup(args.cycles)
    # The gait duration that gives >= `cycles` cycles in all (approach 3 s + settle 0.5 s before).
    gait_s = max(1.0, args.cycles / 1000.0)
    # The shipped configuration first, briefly (do its strict thresholds hold on this host?), then
    # the timing run with the measurement profile for >= `cycles` cycles.
    res["realtime_demo_config"] = chain(
        min(gait_s, 10.0),
        lockstep=False,
        tag="realtime_demo",
        config=DEMO_CONFIG,
        hub_cpu=args.hub_cpu,
        transport=args.transport,
    )
    widened = ["--sync-timeout-periods", str(BENCH_SYNC_TIMEOUT_PERIODS)]
    res["realtime"] = chain(
        gait_s,
        lockstep=False,
        tag="realtime",
        config=BENCH_CONFIG,
        hub_cpu=args.hub_cpu,
        plant_extra=widened,
        transport=args.transport,
    )
    res["realtime"]["profile"] = (
        "measurement profile: configs/bench-timing.toml (N = 1000, heartbeat consumers 2000 ms) + drives' SYNC timeout 1000 periods; deployment thresholds: configs/demo.toml (N = 3, 300 ms, 3 periods)"
    )
    res["lockstep"] = chain(
        gait_s,
        lockstep=True,
        tag="lockstep",
        config=BENCH_CONFIG,
        hub_cpu=args.hub_cpu,
        plant_extra=widened,
        transport=args.transport,
    )
    rep = res["realtime"].get("report") or {}
    res["runtime"] = {
        "work_us": rep.get("compute_us"),
        "sync_to_tpdo_us": rep.get("sync_to_tpdo_us"),
        "period_error_us": rep.get("period_error_us"),
        "missed_cycles": rep.get("missed_cycles"),
        "cycles": rep.get("total_cycles"),
        "host_wakeup_lateness_us": (res["host_wakeup"].get("sched_fifo_80") or {}).get(
            "lateness_us"
        ),
        "host_wakeup_lateness_us_qos0": (res["host_wakeup"].get("sched_fifo_80_qos0") or {}).get(
            "lateness_us"
        ),
        "host_wakeup_lateness_us_qos0_spin100": (
            res["host_wakeup"].get("sched_fifo_80_qos0_spin100") or {}
        ).get("lateness_us"),
        "host_wakeup_lateness_us_sched_other": (res["host_wakeup"].get("sched_other") or {}).get(
            "lateness_us"
        ),
        "lockstep_cycle_cost_us": res["lockstep"].get("wall_per_cycle_us"),
        "outcome": rep.get("outcome"),
        "profile": res["realtime"]["profile"],
    }
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
