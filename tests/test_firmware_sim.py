"""The simulated Elmo drives (`uwml plant`) against an independent master: python ``canopen``.

The hub (``uwml vcan``) and the plant run as child processes on a free loopback port and are
always terminated. The EDS of the simulated drive must parse with ``canopen.import_od``; the
library's ``BaseNode402`` then resets, remaps, configures SYNC and brings every drive to
OPERATION ENABLED in cyclic synchronous torque, the TPDOs arrive at the SYNC rate, and the leg
moves. Finally the master vanishes: the drives, on their own clock, quick-stop and brake.

Timing here is the host's, so the checks are tolerance-based counts, never latencies.
"""

from __future__ import annotations

import csv
import os
import re
import shutil
import signal
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

# Optional test dependencies: skipped when missing, fully typed for mypy.
if TYPE_CHECKING:
    import can
    import canopen
else:
    can = pytest.importorskip("can")
    canopen = pytest.importorskip("canopen")

ROOT = Path(__file__).resolve().parent.parent
EDS = ROOT / "firmware_sim" / "elmo_gold_twitter.eds"
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
VENV_UWML = ROOT / ".venv" / "bin" / "uwml"
SYNC_PERIOD_S = 0.005  # python's SYNC thread; 0x1006 is set to match


def _linked(name: str) -> bool:
    try:
        from uwml import _uwml

        return name in _uwml.programs()
    except ImportError:
        return False


_BUILT = False


def _cargo_bin(name: str, package: str) -> str:
    global _BUILT
    cargo = shutil.which("cargo")
    path = TARGET / "release" / name
    if cargo is not None and not _BUILT:
        subprocess.run(
            [cargo, "build", "--release", "--quiet", "-p", package, "--bins"], cwd=ROOT, check=True
        )
        if package == "uwml_firmware_sim":
            _BUILT = True
    if not path.exists():
        pytest.skip(f"{name} not built and cargo not found")
    return str(path)


def hub_command() -> list[str]:
    if VENV_UWML.exists() and _linked("vcan"):
        return [str(VENV_UWML), "vcan"]
    return [_cargo_bin("uwml-vcan", "uwml_vcan")]


def plant_command() -> list[str]:
    if VENV_UWML.exists() and _linked("plant"):
        return [str(VENV_UWML), "plant"]
    return [_cargo_bin("uwml-plant", "uwml_firmware_sim")]


class Proc:
    """A child process whose stderr is collected by a thread; `ready` waits for a line."""

    def __init__(self, cmd: list[str]) -> None:
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self._cv = threading.Condition()
        for stream in (self.proc.stdout, self.proc.stderr):
            threading.Thread(target=self._pump, args=(stream,), daemon=True).start()

    def _pump(self, stream) -> None:
        # The pipe is closed here at end of file, so no file object outlives the child.
        with stream:
            for line in stream:
                with self._cv:
                    self.lines.append(line.rstrip("\n"))
                    self._cv.notify_all()

    def wait_line(self, pattern: str, timeout: float = 60.0) -> re.Match:
        end = time.monotonic() + timeout
        rx = re.compile(pattern)
        with self._cv:
            while True:
                for line in self.lines:
                    m = rx.search(line)
                    if m:
                        return m
                left = end - time.monotonic()
                if (
                    left <= 0
                    or self.proc.poll() is not None
                    and not any(rx.search(x) for x in self.lines)
                ):
                    raise RuntimeError(f"no line matching {pattern!r}: {self.lines}")
                self._cv.wait(min(left, 0.1))

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait(timeout=20)


@pytest.fixture
def hub() -> Iterator[Proc]:
    h = Proc(hub_command() + ["--host", "127.0.0.1", "--port", "0", "--quiet"])
    try:
        h.port = int(h.wait_line(r"listening on 127\.0\.0\.1:(\d+)").group(1))  # type: ignore[attr-defined]
        yield h
    finally:
        h.stop()


def test_eds_parses_with_canopen_and_matches_the_drive() -> None:
    # The dictionary's entries are looked up by number and name: typed as what they are at run
    # time, not as canopen's union of variable, record and array.
    od: Any = canopen.import_od(str(EDS), 3)
    assert od[0x1000].default == 0x00020192
    assert od[0x1018][1].default == 0x9A  # Elmo's vendor id
    assert od[0x1014].default == 0x83  # $NODEID + 0x80
    assert od[0x1400][1].default == 0x203 and od[0x1400][2].default == 1
    assert od[0x1A00][1].default == 0x60640020 and od[0x1A00][2].default == 0x606C0020
    assert od[0x1801][2].default == 255 and od[0x1801][3].default == 10  # event, 1 ms inhibit
    assert od[0x1401][1].default & 0x80000000  # RPDO2 invalid (Elmo's binary interpreter PDO)
    assert od[0x6502].default & (1 << 9)  # CST
    for name in ("Controlword", "Target torque", "Statusword", "Position actual value"):
        assert od[name].pdo_mappable
    assert od[0x2F90].default == 20  # brake engage delay [ms]


