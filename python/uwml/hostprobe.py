"""The host's wake-up latency, measured the way ``uwml rt`` waits for its cycle, and a verdict.

``uwml demo`` runs this for a second or two before it starts the stack in real time, so a host
that cannot hold a 1 kHz cycle is named up front instead of by a braked stop halfway through the
gait (docs/deployment.md, "`make demo` on this machine").

The probe copies the runtime's waiting (crates/uwml_rt/src/rtos.rs): SCHED_FIFO at the runtime's
priority, pinned to its CPU, memory locked, PM QoS (``/dev/cpu_dma_latency``) at its
``cpu_latency_us``, and per period an absolute-time sleep to ``t_k − wake_spin_us`` followed by a
spin on CLOCK_MONOTONIC to ``t_k`` (the hybrid wake-up). It is written in Python, in a child
process of its own: what it measures is how late the *host* hands the CPU back (a timer firing
late, a vCPU descheduled by the hypervisor, an interrupt storm), which is milliseconds when it
matters; the interpreter adds a few microseconds per wake-up, well below the verdict's thresholds.
The latency of wake-up k is ``(time the spin ends) − t_k``; a wake-up that overruns later periods
is one sample and the schedule restarts from ``now`` (as the runtime's schedule slips).

Thresholds (derived, not tuned): the drives stop themselves when no SYNC has come for
``sync_timeout_periods`` periods (3 at 1 kHz: the plant's ``--sync-timeout-periods`` default,
docs/canopen.md, "Timing semantics and faults"). A SYNC that is ``L`` late leaves a gap of
``T + L`` after the previous one, so a wake-up later than ``(n − 1)·T`` (2 ms) ends the run in
the drives' braked stop: **cannot hold**. A wake-up later than ``T/2`` (500 µs) eats into the
TPDO deadline and counts missed cycles (the runtime tolerates ``N`` in a row), so more than one
in a thousand such wake-ups is **marginal**. Otherwise the host **can hold** 1 kHz — over the
probe's window: a rarer stall can still come later, which is why the verdict states how many
wake-ups it saw.
"""

from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import gc
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass

#: Verdict levels, best first.
CAN_HOLD = "can_hold"
MARGINAL = "marginal"
CANNOT_HOLD = "cannot_hold"
NOT_MEASURED = "not_measured"

#: Share of wake-ups later than the TPDO margin (T/2) above which the host is marginal.
MARGINAL_SHARE = 1e-3


@dataclass(frozen=True)
class Verdict:
    """The probe's result: latency percentiles [µs], the thresholds [µs] and the verdict."""

    level: str
    #: Wake-ups measured.
    count: int
    p50_us: float
    p99_us: float
    p999_us: float
    max_us: float
    #: Wake-ups later than ``late_us``.
    late: int
    #: The TPDO margin T/2 [µs]: later wake-ups may count missed cycles.
    late_us: float
    #: (sync_timeout_periods − 1)·T [µs]: a later wake-up trips the drives' SYNC timeout.
    fatal_us: float
    period_us: float
    sync_timeout_periods: int
    #: What the probe ran with (scheduling, CPU, PM QoS), for the operator.
    setup: str
    #: One line for the operator, the verdict first.
    text: str


def _percentile(sorted_v: Sequence[float], q: float) -> float:
    """Nearest-rank percentile of an ascending sequence (q in [0, 100])."""
    if not sorted_v:
        return math.nan
    k = min(len(sorted_v) - 1, max(0, math.ceil(q / 100.0 * len(sorted_v)) - 1))
    return float(sorted_v[k])


def _ms(us: float) -> str:
    return f"{us / 1000.0:.2f} ms" if us >= 1000.0 else f"{us:.0f} µs"


def verdict(
    latencies_us: Sequence[float],
    period_us: float = 1000.0,
    sync_timeout_periods: int = 3,
    setup: str = "",
) -> Verdict:
    """The verdict on wake-up latencies [µs] for a cycle of `period_us` [µs] whose drives stop
    after `sync_timeout_periods` periods without SYNC (see the module's thresholds).

    Pure: the same samples give the same verdict. No sample (or a non-finite one) → not measured.
    """
    if not (period_us > 0 and math.isfinite(period_us)):
        raise ValueError(f"period_us: {period_us} µs: must be finite and > 0")
    if not (1 <= sync_timeout_periods <= 10000):
        raise ValueError(f"sync_timeout_periods: {sync_timeout_periods}: allowed 1–10000 periods")
    hz = 1e6 / period_us
    rate = f"{hz / 1000:g} kHz" if hz >= 1000 else f"{hz:g} Hz"
    late_us = period_us / 2.0
    fatal_us = (sync_timeout_periods - 1) * period_us
    v = sorted(float(x) for x in latencies_us)
    if not v or not all(math.isfinite(x) for x in v):
        return Verdict(
            NOT_MEASURED,
            len(v),
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            0,
            late_us,
            fatal_us,
            period_us,
            sync_timeout_periods,
            setup,
            "host wake-up latency not measured",
        )
    n = len(v)
    p50, p99, p999, mx = (_percentile(v, q) for q in (50, 99, 99.9, 100))
    late = sum(1 for x in v if x > late_us)
    head = (
        f"host wake-up p99.9 {_ms(p999)}, max {_ms(mx)} over {n} wake-ups "
        f"({late} later than {_ms(late_us)})"
    )
    timeout = f"the drives' {_ms(sync_timeout_periods * period_us)} SYNC timeout"
    if mx > fatal_us:
        level = CANNOT_HOLD
        text = (
            f"{head}: this host cannot hold a {rate} cycle with {timeout} (a wake-up later than "
            f"{_ms(fatal_us)} trips it); the real-time demo will probably end in its braked safe "
            "stop. Run `uwml demo --lockstep` for a result independent of the host."
        )
    elif late > MARGINAL_SHARE * n:
        level = MARGINAL
        text = (
            f"{head}: this host holds a {rate} cycle only marginally (missed cycles likely; "
            f"{timeout} was not reached in the probe). `uwml demo --lockstep` gives a result "
            "independent of the host."
        )
    else:
        level = CAN_HOLD
        text = f"{head}: this host can hold {rate} (over the probe's window)"
    return Verdict(
        level,
        n,
        p50,
        p99,
        p999,
        mx,
        late,
        late_us,
        fatal_us,
        period_us,
        sync_timeout_periods,
        setup,
        text,
    )


