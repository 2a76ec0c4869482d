"""``uwml demo --out DIR``: the deployment stack end to end, in real time.

Starts the socketcand-protocol hub (``uwml vcan``), the simulated drives with the leg physics
of the ``paper-experiment`` bench (``uwml plant --truth``) and the 1 kHz runtime with the Table 6
ASTSMC-ESO (``uwml rt``), runs the approach and one full gait (8 s), then merges the plant's
true trajectory into ``DIR/report.json`` (the foot error of docs/api.md is the true one), keeps the
candump log ``DIR/bus.log``, draws PNG plots of tracking and timing and prints a summary.
Every process it starts is stopped again, whatever happens.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from ..cli import Command, command

REPO = Path(__file__).resolve().parents[3]


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_port(port: int, timeout: float) -> bool:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2) as s:
                s.recv(16)  # the hub's "< hi >"
                return True
        except OSError:
            time.sleep(0.05)
    return False


def _uwml(*args: str) -> list[str]:
    return [sys.executable, "-m", "uwml", *args]


def _stop(p: subprocess.Popen[bytes] | None, name: str) -> None:
    if p is None or p.poll() is not None:
        return
    p.send_signal(signal.SIGTERM)
    try:
        p.wait(timeout=5)
    except subprocess.TimeoutExpired:
        print(f"uwml demo: {name} ignored SIGTERM; killing it", file=sys.stderr)
        p.kill()
        p.wait(timeout=5)


def _realtime(p: subprocess.Popen[bytes], name: str, prio: int, cpu: int) -> str:
    """SCHED_FIFO for a child that stands in for hardware (hub = the wire, plant = the drives).

    On a real bench the drives do not share the motion controller's CPUs; here they do, so
    without priority a compiler running beside the demo delays the simulated drives' answers and
    the runtime counts missed cycles that no real bus would have. Refused without privileges:
    then the demo runs anyway and says so.
    """
    pinned = ""
    try:
        # The runtime pins itself to CPU 1 (configs/demo.toml run.cpu) at FIFO 80. The plant (the
        # drives) stays on CPU 0; the hub (the wire) shares CPU 1 below the runtime's priority:
        # a frame the runtime writes then wakes the hub without a cross-CPU interrupt, which on
        # this kind of VM is a VM exit inside the runtime's cycle (measured in bench/runtime.py:
        # compute_us p99 41 µs with the hub on CPU 0, 19–22 µs on CPU 1).
        if (os.cpu_count() or 1) >= 2:
            os.sched_setaffinity(p.pid, {cpu})
            pinned = f", CPU {cpu}"
    except OSError:
        pass
    try:
        os.sched_setscheduler(p.pid, os.SCHED_FIFO, os.sched_param(prio))
        return f"{name}: SCHED_FIFO {prio}{pinned}"
    except (PermissionError, OSError, AttributeError) as e:
        return f"{name}: normal scheduling ({e})"


def _read_csv(path: Path) -> dict[str, list[str]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head = rows[0]
    cols: dict[str, list[str]] = {h: [] for h in head}
    for r in rows[1:]:
        if len(r) != len(head):
            continue  # a row cut by a stopped writer
        for h, v in zip(head, r, strict=True):
            cols[h].append(v)
    return cols


def merge_truth(report: dict[str, Any], telemetry: Path, truth: Path) -> dict[str, Any]:
    """Foot and joint errors of the TRUE plant state over the gait (docs/api.md).

    Which row of the plant's true trajectory belongs to the runtime's cycle k: the plant writes
    one row per physics step — per SYNC (``clock == "sync"``), or on the drives' own clock when
    SYNC is late — so counting SYNC rows (row ``k + sync_offset``) is right up to a small shift
    that depends on how the first SYNCs of the boot were labelled and on own-clock steps during
    host stalls. The shift is found per block of 200 cycles as the one (within ±10 rows) whose
    true joint positions match what the drives reported in that cycle's TPDO (the true position
    quantised to the sensor's counts), and reported as ``truth_alignment``.
    """
    import numpy as np

    from .. import LegModel

    leg = LegModel()
    tel = _read_csv(telemetry)
    tr = _read_csv(truth)
    off = int(report["sync_offset"])
    sync_rows = [i for i, c in enumerate(tr["clock"]) if c == "sync"]
    q_true = np.array([[float(tr[f"q{j}_rad"][i]) for j in (1, 2, 3)] for i in sync_rows])
    foot_true = np.array([[float(tr[f"foot_{a}_m"][i]) for a in "xyz"] for i in sync_rows])
    cyc = np.array([int(c) for c in tel["cycle"]])
    phase = np.array([int(p) for p in tel["phase"]])
    state = np.array([int(s) for s in tel["state"]])
    qref = np.array([[float(tel[f"q_ref{j}"][i]) for j in (1, 2, 3)] for i in range(len(cyc))])
    qmeas = (
        np.array([[float(tel[f"q{j}"][i]) for j in (1, 2, 3)] for i in range(len(cyc))])
        if "q1" in tel
        else None
    )
    gait = (phase == 2) & (state == 0)
    rows = cyc[gait] + off  # index into the SYNC rows, before alignment
    shifts = np.zeros(len(rows), dtype=int)
    alignment = []
    if qmeas is not None and len(rows) > 0:
        qm = qmeas[gait]
        for b0 in range(0, len(rows), 200):
            sl = slice(b0, min(b0 + 200, len(rows)))
            best, best_err = 0, np.inf
            for d in range(-10, 11):
                ix = rows[sl] + d
                if ix.min() < 0 or ix.max() >= len(q_true):
                    continue
                err = np.abs(qm[sl] - q_true[ix]).mean()
                if err < best_err - 1e-12:
                    best, best_err = d, err
            shifts[sl] = best
            alignment.append(
                {
                    "from_cycle": int(cyc[gait][b0]),
                    "shift_rows": int(best),
                    "mean_abs_q_diff_rad": float(best_err),
                }
            )
    idx = rows + shifts
    ok = (idx >= 0) & (idx < len(sync_rows))
    idx = idx[ok]
    qr = qref[gait][ok]
    if len(idx) == 0:
        raise RuntimeError("no gait cycle matches the plant's true trajectory")
    foot_ref = np.array([leg.fk(q) for q in qr])
    e_mm = np.abs(foot_true[idx] - foot_ref) * 1e3
    e_q = np.abs(q_true[idx] - qr)
    out = dict(report)
    out["foot_error_mm"] = {
        "max": e_mm.max(axis=0).tolist(),
        "mean": e_mm.mean(axis=0).tolist(),
        "std": e_mm.std(axis=0).tolist(),
        "source": "true (plant --truth)",
        "measured": report.get("foot_error_mm"),
    }
    out["joint_error_rad_max"] = e_q.max(axis=0).tolist()
    out["joint_error_rad_max_measured"] = report.get("joint_error_rad_max")
    out["gait_cycles_compared"] = int(len(idx))
    out["truth_alignment"] = alignment
    out["_plot"] = {
        "t": (cyc[gait][ok] * 1e-3).tolist(),
        "e_mm": e_mm.tolist(),
        "foot_true": foot_true[idx].tolist(),
        "foot_ref": foot_ref.tolist(),
    }
    return out


def plots(out_dir: Path, merged: dict[str, Any], telemetry: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    p = merged["_plot"]
    t = np.array(p["t"])
    e = np.array(p["e_mm"])
    ft = np.array(p["foot_true"])
    fr = np.array(p["foot_ref"])
    files = []
    fig, ax = plt.subplots(2, 1, figsize=(9, 7))
    ax[0].plot(fr[:, 0], fr[:, 2], "k--", label="reference (eq. 37)")
    ax[0].plot(ft[:, 0], ft[:, 2], "C0", lw=1, label="true foot (plant)")
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("z [m]")
    ax[0].set_title(
        "Foot path over the gait, ASTSMC-ESO over CANopen at 1 kHz"
        + (" (lock-step)" if merged.get("lockstep") else "")
    )
    ax[0].legend()
    for j, a in enumerate("xyz"):
        ax[1].plot(t, e[:, j], lw=0.8, label=f"|e_{a}|")
    ax[1].set_xlabel("time since start of the cyclic phase [s]")
    ax[1].set_ylabel("true foot error [mm]")
    ax[1].legend()
    fig.tight_layout()
    f = out_dir / "tracking.png"
    fig.savefig(f, dpi=110)
    plt.close(fig)
    files.append(f)

    tel = _read_csv(telemetry)
    s2t = np.array([float(x) for x in tel["sync_to_tpdo_us"]])
    per = np.array([float(x) for x in tel["period_error_us"]])
    comp = np.array([float(x) for x in tel["compute_us"]])
    tt = np.array([float(x) for x in tel["t"]])
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    ax[0, 0].plot(tt, s2t, ".", ms=1)
    ax[0, 0].set_ylabel("SYNC → last TPDO1 [µs]")
    ax[0, 1].hist(s2t[np.isfinite(s2t)], bins=200, log=True)
    ax[0, 1].set_xlabel("SYNC → last TPDO1 [µs]")
    ax[1, 0].plot(tt, per, ".", ms=1)
    ax[1, 0].set_ylabel("|SYNC interval − 1000 µs| [µs]")
    ax[1, 0].set_xlabel("t [s]")
    ax[1, 1].hist(per[np.isfinite(per)], bins=200, log=True, label="period error")
    ax[1, 1].hist(comp[np.isfinite(comp)], bins=200, log=True, alpha=0.6, label="compute")
    ax[1, 1].set_xlabel("µs")
    ax[1, 1].legend()
    fig.suptitle("Loop timing (real time on this host)")
    fig.tight_layout()
    f = out_dir / "timing.png"
    fig.savefig(f, dpi=110)
    plt.close(fig)
    files.append(f)
    return files


def with_gains(config: Path, gains: Path, out_dir: Path) -> Path:
    """A copy of the runtime configuration `config` (in `out_dir`) whose `[controller] gains`
    is the gains file `gains` (docs/tuning.md); the file's `controller` must match `kind`, which
    `uwml rt` checks."""
    import re

    text = config.read_text()
    line = f"gains = {{ file = {json.dumps(str(gains.resolve()))} }}"
    head, sep, rest = text.partition("[controller]")
    if not sep:
        raise ValueError(f"{config}: no [controller] section")
    # The [controller] section ends at the next table header.
    m = re.search(r"(?m)^\[", rest)
    section, tail = (rest, "") if m is None else (rest[: m.start()], rest[m.start() :])
    section, n = re.subn(r"(?m)^gains\s*=.*$", line, section)
    if n == 0:
        section = "\n" + line + section
    out = out_dir / f"{config.stem}.gains.toml"
    out.write_text(head + sep + section + tail)
    return out


def run_demo(
    out_dir: Path,
    config: Path,
    duration: float,
    timeout: float,
    lockstep: bool = False,
    gains: Path | None = None,
    scenario: str | None = None,
) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    if gains is not None:
        config = with_gains(config, gains, out_dir)
    port = _free_port()
    bus = f"socketcand://127.0.0.1:{port}/vcan0"
    truth = out_dir / "truth.csv"
    rt_report = out_dir / "rt_report.json"
    telemetry = out_dir / "telemetry.csv"
    bus_log = out_dir / "bus.log"
    # Never report a previous run's files as this one's.
    for f in (truth, rt_report, telemetry, bus_log, out_dir / "report.json"):
        f.unlink(missing_ok=True)
    code = 1
    hub = plant = rt = None
    sched: list[str] = []
    logs = {n: open(out_dir / f"{n}.log", "w") for n in ("hub", "plant")}
    try:
        hub = subprocess.Popen(
            _uwml("vcan", "--host", "127.0.0.1", "--port", str(port)),
            stdout=logs["hub"],
            stderr=subprocess.STDOUT,
        )
        sched = [_realtime(hub, "hub", 70, cpu=1)]
        if not _wait_port(port, 10):
            print("uwml demo: the hub did not come up", file=sys.stderr)
            return 1
        ls = ["--lockstep"] if lockstep else []
        plant = subprocess.Popen(
            _uwml(
                "plant",
                "--bus",
                bus,
                "--truth",
                str(truth),
                *ls,
                *(["--scenario", scenario] if scenario else []),
            ),
            stdout=logs["plant"],
            stderr=subprocess.STDOUT,
        )
        sched.append(_realtime(plant, "plant", 70, cpu=0))
        time.sleep(0.5)
        print(
            f"uwml demo: hub on 127.0.0.1:{port}, plant ({scenario or 'paper-experiment'}) and runtime "
            f"({'gains ' + str(gains) if gains else 'Table 6 ASTSMC-ESO'}) starting"
        )
        rt = subprocess.Popen(
            _uwml(
                "rt",
                "--config",
                str(config),
                "--bus",
                bus,
                "--duration",
                str(duration),
                "--report",
                str(rt_report),
                "--telemetry",
                str(telemetry),
                "--bus-log",
                str(bus_log),
                *ls,
            )
        )
        try:
            code = rt.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            print(f"uwml demo: the runtime did not finish within {timeout} s", file=sys.stderr)
            return 1
    finally:
        _stop(rt, "runtime")
        _stop(plant, "plant")
        _stop(hub, "hub")
        for log in logs.values():
            log.close()
    if not rt_report.exists():
        print(f"uwml demo: the runtime wrote no report (exit {code})", file=sys.stderr)
        return 1
    report = json.loads(rt_report.read_text())
    try:
        merged = merge_truth(report, telemetry, truth)
    except RuntimeError as e:
        # No gait under control (a fault during the approach): keep the runtime's figures.
        (out_dir / "report.json").write_text(json.dumps(report, indent=2) + "\n")
        print(
            f"uwml demo: {e}; the runtime's report is in {out_dir / 'report.json'}; faults: {report['faults']}",
            file=sys.stderr,
        )
        return 1
    files = plots(out_dir, merged, telemetry)
    merged.pop("_plot")
    merged["demo_processes"] = sched
    (out_dir / "report.json").write_text(json.dumps(merged, indent=2) + "\n")
    fe = merged["foot_error_mm"]
    bl = merged["bus_load_pct"]
    print("uwml demo summary")
    print(
        f"  gait cycles {merged['cycles']} (compared with the truth: {merged['gait_cycles_compared']}), "
        f"missed {merged['missed_cycles']} of {merged['total_cycles']}, N = {merged['missed_cycle_tolerance']}, faults {len(merged['faults'])}"
    )
    print("  true foot error max  [mm] " + " ".join(f"{x:.4f}" for x in fe["max"]))
    print("  true foot error mean [mm] " + " ".join(f"{x:.4f}" for x in fe["mean"]))
    for k in ("sync_to_tpdo_us", "period_error_us"):
        p = merged[k]
        print(
            f"  {k:<16} p50 {p['p50']:.0f}  p99 {p['p99']:.0f}  p99.9 {p['p999']:.0f}  max {p['max']:.0f}"
        )
    print(
        f"  bus load cyclic_worst {bl['cyclic_worst']:.1f} %, window_worst {bl['window_worst']:.1f} %, mean {bl['mean']:.1f} %"
    )
    print(f"  host: {merged['host']}")
    print(f"  simulated side: {'; '.join(sched)}")
    print(f"  files: {out_dir / 'report.json'}, {bus_log}, " + ", ".join(str(f) for f in files))
    if code != 0:
        print(
            f"uwml demo: the runtime ended with exit code {code} (3 = a fault; see faults above)",
            file=sys.stderr,
        )
    return 0 if code == 0 else int(code)


@command(
    "demo",
    "run hub, simulated drives and the 1 kHz runtime end to end in real time; report, bus log, plots",
)
def configure(parser: argparse.ArgumentParser) -> Command:
    parser.add_argument(
        "--out", type=Path, default=Path("out/demo"), help="output directory (default out/demo)"
    )
    parser.add_argument(
        "--config", type=Path, default=REPO / "configs" / "demo.toml", help="runtime configuration"
    )
    parser.add_argument(
        "--duration", type=float, default=8.0, help="gait duration [s] (default one gait, 8 s)"
    )
    parser.add_argument(
        "--timeout", type=float, default=120.0, help="give up after this many seconds"
    )
    parser.add_argument(
        "--lockstep",
        action="store_true",
        help="plant and runtime in lock-step (no wall-clock pacing): results independent of host load; "
        "the timing figures are then not real-time figures",
    )

    parser.add_argument(
        "--gains",
        type=Path,
        help="a gains file (e.g. configs/gains/astsmc-eso-tuned.toml) run instead of the "
        "configuration's gains (docs/tuning.md)",
    )
    parser.add_argument(
        "--scenario", help="the plant's scenario (uwml plant --scenario; default paper-experiment)"
    )

    def run(args: argparse.Namespace) -> int:
        if not (0 < args.duration <= 3600):
            print("uwml demo: --duration allowed (0, 3600] s", file=sys.stderr)
            return 2
        if args.gains is not None and not args.gains.is_file():
            print(f"uwml demo: --gains {args.gains}: no such file", file=sys.stderr)
            return 2
        return run_demo(
            args.out,
            args.config,
            args.duration,
            args.timeout,
            args.lockstep,
            gains=args.gains,
            scenario=args.scenario,
        )

    return run
