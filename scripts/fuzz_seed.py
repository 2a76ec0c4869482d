#!/usr/bin/env python3
"""Seed inputs for the fuzz targets (crates/uwml_fuzz), written to fuzz/seeds/TARGET/.

The TOML and EDS targets start from the repository's real files; the frame targets from the
frames of a boot and a few control cycles (NMT, SDO, SYNC, RPDO/TPDO, EMCY, heartbeat) in the
targets' frame encoding (crates/uwml_fuzz: 2-byte little-endian id, length byte, payload).
`make fuzz` merges these with fuzz/corpus/TARGET (libFuzzer -merge=1) before the long runs.
"""

import pathlib
import re
import struct

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "fuzz" / "seeds"


def frame(cob: int, data: bytes = b"", rtr: bool = False) -> bytes:
    return struct.pack("<H", cob) + bytes([len(data) | (0x10 if rtr else 0)]) + data


def sdo(cmd: int, index: int, sub: int, value: bytes = b"\0\0\0\0") -> bytes:
    return bytes([cmd]) + struct.pack("<H", index) + bytes([sub]) + value.ljust(4, b"\0")


def write(target: str, name: str, data: bytes) -> None:
    d = OUT / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data)


def canopen_section(demo: str) -> str:
    """The `[drives.*]` tables of a runtime configuration as a standalone canopen file."""
    lines = demo.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("[drives."))
    out = []
    for ln in lines[start:]:
        if ln.startswith("[") and "drives" not in ln:
            break
        out.append(ln.replace("[[drives.drive]]", "[[drive]]").replace("[drives.", "["))
    return "\n".join(out) + "\n"