def _enter_realtime(priority: int, cpu: int, cpu_latency_us: int) -> tuple[list[str], object]:
    """SCHED_FIFO, CPU pinning, mlockall and PM QoS as ``uwml rt`` asks for them; each refusal
    is a note, not an error (an unprivileged probe still measures, and says so)."""
    notes: list[str] = []
    keep: object = None
    if cpu >= 0 and (os.cpu_count() or 1) > cpu:
        try:
            os.sched_setaffinity(0, {cpu})
            notes.append(f"CPU {cpu}")
        except OSError as e:
            notes.append(f"not pinned ({e})")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        notes.insert(0, f"SCHED_FIFO {priority}")
    except (OSError, AttributeError) as e:
        notes.insert(0, f"normal scheduling ({e})")
    libc_name = ctypes.util.find_library("c")
    if libc_name:
        libc = ctypes.CDLL(libc_name, use_errno=True)
        mcl_current, mcl_future = 1, 2
        if libc.mlockall(mcl_current | mcl_future) == 0:
            notes.append("memory locked")
        else:
            notes.append(f"memory not locked (errno {ctypes.get_errno()})")
    if cpu_latency_us >= 0:
        try:
            f = open("/dev/cpu_dma_latency", "wb", buffering=0)  # noqa: SIM115 (held open)
            f.write(int(cpu_latency_us).to_bytes(4, sys.byteorder, signed=True))
            keep = f
            notes.append(f"CPU idle latency ≤ {cpu_latency_us} µs (PM QoS)")
        except OSError as e:
            notes.append(f"no PM QoS ({e})")
    return notes, keep


def probe(
    seconds: float,
    period_us: int = 1000,
    priority: int = 80,
    cpu: int = 1,
    cpu_latency_us: int = 0,
    wake_spin_us: int = 100,
) -> tuple[list[float], str]:
    """Wake up every `period_us` [µs] for `seconds` [s] the way ``uwml rt`` does and return the
    wake-up latencies [µs] and a description of the setup. Changes the calling process's
    scheduling: run it in a child (``python -m uwml.hostprobe``), as ``uwml demo`` does."""
    if not (0 < seconds <= 60):
        raise ValueError(f"seconds: {seconds} s: allowed (0, 60] s")
    if not (250 <= period_us <= 10000):
        raise ValueError(f"period_us: {period_us} µs: allowed 250–10000 µs")
    notes, keep = _enter_realtime(priority, cpu, cpu_latency_us)
    spin_ns = max(0, int(wake_spin_us)) * 1000
    notes.append(
        f"hybrid wake-up (sleep to t − {wake_spin_us} µs, then spin)" if spin_ns else "sleep only"
    )
    period_ns = int(period_us) * 1000
    n = int(seconds * 1e6 / period_us)
    lat = [0.0] * n
    mono = time.monotonic_ns
    gc.disable()  # no collector pause inside the measurement
    try:
        t = mono() + period_ns
        for k in range(n):
            coarse = t - spin_ns
            now = mono()
            if now < coarse:
                # Python ≥ 3.11 sleeps with clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) on
                # a deadline computed from this delay: the runtime's absolute sleep to within
                # the few hundred ns between the clock read and the call.
                time.sleep((coarse - now) * 1e-9)
            while (now := mono()) < t:
                pass
            lat[k] = (now - t) * 1e-3
            t += period_ns
            if now >= t:
                t = now + period_ns  # an overrun: the schedule slips, as the runtime's does
    finally:
        gc.enable()
        del keep
    return lat, ", ".join(notes)


def main(argv: list[str] | None = None) -> int:
    """``python -m uwml.hostprobe``: probe, print the verdict (``--json``: as JSON on stdout)."""
    ap = argparse.ArgumentParser(prog="python -m uwml.hostprobe", description=__doc__)
    ap.add_argument("--seconds", type=float, default=1.5, help="probe duration [s], (0, 60]")
    ap.add_argument("--period-us", type=int, default=1000, help="cycle period [µs], 250–10000")
    ap.add_argument("--priority", type=int, default=80, help="SCHED_FIFO priority, 1–99")
    ap.add_argument("--cpu", type=int, default=1, help="CPU to pin to (-1 = not pinned)")
    ap.add_argument("--cpu-latency-us", type=int, default=0, help="PM QoS bound [µs] (-1 = none)")
    ap.add_argument("--wake-spin-us", type=int, default=100, help="spin before each wake-up [µs]")
    ap.add_argument(
        "--sync-timeout-periods",
        type=int,
        default=3,
        help="periods without SYNC before the drives stop, 1–10000",
    )
    ap.add_argument("--json", action="store_true", help="the verdict as JSON on stdout")
    a = ap.parse_args(argv)
    try:
        lat, setup = probe(
            a.seconds, a.period_us, a.priority, a.cpu, a.cpu_latency_us, a.wake_spin_us
        )
        v = verdict(lat, a.period_us, a.sync_timeout_periods, setup)
    except ValueError as e:
        ap.error(str(e))
    print(json.dumps(asdict(v)) if a.json else v.text + f"\n  probe: {v.setup}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
