"""``uwml reproduce`` writes its report and figures (short run; the full run checks the bounds)."""

from __future__ import annotations

import json

from uwml.cli import main


def test_reproduce_writes_report_and_figures(tmp_path):
    out = tmp_path / "repro"
    assert main(["reproduce", "--out", str(out), "--duration", "3", "--no-progress"]) == 0
    report = (out / "report.md").read_text()
    assert "## `paper-sim`" in report and "## `paper-sim-uw`" in report
    assert "2–3 s" in report  # the per-window table of condition 1 (cut at 3 s)
    for scen in ("paper-sim", "paper-sim-uw"):
        for fig in ("fig7_foot", "fig8_joints", "fig9_uncertainty_torque", "fig10_L"):
            f = out / f"{scen}_{fig}.png"
            assert f.stat().st_size > 10_000, f
            assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert f.name in report
    s = json.loads((out / "reproduce.json").read_text())
    assert set(s["scenarios"]) == {"paper-sim", "paper-sim-uw"}
    for r in s["scenarios"].values():
        assert len(r["joint_err_max_rad"]) == 3 and all(x >= 0 for x in r["Me_mm"])
