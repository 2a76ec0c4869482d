"""`uwml demo` on an ordinary machine: the host probe's verdict (a pure function of latency
samples), the probe itself, a fault before the gait (exit 3 with the report and the timing plot of
what ran), the Unix-domain transport, and the success-study script with one lock-step run so it
cannot rot."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from uwml import hostprobe
from uwml.commands import demo

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "configs" / "demo.toml"


def uwml_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "uwml", *args]


# --- the verdict on synthetic samples ---


def test_a_quiet_host_can_hold_1khz() -> None:
    lat = [20.0] * 1990 + [150.0] * 10
    v = hostprobe.verdict(lat, 1000.0, 3)
    assert v.level == hostprobe.CAN_HOLD
    assert v.count == 2000 and v.late == 0
    assert v.max_us == 150.0 and v.p50_us == 20.0
    assert v.text.startswith("host wake-up p99.9 150 µs, max 150 µs over 2000 wake-ups")
    assert "can hold 1 kHz" in v.text


def test_thresholds_come_from_the_period_and_the_sync_timeout() -> None:
    v = hostprobe.verdict([1.0], 1000.0, 3)
    assert (v.late_us, v.fatal_us) == (500.0, 2000.0)
    v = hostprobe.verdict([1.0], 2000.0, 5)
    assert (v.late_us, v.fatal_us) == (1000.0, 8000.0)


def test_one_stall_beyond_the_sync_timeout_means_cannot_hold() -> None:
    # A wake-up 2 ms + 1 µs late leaves a SYNC gap of 3 ms + 1 µs: the drives' timeout.
    lat = [20.0] * 1999 + [2001.0]
    v = hostprobe.verdict(lat, 1000.0, 3)
    assert v.level == hostprobe.CANNOT_HOLD
    assert "cannot hold a 1 kHz cycle with the drives' 3.00 ms SYNC timeout" in v.text
    assert "braked safe stop" in v.text and "uwml demo --lockstep" in v.text
    assert v.text.startswith("host wake-up p99.9 20 µs, max 2.00 ms over 2000 wake-ups")
    # Exactly at the bound: the gap is 3 periods, not more than 3: still held.
    assert hostprobe.verdict([20.0] * 1999 + [2000.0]).level == hostprobe.CAN_HOLD


def test_many_late_wakeups_are_marginal() -> None:
    lat = [20.0] * 1995 + [900.0] * 5  # 0.25 % later than T/2, none beyond (n − 1)·T
    v = hostprobe.verdict(lat)
    assert v.level == hostprobe.MARGINAL and v.late == 5
    assert "only marginally" in v.text
    # One in two thousand is within the share.
    assert hostprobe.verdict([20.0] * 1999 + [900.0]).level == hostprobe.CAN_HOLD


def test_no_samples_is_not_measured_and_bad_parameters_are_named() -> None:
    assert hostprobe.verdict([]).level == hostprobe.NOT_MEASURED
    assert hostprobe.verdict([1.0, math.nan]).level == hostprobe.NOT_MEASURED
    with pytest.raises(ValueError, match="period_us"):
        hostprobe.verdict([1.0], 0.0)
    with pytest.raises(ValueError, match="sync_timeout_periods: 0: allowed 1–10000 periods"):
        hostprobe.verdict([1.0], 1000.0, 0)


def test_the_probe_runs_and_reports_json() -> None:
    r = subprocess.run(
        [sys.executable, "-m", "uwml.hostprobe", "--json", "--seconds", "0.2"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert r.returncode == 0, r.stderr
    v = hostprobe.Verdict(**json.loads(r.stdout))
    assert v.count == 200
    assert v.level in (hostprobe.CAN_HOLD, hostprobe.MARGINAL, hostprobe.CANNOT_HOLD)
    assert "wake-up" in v.setup
    assert all(x >= 0 for x in (v.p50_us, v.max_us))


def test_the_demo_probes_with_the_configurations_run_section() -> None:
    run = demo.run_section(CONFIG)
    assert run["period_us"] == 1000 and run["realtime_priority"] == 80
    assert run["cpu"] == 1 and run["wake_spin_us"] == 100 and run["cpu_latency_us"] == 0


# --- the demo ---


def test_a_fault_before_the_gait_exits_3_with_report_and_timing_plot(tmp_path: Path) -> None:
    """A drive fault during the approach: no gait to compare with the truth, yet a fault of
    the run — exit 3 (not 1), report.json with the fault, the bus log and timing.png."""
    out = tmp_path / "d"
    r = subprocess.run(
        uwml_cmd(
            "demo",
            "-q",
            "--lockstep",
            "--duration",
            "0.5",
            "--out",
            str(out),
            "--plant-fault",
            "kind=drive_fault,node=2,cycle=1000",
        ),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 3, r.stderr
    rep = json.loads((out / "report.json").read_text())
    assert rep["outcome"] == "fault" and rep["cycles"] == 0
    assert [f["kind"] for f in rep["faults"]] == ["drive_fault"]
    assert rep["demo_processes"]
    assert (out / "bus.log").stat().st_size > 0
    pytest.importorskip("matplotlib")
    assert (out / "timing.png").is_file() and not (out / "tracking.png").exists()


@pytest.mark.parametrize("transport", ["unix", "tcp"])
def test_both_transports_run_the_lockstep_demo(tmp_path: Path, transport: str) -> None:
    out = tmp_path / transport
    r = subprocess.run(
        uwml_cmd(
            "demo",
            "--lockstep",
            "--duration",
            "0.3",
            "--out",
            str(out),
            "--transport",
            transport,
        ),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    where = "Unix-domain socket" if transport == "unix" else "TCP 127.0.0.1:"
    assert f"hub on {where}" in r.stderr
    assert "host wake-up" not in r.stderr  # no probe in lock-step: the host does not matter
    rep = json.loads((out / "report.json").read_text())
    assert rep["outcome"] == "completed" and rep["gait_cycles_compared"] > 0


def test_require_rt_needs_the_probe(tmp_path: Path) -> None:
    r = subprocess.run(
        uwml_cmd("demo", "--require-rt", "--lockstep", "--out", str(tmp_path / "x")),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "--require-rt needs the probe" in r.stderr


# --- the success study ---


def test_the_study_script_runs_one_lockstep_run(tmp_path: Path) -> None:
    r = subprocess.run(
        [
            sys.executable,
            str(REPO / "bench" / "demo_success.py"),
            "--runs",
            "1",
            "--variants",
            "after",
            "--loads",
            "quiet",
            "--lockstep",
            "--duration",
            "0.2",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr + r.stdout
    study = json.loads((tmp_path / "study.json").read_text())
    assert study["table"] == [
        {
            "variant": "after",
            "load": "quiet",
            "runs": 1,
            "completed": 1,
            "faulted": 0,
            "fault_kinds": {},
            "other": 0,
            "other_rcs": [],
            "loadavg_1min": study["table"][0]["loadavg_1min"],
        }
    ]
    assert "| after | quiet | 1 | 1 | 0 | 0 |" in (tmp_path / "study.md").read_text()


def test_the_study_classifies_exit_codes() -> None:
    sys.path.insert(0, str(REPO / "bench"))
    try:
        import demo_success
    finally:
        sys.path.pop(0)
    assert [demo_success.classify(c) for c in (0, 3, 1, 2, -1)] == [
        "completed",
        "faulted",
        "other",
        "other",
        "other",
    ]


def test_a_probe_that_cannot_run_is_not_measured_and_says_why(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text(CONFIG.read_text().replace("period_us = 1000", "period_us = 10"))
    v = demo.probe_host(cfg, 0.1)
    assert v.level == hostprobe.NOT_MEASURED
    assert "probe failed (exit 2)" in v.setup and "period_us" in v.setup, v.setup


def test_require_rt_starts_nothing_on_a_bad_verdict(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    bad = hostprobe.verdict([20.0] * 1499 + [9700.0], 1000.0, 3, "synthetic")
    monkeypatch.setattr(demo, "probe_host", lambda config, seconds: bad)

    def no_start(*a: object, **k: object) -> None:
        raise AssertionError("a process was started")

    monkeypatch.setattr(subprocess, "Popen", no_start)
    out = tmp_path / "d"
    code = demo.run_demo(out, CONFIG, 8.0, 60.0, require_rt=True)
    assert code == demo.EXIT_NOT_REALTIME == 4
    saved = json.loads((out / "host_probe.json").read_text())
    assert saved["level"] == hostprobe.CANNOT_HOLD and saved["max_us"] == 9700.0
    assert not (out / "report.json").exists()
