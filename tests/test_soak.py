"""The fault soak's short version (bench/soak.py --quick): every fault kind once in lock-step over
the hub, each run checked for detection with the right kind, latency within the documented
bound, the braked stop holding the true leg, valid report and telemetry, no panic. The full
campaign is `make soak` (docs/soak.md). Also: the checks themselves fail on a bad run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))

import soak  # noqa: E402


@pytest.mark.timeout(600)
def test_quick_soak_every_kind_once(tmp_path: Path) -> None:
    out = tmp_path / "soak"
    p = subprocess.run(
        [
            sys.executable,
            str(ROOT / "bench" / "soak.py"),
            "--quick",
            "--seed",
            "3",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=580,
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    s = json.loads((out / "soak.json").read_text())
    assert s["failed"] == 0, s["failures"]
    rows = {t["kind"]: t for t in s["table"]}
    for kind in soak.KINDS:
        assert rows[kind]["count"] == 1 and rows[kind]["passed"] == 1, rows[kind]
        assert rows[kind]["detected"] == 1, rows[kind]
        assert rows[kind]["exit_codes"] == [3], rows[kind]
        assert rows[kind]["worst_latency_cycles"] <= rows[kind]["bound_cycles"], rows[kind]
    assert rows["none"]["exit_codes"] == [0]


TEL_HEADER = ",".join(soak.TELEMETRY_COLUMNS)


def _telemetry(n: int, state: int) -> str:
    rows = [TEL_HEADER]
    for c in range(n):
        v = ["0"] * len(soak.TELEMETRY_COLUMNS)
        v[0], v[2], v[3] = str(c), "2", str(state)
        rows.append(",".join(v))
    return "\n".join(rows) + "\n"


def _truth(first: int, n: int, q_step: float, brakes: str) -> str:
    rows = ["header"]
    for c in range(first, first + n):
        v = ["0"] * 21
        v[0] = str(c)
        v[2] = repr(q_step * (c - first))
        v[14] = v[15] = v[16] = brakes
        rows.append(",".join(v))
    return "\n".join(rows) + "\n"


def _report(kind: str, injected: int, detected: int, latency: int, bound: int) -> str:
    fault = {
        "kind": kind,
        "node": 2,
        "injected_cycle": injected,
        "detected_cycle": detected,
        "safe_cycle": detected,
        "reaction": "quick_stop",
        "latency_cycles": latency,
        "bound_cycles": bound,
        "detail": 0x2310,
    }
    rep: dict[str, Any] = {k: 0 for k in soak.REPORT_KEYS}
    rep.update(total_cycles=3000, sync_offset=100, faults=[fault], outcome="fault")
    return json.dumps(rep)


def _check(report: str, truth: str, stderr: str = "", exit_code: int = 3) -> list[str]:
    spec = soak.Spec(index=1, kind="drive_fault", gait_s=1.0, cycle=1000, node=2, code=0x2310)
    res = soak.Result(spec=spec, exit_code=exit_code)
    texts = {"report": report, "telemetry": _telemetry(3000, 3), "truth": truth, "stderr": stderr}
    soak.check_run(res, texts, 20.0)
    assert res.ok == (not res.failures)
    return res.failures


def test_the_checks_pass_a_good_run_and_fail_bad_ones() -> None:
    good_truth = _truth(1001, 2100, 1e-6, "1")
    assert _check(_report("drive_fault", 1000, 1001, 1, 3), good_truth) == []
    # Latency over the bound, and a bound that is not the documented one.
    f = _check(_report("drive_fault", 1000, 1005, 5, 3), _truth(1005, 2100, 1e-6, "1"))
    assert any("latency 5" in x for x in f), f
    f = _check(_report("drive_fault", 1000, 1001, 1, 30), good_truth)
    assert any("bound 30" in x for x in f), f
    # The wrong kind, the leg not held, brakes open, a panic, the wrong exit code.
    f = _check(_report("lost_feedback", 1000, 1001, 1, 6), good_truth)
    assert any("kind lost_feedback" in x for x in f), f
    f = _check(_report("drive_fault", 1000, 1001, 1, 3), _truth(1001, 2100, 1e-4, "1"))
    assert any("excursion" in x for x in f), f
    f = _check(_report("drive_fault", 1000, 1001, 1, 3), _truth(1001, 2100, 1e-6, "0"))
    assert any("brakes" in x for x in f), f
    f = _check(_report("drive_fault", 1000, 1001, 1, 3), good_truth, "thread 'main' panicked at")
    assert any("panic" in x for x in f), f
    f = _check(_report("drive_fault", 1000, 1001, 1, 3), good_truth, exit_code=0)
    assert any("exit 0" in x for x in f), f
    # A truncated report or telemetry.
    assert _check('{"outcome": "fault"', good_truth)
    assert any(
        "telemetry has" in x
        for x in _check(
            _report("drive_fault", 1000, 1001, 1, 3).replace("3000", "3001"), good_truth
        )
    )
