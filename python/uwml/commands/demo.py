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
import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path
from typing import Any

from .. import hostprobe
from ..cli import Command, command, is_quiet, log
from ..report import fmt, vec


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


def _wait_unix(path: Path, timeout: float) -> bool:
    """Whether the hub answers on its Unix-domain socket `path` within `timeout` [s]."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        try:
            with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
                s.settimeout(0.2)
                s.connect(str(path))
                s.recv(16)  # the hub's "< hi >"
                return True
        except OSError:
            time.sleep(0.05)
    return False


#: SYNC periods without SYNC after which the demo's simulated drives stop themselves: the
#: plant's ``--sync-timeout-periods`` default, which the demo runs with (docs/canopen.md,
#: "Timing semantics and faults"). The probe's verdict is derived from it.
DRIVE_SYNC_TIMEOUT_PERIODS = 3

#: Exit code of ``uwml demo --require-rt`` when the probe says the host cannot hold the cycle
#: (nothing was started). 0, 1 and 3 keep their meaning: completed, error, fault.
EXIT_NOT_REALTIME = 4


def run_section(config: Path) -> dict[str, float]:
    """The numbers of the ``[run]`` table of the runtime configuration `config` (what the probe
    copies: period, priority, CPU, PM QoS, wake-up spin), read line by line (``key = number``,
    the layout of configs/demo.toml; the package needs no TOML reader on Python 3.10). What is
    not found keeps the probe's defaults, which are the shipped configuration's; ``uwml rt``
    reads the file itself and names any error in it."""
    import re

    out: dict[str, float] = {}
    try:
        text = config.read_text(errors="replace")
    except OSError:
        return out
    section = ""
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line.startswith("["):
            section = line.strip("[] ")
        elif section == "run":
            m = re.fullmatch(r"([A-Za-z_]+)\s*=\s*(-?[0-9][0-9_.eE+-]*)", line)
            if m:
                try:
                    out[m.group(1)] = float(m.group(2).replace("_", ""))
                except ValueError:
                    pass
    return out


def probe_host(config: Path, seconds: float) -> hostprobe.Verdict:
    """Probe the host's wake-up latency for `seconds` [s] as ``uwml rt`` with `config` will wait
    (its ``[run]`` period, SCHED_FIFO priority, CPU, PM QoS and hybrid wake-up), in a child
    process (python -m uwml.hostprobe) so this process keeps normal scheduling."""
    run = run_section(config)

    def num(key: str, default: int) -> int:
        v = run.get(key, float(default))
        return int(v) if v == v and abs(v) < 1e9 else default  # not NaN, not absurd

    period_us = num("period_us", 1000)
    cmd = [
        sys.executable,
        "-m",
        "uwml.hostprobe",
        "--json",
        "--seconds",
        str(seconds),
        "--period-us",
        str(period_us),
        "--priority",
        str(num("realtime_priority", 80)),
        "--cpu",
        str(num("cpu", 1)),
        "--cpu-latency-us",
        str(num("cpu_latency_us", 0)),
        "--wake-spin-us",
        str(num("wake_spin_us", 100)),
        "--sync-timeout-periods",
        str(DRIVE_SYNC_TIMEOUT_PERIODS),
    ]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=seconds + 30)
    except (OSError, subprocess.SubprocessError) as e:
        return hostprobe.verdict([], period_us, DRIVE_SYNC_TIMEOUT_PERIODS, f"probe failed: {e}")
    try:
        return hostprobe.Verdict(**json.loads(r.stdout))
    except (ValueError, TypeError):
        why = (r.stderr.strip().splitlines() or ["no output"])[-1]
        return hostprobe.verdict(
            [], period_us, DRIVE_SYNC_TIMEOUT_PERIODS, f"probe failed (exit {r.returncode}): {why}"
        )


def _uwml(*args: str) -> list[str]:
    return [sys.executable, "-m", "uwml", *args]


def _stop(p: subprocess.Popen[bytes] | None, name: str) -> None:
    if p is None or p.poll() is not None:
        return
    p.send_signal(signal.SIGTERM)
    try:
        p.wait(timeout=5)
    except subprocess.TimeoutExpired:
        log.warning("demo: %s ignored SIGTERM; killing it", name)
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
    qref = np.array([[float(tel[f"q_ref{j}_rad"][i]) for j in (1, 2, 3)] for i in range(len(cyc))])
    qmeas = (
        np.array([[float(tel[f"q{j}_rad"][i]) for j in (1, 2, 3)] for i in range(len(cyc))])
        if "q1_rad" in tel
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

    from .. import report as rp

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
    ax[1].set_xlabel("t [s] on the runtime's clock (the gait follows the approach and the rest)")
    ax[1].set_ylabel("true foot error [mm]")
    rp.legend_outside(ax[1], fontsize=8)
    fig.tight_layout()
    f = out_dir / "tracking.png"
    fig.savefig(f, dpi=110)
    plt.close(fig)
    files.append(f)
    files.append(timing_png(out_dir, merged, telemetry))
    return files


def timing_png(out_dir: Path, merged: dict[str, Any], telemetry: Path) -> Path:
    """``DIR/timing.png``: SYNC → TPDO, the runtime's work and the period error per cycle, from
    the telemetry alone (so it is drawn for a run that faulted before the gait too)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .. import report as rp

    tel = _read_csv(telemetry)

    def col(name: str) -> np.ndarray:
        return np.array([float(x) for x in tel[name]]) if name in tel else np.array([])

    tt = col("t_s")
    lockstep = bool(merged.get("lockstep"))
    panels = [
        ("SYNC → last TPDO1 [µs]", col("sync_to_tpdo_us")),
        ("runtime's own work per cycle [µs]", col("compute_us")),
    ]
    per = col("period_error_us")
    # In lock-step there is no wall-clock period, so no period error: no empty panel for it.
    if not lockstep and np.isfinite(per).any():
        panels.append(("|SYNC interval − 1000 µs| [µs]", per))
    fig, ax = plt.subplots(len(panels), 2, figsize=(11, 2.6 * len(panels) + 0.8), squeeze=False)
    for r, (name, v) in enumerate(panels):
        ax[r, 0].plot(tt[: len(v)], v, ".", ms=1)
        ax[r, 0].set_ylabel(name, fontsize=9)
        rp.log_if_wide(ax[r, 0], v)
        rp.hist_bulk(ax[r, 1], v)
        ax[r, 1].set_xlabel(name, fontsize=9)
        ax[r, 1].set_ylabel("cycles")
        if ax[r, 1].get_legend_handles_labels()[0]:
            ax[r, 1].legend(fontsize=8, loc="upper right")
    ax[-1, 0].set_xlabel("t [s]")
    if lockstep:
        title = "Loop timing in lock-step (no wall-clock pacing: not real-time figures)"
    else:
        # The host line is long (scheduling, PM QoS, wake-up, kernel, load): wrapped under the
        # title, so it stays inside the figure.
        host = textwrap.fill(str(merged.get("host", "?")), width=150)
        title = f"Loop timing in real time on this host\n{host}"
    fig.suptitle(title, fontsize=9 if not lockstep else 11)
    fig.tight_layout()
    f = out_dir / "timing.png"
    fig.savefig(f, dpi=110)
    plt.close(fig)
    return f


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
    quiet: bool = False,
    gains: Path | None = None,
    scenario: str | None = None,
    transport: str = "unix",
    probe_seconds: float | None = 1.5,
    require_rt: bool = False,
    plant_faults: list[str] | None = None,
) -> int:
    """The demo (see the module): 0 completed, 1 an error of the demo, 3 a fault of the run
    (the designed braked stop; the report and the plots of what ran are written all the same),
    4 not started because `require_rt` and the probe said the host cannot hold the cycle.

    `transport`: the hub's Unix-domain socket (``unix``, the default) or TCP loopback (``tcp``).
    `probe_seconds`: the host probe before a real-time run (None = skip; never in lock-step).
    `plant_faults`: ``uwml plant --fault`` specifications (a test hook).
    """
    if transport not in ("unix", "tcp"):
        raise ValueError(f"transport: {transport!r}: allowed 'unix' or 'tcp'")
    out_dir.mkdir(parents=True, exist_ok=True)
    if gains is not None:
        config = with_gains(config, gains, out_dir)
    truth = out_dir / "truth.csv"
    rt_report = out_dir / "rt_report.json"
    telemetry = out_dir / "telemetry.csv"
    bus_log = out_dir / "bus.log"
    probe_file = out_dir / "host_probe.json"
    # Never report a previous run's files as this one's.
    for f in (truth, rt_report, telemetry, bus_log, out_dir / "report.json", probe_file):
        f.unlink(missing_ok=True)
    v: hostprobe.Verdict | None = None
    if probe_seconds is not None and not lockstep:
        # Before anything starts: the verdict first, so a host that cannot hold the cycle is
        # named up front rather than by a braked stop halfway through the gait.
        v = probe_host(config, probe_seconds)
        probe_file.write_text(json.dumps(dataclasses.asdict(v), indent=2) + "\n")
        say = log.warning if v.level != hostprobe.CAN_HOLD else log.info
        say("demo: %s\n  probe: %s", v.text, v.setup)
        if require_rt and v.level in (hostprobe.CANNOT_HOLD, hostprobe.NOT_MEASURED):
            log.error(
                "demo: --require-rt: not started (probe verdict %s); `uwml demo --lockstep` "
                "runs independent of the host",
                v.level,
            )
            return EXIT_NOT_REALTIME
    # The hub's Unix-domain socket by default: a frame crosses it without the TCP stack, whose
    # loopback path runs in softirq context (ksoftirqd at normal priority under load), so a
    # busy host delays the frames between the FIFO processes (docs/deployment.md, section 6).
    tmp = Path(tempfile.mkdtemp(prefix="uwml-demo-")) if transport == "unix" else None
    sock = tmp / "vcan.sock" if tmp is not None else None
    port = 0 if sock is not None else _free_port()
    bus = (
        f"socketcand://{sock}/vcan0" if sock is not None else f"socketcand://127.0.0.1:{port}/vcan0"
    )
    where = f"Unix-domain socket {sock}" if sock is not None else f"TCP 127.0.0.1:{port}"
    code = 1
    hub = plant = rt = None
    sched: list[str] = []
    logs = {n: open(out_dir / f"{n}.log", "w") for n in ("hub", "plant", "rt")}
    try:
        hub = subprocess.Popen(
            _uwml(
                "vcan",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                *(["--unix", str(sock)] if sock is not None else []),
            ),
            stdout=logs["hub"],
            stderr=subprocess.STDOUT,
        )
        sched = [_realtime(hub, "hub", 70, cpu=1)]
        up = _wait_unix(sock, 10) if sock is not None else _wait_port(port, 10)
        if not up:
            log.error("demo: the hub did not come up (log: %s)", out_dir / "hub.log")
            return 1
        ls = ["--lockstep"] if lockstep else []
        faults = [a for spec in plant_faults or [] for a in ("--fault", spec)]
        plant = subprocess.Popen(
            _uwml(
                "plant",
                "--bus",
                bus,
                "--truth",
                str(truth),
                *ls,
                *(["--scenario", scenario] if scenario else []),
                *faults,
            ),
            stdout=logs["plant"],
            stderr=subprocess.STDOUT,
        )
        sched.append(_realtime(plant, "plant", 70, cpu=0))
        time.sleep(0.5)
        log.info(
            "demo: hub on %s, plant (%s) and runtime (%s%s) starting",
            where,
            scenario or "paper-experiment",
            config,
            f", gains {gains}" if gains else "",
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
            ),
            # Quiet: the runtime's messages go to rt.log (shown if it fails).
            stdout=logs["rt"] if quiet else None,
            stderr=subprocess.STDOUT if quiet else None,
        )
        try:
            code = rt.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            log.error("demo: the runtime did not finish within %g s", timeout)
            return 1
    finally:
        _stop(rt, "runtime")
        _stop(plant, "plant")
        _stop(hub, "hub")
        for fh in logs.values():
            fh.close()
        if tmp is not None:
            import shutil

            shutil.rmtree(tmp, ignore_errors=True)
    if quiet and code != 0:
        tail = (out_dir / "rt.log").read_text(errors="replace").splitlines()[-20:]
        log.error(
            "demo: the runtime's last messages (%s):\n%s", out_dir / "rt.log", "\n".join(tail)
        )
    if not rt_report.exists():
        log.error("demo: the runtime wrote no report (exit %d)", code)
        return 3 if code == 3 else 1
    report = json.loads(rt_report.read_text())
    try:
        merged = merge_truth(report, telemetry, truth)
    except RuntimeError as e:
        # No gait under control (a fault during the boot or the approach): the runtime's report,
        # its timing plot and the tables of what ran, and the runtime's exit code — a fault is a
        # fault (3), wherever it came.
        report["demo_processes"] = sched
        report = with_provenance(report, config)
        (out_dir / "report.json").write_text(json.dumps(report, indent=2) + "\n")
        files = timing_files(out_dir, report, telemetry)
        tables = parquet_copies([telemetry, truth])
        kinds = ", ".join(str(f.get("kind")) for f in report.get("faults", [])) or "none"
        log.error(
            "demo: %s (no gait cycle under control); faults: %s; files: %s",
            e,
            kinds,
            ", ".join(str(f) for f in [out_dir / "report.json", bus_log, *tables, *files]),
        )
        if code == 0:
            return 1  # a run that reports success without a gait is the demo's error
        log.error("demo: the runtime ended with exit code %d (3 = a fault; see faults above)", code)
        _after_fault(code, v)
        return int(code)
    files = plot_files(out_dir, merged, telemetry)
    merged.pop("_plot")
    merged["demo_processes"] = sched
    merged = with_provenance(merged, config)
    (out_dir / "report.json").write_text(json.dumps(merged, indent=2) + "\n")
    tables = parquet_copies([telemetry, truth])
    summary(merged, sched, [out_dir / "report.json", bus_log, *tables, *files])
    if code != 0:
        log.error("demo: the runtime ended with exit code %d (3 = a fault; see faults above)", code)
        _after_fault(code, v)
    return 0 if code == 0 else int(code)


