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