def _remap(node: canopen.BaseNode402) -> None:
    """The default layout of docs/canopen.md, through the library's own remap (invalidate, map, validate)."""
    node.tpdo.read()
    node.rpdo.read()
    node.tpdo[1].clear()
    node.tpdo[1].add_variable(0x6064)
    node.tpdo[1].add_variable(0x606C)
    node.tpdo[1].trans_type = 1
    node.tpdo[1].enabled = True
    node.tpdo[2].clear()
    node.tpdo[2].add_variable(0x6041)
    node.tpdo[2].add_variable(0x6061)
    node.tpdo[2].trans_type = 255
    node.tpdo[2].inhibit_time = 10  # ×100 µs
    node.tpdo[2].enabled = True
    node.rpdo[1].clear()
    node.rpdo[1].add_variable(0x6040)
    node.rpdo[1].add_variable(0x6071)
    node.rpdo[1].trans_type = 1
    node.rpdo[1].enabled = True
    node.tpdo.save()
    node.rpdo.save()


def _plot(truth: Path, out: Path, title: str) -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "plot_truth", ROOT / "firmware_sim" / "tools" / "plot_truth.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.plot(truth, out, title)
    assert out.stat().st_size > 10_000


def _truth(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_basenode402_enables_every_drive_in_cst_over_the_hub(hub: Proc, tmp_path: Path) -> None:
    truth = tmp_path / "truth.csv"
    port = hub.port  # type: ignore[attr-defined]
    plant = Proc(
        plant_command() + ["--bus", f"socketcand://127.0.0.1:{port}/vcan0", "--truth", str(truth)]
    )
    network = canopen.Network()
    spy: can.BusABC | None = None
    nodes: list[canopen.BaseNode402] = []
    try:
        plant.wait_line(r"uwml plant: scenario paper-experiment")
        network.connect(
            interface="socketcand", host="127.0.0.1", port=port, channel="vcan0", tcp_tune=True
        )
        spy = can.Bus(
            interface="socketcand", host="127.0.0.1", port=port, channel="vcan0", tcp_tune=True
        )
        time.sleep(0.1)  # the hub holds frames for a new client ~20 ms
        nodes = [canopen.BaseNode402(n, str(EDS)) for n in (1, 2, 3)]
        for node in nodes:
            network.add_node(node)
        # The plant booted before we joined: reset each node and see its boot-up (on the spy:
        # NmtMaster.wait_for_bootup starts waiting after the reset and misses a fast answer).
        assert spy is not None
        while spy.recv(0.05) is not None:
            pass
        for node in nodes:
            node.nmt.state = "RESET"
        booted: set[int] = set()
        t_end = time.monotonic() + 5.0
        while booted != {0x701, 0x702, 0x703} and time.monotonic() < t_end:
            msg = spy.recv(0.1)
            if (
                msg is not None
                and 0x701 <= msg.arbitration_id <= 0x703
                and bytes(msg.data) == b"\x00"
            ):
                booted.add(msg.arbitration_id)
        assert booted == {0x701, 0x702, 0x703}, booted
        for node in nodes:
            assert node.sdo[0x1018][1].raw == 0x9A
            assert node.sdo[0x1008].raw == "Elmo Gold Twitter (uwml simulated)"  # segmented upload
            # 0x1006 = 10 × python's SYNC interval: the drives' SYNC timeout (3 × 0x1006) then
            # tolerates python's SYNC thread stalling up to 150 ms on a loaded host.
            node.sdo[0x1006].raw = int(10 * SYNC_PERIOD_S * 1e6)
            # python-can's periodic RPDO thread is not phase-locked to the SYNC thread, so a
            # SYNC may now and then see no new setpoint: switch the 0x2F75 check off here.
            node.sdo[0x2F75].raw = 0
            _remap(node)
            node.setup_402_state_machine(read_pdos=True)
            assert node.tpdo[1].map[0].index == 0x6064 and node.rpdo[1].map[1].index == 0x6071
        network.sync.start(SYNC_PERIOD_S)
        for node in nodes:
            node.rpdo[1]["Target torque"].raw = 0
            node.rpdo[1].start(SYNC_PERIOD_S)
            node.nmt.state = "OPERATIONAL"
        time.sleep(0.1)
        for node in nodes:
            node.op_mode = "CYCLIC SYNCHRONOUS TORQUE"
            assert node.sdo[0x6061].raw == 10
            node.state = "OPERATION ENABLED"
        time.sleep(0.1)
        states = [node.state for node in nodes]
        assert states == ["OPERATION ENABLED"] * 3, states
        assert all(node.statusword & 0x1000 for node in nodes), "CST: following the target torque"

        # TPDOs at the SYNC rate: over ~1 s every SYNC is answered by every node's TPDO1.
        counts = {0x080: 0, 0x181: 0, 0x182: 0, 0x183: 0}
        q_first: dict[int, int] = {}
        q_last: dict[int, int] = {}
        # Joint 1 (hip yaw, no gravity) gets 150 ‰ ≈ 29 N·m; 2 and 3 a rough gravity hold.
        nodes[0].rpdo[1]["Target torque"].raw = 150
        nodes[1].rpdo[1]["Target torque"].raw = 600
        nodes[2].rpdo[1]["Target torque"].raw = 10
        assert spy is not None
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            msg = spy.recv(0.1)
            if msg is None:
                continue
            if msg.arbitration_id in counts:
                counts[msg.arbitration_id] += 1
            if msg.arbitration_id in (0x181, 0x182, 0x183):
                pos = int.from_bytes(msg.data[0:4], "little", signed=True)
                q_first.setdefault(msg.arbitration_id, pos)
                q_last[msg.arbitration_id] = pos
        syncs = counts[0x080]
        assert syncs > 50, counts
        for cob in (0x181, 0x182, 0x183):
            assert abs(counts[cob] - syncs) <= 2, counts
        moved = q_last[0x181] - q_first[0x181]
        print(f"BaseNode402 over the hub: {counts} frames in 1 s; joint 1 turned {moved} counts")
        assert moved > 50, f"joint 1 turned by {moved} counts under +150 per mille"

        # The master vanishes: SYNC, RPDOs and the network stop.
        for node in nodes:
            node.rpdo[1].stop()
        network.sync.stop()
        time.sleep(0.5)
    finally:
        # Also when an assertion failed above: python-can's periodic threads must stop before
        # the socket closes, or they die on a closed descriptor.
        for node in nodes:
            node.rpdo[1].stop()
        network.sync.stop()
        if spy is not None:
            spy.shutdown()
        network.disconnect()
        code = plant.stop()
    assert code == 0, plant.lines
    rows = _truth(truth)
    assert rows, plant.lines
    by_sync = [r for r in rows if r["clock"] == "sync"]
    assert len(by_sync) >= syncs
    # The leg moved (joint 1) while enabled.
    q1 = [float(r["q1_rad"]) for r in by_sync]
    assert max(q1) - min(q1) > 1e-3
    # After the master vanished the drives, on their own clock, quick-stopped and braked.
    last = rows[-1]
    assert last["clock"] == "own", last
    for j in (1, 2, 3):
        assert last[f"brake{j}"] == "1", last
        assert int(last[f"sw{j}"], 16) & 0x6F == 0x07, last  # QUICK STOP ACTIVE
    _plot(truth, tmp_path / "truth.png", "BaseNode402 over the hub, then the master vanishes")


def test_lockstep_cli_disconnect_then_hold(hub: Proc, tmp_path: Path) -> None:
    """`uwml plant --lockstep --fault kind=disconnect,cycle=50`: 50 SYNC cycles, then the drives'
    own (virtual) clock for --hold 0.5 s, and a clean exit without any signal."""
    truth = tmp_path / "truth.csv"
    port = hub.port  # type: ignore[attr-defined]
    plant = Proc(
        plant_command()
        + [
            "--bus",
            f"socketcand://127.0.0.1:{port}/vcan0",
            "--lockstep",
            "--truth",
            str(truth),
            "--fault",
            "kind=disconnect,cycle=50",
            "--hold",
            "0.5",
        ]
    )
    bus = None
    try:
        plant.wait_line(r"uwml plant: scenario paper-experiment")
        bus = can.Bus(
            interface="socketcand", host="127.0.0.1", port=port, channel="vcan0", tcp_tune=True
        )
        time.sleep(0.1)
        for _ in range(80):
            bus.send(can.Message(arbitration_id=0x080, data=b"", is_extended_id=False))
            time.sleep(0.002)
        code = plant.proc.wait(timeout=30)
    finally:
        if bus is not None:
            bus.shutdown()
        plant.stop()
    assert code == 0, plant.lines
    assert any("Disconnected" in line for line in plant.lines), plant.lines
    rows = _truth(truth)
    clocks = [r["clock"] for r in rows]
    assert clocks[:50] == ["sync"] * 50 and clocks[50:] == ["own"] * 500, (
        clocks.count("sync"),
        clocks.count("own"),
    )
    # Never enabled: every brake held the leg the whole time.
    assert all(r["brake1"] == r["brake2"] == r["brake3"] == "1" for r in rows)
    assert rows[0]["q2_rad"] == rows[-1]["q2_rad"]
