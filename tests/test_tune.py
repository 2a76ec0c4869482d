"""Gains as data (dict, TOML gains file, pickle, copy) and `uwml tune`: a small study, resume,
same seed -> same result, clear errors, the two-node Ray cluster, and the examples."""

from __future__ import annotations

import copy
import os
import pickle
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import uwml
from uwml.commands import tune as T

REPO = Path(__file__).resolve().parents[1]
# Ray on loopback only: without this, Ray resolves 127.0.0.1 to the host's routable address
# (and its nodes then fail to reach each other where only loopback is open). Read at `import
# ray`, so set before any test imports it.
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
CLASSES = [uwml.AstSmcEsoParams, uwml.SmcEsoParams, uwml.SmcParams, uwml.AfsmcParams]
# Runs just past the metrics window's start (8 s): enough for the machinery, short for CI.
SHORT = 9.0


@pytest.mark.parametrize("cls", CLASSES)
def test_params_round_trip_dict_toml_pickle_copy(cls: Any, tmp_path: Path) -> None:
    p = cls.table6()
    assert cls.from_dict(p.to_dict()) == p
    assert pickle.loads(pickle.dumps(p)) == p
    assert copy.deepcopy(p) == p and copy.copy(p) == p
    g = p.gain_fields()[1]
    q = p.replace(**{g: [1.5, 2.5, 3.5]})
    assert q != p
    f = tmp_path / "g.toml"
    text = q.to_toml(f, header="a test")
    assert f.read_text() == text and text.startswith("# a test\n")
    assert cls.from_toml(f).to_dict()[g] == [1.5, 2.5, 3.5]
    # the fields that are not gains come from `base`
    base = cls.table6().replace(delay_periods=1, tau_max=100.0)
    r = cls.from_toml(f, base=base)
    assert r.delay_periods == 1 and list(r.tau_max) == [100.0] * 3
    keys = {line.split("=")[0].strip() for line in text.splitlines() if "=" in line}
    assert keys == {"controller", *cls.gain_fields()}


def test_gains_file_refusals(tmp_path: Path) -> None:
    p = uwml.AstSmcEsoParams.table6()
    f = tmp_path / "g.toml"
    text = p.to_toml()
    for extra, needle in [
        ("h = 0.002", "gains.h: not a gain"),
        ("tau_max = 5", "gains.tau_max: not a gain"),
        ('observer_init = "zero"', "gains.observer_init: not a gain"),
        ("delay_periods = 1", "gains.delay_periods: not a gain"),
        ("lambda9 = 1", "gains.lambda9: unknown gain of astsmc-eso"),
    ]:
        f.write_text(text.replace("[gains]\n", f"[gains]\n{extra}\n"))
        with pytest.raises(ValueError, match=needle):
            uwml.AstSmcEsoParams.from_toml(f)
    f.write_text(text.replace("k10 = [10.0, 20.0, 8.0]", "k10 = [10.0, -20.0, 8.0]"))
    with pytest.raises(ValueError, match=r"k10\[joint 2\]"):
        uwml.AstSmcEsoParams.from_toml(f)
    f.write_text(text)
    with pytest.raises(
        ValueError, match='the gains are for "astsmc-eso" but the controller is "smc"'
    ):
        uwml.SmcParams.from_toml(f)


def test_committed_tuned_gains_load_and_are_certified() -> None:
    f = REPO / "configs" / "gains" / "astsmc-eso-tuned.toml"
    p = uwml.AstSmcEsoParams.from_toml(f)
    assert p != uwml.AstSmcEsoParams.table6()
    assert uwml.validate_gains(p) == []


def _cfg(out: Path, **kw: Any) -> T.TuneConfig:
    base: dict[str, Any] = dict(
        scenario="paper-experiment",
        trials=20,
        perturbations=4,
        duration=SHORT,
        out=out,
        heldout=4,
        progress=False,
        plots=True,
        seed=3,
    )
    base.update(kw)
    return T.TuneConfig(**base)


