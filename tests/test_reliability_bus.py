"""Stop signals through the Python `uwml` command: SIGINT while `uwml rt` / `uwml vcan` are still
starting (blocked on a FIFO: the configuration to read, the log to open) is a stop, not lost."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "configs" / "demo.toml"


def uwml_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "uwml", *args]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_sigint_while_rt_reads_its_configuration_is_a_stop(tmp_path: Path) -> None:
    fifo = tmp_path / "cfg.toml"
    os.mkfifo(fifo)
    rep = tmp_path / "r.json"
    p = subprocess.Popen(
        uwml_cmd(
            "rt",
            "--config",
            str(fifo),
            "--bus",
            "mem://py_sigfifo",
            "--lockstep",
            "--report",
            str(rep),
        ),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Python's startup, then the Rust program blocks opening the FIFO; interrupt it there.
    time.sleep(2.0)
    p.send_signal(2)
    fifo.write_bytes(CONFIG.read_bytes())
    _, err = p.communicate(timeout=30)
    assert p.returncode == 0, err
    assert '"outcome": "stopped"' in rep.read_text(), err


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_sigint_while_vcan_opens_its_log_is_a_stop(tmp_path: Path) -> None:
    fifo = tmp_path / "log.fifo"
    os.mkfifo(fifo)
    p = subprocess.Popen(
        uwml_cmd("vcan", "--port", "0", "--quiet", "--log", str(fifo)),
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    time.sleep(2.0)
    p.send_signal(2)
    reader = threading.Thread(target=lambda: fifo.read_bytes())
    reader.start()
    out, _ = p.communicate(timeout=10)
    reader.join(timeout=10)
    assert p.returncode == 0
    assert "uwml vcan stats:" in out


@pytest.mark.parametrize("delay_s", [0.0, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5])
def test_sigint_at_any_time_of_startup_is_never_lost(tmp_path: Path, delay_s: float) -> None:
    # No drives answer on this bus, so a lost SIGINT would show as a boot failure (exit 1, a
    # report with outcome "boot_failed") after the boot timeout. Whenever the signal comes —
    # Python starting (its own KeyboardInterrupt, before any uwml code), `uwml` parsing its
    # arguments, the hand-over to the Rust program (130, "interrupted before it started"), the
    # program booting (0, outcome "stopped") — nothing runs on.
    rep = tmp_path / "r.json"
    p = subprocess.Popen(
        uwml_cmd(
            "rt",
            "--config",
            str(CONFIG),
            "--bus",
            f"mem://py_sigstart_{int(delay_s * 1000)}",
            "--lockstep",
            "--report",
            str(rep),
        ),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(delay_s)
    p.send_signal(2)
    _, err = p.communicate(timeout=60)
    assert "boot failed" not in err, err
    if rep.exists():
        assert '"outcome": "stopped"' in rep.read_text(), err
    if p.returncode == 0:
        assert rep.exists(), err
    elif p.returncode == 130:
        assert "interrupted" in err, err
    else:
        # Ended by the signal's default action before Python installed its handler (-2), or
        # Python's own KeyboardInterrupt inside its start-up or imports.
        assert p.returncode == -2 or "KeyboardInterrupt" in err, (p.returncode, err)
