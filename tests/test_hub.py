"""The `uwml vcan` hub with python-can clients and the Rust client (`uwml-can-peer`).

The hub runs as a child process on a free loopback port (`--port 0`, the chosen port is read
from its first line); every process is terminated when the test ends. The hub is
``.venv/bin/uwml vcan`` when the extension links it, else the cargo-built ``uwml-vcan``; the Rust
client is the cargo-built ``uwml-can-peer`` (built once per pytest run, ``cargo build --profile test``).
Correctness only: order, loss, byte content, the log; no timing asserts.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

# Optional test dependencies: skipped when missing, fully typed for mypy.
if TYPE_CHECKING:
    import can
else:
    can = pytest.importorskip("can")

ROOT = Path(__file__).resolve().parent.parent
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
VENV_UWML = ROOT / ".venv" / "bin" / "uwml"


def _cargo_bins() -> Path:
    """Build (if needed) and locate uwml-vcan and uwml-can-peer.

    The `test` profile (optimised, into target/debug) shares its dependencies with
    `cargo test --workspace`, which `make test` runs first, so this only relinks uwml_can and uwml_vcan.
    """
    cargo = shutil.which("cargo")
    out = TARGET / "debug"
    if cargo is None:
        if (out / "uwml-can-peer").exists():
            return out
        pytest.skip(
            "cargo not found and target/debug/uwml-can-peer not built: cannot run the Rust client"
        )
    subprocess.run(
        [
            cargo,
            "build",
            "--quiet",
            "--profile",
            "test",
            "-p",
            "uwml_can",
            "-p",
            "uwml_vcan",
            "--bins",
        ],
        cwd=ROOT,
        check=True,
    )
    return out


_BINS: Path | None = None


def bins() -> Path:
    global _BINS
    if _BINS is None:
        _BINS = _cargo_bins()
    return _BINS


def hub_command() -> list[str]:
    """`uwml vcan` through the extension when it links the hub, else the standalone binary."""
    if os.environ.get("UWML_HUB_BIN"):
        return [os.environ["UWML_HUB_BIN"]]
    if VENV_UWML.exists():
        try:
            from uwml import _uwml  # noqa: WPS433

            if "vcan" in _uwml.programs():
                return [str(VENV_UWML), "vcan"]
        except ImportError:
            pass
    return [str(bins() / "uwml-vcan")]


class Hub:
    """A running hub process on a free loopback port."""

    def __init__(self, *extra: str) -> None:
        # stderr to a file: after the first line is read through the buffered pipe, the rest
        # must be read from that same buffer (communicate() would bypass it and lose lines).
        self.err = tempfile.TemporaryFile(mode="w+")
        self.proc = subprocess.Popen(
            hub_command() + ["--host", "127.0.0.1", "--port", "0", "--quiet", *extra],
            stdout=subprocess.PIPE,
            stderr=self.err,
            text=True,
        )
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        m = re.search(r"listening on 127\.0\.0\.1:(\d+)", line)
        if not m:
            self.proc.kill()
            self.proc.wait(timeout=20)
            err = _read_all(self.err)
            _close(self.proc, self.err)
            raise RuntimeError(f"hub did not start: {line!r} {err}")
        self.port = int(m.group(1))
        self.output = ""

    def uri(self, channel: str = "vcan0") -> str:
        return f"socketcand://127.0.0.1:{self.port}/{channel}"

    def bus(self, channel: str = "vcan0") -> can.BusABC:
        return can.Bus(
            interface="socketcand", host="127.0.0.1", port=self.port, channel=channel, tcp_tune=True
        )

    def stop(self, sig: int = signal.SIGTERM) -> dict:
        """Signal the hub, wait for it, return its final stats (the JSON line)."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        self.proc.wait(timeout=20)
        assert self.proc.stdout is not None
        out = self.proc.stdout.read()
        self.output = out + _read_all(self.err)
        _close(self.proc, self.err)
        assert self.proc.returncode == 0, self.output
        m = re.search(r"^uwml vcan stats: (\{.*\})$", out, re.M)
        assert m, self.output
        return json.loads(m.group(1))

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=20)
        _close(self.proc, self.err)


def _read_all(f: Any) -> str:
    f.seek(0)
    return str(f.read())


def _close(proc: subprocess.Popen[str], err: Any) -> None:
    """Close the child's stdout pipe and its stderr file (idempotent): a file object left open
    is a ResourceWarning, which fails the run."""
    if proc.stdout is not None:
        proc.stdout.close()
    err.close()


