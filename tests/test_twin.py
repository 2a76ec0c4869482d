"""The twin's Python side: Table 7's data, the calibration's bookkeeping and a short rollout.

``uwml calibrate`` is imported by file path so these tests need neither the extension module nor
scipy; the rollout test needs the ``twin_eval`` example (``cargo build --release -p uwml_sim
--example twin_eval``) and is skipped without it.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

ROOT = Path(__file__).resolve().parents[1]
if TYPE_CHECKING:  # the same file, type-checked as the package's module
    from uwml.commands import calibrate as cal
else:
    _spec = importlib.util.spec_from_file_location(
        "twin_calibrate", ROOT / "python" / "uwml" / "commands" / "calibrate.py"
    )
    assert _spec is not None and _spec.loader is not None
    cal = importlib.util.module_from_spec(_spec)
    _spec.loader.exec_module(cal)

EXE = Path(
    os.environ.get("UWML_TWIN_EVAL") or ROOT / "target" / "release" / "examples" / "twin_eval"
)


def test_table7_has_three_rows_of_nine_and_the_papers_ranking() -> None:
    t = cal.load_table7()
    assert set(t) == {"smc", "afsmc", "astsmc_eso"}
    assert cal.nine(t["smc"])[:3] == [17.90, 22.76, 21.15]
    assert cal.nine(t["astsmc_eso"])[-3:] == [0.91, 1.49, 1.28]
    # The paper's ranking holds on all 9 numbers.
    for a, b, c in zip(
        cal.nine(t["astsmc_eso"]), cal.nine(t["afsmc"]), cal.nine(t["smc"]), strict=False
    ):
        assert a < b < c


def test_prior_declares_at_most_four_bounded_parameters_inside_their_bounds() -> None:
    prior = cal.read_prior()
    params = cal.calibrated_params(prior)
    assert 1 <= len(params) <= 4
    for name, lo, hi in params:
        sec, key = name.split(".")
        assert 0 < lo < float(prior[sec][key]) < hi, name
    rules = prior["calibration"]
    assert rules["seeds"] == [1, 2, 3] and rules["starts"] >= 20
    assert rules["tolerance"] == 0.15 and rules["max_saturated_fraction"] == 0.01


def test_write_twin_substitutes_only_the_calibrated_values(tmp_path: Path) -> None:
    text = cal.PRIOR.read_text()
    vals = {"sensor.position_quantum_rad": 1.234e-4, "transport.delay_s": 0.0015}
    out = tmp_path / "twin.toml"
    cal.write_twin(text, vals, {"command": "uwml calibrate", "residuals_pct": {"Me x": 1.0}}, out)
    got = cal._toml().loads(out.read_text())
    prior = cal._toml().loads(text)
    assert got["sensor"]["position_quantum_rad"] == pytest.approx(1.234e-4)
    assert got["transport"]["delay_s"] == pytest.approx(0.0015)
    # Everything else is the prior's.
    assert got["transmission"] == prior["transmission"]
    assert got["transport"]["jitter_s"] == prior["transport"]["jitter_s"]
    assert "# residuals_pct" in out.read_text()


def test_verdict_applies_the_rejection_rules() -> None:
    rules = {"max_saturated_fraction": 0.01, "max_hf_ratio": 0.5}
    calm = {"sat": 0.0, "hf_ratio": [0.1] * 3, "hf_rms": [1e-5] * 3}
    assert cal.verdict(calm, rules, 1e-4)[0]
    assert not cal.verdict({**calm, "sat": 0.02}, rules, 1e-4)[0]
    cyc = {**calm, "hf_ratio": [0.1, 0.9, 0.1], "hf_rms": [1e-5, 1e-3, 1e-5]}
    ok, why = cal.verdict(cyc, rules, 1e-4)
    assert not ok and "joint 2" in why
    assert not cal.verdict({"error": "diverged"}, rules, 1e-4)[0]


@pytest.mark.skipif(not EXE.exists(), reason="twin_eval not built")
def test_short_rollout_is_deterministic_and_file_errors_name_file_key_unit_range(
    tmp_path: Path,
) -> None:
    req = "smc 1 experiment.duration_s=1.0 experiment.window_t0_s=0.2 experiment.window_t1_s=1.0\n"
    runs = [
        subprocess.run(
            [str(EXE), str(cal.PRIOR)], input=req * 2, capture_output=True, text=True, check=True
        )
    ]
    a, b = [json.loads(x) for x in runs[0].stdout.splitlines()]
    assert a["me"] == b["me"] and a["mu"] == b["mu"]
    bad = tmp_path / "bad.toml"
    bad.write_text(cal.PRIOR.read_text().replace("delay_s = 0.002", "delay_s = 0.5"))
    r = subprocess.run([str(EXE), str(bad)], input="", capture_output=True, text=True)
    assert r.returncode == 2
    assert (
        str(bad) in r.stderr
        and "transport.delay_s" in r.stderr
        and "[s]" in r.stderr
        and "[0, 0.01]" in r.stderr
    )


@pytest.mark.skipif(not EXE.exists(), reason="twin_eval not built")
def test_effect_names_come_from_the_twin_and_each_switch_is_accepted() -> None:
    names = cal.TwinEval.effects()
    assert len(names) == len(set(names)) >= 1 and "elastic" in names and "jitter" in names
    req = " ".join(
        ["smc", "1", "experiment.duration_s=0.2", "experiment.window_t0_s=0.05"]
        + ["experiment.window_t1_s=0.2"]
        + [f"effects.{e}=false" for e in names]
    )
    r = subprocess.run(
        [str(EXE), str(cal.PRIOR)], input=req + "\n", capture_output=True, text=True, check=True
    )
    assert "error" not in json.loads(r.stdout), r.stdout