def _after_fault(code: int, v: hostprobe.Verdict | None) -> None:
    """After a fault of a real-time run that the probe saw coming: say so once more, with the
    way to a result independent of the host."""
    if code == 3 and v is not None and v.level in (hostprobe.CANNOT_HOLD, hostprobe.MARGINAL):
        log.error(
            "demo: the probe said %s before the run (max wake-up %.2f ms); "
            "`uwml demo --lockstep` gives a result independent of the host",
            v.level,
            v.max_us / 1000.0,
        )


#: Version of report.json's layout; raised when a field changes meaning or goes away.
REPORT_SCHEMA_VERSION = 2
_PERCENTILE_KEYS = ("sync_to_tpdo_us", "period_error_us", "compute_us")


def git_describe() -> str | None:
    """``git describe --always --dirty --tags`` of the source checkout this package runs from
    (``make dev``); None when installed from a wheel or without git."""
    src = Path(__file__).resolve().parents[3]
    if not (src / ".git").exists():
        return None
    try:
        r = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--tags"],
            cwd=src,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() or None


def with_provenance(report: dict[str, Any], config: Path) -> dict[str, Any]:
    """report.json's header (what produced it, from what, where, when) and its statistics as
    floats, with null for what was not measured.

    In lock-step nothing waits for the wall clock, so there is no period error: null (with the
    reason) rather than a row of zeros.
    """
    import datetime
    import hashlib
    import platform

    from .. import __version__

    out: dict[str, Any] = {
        "schema_version": REPORT_SCHEMA_VERSION,
        "uwml_version": __version__,
        "git_describe": git_describe(),
        "timestamp_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "config": str(config),
        "config_sha256": hashlib.sha256(config.read_bytes()).hexdigest(),
        "hostname": platform.node() or None,
        "platform": platform.platform(),
        "python": platform.python_version(),
    }
    out.update(report)
    lockstep = bool(report.get("lockstep"))
    for k in _PERCENTILE_KEYS:
        p = report.get(k)
        if not isinstance(p, dict):
            continue
        if not p.get("count") or (lockstep and k == "period_error_us"):
            out[k] = None
            out[k + "_note"] = (
                "not measured in lock-step (no wall-clock period)" if lockstep else "no samples"
            )
            continue
        out[k] = {
            key: (float(v) if key != "count" and isinstance(v, int | float) else v)
            for key, v in p.items()
        }
    if lockstep and isinstance(report.get("bus_load_pct"), dict):
        out["bus_load_note"] = (
            "lock-step: bits per SYNC cycle over the nominal 1000 µs period, not a wall-clock load"
        )
    return out