def test_small_study_outputs_resume_and_determinism(tmp_path: Path) -> None:
    pytest.importorskip("optuna")
    a = T.tune(_cfg(tmp_path / "a"))
    assert a.trials_total == 20 and a.trials_run == 20
    for f in (
        "best.toml",
        "certificate.json",
        "summary.json",
        "study.db",
        "convergence.png",
        "error_vs_chattering.png",
    ):
        assert (tmp_path / "a" / f).exists(), f
    best = uwml.AstSmcEsoParams.from_toml(tmp_path / "a" / "best.toml")
    assert best == a.best
    if a.feasible:
        assert uwml.validate_gains(best) == []
    # Interrupted after 12 trials, then the same command: it continues (8 more), not restarts.
    b1 = T.tune(_cfg(tmp_path / "b", trials=12, heldout=0, plots=False))
    assert b1.trials_run == 12
    b2 = T.tune(_cfg(tmp_path / "b", heldout=0, plots=False))
    assert b2.trials_run == 8 and b2.trials_total == 20
    # Same seed, uninterrupted -> same result.
    c = T.tune(_cfg(tmp_path / "c", heldout=0, plots=False))
    assert (c.best_trial, c.best_value, c.best) == (a.best_trial, a.best_value, a.best)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize(
    "kw, needle",
    [
        (dict(controller="pid"), "unknown controller; allowed: astsmc-eso"),
        (dict(bounds={"k10": (5.0, 1.0)}), "inverted bounds"),
        (dict(bounds={"k10": (0.0, 1.0)}), "finite and > 0"),
        (dict(bounds={"k20": (1.0, 10.0)}), "k20_margin"),
        (dict(storage="nosuchdb://x/y"), "cannot open the study database"),
        (dict(objective="median"), "--objective 'median'"),
    ],
)
def test_clear_errors(tmp_path: Path, kw: dict[str, Any], needle: str) -> None:
    pytest.importorskip("optuna")
    with pytest.raises(T.TuneError, match=needle):
        T.tune(_cfg(tmp_path, trials=1, perturbations=1, **kw))


def test_unreachable_ray_address(tmp_path: Path) -> None:
    pytest.importorskip("optuna")
    pytest.importorskip("ray")
    with pytest.raises(T.TuneError, match="unreachable"):
        T.tune(_cfg(tmp_path, trials=1, perturbations=1, ray=f"127.0.0.1:{_free_port()}"))


def test_cli_says_what_to_install(tmp_path: Path) -> None:
    # Without optuna importable, `uwml tune` names the extra.
    code = (
        "import sys; sys.modules['optuna'] = None\n"
        "from uwml.cli import main\n"
        f"raise SystemExit(main(['tune', '--out', {str(tmp_path)!r}, '--trials', '1']))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "pip install 'uwml[tune]'" in r.stderr


def test_ray_two_node_cluster_same_best_trial(tmp_path: Path) -> None:
    pytest.importorskip("optuna")
    ray = pytest.importorskip("ray")
    from ray.cluster_utils import Cluster

    cluster = Cluster(
        initialize_head=True,
        head_node_args={"num_cpus": 1, "include_dashboard": False, "node_ip_address": "127.0.0.1"},
    )
    try:
        cluster.add_node(num_cpus=1, node_ip_address="127.0.0.1")
        cluster.wait_for_nodes()
        kw: dict[str, Any] = dict(trials=6, perturbations=4, heldout=0, plots=False)
        local = T.tune(_cfg(tmp_path / "local", **kw))
        dist = T.tune(_cfg(tmp_path / "ray", ray=cluster.address, **kw))
        assert (dist.best_trial, dist.best_value, dist.best) == (
            local.best_trial,
            local.best_value,
            local.best,
        )
    finally:
        if ray.is_initialized():
            ray.shutdown()
        cluster.shutdown()  # type: ignore[no-untyped-call]


EXAMPLES = REPO / "examples"


@pytest.mark.parametrize(
    "script, args",
    [
        ("optuna_tune.py", ["3", "2"]),
        ("scipy_de.py", ["1", "2"]),
        ("ray_rollouts.py", ["2"]),
    ],
)
def test_examples_run(script: str, args: list[str]) -> None:
    if script.startswith("ray"):
        pytest.importorskip("ray")
    if script.startswith("optuna"):
        pytest.importorskip("optuna")
    if script.startswith("scipy"):
        pytest.importorskip("scipy")
    env = dict(os.environ, UWML_EXAMPLE_DURATION=str(SHORT), RAY_USAGE_STATS_ENABLED="0")
    r = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=REPO,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "p95" in r.stdout


def test_demo_config_with_gains(tmp_path: Path) -> None:
    from uwml.commands.demo import with_gains

    g = tmp_path / "g.toml"
    uwml.AstSmcEsoParams.table6().replace(k10=[9.0, 9.0, 9.0]).to_toml(g)
    cfg = with_gains(REPO / "configs" / "demo.toml", g, tmp_path)
    text = cfg.read_text()
    assert f'gains = {{ file = "{g.resolve()}" }}' in text
    assert 'gains = "table6"' not in text
    assert text.count("[controller]") == 1 and "[limits]" in text
