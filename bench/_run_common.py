"""run_all.py's shared ground: paths, the section list, logging, subprocesses and the machine record."""

from __future__ import annotations

import os
import platform
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
BENCH = ROOT / "bench"
OUT_JSON = BENCH / "results.json"
OUT_MD = ROOT / "BENCHMARKS.md"
PY = sys.executable
SECTIONS = [
    "rust",
    "icount",
    "paired",
    "paper_sim",
    "master",
    "pinocchio_cpp",
    "pinocchio_py",
    "numpy",
    "numpy_pin",
    "mujoco",
    "python",
    "runtime",
]


def log(msg: str) -> None:
    print(f"[run_all {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def sh(
    cmd: list[str], *, env: dict[str, str] | None = None, timeout: float = 3600, check: bool = True
) -> subprocess.CompletedProcess[str]:
    log("$ " + " ".join(shlex.quote(c) for c in cmd))
    e = dict(os.environ)
    if env:
        e.update(env)
    p = subprocess.run(cmd, cwd=ROOT, env=e, capture_output=True, text=True, timeout=timeout)
    if check and p.returncode != 0:
        raise RuntimeError(
            f"{cmd[0]} exited {p.returncode}:\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
        )
    return p


def load_avg() -> str:
    try:
        return Path("/proc/loadavg").read_text().split(" ", 3)[:3].__str__()
    except OSError:
        return "?"


def machine() -> dict[str, Any]:
    info: dict[str, Any] = {"platform": platform.platform(), "python": platform.python_version()}
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for key in (
            "Model name",
            "CPU(s)",
            "Thread(s) per core",
            "Hypervisor vendor",
            "L2 cache",
            "L3 cache",
        ):
            m = re.search(rf"^{re.escape(key)}:\s*(.+)$", lscpu, re.M)
            if m:
                info[key] = m.group(1).strip()
    except OSError:
        pass
    for name, cmd in (
        ("rustc", ["rustc", "--version"]),
        ("g++", ["g++", "--version"]),
        ("valgrind", ["valgrind", "--version"]),
    ):
        try:
            info[name] = subprocess.run(cmd, capture_output=True, text=True).stdout.splitlines()[0]
        except (OSError, IndexError):
            info[name] = "not found"
    try:
        info["git_commit"] = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=ROOT,
            capture_output=True,
            text=True,
        ).stdout
        info["git_dirty"] = bool(dirty.strip())
    except OSError:
        pass
    return info