def parquet_copies(csvs: list[Path]) -> list[Path]:
    """Parquet beside each CSV when pyarrow is installed (the [parquet] extra); else nothing.

    The CSVs stay the primary record (the runtime and the plant write them while they run); the
    Parquet files are typed, compressed copies for analysis (``NaN`` cells become nulls).
    """
    try:
        import pyarrow.csv as pa_csv
        import pyarrow.parquet as pq
    except ImportError:
        log.debug("demo: pyarrow is not installed, no Parquet copies")
        return []
    out = []
    for f in csvs:
        if f.is_file():
            pq.write_table(pa_csv.read_csv(f), f.with_suffix(".parquet"))
            out.append(f.with_suffix(".parquet"))
    return out


def plot_files(out_dir: Path, merged: dict[str, Any], telemetry: Path) -> list[Path]:
    """The PNG figures, or none (with a warning) when matplotlib is not installed."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        log.warning('demo: matplotlib is not installed, no figures (pip install "uwml[plot]")')
        return []
    log.info("demo: drawing tracking.png and timing.png")
    return plots(out_dir, merged, telemetry)


def timing_files(out_dir: Path, report: dict[str, Any], telemetry: Path) -> list[Path]:
    """The timing figure of a run without a gait to compare (a fault before it), or none: no
    matplotlib, or no telemetry row to draw."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        log.warning('demo: matplotlib is not installed, no figures (pip install "uwml[plot]")')
        return []
    if not telemetry.is_file() or not _read_csv(telemetry).get("cycle"):
        return []
    log.info("demo: drawing timing.png (no gait: no tracking.png)")
    return [timing_png(out_dir, report, telemetry)]