class Peer:
    """A running uwml-can-peer process, ready when its first line says so."""

    def __init__(self, *args: str) -> None:
        self.err = tempfile.TemporaryFile(mode="w+")
        self.proc = subprocess.Popen(
            [str(bins() / "uwml-can-peer"), *args],
            stdout=subprocess.PIPE,
            stderr=self.err,
            text=True,
        )
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        if not line.startswith("peer: ready"):
            self.proc.kill()
            self.proc.wait(timeout=20)
            err = _read_all(self.err)
            _close(self.proc, self.err)
            raise RuntimeError(f"peer did not start: {line!r} {err}")

    def wait(self, timeout: float = 30) -> str:
        """Wait for the exit; its stdout after the ready line (it prints only a few lines)."""
        self.proc.wait(timeout=timeout)
        assert self.proc.stdout is not None
        out = self.proc.stdout.read()
        err = _read_all(self.err)
        _close(self.proc, self.err)
        assert self.proc.returncode == 0, out + err
        return out

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=20)
        _close(self.proc, self.err)


@pytest.fixture
def hub() -> Iterator[Hub]:
    h = Hub()
    try:
        yield h
    finally:
        h.kill()


def seq_frame(arb_id: int, k: int) -> can.Message:
    return can.Message(
        arbitration_id=arb_id,
        data=list(k.to_bytes(4, "little")) + [0xA5, 0x5A, 0, 0xFF],
        is_extended_id=False,
    )


def seq_of(msg: can.Message) -> int:
    return int.from_bytes(bytes(msg.data[:4]), "little")


def recv_n(bus: can.BusABC, n: int, timeout: float = 20.0) -> list[can.Message]:
    out: list[can.Message] = []
    deadline = time.monotonic() + timeout
    while len(out) < n:
        left = deadline - time.monotonic()
        assert left > 0, f"received {len(out)} of {n} frames"
        m = bus.recv(timeout=min(left, 1.0))
        if m is not None:
            out.append(m)
    return out


def test_python_can_and_rust_client_exchange_10k_frames_in_order(hub: Hub) -> None:
    n = 10_000
    py = hub.bus()
    peer = Peer("echo", "--bus", hub.uri(), "--count", str(n), "--reply-id", "0x181")
    try:
        time.sleep(0.03)  # python-can's own join delay is over; the peer is in raw mode
        got: list[can.Message] = []
        window = 100
        for start in range(0, n, window):
            for k in range(start, start + window):
                py.send(seq_frame(0x201, k))
            got.extend(recv_n(py, window))
        assert [m.arbitration_id for m in got] == [0x181] * n
        assert [seq_of(m) for m in got] == list(range(n)), "echoes lost or reordered"
        assert all(bytes(m.data[4:]) == b"\xa5\x5a\x00\xff" and not m.is_extended_id for m in got)
        out = peer.wait()
        assert f"echoed {n} frames, 0 out of order or lost" in out
    finally:
        peer.kill()
        py.shutdown()
    stats = hub.stop()
    assert stats["frames_in"] == 2 * n and stats["frames_out"] == 2 * n


def test_rust_client_sends_10k_frames_to_two_python_can_clients(hub: Hub) -> None:
    n = 10_000
    a, b = hub.bus(), hub.bus()
    try:
        time.sleep(0.03)
        peer = Peer("send", "--bus", hub.uri(), "--count", str(n), "--id", "0x182", "--batch", "7")
        try:
            for bus in (a, b):
                got = recv_n(bus, n)
                assert [seq_of(m) for m in got] == list(range(n))
                assert {m.arbitration_id for m in got} == {0x182}
            assert f"sent {n} frames" in peer.wait()
        finally:
            peer.kill()
        # The receivers are silent: nothing was echoed to the sender, nothing else arrives.
        assert a.recv(timeout=0.05) is None
    finally:
        a.shutdown()
        b.shutdown()
    stats = hub.stop()
    assert stats["frames_in"] == n and stats["frames_out"] == 2 * n
    # 10^4 8-byte frames in a fraction of a second is more than a 1 Mbit/s bus carries: reported.
    ch = stats["channels"][0]
    assert ch["name"] == "vcan0" and ch["frames"] == n
    assert ch["window_worst"] > 0


def test_no_echo_and_frame_kinds_between_python_can_clients(hub: Hub) -> None:
    a, b = hub.bus(), hub.bus()
    try:
        time.sleep(0.03)
        sent = [
            can.Message(arbitration_id=0x080, data=[], is_extended_id=False),
            can.Message(arbitration_id=0x7FF, data=[0xFF] * 8, is_extended_id=False),
            can.Message(arbitration_id=0x1ABCDEF0, data=[1, 2, 3], is_extended_id=True),
            can.Message(arbitration_id=0x000, data=[0x01, 0x00], is_extended_id=False),
        ]
        for m in sent:
            a.send(m)
        got = recv_n(b, len(sent))
        for s, g in zip(sent, got, strict=True):
            assert (g.arbitration_id, bytes(g.data), g.is_extended_id) == (
                s.arbitration_id,
                bytes(s.data),
                s.is_extended_id,
            )
            assert abs(g.timestamp - time.time()) < 60, "frame time stamps are wall-clock seconds"
        assert a.recv(timeout=0.1) is None, "the hub echoed a frame to its sender"
    finally:
        a.shutdown()
        b.shutdown()
    hub.stop()


