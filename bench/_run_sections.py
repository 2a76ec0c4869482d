"""run_all.py's sections: one runner per section name (`RUNNERS`), each returning its figures."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import time
from typing import Any

from _run_common import BENCH, PY, ROOT, load_avg, log, sh


# ---- Rust ----------------------------------------------------------------------------------------
def cargo_bench_executables() -> dict[str, str]:
    """Build each uwml_core bench target (release/bench profile) on its own, so one target that
    does not compile (another helper mid-edit) costs only its own figures; {name: executable}."""
    exes: dict[str, str] = {}
    for target in ("core", "icount", "paper_sim"):
        p = sh(
            [
                "cargo",
                "bench",
                "-p",
                "uwml_core",
                "--bench",
                target,
                "--no-run",
                "--message-format=json",
            ],
            check=False,
        )
        if p.returncode != 0:
            log(f"bench target {target} did not build: {p.stderr.strip().splitlines()[-1:]}")
            continue
        for line in p.stdout.splitlines():
            try:
                msg = json.loads(line)
            except json.JSONDecodeError:
                continue
            if (
                msg.get("reason") == "compiler-artifact"
                and msg.get("executable")
                and "bench" in msg["target"]["kind"]
            ):
                exes[msg["target"]["name"]] = msg["executable"]
    return exes


def run_rust(quick: bool) -> dict[str, Any]:
    """Criterion medians [ns] from target/criterion/<group>/<name>/new/estimates.json.

    The machine is shared: criterion runs `runs` times (3; 1 with --quick) and each figure keeps
    the lowest of its per-run medians (`median_ns`, "best of N runs", the least-disturbed
    estimate) beside all of them (`run_medians_ns`) and the load average before each run."""
    args = ["cargo", "bench", "-p", "uwml_core", "--bench", "core", "--"]
    if quick:
        args += ["--warm-up-time", "0.2", "--measurement-time", "0.5", "--sample-size", "20"]
    crit = ROOT / "target" / "criterion"
    runs = 1 if quick else 3
    out: dict[str, Any] = {}
    loads = []
    for _ in range(runs):
        loads.append(load_avg())
        started = time.time()
        sh(args, timeout=3600)
        for est in crit.glob("*/*/new/estimates.json"):
            if est.stat().st_mtime < started - 1:
                continue  # a stale figure from an earlier run must not pass as this run's
            group, name = est.parts[-4], est.parts[-3]
            d = json.loads(est.read_text())
            rec = out.setdefault(f"{group}/{name}", {"run_medians_ns": []})
            rec["run_medians_ns"].append(d["median"]["point_estimate"])
    for rec in out.values():
        rec["median_ns"] = min(rec["run_medians_ns"])
    out["_meta"] = {
        "runs": runs,
        "load_before_each_run": loads,
        "statistic": "lowest per-run criterion median (best of runs)",
    }
    return out


def callgrind_ir(cmd: list[str]) -> int:
    p = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", *cmd],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    m = re.search(r"Collected\s*:\s*(\d+)", p.stderr)
    if p.returncode != 0 or not m:
        raise RuntimeError(f"callgrind failed for {cmd}: {p.stderr[-2000:]}")
    return int(m.group(1))


def per_call_ir(cmd: list[str], n1: int, n2: int) -> float:
    """Instructions per call: (Ir(n2) − Ir(n1)) / (n2 − n1), start-up cost cancelled."""
    return (callgrind_ir([*cmd, str(n2)]) - callgrind_ir([*cmd, str(n1)])) / (n2 - n1)


def run_icount(quick: bool) -> dict[str, Any]:
    if not shutil.which("valgrind"):
        return {"skipped": "valgrind not installed"}
    exes = cargo_bench_executables()
    ic = exes["icount"]
    names = subprocess.run(
        [ic, "--list"], capture_output=True, text=True, check=True
    ).stdout.split()
    n1, n2 = (200, 1200) if quick else (1000, 11000)
    out: dict[str, Any] = {
        "method": f"valgrind --tool=callgrind, (Ir(N={n2}) - Ir(N={n1})) / {n2 - n1}",
        "uwml": {},
        "pinocchio_cpp": {},
    }
    for name in names:
        a, b = (n1 // 10, n2 // 10) if name.startswith("plant_period_10") else (n1, n2)
        out["uwml"][name] = per_call_ir([ic, name], a, b)
        log(f"icount uwml {name}: {out['uwml'][name]:.0f} instructions/call")
    pin = pinocchio_binary()
    if pin:
        for name in ("crba", "coriolis_matrix", "gravity", "mcg", "m_nle"):
            out["pinocchio_cpp"][name] = per_call_ir([pin, "--count", name], n1, n2)
            log(f"icount pinocchio {name}: {out['pinocchio_cpp'][name]:.0f} instructions/call")
    return out


def run_paired(quick: bool) -> dict[str, Any]:
    """uwml and Pinocchio C++ alternately, same timing loop (median of batch means), so both
    see the same machine load; the figure is the median of the per-round ratios."""
    exes = cargo_bench_executables()
    pin = pinocchio_binary()
    if not pin:
        return {"skipped": "Pinocchio C++ baseline not built"}
    rounds, reps = (3, 51) if quick else (9, 201)
    out: dict[str, Any] = {
        "rounds": rounds,
        "method": f"alternating rounds; each: median over {reps} batches of 2000 calls",
    }
    for fig in ("mcg", "m_nle"):
        ours, base, ratios = [], [], []
        for _ in range(rounds):
            u = json.loads(
                subprocess.run(
                    [exes["icount"], "--time", fig, str(reps)],
                    capture_output=True,
                    text=True,
                    check=True,
                ).stdout
            )["median_ns"]
            p = json.loads(
                subprocess.run(
                    [pin, "--time", fig, str(reps)], capture_output=True, text=True, check=True
                ).stdout
            )["result"][fig]["median_ns"]
            ours.append(u)
            base.append(p)
            ratios.append(p / u)
        med = lambda v: sorted(v)[len(v) // 2]  # noqa: E731
        out[fig] = {
            "uwml_median_ns": med(ours),
            "pinocchio_median_ns": med(base),
            "ratio_median": med(ratios),
            "ratios": ratios,
            "uwml_ns": ours,
            "pinocchio_ns": base,
        }
        log(
            f"paired {fig}: uwml {med(ours):.1f} ns, Pinocchio {med(base):.1f} ns, ratio {med(ratios):.1f}x"
        )
    return out


def run_paper_sim(quick: bool) -> dict[str, Any]:
    exes = cargo_bench_executables()
    args = [exes["paper_sim"], "--json", "--repeats", "3" if quick else "7"]
    if quick:
        args += ["--duration", "20"]
    return json.loads(sh(args, timeout=3600).stdout)


def run_master(quick: bool) -> dict[str, Any]:
    sh(
        [
            "cargo",
            "build",
            "--release",
            "--manifest-path",
            str(BENCH / "master" / "Cargo.toml"),
            "--target-dir",
            str(ROOT / "target" / "master-bench"),
        ],
        timeout=1800,
    )
    exe = str(ROOT / "target" / "master-bench" / "release" / "uwml_master_bench")
    out = json.loads(sh([exe, "--json"]).stdout)
    if shutil.which("valgrind"):
        n1, n2 = (200, 1200) if quick else (1000, 11000)
        out["instructions_per_cycle"] = per_call_ir([exe, "--count"], n1, n2)
    rc = str(ROOT / "target" / "master-bench" / "release" / "runtime_cycle")
    out["runtime_cycle"] = json.loads(
        sh([rc, "--json", "--cycles", "20000" if quick else "100000"]).stdout
    )
    out["runtime_cycle"]["load_before"] = load_avg()
    return out


# ---- Baselines -----------------------------------------------------------------------------------
def pinocchio_binary() -> str | None:
    exe = ROOT / "target" / "bench" / "pinocchio_leg"
    src = BENCH / "cpp" / "pinocchio_leg.cpp"
    if not exe.exists() or exe.stat().st_mtime < src.stat().st_mtime:
        try:
            sh(
                ["bash", str(BENCH / "build_pinocchio.sh"), str(exe)],
                env={"PYTHON": PY},
                timeout=1800,
            )
        except RuntimeError as err:
            log(f"Pinocchio C++ baseline not built: {err}")
            return None
    return str(exe)


def run_pinocchio_cpp(quick: bool) -> dict[str, Any]:
    exe = pinocchio_binary()
    if not exe:
        return {"skipped": "could not build (pip install -r bench/requirements.txt)"}
    d = json.loads(sh([exe, "51" if quick else "301", "2000"]).stdout)
    d["flags"] = "g++ -std=c++17 -O3 -DNDEBUG (+ Pinocchio's BOOST_* defines), header-only"
    return d


def run_py_script(script: str, quick: bool, extra: list[str] | None = None) -> dict[str, Any]:
    env = {"UWML_BENCH_QUICK": "1" if quick else "0"}
    p = sh([PY, str(BENCH / script), *(extra or [])], env=env, timeout=3600, check=False)
    if p.returncode != 0:
        return {
            "skipped": f"{script} failed: {p.stderr.strip().splitlines()[-1] if p.stderr.strip() else p.returncode}"
        }
    return json.loads(p.stdout)


def run_numpy(quick: bool, dynamics: str = "numpy") -> dict[str, Any]:
    extra = ["--json", "--duration", "0.5" if quick else "2", "--dynamics", dynamics]
    try:
        import uwml

        if hasattr(uwml, "simulate") and hasattr(uwml, "AstSmcEso"):
            extra.append("--compare")
    except ImportError:
        pass
    return run_py_script("numpy_baseline.py", quick, extra)


# ---- Python API and runtime ----------------------------------------------------------------------
def run_python(quick: bool) -> dict[str, Any]:
    out_json = ROOT / "target" / "bench" / "pytest_benchmark.json"
    out_json.parent.mkdir(parents=True, exist_ok=True)
    if out_json.exists():
        out_json.unlink()
    args = [
        PY,
        "-m",
        "pytest",
        "-q",
        "-p",
        "no:cacheprovider",
        str(BENCH / "python"),
        f"--benchmark-json={out_json}",
        "--benchmark-disable-gc",
    ]
    if quick:
        args += ["--benchmark-max-time=0.2", "--benchmark-min-rounds=5"]
    p = sh(args, timeout=3600, check=False)
    res: dict[str, Any] = {"pytest_tail": p.stdout.strip().splitlines()[-3:]}
    if out_json.exists():
        data = json.loads(out_json.read_text())
        for b in data.get("benchmarks", []):
            st = b["stats"]
            res[b["name"]] = {
                "median_ns": st["median"] * 1e9,
                "min_ns": st["min"] * 1e9,
                "rounds": st["rounds"],
                "extra": b.get("extra_info", {}),
            }
    return res


def run_runtime(quick: bool) -> dict[str, Any]:
    return run_py_script("runtime.py", quick, ["--json"])


RUNNERS = {
    "rust": run_rust,
    "icount": run_icount,
    "paired": run_paired,
    "paper_sim": run_paper_sim,
    "master": run_master,
    "pinocchio_cpp": run_pinocchio_cpp,
    "pinocchio_py": lambda q: run_py_script("pinocchio_py.py", q),
    "numpy": run_numpy,
    "numpy_pin": lambda q: run_numpy(q, "pinocchio"),
    "mujoco": lambda q: run_py_script("mujoco_baseline.py", q),
    "python": run_python,
    "runtime": run_runtime,
}
