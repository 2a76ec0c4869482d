"""The package stands on its own: shipped files equal their canonical copies, the metadata says
only what is true, and the command line keeps the ecosystem's conventions.

What a wheel or sdist installed into a clean environment does from outside the repository is
``make package-check`` (scripts/package_check.sh); these tests check the pieces it relies on
in the development install.
"""

from __future__ import annotations

import ast
import hashlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import uwml
from uwml.commands import compare, config

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "python" / "uwml"

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - the tests run on 3.11+
    tomllib = pytest.importorskip("tomli")


def _uwml(
    *args: str, cwd: Path | None = None, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "uwml", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
        env=env,
    )


# --- one canonical copy of each shipped file ---


def test_shipped_demo_config_is_the_canonical_one() -> None:
    shipped = (PKG / "data" / "demo.toml").read_bytes()
    canonical = (ROOT / "configs" / "demo.toml").read_bytes()
    assert shipped == canonical, (
        "python/uwml/data/demo.toml differs from configs/demo.toml (the canonical copy): "
        "cp configs/demo.toml python/uwml/data/demo.toml"
    )


def test_compiled_in_bench_file_is_the_canonical_one() -> None:
    text = (ROOT / "scenarios" / "paper-experiment.bench.toml").read_text(encoding="utf-8")
    assert uwml.paper_experiment_bench_toml() == text


def test_compare_derives_bench_figures_without_the_repository() -> None:
    # The figures come from the compiled-in text, so they are the same from a wheel.
    on_disk = uwml.read_bench(str(ROOT / "scenarios" / "paper-experiment.bench.toml"))
    assert compare.derived_bench() == dict(on_disk)


def test_config_example_is_commented_valid_toml_and_the_demo_config() -> None:
    text = config.example_text()
    assert text.endswith((ROOT / "configs" / "demo.toml").read_text(encoding="utf-8"))
    assert text.startswith("# A starter configuration")
    parsed = tomllib.loads(text)
    assert parsed["controller"]["kind"] == "astsmc-eso"
    r = _uwml("config", "example")
    assert r.returncode == 0, r.stderr
    assert r.stdout == text


def test_demo_default_config_is_found_from_any_directory(tmp_path: Path) -> None:
    r = _uwml("config", "path", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert Path(r.stdout.strip()).read_bytes() == (ROOT / "configs" / "demo.toml").read_bytes()


# --- metadata ---


def _pyproject() -> dict[str, object]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


#: Distribution name -> import name, where they differ.
IMPORT_NAME = {"python-can": "can", "pyarrow": "pyarrow"}


def _third_party_imports() -> set[str]:
    names: set[str] = set()
    for f in PKG.rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    # The package's own modules imported by their plain names (the twin commands also run as
    # scripts, where `import calibrate` finds the sibling file) are not third-party.
    own = {f.stem for f in PKG.rglob("*.py")}
    return {n for n in names if n not in sys.stdlib_module_names and n != "uwml" and n not in own}


def _dist(req: str) -> str:
    return re.split(r"[<>=!~\[; ]", req, maxsplit=1)[0]


def test_dependencies_are_what_the_package_imports() -> None:
    project = _pyproject()["project"]
    assert isinstance(project, dict)
    required = {IMPORT_NAME.get(_dist(r), _dist(r)) for r in project["dependencies"]}
    optional = {
        IMPORT_NAME.get(_dist(r), _dist(r))
        for extra, reqs in project["optional-dependencies"].items()
        if extra != "test"
        for r in reqs
    }
    imported = _third_party_imports()
    # Every requirement is imported at module level somewhere in the package ...
    assert required <= imported, required - imported
    # ... and every import is a requirement or an extra's (imported where it is used).
    assert imported <= required | optional, imported - (required | optional)


def test_metadata_is_complete() -> None:
    project = _pyproject()["project"]
    assert isinstance(project, dict)
    assert project["license"] == "MIT OR Apache-2.0"
    for f in project["license-files"]:
        assert (ROOT / f).is_file(), f
    assert "Copyright (c) 2026 the uwml developers" in (ROOT / "LICENSE-MIT").read_text()
    assert "Apache License" in (ROOT / "LICENSE-APACHE").read_text()
    assert project["authors"] and project["keywords"] and project["urls"]
    classifiers = project["classifiers"]
    for c in ("Typing :: Typed", "Operating System :: POSIX :: Linux"):
        assert c in classifiers
    assert any(c.startswith("Programming Language :: Python :: 3.1") for c in classifiers)
    assert (PKG / "py.typed").is_file()


def test_pypi_description_stands_on_its_own() -> None:
    readme = (ROOT / _pyproject()["project"]["readme"]).read_text(encoding="utf-8")  # type: ignore[index]
    first_code = readme.split("```", 2)[1]
    assert "make " not in first_code, "the PyPI page must not start with make commands"
    # Relative links would be broken on the package index.
    links = re.findall(r"\]\(([^)]+)\)", readme)
    assert all(re.match(r"https?://", link) for link in links), links


def _python_snippet(md: Path) -> str:
    m = re.search(
        r"## Use from Python\n\n```python\n(.*?)```", md.read_text(encoding="utf-8"), re.S
    )
    assert m, md
    return m.group(1)


def test_readme_snippets_agree() -> None:
    # make package-check runs README.md's snippet from a clean install; the PyPI page shows the
    # same one.
    assert _python_snippet(ROOT / "README.md") == _python_snippet(ROOT / "python" / "README.md")


# --- typing ---


def test_mypy_checks_replace_per_field(tmp_path: Path) -> None:
    snippet = tmp_path / "snippet.py"
    snippet.write_text(
        "import uwml\n"
        "p = uwml.AstSmcEsoParams.table3()\n"
        "ok = p.replace(omega0=80.0, lambda1=[1.0, 2.0, 3.0], tau_max=None)\n"
        'bad = p.replace(omega0="fast")\n'
        "typo = uwml.SmcParams.table6().replace(lamda1=3.0)\n"
    )
    r = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--no-incremental", str(snippet)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
        env={**os.environ, "MYPYPATH": str(ROOT / "python")},
    )
    out = r.stdout
    assert r.returncode == 1, out
    errors = [line for line in out.splitlines() if ": error:" in line]
    assert len(errors) == 2, out
    assert "snippet.py:4:" in errors[0] and "omega0" in errors[0], out
    assert "snippet.py:5:" in errors[1] and "lamda1" in errors[1], out