def test_log_is_read_back_by_python_can(tmp_path: Path) -> None:
    log = tmp_path / "bus.log"
    h = Hub("--log", str(log))
    try:
        a, b = h.bus("vcan0"), h.bus("vcan0")
        c = h.bus("can1")
        time.sleep(0.03)
        sent = []
        for k in range(200):
            m = can.Message(
                arbitration_id=0x180 + k % 8, data=bytes([k % 256] * (k % 9)), is_extended_id=False
            )
            sent.append(("vcan0", m))
            a.send(m)
        ext = can.Message(arbitration_id=0x12345678, data=[0xDE, 0xAD], is_extended_id=True)
        c.send(ext)
        sent.append(("can1", ext))
        recv_n(b, 200)
        for bus in (a, b, c):
            bus.shutdown()
        stats = h.stop(signal.SIGINT)
    finally:
        h.kill()
    assert stats["frames_in"] == 201
    read = list(can.CanutilsLogReader(str(log)))
    assert len(read) == len(sent)
    # Each channel is its own bus: order holds within a channel, not across channels.
    for channel in ("vcan0", "can1"):
        want = [m for ch, m in sent if ch == channel]
        got = [r for r in read if r.channel == channel]
        assert len(got) == len(want)
        for s_, r in zip(want, got, strict=True):
            assert (r.arbitration_id, bytes(r.data), r.is_extended_id) == (
                s_.arbitration_id,
                bytes(s_.data),
                s_.is_extended_id,
            )
    stamps = [r.timestamp for r in read]
    assert stamps == sorted(stamps) and abs(stamps[0] - time.time()) < 600
    first = log.read_text().splitlines()[0]
    assert re.fullmatch(r"\(\d+\.\d{6}\) vcan0 180#", first), first


def test_canopen_library_joins_the_hub(hub: Hub) -> None:
    canopen = pytest.importorskip("canopen")
    watcher = hub.bus()
    net = canopen.Network()
    net.connect(
        interface="socketcand", host="127.0.0.1", port=hub.port, channel="vcan0", tcp_tune=True
    )
    try:
        time.sleep(0.03)
        net.nmt.send_command(0x01)  # start all nodes: frame 0x000 [01 00]
        net.sync.transmit()  # SYNC 0x080, no data
        got = recv_n(watcher, 2)
        assert [(m.arbitration_id, bytes(m.data)) for m in got] == [
            (0x000, b"\x01\x00"),
            (0x080, b""),
        ]
    finally:
        net.disconnect()
        watcher.shutdown()
    hub.stop()


def test_refuses_non_loopback_and_bad_arguments() -> None:
    r = subprocess.run(
        hub_command() + ["--host", "0.0.0.0", "--port", "0"],
        capture_output=True,
        text=True,
        timeout=20,
    )
    assert r.returncode == 1 and "--allow-non-loopback" in r.stderr, r.stderr
    r = subprocess.run(
        hub_command() + ["--cycle-us", "0"], capture_output=True, text=True, timeout=20
    )
    assert r.returncode == 2 and "--cycle-us" in r.stderr and "µs" in r.stderr, r.stderr
    r = subprocess.run(hub_command() + ["--help"], capture_output=True, text=True, timeout=20)
    assert r.returncode == 0 and "socketcand" in r.stdout


def test_sigint_and_sigterm_stop_cleanly_with_stats() -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        h = Hub()
        try:
            bus = h.bus()
            bus.shutdown()
            stats = h.stop(sig)
            assert stats["clients_total"] == 1
            assert "stopped after" in h.output
        finally:
            h.kill()


def test_round_trip_benchmark_code_runs() -> None:
    # The round-trip benchmark (tests/test_hub_bench.py, 10^5 frames) on a small count, so its
    # code cannot rot; figures are printed, not asserted.
    sys.path.insert(0, str(Path(__file__).parent))
    from test_hub_bench import run_benchmark

    res = run_benchmark(frames=2000, out_dir=None)
    assert res["python_can"]["frames"] == 2000 and res["python_can"]["lost_or_reordered"] == 0
    assert res["rust"]["frames"] == 2000
