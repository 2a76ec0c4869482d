"""``uwml compare`` writes compare.md / compare.json / PNGs, and a rerun gives the same numbers."""

from __future__ import annotations

import json

from uwml.cli import main


def _run(out):
    assert (
        main(["compare", "--out", str(out), "--seeds", "1,2", "--duration", "8.3", "--no-progress"])
        == 0
    )
    return json.loads((out / "compare.json").read_text())


def test_compare_writes_files_and_is_reproducible(tmp_path):
    a = _run(tmp_path / "a")
    md = (tmp_path / "a" / "compare.md").read_text()
    for png in ("compare_metrics.png", "compare_foot_error.png", "compare_ablation.png"):
        assert (tmp_path / "a" / png).read_bytes()[:4] == b"\x89PNG"
        assert png in md
    assert set(a["controllers"]) == {"SMC", "AFSMC", "SMC-ESO", "ASTSMC-ESO"}
    assert len(a["ranking"]) == 9
    assert all(r["explanation"] for r in a["ranking"])
    assert len(a["bench_file"]["sha256_compiled_in"]) == 64
    assert a["bench_file"]["sha256_compiled_in"] in md
    # Each effect alone plus the ideal bench.
    assert set(a["ablation"]) == {
        "torque",
        "delay",
        "quantisation",
        "velocity_noise",
        "mass_mismatch",
        "underwater",
        "rotor_inertia",
        "none",
    }
    assert "Table 7" in md and "ablation" in md
    b = _run(tmp_path / "b")
    a.pop("timing")
    b.pop("timing")
    assert a == b


def test_table7_in_compare_is_the_csv_of_docs_data() -> None:
    # compare.py carries Table 7 in the package (the wheel has no docs/); docs/data/table7.csv is
    # the canonical copy the twin's calibration reads. They must not drift apart.
    from uwml.commands import calibrate as cal
    from uwml.commands import compare as cmp

    csv_rows = cal.load_table7()
    names = {"SMC": "smc", "AFSMC": "afsmc", "ASTSMC-ESO": "astsmc_eso"}
    assert set(cmp.TABLE7) == set(names)
    for c, row in cmp.TABLE7.items():
        want = csv_rows[names[c]]
        assert row == {"Me": want["me"], "mu_e": want["mu"], "sigma_e": want["sigma"]}, c