# --- command-line conventions ---


@pytest.mark.parametrize("args", [["info"], ["rt", "--help"], ["vcan", "--help"]])
def test_output_into_a_closed_pipe_ends_quietly(args: list[str]) -> None:
    p = subprocess.Popen(
        [sys.executable, "-m", "uwml", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()  # the reader is gone before the first line (as with `| head -0`)
    err = p.stderr.read().decode()
    p.stderr.close()
    code = p.wait(timeout=120)
    assert "Traceback" not in err and "Broken" not in err and "panicked" not in err, err
    # 141 = 128 + SIGPIPE, from Python's handler or, for the Rust programs' help, the signal.
    assert code in (141, -13), code


@pytest.mark.parametrize(
    ("cmd", "shown"),
    [
        ("compare", "(default: 1,2,3)"),
        ("demo", "(default: 8.0)"),
        ("demo", "(default: out/demo)"),
    ],
)
def test_help_shows_defaults(cmd: str, shown: str) -> None:
    r = _uwml(cmd, "--help", env={**os.environ, "COLUMNS": "200"})
    assert r.returncode == 0, r.stderr
    assert shown in r.stdout, r.stdout


def test_quiet_means_quiet(tmp_path: Path) -> None:
    r = _uwml("reproduce", "-q", "--duration", "2.5", "--out", str(tmp_path / "r"))
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and r.stderr == "", (r.stdout, r.stderr)
    r = _uwml("reproduce", "--duration", "2.5", "--no-progress", "--out", str(tmp_path / "r"))
    assert "reproduce:" in r.stderr and "wrote" in r.stderr, r.stderr


@pytest.mark.parametrize("value", ["nan", "-1", "0", "1e9"])
def test_durations_are_range_checked(tmp_path: Path, value: str) -> None:
    for cmd in ("reproduce", "compare", "demo"):
        r = _uwml(cmd, "--duration", value, "--out", str(tmp_path / cmd))
        assert r.returncode == 2, (cmd, value, r.stderr)
        assert "--duration" in r.stderr and "(0, 3600] s" in r.stderr, r.stderr


# --- report.json and data files ---


def test_report_provenance_and_nulls_in_lockstep(tmp_path: Path) -> None:
    from uwml.commands import demo

    cfg = ROOT / "configs" / "demo.toml"
    stats = {"p50": 109, "p99": 2258, "p999": 5131, "max": 9554.5, "mean": 158.9, "count": 13702}
    report = {
        "lockstep": True,
        "sync_to_tpdo_us": stats,
        "period_error_us": {"p50": 0, "p99": 0, "p999": 0, "max": 0, "mean": 0, "count": 0},
        "compute_us": stats,
        "bus_load_pct": {"cyclic_worst": 74.5, "window_worst": 75.2, "mean": 74.8},
    }
    r = demo.with_provenance(report, cfg)
    assert r["schema_version"] == demo.REPORT_SCHEMA_VERSION
    assert r["uwml_version"] == uwml.__version__
    assert r["config_sha256"] == hashlib.sha256(cfg.read_bytes()).hexdigest()
    assert r["timestamp_utc"].endswith("+00:00") and r["platform"]
    assert "git_describe" in r and "hostname" in r
    # Nothing measured: null and the reason, not zeros.
    assert r["period_error_us"] is None and "lock-step" in r["period_error_us_note"]
    assert "bus_load_note" in r
    # Percentiles are floats, counts stay integers.
    assert isinstance(r["sync_to_tpdo_us"]["p50"], float)
    assert isinstance(r["sync_to_tpdo_us"]["count"], int)
    real = demo.with_provenance({**report, "lockstep": False, "period_error_us": stats}, cfg)
    assert real["period_error_us"]["p99"] == 2258.0 and "bus_load_note" not in real


def test_parquet_copies_when_pyarrow_is_installed(tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    from uwml.commands import demo

    f = tmp_path / "telemetry.csv"
    f.write_text("cycle,t,sync_to_tpdo_us,period_error_us\n0,0.000,609.4,NaN\n1,0.001,155.1,NaN\n")
    (out,) = demo.parquet_copies([f, tmp_path / "absent.csv"])
    t = pq.read_table(out)
    assert t.column_names == ["cycle", "t", "sync_to_tpdo_us", "period_error_us"]
    assert t.column("sync_to_tpdo_us").to_pylist() == [609.4, 155.1]
    assert t.column("period_error_us").null_count == 2


@pytest.mark.parametrize(
    ("prog", "shown"),
    [
        ("vcan", ["[default: 20]", "[ms]", "--quiet", "--verbose"]),
        ("plant", ["[default: paper-experiment]", "[default: 2]", "[s]", "[ms]", "--quiet"]),
        ("rt", ["[default: 300]", "[ms]", "[s]", "--quiet", "--verbose"]),
    ],
)
def test_rust_programs_help_shows_defaults_and_units(prog: str, shown: list[str]) -> None:
    r = _uwml(prog, "--help")
    assert r.returncode == 0, r.stderr
    text = " ".join(r.stdout.split())  # clap wraps at 100 columns
    for w in shown:
        assert w in text, (w, r.stdout)
    r = _uwml(prog, "--version")
    assert r.returncode == 0 and uwml.__version__ in r.stdout, (r.stdout, r.stderr)


def test_rust_programs_run_twice_in_one_process_and_quiet_is_quiet(capfd) -> None:
    # The extension installs the logger once per process; a second program run (here with
    # another level) must neither panic nor lose its level. With -q a clean run writes nothing
    # on stderr; the product (the hub's address and stats) stays on stdout.
    from uwml import _uwml

    if "vcan" not in _uwml.programs():
        pytest.skip("this build has no deployment programs")
    assert _uwml.run_program("vcan", ["--port=0", "--duration=0.2", "-q"]) == 0
    out, err = capfd.readouterr()
    assert "uwml vcan stats:" in out and err == "", (out, err)
    assert _uwml.run_program("vcan", ["--port=0", "--duration=0.2", "-v"]) == 0
    out, err = capfd.readouterr()
    assert "uwml vcan stats:" in out, out
    assert "warning" not in err and "error" not in err, err


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (
            ["rt", "--config=x.toml", "--bus=mem://a", "--duration=nan"],
            ["--duration", "(0, 86400]"],
        ),
        (["rt", "--config", "x.toml", "--bus", "mem://a", "--duration=-1"], ["--duration"]),
        (["vcan", "--port=70000"], ["--port"]),
        (["vcan", "--duration", "nan"], ["--duration", "(0, 1000000] s"]),
        (["plant", "--bus=mem://a", "--hold=nan"], ["--hold", "seconds, 0–3600"]),
        (["plant", "--bus", "mem://a", "--hold", "-1"], ["--hold", "seconds, 0–3600"]),
        (["plant", "--bus=mem://a", "--sync-timeout-periods=0"], ["SYNC periods, 1–10000"]),
        (
            ["rt", "--config=x.toml", "--bus=mem://a", "--lockstep-wait-ms=1e9"],
            ["--lockstep-wait-ms", "1–60000 ms"],
        ),
        (["rt", "--config", "x.toml", "--bus", "mem://a", "--frobnicate"], ["--frobnicate"]),
    ],
)
def test_rust_programs_take_opt_equals_value_and_keep_range_checks(
    args: list[str], words: list[str]
) -> None:
    # `--opt=value` reaches the value's range check (and `nan` parses as a number, so the check
    # must reject it); a usage error is exit code 2 in every program (docs/api.md).
    r = _uwml(*args)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    for w in words:
        assert w in r.stderr, r.stderr
