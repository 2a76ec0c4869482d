"""`uwml rt` and `uwml demo` from Python: configuration errors, the report's fields of docs/api.md from a
lock-step run over the hub with real processes, and the demo's truth merge."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import uwml
from uwml.commands import demo

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "configs" / "demo.toml"


def uwml_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "uwml", *args]


def run_rt(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(uwml_cmd("rt", *args), capture_output=True, text=True, timeout=timeout)


def test_rt_is_a_linked_program():
    from uwml import _uwml

    assert "rt" in _uwml.programs()
    r = run_rt("--help")
    assert r.returncode == 0
    assert "--lockstep" in r.stdout


@pytest.mark.parametrize(
    "edit,needle",
    [
        (
            ("tau_max_nm = [384.0, 384.0, 384.0]", "tau_max_nm = [384.0, -5.0, 384.0]"),
            "limits.tau_max_nm[1]: joint 2: -5 N·m is outside the allowed range (0, 10000] N·m",
        ),
        (('kind = "astsmc-eso"', 'kind = "pid"'), "controller.kind"),
        (
            ("period_us = 1000", "period_us = 10"),
            "run.period_us: 10 µs is outside the allowed range 250–10000 µs",
        ),
        (
            ("efficiency = 0.80", "efficiency = 1.5"),
            "drives.drive[0].efficiency: 1.5 (fraction): allowed (0, 1]",
        ),
        (("node = 3\n", "node = 300\n"), "drives.drive[2].node"),
        (("depth_m = 0.0", "depth_m = -1.0"), "environment.depth_m"),
        (("max_torque_permille = 2000", "max_torque_permille = 100"), "limits.tau_max_nm[0]"),
    ],
)
def test_config_errors_name_file_key_unit_range(tmp_path, edit, needle):
    text = CONFIG.read_text()
    assert edit[0] in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(edit[0], edit[1], 1))
    r = run_rt("--config", str(bad), "--bus", "mem://unused", "--check")
    assert r.returncode != 0
    assert str(bad) in r.stderr
    assert needle in r.stderr, r.stderr


def test_missing_arguments_are_reported():
    r = run_rt("--bus", "mem://x")
    assert r.returncode == 2
    assert "--config FILE is required" in r.stderr


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_lockstep_over_the_hub_with_processes(tmp_path):
    port = _free_port()
    bus = f"socketcand://127.0.0.1:{port}/vcan0"
    hub = subprocess.Popen(
        uwml_cmd("vcan", "--port", str(port)), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    plant = None
    try:
        assert demo._wait_port(port, 10)
        plant = subprocess.Popen(
            uwml_cmd("plant", "--bus", bus, "--lockstep", "--truth", str(tmp_path / "truth.csv")),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        time.sleep(0.5)
        rep = tmp_path / "r.json"
        r = run_rt(
            "--config",
            str(CONFIG),
            "--bus",
            bus,
            "--lockstep",
            "--duration",
            "1",
            "--report",
            str(rep),
            "--telemetry",
            str(tmp_path / "t.csv"),
            "--bus-log",
            str(tmp_path / "bus.log"),
            timeout=120,
        )
        assert r.returncode == 0, r.stderr + r.stdout
    finally:
        for p in (plant, hub):
            if p is not None:
                p.terminate()
                p.wait(timeout=10)
    j = json.loads(rep.read_text())
    for key in (
        "cycles",
        "missed_cycles",
        "foot_error_mm",
        "joint_error_rad_max",
        "sync_to_tpdo_us",
        "period_error_us",
        "bus_load_pct",
        "faults",
    ):
        assert key in j
    for key in ("p50", "p99", "p999", "max"):
        assert key in j["sync_to_tpdo_us"]
    # Lock-step waits for no wall clock: no period error (null with the reason, not zeros).
    assert j["period_error_us"] is None
    assert "lock-step" in j["period_error_us_note"]
    for key in ("cyclic_worst", "window_worst", "mean"):
        assert key in j["bus_load_pct"]
    assert j["cycles"] == 1000
    assert j["missed_cycles"] == 0
    assert j["faults"] == []
    assert abs(j["bus_load_pct"]["cyclic_worst"] - 74.5) < 1e-9
    assert max(j["foot_error_mm"]["max"]) < 1.0
    # The candump log reads back with python-can.
    import can

    msgs = list(can.CanutilsLogReader(str(tmp_path / "bus.log")))
    assert sum(1 for m in msgs if m.arbitration_id == 0x080) >= 1000
    # The demo's merge of the plant's truth runs on this lock-step output as well.
    merged = demo.merge_truth(j, tmp_path / "t.csv", tmp_path / "truth.csv")
    assert merged["gait_cycles_compared"] == 1000
    assert merged["foot_error_mm"]["source"].startswith("true")
    assert max(merged["foot_error_mm"]["max"]) < 1.0


def test_merge_truth_maps_sync_rows_to_cycles(tmp_path):
    """Synthetic data: the plant's n-th SYNC row is the runtime's cycle n − sync_offset."""
    leg = uwml.LegModel()
    off = 5
    q = np.array([0.29, 0.37, -0.28])
    tel = ["cycle,t_s,phase,state,q_ref1_rad,q_ref2_rad,q_ref3_rad"]
    for k in range(10):
        tel.append(f"{k},{k * 1e-3},2,0,{q[0]},{q[1]},{q[2]}")
    (tmp_path / "t.csv").write_text("\n".join(tel) + "\n")
    tr = ["cycle,t_s,q1_rad,q2_rad,q3_rad,foot_x_m,foot_y_m,foot_z_m,clock"]
    tr.append("0,0,0,0,0,9,9,9,own")  # a row of the drives' own clock is skipped
    for n in range(off + 10):
        dq = 1e-4 * (n - off) if n >= off else 0.0
        qq = q + [dq, 0, 0]
        f = leg.fk(qq)
        tr.append(f"{n},{n * 1e-3},{qq[0]},{qq[1]},{qq[2]},{f[0]},{f[1]},{f[2]},sync")
    (tmp_path / "tr.csv").write_text("\n".join(tr) + "\n")
    m = demo.merge_truth(
        {"sync_offset": off, "foot_error_mm": None, "joint_error_rad_max": None},
        tmp_path / "t.csv",
        tmp_path / "tr.csv",
    )
    assert m["gait_cycles_compared"] == 10
    assert abs(m["joint_error_rad_max"][0] - 9e-4) < 1e-12
    assert m["joint_error_rad_max"][1] == 0.0


def test_sigint_gives_a_clean_braked_stop(tmp_path):
    """SIGINT during the gait: quick stop with brakes, the report written, exit 0, outcome stopped."""
    import signal as sig

    port = _free_port()
    bus = f"socketcand://127.0.0.1:{port}/vcan0"
    hub = subprocess.Popen(
        uwml_cmd("vcan", "--port", str(port)), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    plant = rt = None
    truth = tmp_path / "truth.csv"
    rep = tmp_path / "r.json"
    try:
        assert demo._wait_port(port, 10)
        plant = subprocess.Popen(
            uwml_cmd("plant", "--bus", bus, "--lockstep", "--truth", str(truth)),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        time.sleep(0.5)
        rt = subprocess.Popen(
            uwml_cmd(
                "rt",
                "--config",
                str(CONFIG),
                "--bus",
                bus,
                "--lockstep",
                "--duration",
                "600",
                "--report",
                str(rep),
                "--telemetry",
                str(tmp_path / "t.csv"),
            ),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        # Wait until the gait runs (telemetry rows in phase 2), then interrupt.
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end:
            time.sleep(0.5)
            tel = tmp_path / "t.csv"
            if tel.exists() and tel.stat().st_size > 2_000_000:
                break
        rt.send_signal(sig.SIGINT)
        out, err = rt.communicate(timeout=60)
        assert rt.returncode == 0, err + out
    finally:
        for p in (rt, plant, hub):
            if p is not None and p.poll() is None:
                p.terminate()
                p.wait(timeout=10)
    j = json.loads(rep.read_text())
    assert j["outcome"] == "stopped"
    assert j["faults"] == []
    rows = demo._read_csv(truth)
    # At the end every brake is locked and the leg has not moved over the last second.
    assert all(rows[f"brake{i}"][-1] == "1" for i in (1, 2, 3))
    q = np.array(
        [
            [float(rows[f"q{i}_rad"][n]) for i in (1, 2, 3)]
            for n in range(len(rows["cycle"]) - 1000, len(rows["cycle"]))
        ]
    )
    assert np.abs(q - q[0]).max() < 0.01


def test_merge_truth_aligns_on_the_reported_positions(tmp_path):
    """A plant whose SYNC rows are shifted by one (an extra row labelled sync at the boot):
    the alignment finds the shift from the positions the drives reported."""
    leg = uwml.LegModel()
    off = 3
    n = 400
    qs = [np.array([0.29 + 1e-3 * k, 0.37, -0.28]) for k in range(n + 20)]
    tel = ["cycle,t_s,phase,state,q1_rad,q2_rad,q3_rad,q_ref1_rad,q_ref2_rad,q_ref3_rad"]
    for k in range(n):
        q = qs[k + 5]
        tel.append(f"{k},{k * 1e-3},2,0,{q[0]},{q[1]},{q[2]},{q[0]},{q[1]},{q[2]}")
    (tmp_path / "t.csv").write_text("\n".join(tel) + "\n")
    tr = ["cycle,t_s,q1_rad,q2_rad,q3_rad,foot_x_m,foot_y_m,foot_z_m,clock"]
    # Row r holds qs[r - off + 5 - 1]: one row later than the plain count says.
    for r in range(n + off + 10):
        q = qs[max(r - off + 5 - 1, 0)]
        f = leg.fk(q)
        tr.append(f"{r},{r * 1e-3},{q[0]},{q[1]},{q[2]},{f[0]},{f[1]},{f[2]},sync")
    (tmp_path / "tr.csv").write_text("\n".join(tr) + "\n")
    m = demo.merge_truth(
        {"sync_offset": off, "foot_error_mm": None, "joint_error_rad_max": None},
        tmp_path / "t.csv",
        tmp_path / "tr.csv",
    )
    assert {a["shift_rows"] for a in m["truth_alignment"]} == {1}
    assert max(m["foot_error_mm"]["max"]) < 1e-9