def _pct(p: dict[str, Any] | None) -> str:
    if not p:
        return "not measured"
    keys = (("p50", "p50"), ("p99", "p99"), ("p999", "p99.9"), ("max", "max"))
    return "  ".join(f"{name} {fmt(p[k])}" for k, name in keys if p.get(k) is not None) or (
        "not measured"
    )


def summary(merged: dict[str, Any], sched: list[str], files: list[Path]) -> None:
    """The demo's summary through the ``uwml`` logger (``-q`` silences it)."""
    fe = merged["foot_error_mm"]
    lines = [
        "demo summary",
        f"  gait cycles {merged['cycles']} (compared with the truth: "
        f"{merged['gait_cycles_compared']}), missed {merged['missed_cycles']} of "
        f"{merged['total_cycles']}, N = {merged['missed_cycle_tolerance']}, "
        f"faults {len(merged['faults'])}",
        f"  true foot error max  [mm] {vec(fe['max'])}",
        f"  true foot error mean [mm] {vec(fe['mean'])}",
    ]
    for k in ("sync_to_tpdo_us", "period_error_us"):
        note = merged.get(k + "_note")
        lines.append(f"  {k:<16} [µs] {note if note else _pct(merged.get(k))}")
    bl = merged.get("bus_load_pct")
    if isinstance(bl, dict):
        parts = [f"{k} {fmt(v)} %" for k, v in bl.items() if isinstance(v, int | float)]
        lines.append("  bus load " + (", ".join(parts) if parts else str(bl)))
    lines += [
        f"  host: {merged['host']}",
        f"  simulated side: {'; '.join(sched)}",
        "  files: " + ", ".join(str(f) for f in files),
    ]
    log.info("\n".join(lines))


