"""The Rust CANopen master against the python `canopen` library's LocalNode over the hub.

Cross-process, over loopback only: the `uwml vcan` hub (a child process on a free port), a
`canopen.LocalNode` serving SDO/NMT/heartbeat on a python-can socketcand bus (tcp_tune=True), and
the cargo-built `canopen_probe` example of crates/uwml_canopen running the master's real boot
(NMT reset → boot-up → SDO configuration → remap of every PDO with read-back → CST with
read-back → NMT start), then segmented and expedited transfers, a TPDO3 remap in pre-operational
read back, a server abort, and a timeout abort on the wire. The LocalNode's own object dictionary is checked afterwards, so the
master's view is confirmed by the other side. Every process is terminated when the test ends.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

# Optional test dependencies: skipped when missing, fully typed for mypy.
if TYPE_CHECKING:
    import can
    import canopen
else:
    can = pytest.importorskip("can")
    canopen = pytest.importorskip("canopen")
from canopen import objectdictionary as cod  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
VENV_UWML = ROOT / ".venv" / "bin" / "uwml"
NODE = 5
DEVICE_NAME = "uwml LocalNode drive (python canopen)"


def _build() -> Path:
    """Build the hub binary and the probe (release; no-ops when up to date)."""
    cargo = shutil.which("cargo")
    release = TARGET / "release"
    if cargo is None:
        if (release / "examples" / "canopen_probe").exists() and (release / "uwml-vcan").exists():
            return release
        pytest.skip("cargo not found and the probe is not built")
    subprocess.run(
        [cargo, "build", "--release", "--quiet", "-p", "uwml_vcan", "--bin", "uwml-vcan"],
        cwd=ROOT,
        check=True,
    )
    subprocess.run(
        [
            cargo,
            "build",
            "--release",
            "--quiet",
            "-p",
            "uwml_canopen",
            "--example",
            "canopen_probe",
        ],
        cwd=ROOT,
        check=True,
    )
    return release


def _hub_command(release: Path) -> list[str]:
    if os.environ.get("UWML_HUB_BIN"):
        return [os.environ["UWML_HUB_BIN"]]
    if VENV_UWML.exists():
        try:
            from uwml import _uwml

            if "vcan" in _uwml.programs():
                return [str(VENV_UWML), "vcan"]
        except (ImportError, AttributeError):
            pass
    return [str(release / "uwml-vcan")]


def _var(
    name: str, index: int, sub: int, dtype: int, access: str = "rw", default: object = 0
) -> cod.ODVariable:
    v = cod.ODVariable(name, index, sub)
    v.data_type = dtype
    v.access_type = access
    v.default = default  # type: ignore[assignment]  # canopen annotates int | None; str and bytes work
    return v


def _record(od: cod.ObjectDictionary, name: str, index: int, members: list[cod.ODVariable]) -> None:
    r = cod.ODRecord(name, index)
    for m in members:
        r.add_member(m)
    od.add_object(r)


def drive_od(node: int) -> cod.ObjectDictionary:
    """An object dictionary with what the master's boot touches: communication objects, the
    PDO communication and mapping records (RPDO/TPDO 1–4), the CiA 402 objects of docs/canopen.md."""
    U8, U16, U32, I8, I16, I32 = (
        cod.UNSIGNED8,
        cod.UNSIGNED16,
        cod.UNSIGNED32,
        cod.INTEGER8,
        cod.INTEGER16,
        cod.INTEGER32,
    )
    od = cod.ObjectDictionary()
    od.add_object(_var("device type", 0x1000, 0, U32, "ro", 0x00020192))
    od.add_object(_var("error register", 0x1001, 0, U8, "ro", 0))
    od.add_object(_var("device name", 0x1008, 0, cod.VISIBLE_STRING, "const", DEVICE_NAME))
    od.add_object(_var("comm cycle period", 0x1006, 0, U32, "rw", 0))
    _record(
        od,
        "consumer heartbeat",
        0x1016,
        [_var("n", 0x1016, 0, U8, "ro", 1), _var("c1", 0x1016, 1, U32)],
    )
    od.add_object(_var("producer heartbeat", 0x1017, 0, U16, "rw", 0))
    defaults = {
        0x1400: 0x200,
        0x1401: 0x300,
        0x1402: 0x400,
        0x1403: 0x500,
        0x1800: 0x180,
        0x1801: 0x280,
        0x1802: 0x380,
        0x1803: 0x480,
    }
    for comm, base in defaults.items():
        subs = [
            _var("n", comm, 0, U8, "ro", 5),
            _var("cob", comm, 1, U32, "rw", base + node),
            _var("type", comm, 2, U8, "rw", 255),
        ]
        if comm >= 0x1800:
            subs += [_var("inhibit", comm, 3, U16), _var("event timer", comm, 5, U16)]
        _record(od, f"pdo comm {comm:04X}", comm, subs)
        mapping = comm + 0x200
        _record(
            od,
            f"pdo map {mapping:04X}",
            mapping,
            [_var("n", mapping, 0, U8, "rw", 0)]
            + [_var(f"e{k}", mapping, k, U32) for k in range(1, 9)],
        )
    od.add_object(_var("domain", 0x2000, 0, cod.DOMAIN, "rw", b""))
    od.add_object(_var("slow", 0x2001, 0, U32, "ro", 7))
    for index, dtype, access, default in [
        (0x6007, I16, "rw", 0),
        (0x6040, U16, "rw", 0),
        (0x6041, U16, "ro", 0x0250),
        (0x605A, I16, "rw", 0),
        (0x6060, I8, "rw", 0),
        (0x6061, I8, "ro", 0),
        (0x6064, I32, "ro", 0),
        (0x606C, I32, "ro", 0),
        (0x6071, I16, "rw", 0),
        (0x6072, U16, "rw", 0),
        (0x6077, I16, "ro", 0),
        (0x6502, U32, "ro", 1 << 9 | 1 << 7),
    ]:
        od.add_object(_var(f"obj {index:04X}", index, 0, dtype, access, default))
    _record(
        od,
        "interpolation period",
        0x60C2,
        [
            _var("n", 0x60C2, 0, U8, "ro", 2),
            _var("value", 0x60C2, 1, U8, "rw", 1),
            _var("index", 0x60C2, 2, I8, "rw", -3),
        ],
    )
    return od


class Hub:
    def __init__(self, cmd: list[str]) -> None:
        self.proc = subprocess.Popen(
            cmd + ["--host", "127.0.0.1", "--port", "0", "--quiet"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        m = re.search(r"listening on 127\.0\.0\.1:(\d+)", line)
        if not m:
            self.stop()
            raise RuntimeError(f"hub did not start: {line!r}")
        self.port = int(m.group(1))

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        # communicate() also when it has already exited: it drains and closes the pipes.
        try:
            self.proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.communicate(timeout=20)


class Drive:
    """A canopen LocalNode that behaves as CiA 301 says on NMT reset (boot-up, then
    pre-operational with its heartbeat), and mirrors 0x6060 into 0x6061 as a 402 drive does."""

    def __init__(self, port: int) -> None:
        self.network = canopen.Network()
        self.network.connect(
            interface="socketcand", host="127.0.0.1", port=port, channel="vcan0", tcp_tune=True
        )
        self.node = canopen.LocalNode(NODE, drive_od(NODE))
        self.network.add_node(self.node)
        self.writes: list[tuple] = []
        self.nmt_seen: list[int] = []
        self.node.add_write_callback(self._on_write)
        self.node.add_read_callback(self._on_read)
        self.network.subscribe(0, self._on_nmt)
        self.requests: list[bytes] = []
        self.network.subscribe(
            0x600 + NODE, lambda can_id, data, ts: self.requests.append(bytes(data))
        )

    def _on_read(self, index: int, subindex: int, od: object) -> None:
        if index == 0x2001:
            time.sleep(0.6)  # slower than the master's 200 ms timeout for this object
        return None

    def _on_write(self, index: int, subindex: int, od: object, data: bytes) -> None:
        self.writes.append((index, subindex, bytes(data)))
        if index == 0x6060:
            self.node.set_data(0x6061, 0, bytes(data), check_writable=False)

    def _on_nmt(self, can_id: int, data: bytearray, timestamp: float) -> None:
        cs, node = data[0], data[1]
        if node not in (0, NODE):
            return
        self.nmt_seen.append(cs)
        if cs in (0x81, 0x82):
            # LocalNode only changes its state on a received reset; a real node reboots: send
            # the boot-up, then enter pre-operational, which starts the heartbeat from 0x1017.
            threading.Timer(0.01, self._reboot).start()

    def _reboot(self) -> None:
        self.node.nmt.send_command(0x81)
        self.node.nmt.send_command(0x80)

    def value(self, index: int, sub: int) -> bytes:
        return self.node.get_data(index, sub)

    def close(self) -> None:
        self.node.nmt.stop_heartbeat()
        self.network.disconnect()


def test_rust_master_boots_reads_writes_and_remaps_local_node() -> None:
    release = _build()
    hub = Hub(_hub_command(release))
    drive: Drive | None = None
    probe: subprocess.Popen | None = None
    try:
        drive = Drive(hub.port)
        time.sleep(0.2)  # let the hub's join delay pass before traffic
        probe = subprocess.Popen(
            [
                str(release / "examples" / "canopen_probe"),
                "--bus",
                f"socketcand://127.0.0.1:{hub.port}/vcan0",
                "--node",
                str(NODE),
                "--timeout-ms",
                "10000",
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        out, err = probe.communicate(timeout=120)
        lines = [json.loads(ln) for ln in out.splitlines() if ln.startswith("{")]
        checks: dict[str, bool] = {ln["check"]: ln["ok"] for ln in lines if "check" in ln}
        summary = [ln["summary"] for ln in lines if "summary" in ln]
        print(out[-4000:], err[-2000:])
        assert summary and summary[0]["ok"], (summary, err[-2000:])
        assert probe.returncode == 0
        for name in [
            "boot_up_detected",
            "boot_done",
            "operational",
            "read_0x1008_segmented",
            "write_read_0x2000_segmented",
            "write_read_0x6072_expedited",
            "pre_operational",
            "tpdo3_remapped_and_read_back",
            "operational_again",
            "abort_no_object",
            "timeout_abort",
            "after_timeout",
        ]:
            assert checks.get(name) is True, (name, checks)
        # The other side's view: what the LocalNode stores after the master's boot and remap.
        u32 = lambda i, s: int.from_bytes(drive.value(i, s), "little")  # noqa: E731
        assert drive.nmt_seen[:1] == [0x81] and 0x01 in drive.nmt_seen and 0x80 in drive.nmt_seen
        assert (
            u32(0x1017, 0) == 100 and u32(0x1006, 0) == 1000 and u32(0x1016, 1) == (127 << 16) | 300
        )
        assert [u32(0x1600, k) for k in range(3)] == [2, 0x60400010, 0x60710010]
        assert u32(0x1400, 1) == 0x200 + NODE and u32(0x1400, 2) == 1
        assert [u32(0x1A00, k) for k in range(3)] == [2, 0x60640020, 0x606C0020]
        assert (
            [u32(0x1A01, k) for k in range(2)] == [1, 0x60410010]
            and u32(0x1801, 2) == 255
            and u32(0x1801, 3) == 10
        )
        assert u32(0x1401, 1) & 0x80000000 and u32(0x1601, 0) == 0  # RPDO2 disabled
        assert [u32(0x1A02, k) for k in range(3)] == [2, 0x60770010, 0x60610008] and u32(
            0x1802, 1
        ) == 0x380 + NODE
        assert drive.value(0x6060, 0) == b"\x0a" and drive.value(0x6061, 0) == b"\x0a"
        assert drive.value(0x2000, 0) == b"uwml segmented download test"
        assert u32(0x6072, 0) == 1234
        # The master's timeout abort reached the drive, byte-exact: 0x80, 0x2001:00, 0x05040000.
        assert bytes([0x80, 0x01, 0x20, 0x00, 0x00, 0x00, 0x04, 0x05]) in drive.requests
        # The remap order on the wire: invalidate, type, count 0, entries, count, validate.
        tpdo1 = [
            (i, s, int.from_bytes(d, "little")) for i, s, d in drive.writes if i in (0x1800, 0x1A00)
        ]
        assert tpdo1 == [
            (0x1800, 1, 0x80000180 + NODE),
            (0x1800, 2, 1),
            (0x1A00, 0, 0),
            (0x1A00, 1, 0x60640020),
            (0x1A00, 2, 0x606C0020),
            (0x1A00, 0, 2),
            (0x1800, 1, 0x180 + NODE),
        ]
    finally:
        if probe is not None and probe.poll() is None:
            probe.kill()
            probe.communicate(timeout=20)
        if drive is not None:
            drive.close()
        hub.stop()
