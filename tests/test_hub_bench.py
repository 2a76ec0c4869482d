"""Round-trip benchmark of the `uwml vcan` hub: N frames ping-ponged between
a python-can client (`interface="socketcand"`, `tcp_tune=True`) and the Rust client
(`uwml-can-peer echo`), none lost or reordered, with the round-trip median/p99/max; beside it
the same between two Rust clients (`uwml-can-peer ping` ↔ `echo`) as the baseline.

Run it (10^5 frames, figures printed, JSON and PNG written):
    .venv/bin/python tests/test_hub_bench.py --frames 100000 --out out/bench
or as an opt-in test: ``UWML_BENCH=1 .venv/bin/python -m pytest -s tests/test_hub_bench.py``.
Timing is noisy on a shared 2-core machine: the figures are measurements, not asserts.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import pytest  # noqa: E402

from test_hub import Hub, Peer, seq_frame, seq_of  # noqa: E402


def _pct(sorted_us: list[float], p: float) -> float:
    if not sorted_us:
        return float("nan")
    return sorted_us[min(len(sorted_us) - 1, round((len(sorted_us) - 1) * p))]


def _summary(samples_us: list[float]) -> dict[str, float]:
    s = sorted(samples_us)
    return {
        "median": _pct(s, 0.5),
        "p99": _pct(s, 0.99),
        "p999": _pct(s, 0.999),
        "max": s[-1] if s else float("nan"),
    }


def python_can_round_trips(hub: Hub, frames: int) -> dict[str, Any]:
    """Ping-pong `frames` frames: python-can sends seq k, the Rust peer echoes it on 0x181."""
    bus = hub.bus()
    peer = Peer(
        "echo",
        "--bus",
        hub.uri(),
        "--count",
        str(frames),
        "--reply-id",
        "0x181",
        "--timeout-s",
        "600",
    )
    rtt: list[float] = []
    bad = 0
    try:
        time.sleep(0.05)  # past the hub's join delay for both clients
        step = max(1, frames // 20)
        for k in range(frames):
            msg = seq_frame(0x201, k)
            t0 = time.perf_counter_ns()
            bus.send(msg)
            r = bus.recv(timeout=5.0)
            t1 = time.perf_counter_ns()
            if r is None or r.arbitration_id != 0x181 or seq_of(r) != k:
                bad += 1
                if r is None:
                    break
            rtt.append((t1 - t0) / 1000.0)
            if k % step == 0 and frames >= 10_000:
                print(f"  python-can round trips: {k}/{frames}", file=sys.stderr, flush=True)
        out = peer.wait(timeout=60)
    finally:
        peer.kill()
        bus.shutdown()
    assert f"echoed {frames} frames, 0 out of order or lost" in out, out
    return {"frames": len(rtt), "lost_or_reordered": bad, "rtt_us": _summary(rtt), "samples": rtt}


def rust_round_trips(hub: Hub, frames: int) -> dict[str, Any]:
    """The baseline: two Rust clients (`ping` ↔ `echo`)."""
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "rtt.txt"
        echo = Peer(
            "echo",
            "--bus",
            hub.uri(),
            "--count",
            str(frames),
            "--reply-id",
            "0x182",
            "--timeout-s",
            "600",
        )
        ping = Peer(
            "ping",
            "--bus",
            hub.uri(),
            "--count",
            str(frames),
            "--id",
            "0x202",
            "--reply-id",
            "0x182",
            "--samples",
            str(path),
            "--timeout-s",
            "600",
        )
        try:
            line = ping.wait(timeout=600)
            echo.wait(timeout=60)
        finally:
            ping.kill()
            echo.kill()
        assert "none lost or reordered" in line, line
        rtt = [float(x) for x in path.read_text().split()]
    # The peer sleeps past the join delay before its first ping, so all samples are the bus.
    return {"frames": len(rtt), "lost_or_reordered": 0, "rtt_us": _summary(rtt), "samples": rtt}


def _plot(res: dict[str, Any], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for key, label in (("python_can", "python-can ↔ Rust"), ("rust", "Rust ↔ Rust")):
        s = np.sort(np.asarray(res[key]["samples"]))
        if s.size == 0:
            continue
        q = 1.0 - np.arange(s.size) / s.size
        r = res[key]["rtt_us"]
        ax.loglog(
            s,
            q,
            label=f"{label}: median {r['median']:.0f} µs, p99 {r['p99']:.0f} µs, max {r['max']:.0f} µs",
        )
    ax.set_xlabel("round trip through the hub [µs]")
    ax.set_ylabel("fraction of round trips ≥ x")
    ax.set_title(f"uwml vcan on loopback: {res['python_can']['frames']} round trips each")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)


def run_benchmark(frames: int, out_dir: Path | None) -> dict[str, Any]:
    hub = Hub()
    try:
        res = {
            "python_can": python_can_round_trips(hub, frames),
            "rust": rust_round_trips(hub, frames),
        }
        res["hub"] = hub.stop()
    finally:
        hub.kill()
    print(f"hub round trips ({frames} frames each way, none lost or reordered):")
    for key, label in (("python_can", "python-can <-> Rust"), ("rust", "Rust <-> Rust (baseline)")):
        r = res[key]["rtt_us"]
        print(
            f"  {label:26s} median {r['median']:8.1f} µs  p99 {r['p99']:8.1f} µs  p99.9 {r['p999']:8.1f} µs  max {r['max']:9.1f} µs"
        )
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        _plot(res, out_dir / "hub_rtt.png")
        slim = {
            k: ({kk: vv for kk, vv in v.items() if kk != "samples"} if isinstance(v, dict) else v)
            for k, v in res.items()
        }
        (out_dir / "hub_rtt.json").write_text(json.dumps(slim, indent=2))
        print(f"  wrote {out_dir / 'hub_rtt.json'} and {out_dir / 'hub_rtt.png'}")
    return res


@pytest.mark.skipif(
    os.environ.get("UWML_BENCH") != "1",
    reason="benchmark: set UWML_BENCH=1 to run (10^5 frames, ~1 min)",
)
def test_hub_round_trip_benchmark_1e5() -> None:
    res = run_benchmark(
        frames=int(os.environ.get("UWML_BENCH_FRAMES", "100000")), out_dir=Path("out/bench")
    )
    assert res["python_can"]["lost_or_reordered"] == 0


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--frames", type=int, default=100_000, help="round trips per pair (default 100000)"
    )
    ap.add_argument(
        "--out", type=Path, default=Path("out/bench"), help="directory for hub_rtt.json/png"
    )
    a = ap.parse_args()
    if a.frames < 1:
        ap.error("--frames: at least 1")
    res = run_benchmark(a.frames, a.out)
    return 0 if res["python_can"]["lost_or_reordered"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