def default_config() -> Path:
    """The configuration ``uwml demo`` runs without ``--config``: the one shipped with the
    package (a copy of the repository's configs/demo.toml; ``uwml config example`` prints it)."""
    from ..data import demo_config_path

    return demo_config_path()


@command(
    "demo",
    "run hub, simulated drives and the 1 kHz runtime end to end in real time; report, bus log, plots",
)
def configure(parser: argparse.ArgumentParser) -> Command:
    parser.add_argument("--out", type=Path, default=Path("out/demo"), help="output directory")
    parser.add_argument(
        "--config",
        type=Path,
        default=None,
        help="runtime configuration (default: the shipped demo configuration, which "
        "`uwml config example` prints)",
    )
    parser.add_argument(
        "--duration", type=float, default=8.0, help="gait duration [s], (0, 3600]; 8 s = one gait"
    )
    parser.add_argument(
        "--timeout", type=float, default=120.0, help="give up after this many seconds [s]"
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
    parser.add_argument(
        "--transport",
        choices=("unix", "tcp"),
        default="unix",
        help="how the processes reach the local hub: its Unix-domain socket (default; no TCP "
        "stack, whose loopback softirq work is not real-time on a stock kernel) or TCP loopback",
    )
    parser.add_argument(
        "--probe-seconds",
        type=float,
        default=1.5,
        help="probe the host's wake-up latency this long before a real-time run [s], (0, 60]",
    )
    parser.add_argument(
        "--skip-probe", action="store_true", help="no host probe before the real-time run"
    )
    parser.add_argument(
        "--require-rt",
        action="store_true",
        help="do not start when the probe says the host cannot hold the cycle (exit 4); "
        "without it the demo runs anyway and a host stall ends in the braked stop (exit 3)",
    )
    parser.add_argument(
        "--plant-fault",
        action="append",
        default=[],
        metavar="FAULT",
        help="test hook: a fault for the simulated drives (uwml plant --fault kind=K,node=N,cycle=C; repeatable)",
    )

    def run(args: argparse.Namespace) -> int:
        if args.gains is not None and not args.gains.is_file():
            parser.error(f"--gains {args.gains}: no such file")
        if not (0 < args.duration <= 3600):  # also false for nan
            parser.error(f"--duration {args.duration}: allowed (0, 3600] s")
        if not (args.timeout > 0):
            parser.error(f"--timeout {args.timeout}: must be > 0 s")
        if not (0 < args.probe_seconds <= 60):
            parser.error(f"--probe-seconds {args.probe_seconds}: allowed (0, 60] s")
        if args.require_rt and (args.skip_probe or args.lockstep):
            parser.error("--require-rt needs the probe: not with --skip-probe or --lockstep")
        config = args.config if args.config is not None else default_config()
        if not config.is_file():
            parser.error(f"--config {config}: no such file")
        return run_demo(
            args.out,
            config,
            args.duration,
            args.timeout,
            args.lockstep,
            quiet=is_quiet(args),
            gains=args.gains,
            scenario=args.scenario,
            transport=args.transport,
            probe_seconds=None if args.skip_probe else args.probe_seconds,
            require_rt=args.require_rt,
            plant_faults=args.plant_fault,
        )

    return run