def main() -> None:
    rt = [ROOT / "configs/demo.toml", ROOT / "configs/bench-timing.toml"]
    for p in rt:
        write("rt_config", p.name, p.read_bytes())
        write("canopen_config", p.name, canopen_section(p.read_text()).encode())
    for p in (ROOT / "configs/gains").glob("*.toml"):
        write("gains", p.name, p.read_bytes())
    write("gains", "smc.toml", b'controller = "smc"\n[gains]\nlambda = [5.0, 5.0, 5.0]\n')
    write("scenario_file", "uncertain.toml", (ROOT / "scenarios/paper-experiment-uncertain.toml").read_bytes())
    for p in [ROOT / "scenarios/paper-experiment.bench.toml", ROOT / "crates/uwml_sim/data/paper-experiment.bench.toml"]:
        write("bench_file", p.parent.name + "-" + p.name, p.read_bytes())
    write("twin_file", "twin.prior.toml", (ROOT / "scenarios/twin.prior.toml").read_bytes())
    eds = (ROOT / "firmware_sim/elmo_gold_twitter.eds").read_bytes()
    write("eds", "elmo_gold_twitter.eds", eds)
    # A few objects of it, so mutations of single sections are cheap.
    sections = re.split(rb"\n(?=\[)", eds)
    for i in range(0, len(sections), max(1, len(sections) // 8)):
        write("eds", f"part{i}.eds", b"\n".join(sections[i : i + 6]))
    write("fault_file", "example.toml", (ROOT / "firmware_sim/faults/example.toml").read_bytes())

    # The drive's receive side: boot, configuration by SDO, enable, cyclic SYNC + RPDO.
    boot = [
        frame(0x000, b"\x81\x01"),
        frame(0x601, sdo(0x40, 0x1000, 0)),
        frame(0x601, sdo(0x2B, 0x1017, 0, b"\x64\0")),
        frame(0x601, sdo(0x23, 0x1016, 1, struct.pack("<I", (127 << 16) | 300))),
        frame(0x601, sdo(0x2F, 0x6060, 0, b"\x0a")),
        frame(0x601, sdo(0x21, 0x1008, 0, struct.pack("<I", 20))),
        frame(0x601, bytes([0x00]) + b"Elmo Go"),
        frame(0x601, bytes([0x10 | 0x01 | 0x0C]) + b"ld\0\0\0\0\0"),
        frame(0x601, sdo(0x40, 0x1008, 0)),
        frame(0x601, bytes([0x60]) + bytes(7)),
        frame(0x601, bytes([0x70]) + bytes(7)),
        frame(0x601, sdo(0x80, 0x6040, 0, struct.pack("<I", 0x06040000))),
        frame(0x000, b"\x01\x01"),
    ]
    cyc = []
    for cw in (0x06, 0x07, 0x0F, 0x0F, 0x0F, 0x02, 0x80):
        cyc += [frame(0x201, struct.pack("<Hh", cw, 100)), frame(0x080), frame(0x77F, b"\x05")]
    write("drive_frames", "boot", b"".join(boot))
    write("drive_frames", "cycle", b"".join(boot + cyc))
    write("drive_frames", "nmt", frame(0x000, b"\x80\x00") + frame(0x000, b"\x02\x01") + frame(0x701, b"", rtr=True))

    # The master's receive side: boot-ups, SDO answers, heartbeats, TPDOs, EMCY.
    m = []
    for n in (1, 2, 3):
        m.append(frame(0x700 + n, b"\x00"))
    for n in (1, 2, 3):
        m.append(frame(0x580 + n, sdo(0x43, 0x1000, 0, struct.pack("<I", 0x00020192))))
        m.append(frame(0x580 + n, sdo(0x60, 0x1017, 0)))
        m.append(frame(0x580 + n, sdo(0x80, 0x6060, 0, struct.pack("<I", 0x06090011))))
    for k in range(6):
        for n in (1, 2, 3):
            m.append(frame(0x180 + n, struct.pack("<Hi", 0x0237, 1000 * k)))
            m.append(frame(0x280 + n, struct.pack("<ih", 50 * k, 10)))
            m.append(frame(0x700 + n, b"\x05"))
    m.append(frame(0x082, struct.pack("<HB5s", 0x2310, 0x03, b"\x56\0\0\0\0")))
    write("master_frames", "boot-and-cycles", b"".join(m))
    write("emcy_nmt", "mixed", b"".join(m[:6] + boot[:1] + [frame(0x081, struct.pack("<HB5s", 0x8130, 0x11, b"\0" * 5)), frame(0x701, b"\x7f")]))

    # SDO client: mode byte (upload / expedited / segmented download, length) then responses.
    write("sdo_client", "upload-expedited", b"\x00" + frame(0x581, sdo(0x43, 0x1018, 1, b"\x9a\0\0\0")))
    write("sdo_client", "upload-segmented", b"\x00" + frame(0x581, sdo(0x41, 0x1018, 1, struct.pack("<I", 10))) + frame(0x581, b"\x00abcdefg") + frame(0x581, b"\x17xyz\0\0\0\0"))
    write("sdo_client", "download", b"\x01" + frame(0x581, sdo(0x60, 0x6040, 0)))
    write("sdo_client", "download-segmented", b"\x1a" + frame(0x581, sdo(0x60, 0x2000, 0)) + frame(0x581, b"\x20" + bytes(7)) + frame(0x581, b"\x30" + bytes(7)))
    write("sdo_client", "abort", b"\x00" + frame(0x581, sdo(0x80, 0x1018, 1, struct.pack("<I", 0x06020000))))

    codec = [sdo(c, 0x6041, 0) for c in (0x40, 0x43, 0x4B, 0x4F, 0x41, 0x60, 0x80, 0x23, 0x2B, 0x2F, 0x21, 0x20, 0x00, 0x10, 0x70, 0xA0, 0xC0)]
    write("sdo_codec", "commands", b"".join(codec))
    write("sdo_codec", "one", codec[1])

    write("pdo", "tpdo1", bytes([2]) + struct.pack("<HBB", 0x6041, 0, 16) + struct.pack("<HBB", 0x6064, 0, 32) + struct.pack("<Hi", 0x0237, -5000))
    write("pdo", "rpdo", bytes([3]) + struct.pack("<HBB", 0x6040, 0, 16) + struct.pack("<HBB", 0x6071, 0, 16) + struct.pack("<HBB", 0x60B2, 0, 16) + struct.pack("<Hhh", 0x0F, -300, 7))
    write("pdo", "bits", bytes([4]) + b"".join(struct.pack("<HBB", 0x2000 + i, 1, b) for i, b in enumerate((1, 7, 13, 43))) + bytes(range(8)))

    lines = [
        b"< hi >", b"< open vcan0 >", b"< ok >", b"< rawmode >", b"< echo >", b"< bcmmode >",
        b"< send 601 8 40 00 10 00 00 00 00 00 >", b"< send 205 4 f 0 64 0 >", b"< send 1FFFFFFF 0 >",
        b"< frame 181 12.000250 3702E8030000 >", b"< frame 080 12.000000  >", b"< frame 12345678 0.000001 00 >",
        b"< error 20000040 1.000000 >", b"< subscribe 0 0 123 >",
    ]
    write("socketcand", "session", b"\x05" + b"".join(lines))
    for i, ln in enumerate(lines):
        write("socketcand", f"line{i:02}", b"\x00" + ln)


if __name__ == "__main__":
    main()
