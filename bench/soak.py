"""Fault soak: a seeded random schedule of lock-step runs of the whole stack, one fault each.

Every run boots `uwml-vcan` (the hub) + `uwml-plant` (the simulated drives and the leg, `--truth`)
+ `uwml-rt` (configs/demo.toml, `--report`, `--telemetry`) in lock-step over the hub's
Unix-domain socket, runs the approach and the gait, injects one fault of one kind at a random
cycle on a random node or joint, and checks (`check_run`):

- the fault is reported with the right `kind`, its `bound_cycles` is the one of docs/deployment.md
  section 5 for this configuration, and the latency is within it;
- the reaction is the braked safe stop: exit code 3 (0 for a fault-free run), outcome `fault`,
  every brake engaged at the end of the plant's truth file and the true joints held (excursion
  from the safe state over the next 2 s of plant time within `--max-excursion-mrad`);
- the report JSON parses and has every field, the telemetry CSV parses, has one row per cycle of
  the cyclic phase with every column, cycles contiguous;
- no process printed a panic.

Fault kinds (`KINDS`): drive fault + EMCY, lost feedback (TPDOs dropped), lost drive heartbeat,
lost master heartbeat (`uwml rt --stop-master-heartbeat`), non-finite measurement (`--inject-nan`),
disconnect of the drives (plant `disconnect`), joint limit (a generated configuration whose
`[limits]` range one joint's measured trajectory leaves at a chosen cycle: the real limit path,
found from a fault-free baseline run, which lock-step makes bit-for-bit repeatable), SIGKILL of the
plant and SIGKILL of the hub mid-run. The stack is fresh processes per run, except the hub: one
long-lived hub serves every run but the hub kills (a channel per run), so its memory is measured
over the whole soak. One long fault-free run (`--long-gait-s`, 10^5 cycles by default) samples the
runtime's RSS as it goes.

    python bench/soak.py [--cycles 1000000] [--seed 1] [--per-kind 20] [--out out/soak]
                         [--json docs/data/soak.json] [--md docs/data/soak.md] [--quick]

`--quick` (the test in `make test`): each kind once, short gaits, no long run. Progress on stderr;
the summary table on stdout; exit status 1 when any check failed (the failing runs' files are
kept under OUT/runs). Uses the release binaries (built first with cargo).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
REL = ROOT / "target" / "release"
CONFIG = ROOT / "configs" / "demo.toml"

# configs/demo.toml's thresholds: N missed cycles, the heartbeat consumer times [cycles of 1 ms].
N_MISSED = 3
DRIVE_HB_CONSUMER = 300
MASTER_HB_CONSUMER = 300
# Cycles of the plant before the approach starts are the boot's; inject after it.
FIRST_FAULT_CYCLE = 300
APPROACH_SETTLE_CYCLES = 3500
POST_STOP_CYCLES = 2000
# The bounds of docs/deployment.md section 5 for configs/demo.toml [cycles].
BOUND = {
    "drive_fault": 3,
    "lost_feedback": N_MISSED + 3,
    "lost_drive_heartbeat": DRIVE_HB_CONSUMER + 3,
    "lost_master_heartbeat": MASTER_HB_CONSUMER + 1,
    "non_finite": 1,
    "disconnect": N_MISSED + 3,
    "limit": 1,
}
# Soak kind -> the report kind it must produce (None: a fault-free run, outcome "completed").
KINDS: dict[str, str | None] = {
    "drive_fault": "drive_fault",
    "lost_feedback": "lost_feedback",
    "lost_drive_heartbeat": "lost_drive_heartbeat",
    "lost_master_heartbeat": "lost_master_heartbeat",
    "non_finite": "non_finite",
    "disconnect": "disconnect",
    "limit": "limit",
    "kill_plant": "disconnect",
    "kill_hub": "disconnect",
}
# Kinds whose injection cycle is not known to the runtime: the latency is counted from the last
# cycle with complete feedback (telemetry `missed` = 0) before the detection, as in e2e_hub.rs.
FROM_LAST_GOOD = {"kill_plant", "kill_hub"}
# Kinds after which there is no plant to show the hold (it was killed, or exits with the hub).
NO_TRUTH = {"kill_plant", "kill_hub"}
EMCY_CODES = (0x2310, 0x3210, 0x4310, 0x5441, 0x7300, 0xFF00)

TELEMETRY_COLUMNS = (
    "cycle,t_s,phase,state,q1_rad,q2_rad,q3_rad,dq1_rad_s,dq2_rad_s,dq3_rad_s,q_ref1_rad,"
    "q_ref2_rad,q_ref3_rad,tau1_nm,tau2_nm,tau3_nm,x3_hat1_rad_s2,x3_hat2_rad_s2,x3_hat3_rad_s2,"
    "L1,L2,L3,sync_to_tpdo_us,period_error_us,compute_us,missed"
).split(",")
REPORT_KEYS = (
    "schema_version",
    "cycles",
    "total_cycles",
    "missed_cycles",
    "max_consecutive_missed",
    "foot_error_mm",
    "sync_to_tpdo_us",
    "compute_us",
    "bus_load_pct",
    "faults",
    "lockstep",
    "sync_offset",
    "outcome",
)
FAULT_KEYS = (
    "kind",
    "node",
    "injected_cycle",
    "detected_cycle",
    "safe_cycle",
    "reaction",
    "latency_cycles",
    "bound_cycles",
    "detail",
)
PANIC_MARKERS = ("panicked at", "RUST_BACKTRACE", "stack backtrace")


def log(msg: str) -> None:
    print(f"[soak {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


@dataclass
class Spec:
    """One run of the schedule. Cycles are the drives' SYNC count (plant cycles)."""

    index: int
    kind: str  # a key of KINDS, or "none"
    gait_s: float
    cycle: int = 0  # injection (or, for kills, the telemetry cycle after which to kill)
    node: int = 0  # 1-3 (drive kinds; 0 = every drive for a disconnect)
    joint: int = 0  # 1-3 (non_finite, limit)
    code: int = 0  # EMCY code of a drive fault
    limit: list[float] = field(default_factory=list)  # limit: [q_min or q_max, value, side]
    predicted: int = -1  # limit: telemetry cycle of the crossing
    long: bool = False


@dataclass
class Result:
    spec: Spec
    ok: bool = False
    failures: list[str] = field(default_factory=list)
    exit_code: int | None = None
    outcome: str | None = None
    report_kind: str | None = None
    latency: int | None = None
    bound: int | None = None
    excursion_mrad: float | None = None
    cycles: int = 0
    wall_s: float = 0.0
    rt_rss_kb: list[int] = field(default_factory=list)  # first, last sample in the cyclic phase
    rt_rss_series: list[list[float]] = field(default_factory=list)  # long run: [t_s, kB]


def proc_kb(pid: int, key: str) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def build() -> None:
    cmd = ["cargo", "build", "--release", "--quiet", "-p", "uwml_vcan"]
    cmd += ["-p", "uwml_firmware_sim", "-p", "uwml_rt", "--bins"]
    subprocess.run(cmd, cwd=ROOT, check=True)


# ---------------------------------------------------------------- the schedule


def limit_candidates(tel_q: list[list[float]], last: int) -> list[tuple[int, int, str, float]]:
    """(telemetry cycle, joint 1-3, side, limit value): cycles where a joint's measured position
    sets a new record (above every earlier value for `q_max`, below for `q_min`) by more than
    1e-5 rad; a limit half-way between the earlier record and that value is first crossed at
    exactly that cycle (lock-step repeats the trajectory bit for bit up to the crossing)."""
    out: list[tuple[int, int, str, float]] = []
    for j in range(3):
        hi = lo = tel_q[0][j]
        for c in range(1, min(last, len(tel_q))):
            q = tel_q[c][j]
            if q > hi + 1e-5:
                if c >= FIRST_FAULT_CYCLE:
                    out.append((c, j + 1, "q_max_rad", (hi + q) / 2))
                hi = q
            elif q < lo - 1e-5:
                if c >= FIRST_FAULT_CYCLE:
                    out.append((c, j + 1, "q_min_rad", (lo + q) / 2))
                lo = q
            hi, lo = max(hi, q), min(lo, q)
    return out


def fault_spec(
    rng: random.Random,
    index: int,
    kind: str,
    gait: tuple[float, float],
    baseline: list[list[float]],
) -> Spec:
    gait_s = round(rng.uniform(*gait), 3)
    end = FIRST_FAULT_CYCLE - 200 + APPROACH_SETTLE_CYCLES + int(gait_s * 1000)
    s = Spec(index=index, kind=kind, gait_s=gait_s)
    s.cycle = rng.randint(FIRST_FAULT_CYCLE, end)
    s.node = rng.randint(1, 3)
    s.joint = rng.randint(1, 3)
    if kind == "drive_fault":
        s.code = rng.choice(EMCY_CODES)
    if kind == "disconnect" and rng.random() < 0.5:
        s.node = 0  # every drive at once (otherwise one drive leaves the bus)
    if kind == "limit":
        cands = limit_candidates(baseline, end - 104)
        c, j, side, value = rng.choice(cands)
        s.joint, s.predicted, s.limit = j, c, [0.0 if side == "q_min_rad" else 1.0, value]
    return s


def make_schedule(
    rng: random.Random, per_kind: int, gait: tuple[float, float], baseline: list[list[float]]
) -> list[Spec]:
    kinds = [k for k in KINDS for _ in range(per_kind)]
    rng.shuffle(kinds)
    return [fault_spec(rng, i, k, gait, baseline) for i, k in enumerate(kinds)]


def expected_cycles(s: Spec) -> int:
    """Cyclic-phase cycles a run will have (for the schedule's length and the ETA)."""
    full = APPROACH_SETTLE_CYCLES + int(s.gait_s * 1000) + POST_STOP_CYCLES // 100
    if s.kind == "none":
        return full
    return min(full, max(0, s.cycle - 104)) + POST_STOP_CYCLES


# ---------------------------------------------------------------- one run


class Stack:
    """The long-lived hub (or a per-run one), with its stderr/stdout in files."""

    def __init__(self, out: Path, tag: str) -> None:
        self.dir = out
        self.sock = Path(f"/tmp/uwml_soak_{os.getpid()}_{tag}.sock")
        self.sock.unlink(missing_ok=True)
        self.err = open(out / f"hub_{tag}.err", "wb")
        self.outf = open(out / f"hub_{tag}.out", "wb")
        cmd = [str(REL / "uwml-vcan"), "--port", "0", "--unix", str(self.sock), "--quiet"]
        self.p = subprocess.Popen(cmd, stdout=self.outf, stderr=self.err)
        t0 = time.monotonic()
        while not self.sock.exists():
            if self.p.poll() is not None or time.monotonic() - t0 > 10:
                raise RuntimeError(f"uwml-vcan did not start ({out / f'hub_{tag}.err'})")
            time.sleep(0.01)

    def uri(self, channel: str) -> str:
        return f"socketcand://{self.sock}/{channel}"

    def stop(self) -> int | None:
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGTERM)
            try:
                self.p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        self.err.close()
        self.outf.close()
        self.sock.unlink(missing_ok=True)
        return self.p.returncode


def last_line(path: Path) -> str:
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            n = f.tell()
            f.seek(max(0, n - 2048))
            lines = f.read().decode(errors="replace").splitlines()
    except OSError:
        return ""
    return lines[-2] if len(lines) >= 2 else ""


def limit_config(run_dir: Path, s: Spec) -> Path:
    key = "q_max_rad" if s.limit[0] == 1.0 else "q_min_rad"
    text = CONFIG.read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith(key + " = "))
    vals = [float(v) for v in line.split("[")[1].split("]")[0].split(",")]
    vals[s.joint - 1] = s.limit[1]
    text = text.replace(line, f"{key} = [{', '.join(repr(v) for v in vals)}]")
    cfg = run_dir / "limit.toml"
    cfg.write_text(text)
    return cfg


def run_one(s: Spec, hub: Stack | None, out: Path, wait_ms: int) -> tuple[Result, dict[str, str]]:
    """Run `s`; returns the result (not yet checked) and the texts to check."""
    d = out / "runs" / f"{s.index:04d}_{s.kind}"
    d.mkdir(parents=True, exist_ok=True)
    res = Result(spec=s)
    own_hub = hub is None
    if hub is None:
        hub = Stack(d, "run")
    # A channel per run: past 1024 runs the hub folds the oldest closed channels' figures
    # (uwml_vcan::hub::MAX_CHANNELS) to make room, which a long soak exercises too.
    uri = hub.uri(f"soak{s.index}")
    plant = [str(REL / "uwml-plant"), "--bus", uri, "--lockstep", "--truth", str(d / "truth.csv")]
    plant += ["--scenario", "paper-experiment"]
    cfg = CONFIG
    rt_x: list[str] = []
    if s.kind == "drive_fault":
        plant += ["--fault", f"kind=drive_fault,node={s.node},cycle={s.cycle},code={s.code:#06x}"]
        rt_x += ["--expect-fault", f"drive_fault@{s.cycle}"]
    elif s.kind == "lost_feedback":
        plant += ["--fault", f"kind=drop_tpdo,node={s.node},cycle={s.cycle}"]
        rt_x += ["--expect-fault", f"lost_feedback@{s.cycle}"]
    elif s.kind == "lost_drive_heartbeat":
        plant += ["--fault", f"kind=stop_heartbeat,node={s.node},cycle={s.cycle}"]
        rt_x += ["--expect-fault", f"lost_drive_heartbeat@{s.cycle}"]
    elif s.kind == "lost_master_heartbeat":
        rt_x += ["--stop-master-heartbeat", str(s.cycle)]
    elif s.kind == "non_finite":
        rt_x += ["--inject-nan", f"{s.cycle}:{s.joint}"]
    elif s.kind == "disconnect":
        node = f",node={s.node}" if s.node else ""
        plant += ["--fault", f"kind=disconnect{node},cycle={s.cycle}"]
        rt_x += ["--expect-fault", f"disconnect@{s.cycle}"]
    elif s.kind == "limit":
        cfg = limit_config(d, s)
    files = {n: open(d / f"{n}.{x}", "wb") for n in ("plant", "rt") for x in ("out", "err")}
    pl = subprocess.Popen(plant, stdout=files["plant"], stderr=files["plant"])
    # The plant joins the hub before the master resets the nodes (the hub's join delay: 20 ms).
    time.sleep(0.15)
    rt = [str(REL / "uwml-rt"), "--config", str(cfg), "--bus", uri, "--lockstep"]
    rt += ["--duration", str(s.gait_s), "--report", str(d / "report.json")]
    rt += ["--telemetry", str(d / "telemetry.csv"), "--lockstep-wait-ms", str(wait_ms), *rt_x]
    t0 = time.monotonic()
    r = subprocess.Popen(rt, stdout=files["rt"], stderr=files["rt"])
    killed = False
    tel = d / "telemetry.csv"
    next_sample = 0.0
    limit_s = 600.0 + s.gait_s * 5
    while r.poll() is None:
        now = time.monotonic() - t0
        if now > limit_s:
            r.kill()
            res.failures.append(f"uwml-rt still running after {limit_s:.0f} s: killed")
            break
        if tel.exists() and tel.stat().st_size > 4096:
            kb = proc_kb(r.pid, "VmRSS")
            if kb is not None:
                if not res.rt_rss_kb:
                    res.rt_rss_kb = [kb, kb]
                res.rt_rss_kb[1] = kb
                if s.long and now >= next_sample:
                    res.rt_rss_series.append([round(now, 2), kb])
                    next_sample = now + 1.0
            if s.kind in FROM_LAST_GOOD and not killed:
                ln = last_line(tel)
                if ln and int(ln.split(",")[0]) + 104 >= s.cycle:
                    victim = pl if s.kind == "kill_plant" else hub.p
                    victim.send_signal(signal.SIGKILL)
                    killed = True
        time.sleep(0.005 if s.kind in FROM_LAST_GOOD else 0.02)
    r.wait()
    res.wall_s = time.monotonic() - t0
    res.exit_code = r.returncode
    if s.kind in FROM_LAST_GOOD and not killed:
        res.failures.append("the run ended before the kill")
    # The runtime is gone; the plant in lock-step waits for SYNC: stop it (it flushes its truth).
    if pl.poll() is None:
        pl.send_signal(signal.SIGTERM)
        try:
            pl.wait(timeout=20)
        except subprocess.TimeoutExpired:
            pl.kill()
            pl.wait()
            res.failures.append("uwml-plant did not stop on SIGTERM within 20 s")
    elif s.kind != "kill_plant" and pl.returncode not in (0,):
        res.failures.append(f"uwml-plant exit {pl.returncode}")
    hub_text = ""
    if own_hub:
        hub.stop()
        hub_text = (d / "hub_run.err").read_text(errors="replace")
    for f in files.values():
        f.close()
    texts = {
        "report": _read(d / "report.json"),
        "telemetry": _read(tel),
        "truth": "" if s.kind in NO_TRUTH else _read(d / "truth.csv"),
        "stderr": _read(d / "rt.err") + _read(d / "plant.err") + hub_text,
        "dir": str(d),
    }
    return res, texts


def _read(p: Path) -> str:
    try:
        return p.read_text(errors="replace")
    except OSError:
        return ""


# ---------------------------------------------------------------- the checks


def parse_telemetry(text: str, failures: list[str]) -> list[list[float]]:
    rows: list[list[float]] = []
    rd = csv.reader(io.StringIO(text))
    header = next(rd, None)
    if header != TELEMETRY_COLUMNS:
        failures.append(f"telemetry header {header}")
        return rows
    for i, row in enumerate(rd):
        if len(row) != len(TELEMETRY_COLUMNS):
            failures.append(f"telemetry row {i}: {len(row)} fields")
            return rows
        try:
            v = [float(x) for x in row]
        except ValueError:
            failures.append(f"telemetry row {i}: not a number: {row}")
            return rows
        if v[0] != i:
            failures.append(f"telemetry row {i}: cycle {v[0]} (not contiguous)")
            return rows
        rows.append(v)
    return rows


def excursion(truth: str, start: int, failures: list[str]) -> tuple[float, bool]:
    """Max true joint excursion [rad] over [start, start + 2000] plant cycles and whether all
    three brakes are engaged at the end of the truth file."""
    lines = truth.splitlines()
    rows = [ln.split(",") for ln in lines[1:]]
    win = [r for r in rows if len(r) == 21 and start <= int(r[0]) <= start + 2000]
    if len(win) < 1000:
        failures.append(f"truth has {len(win)} rows from the safe state (cycle {start}) on")
        return math.nan, False
    q0 = [float(win[0][2 + j]) for j in range(3)]
    dev = max(abs(float(r[2 + j]) - q0[j]) for r in win for j in range(3))
    last = rows[-1]
    return dev, len(last) == 21 and all(b == "1" for b in last[14:17])


def check_run(res: Result, texts: dict[str, str], max_exc_mrad: float) -> None:
    """Every check of the module docstring; appends to `res.failures`, sets `res.ok`."""
    s, fl = res.spec, res.failures
    want = KINDS.get(s.kind)
    for m in PANIC_MARKERS:
        if m in texts["stderr"]:
            fl.append(f"panic text on stderr: {m!r}")
    want_code = 0 if want is None else 3
    if res.exit_code != want_code:
        fl.append(f"uwml-rt exit {res.exit_code}, expected {want_code}")
    try:
        rep: dict[str, Any] = json.loads(texts["report"])
    except ValueError as e:
        fl.append(f"report JSON: {e}")
        res.ok = False
        return
    missing = [k for k in REPORT_KEYS if k not in rep]
    if missing:
        fl.append(f"report lacks {missing}")
        return
    res.outcome = rep["outcome"]
    res.cycles = int(rep["total_cycles"])
    off = int(rep["sync_offset"])
    rows = parse_telemetry(texts["telemetry"], fl)
    if len(rows) != res.cycles:
        fl.append(f"telemetry has {len(rows)} rows, report total_cycles {res.cycles}")
    faults = rep["faults"]
    if want is None:
        if res.outcome != "completed" or faults:
            fl.append(f"fault-free run: outcome {res.outcome}, faults {faults}")
        if rows and rows[-1][2] != 3:
            fl.append(f"fault-free run ends in phase {rows[-1][2]}")
        res.ok = not fl
        return
    if res.outcome != "fault" or not faults:
        fl.append(f"outcome {res.outcome}, faults {faults}")
        return
    f = faults[0]
    if any(k not in f for k in FAULT_KEYS):
        fl.append(f"fault entry lacks fields: {f}")
        return
    res.report_kind = f["kind"]
    if f["kind"] != want:
        fl.append(f"kind {f['kind']}, expected {want}")
    res.bound = f["bound_cycles"]
    if res.bound != BOUND[want]:
        fl.append(f"bound {res.bound} cycles, docs/deployment.md says {BOUND[want]}")
    detected = int(f["detected_cycle"])
    if s.kind in FROM_LAST_GOOD:
        good = [int(r[0]) for r in rows if r[-1] == 0 and int(r[0]) + off < detected]
        res.latency = detected - (max(good) + off) if good else None
    elif s.kind == "limit":
        res.latency = detected - (s.predicted + off)
        if f["detail"] != s.joint:
            fl.append(f"limit on joint {f['detail']}, expected {s.joint}")
    else:
        res.latency = f["latency_cycles"]
        if f["injected_cycle"] != s.cycle:
            fl.append(f"injected_cycle {f['injected_cycle']}, expected {s.cycle}")
        if detected < s.cycle:
            fl.append(f"detected at {detected}, before the injection at {s.cycle}")
    if res.latency is None or res.bound is None or not 0 <= res.latency <= res.bound:
        fl.append(f"latency {res.latency} cycles, bound {res.bound}")
    if s.kind == "drive_fault" and f["detail"] != s.code:
        fl.append(f"EMCY {f['detail']:#06x} in the report, injected {s.code:#06x}")
    if s.kind == "non_finite" and f["detail"] != s.joint:
        fl.append(f"non_finite on joint {f['detail']}, injected on {s.joint}")
    if f["reaction"] not in ("quick_stop", "none_reachable"):
        fl.append(f"reaction {f['reaction']}")
    if rows and rows[-1][3] not in (2, 3):
        fl.append(f"runtime ends in state {rows[-1][3]}, not stopping/safe")
    if s.kind not in NO_TRUTH:
        start = int(f["safe_cycle"] if f["safe_cycle"] is not None else detected)
        dev, braked = excursion(texts["truth"], start, fl)
        res.excursion_mrad = dev * 1e3
        if not braked:
            fl.append("brakes not all engaged at the end of the truth file")
        if not dev * 1e3 <= max_exc_mrad:
            fl.append(f"true joint excursion {dev * 1e3:.2f} mrad > {max_exc_mrad} mrad")
    res.ok = not fl


# ---------------------------------------------------------------- the summary


def summarize(results: list[Result]) -> list[dict[str, Any]]:
    table: list[dict[str, Any]] = []
    for kind in [*KINDS, "none"]:
        rs = [r for r in results if r.spec.kind == kind]
        if not rs:
            continue
        lat = [r.latency for r in rs if r.latency is not None]
        exc = [r.excursion_mrad for r in rs if r.excursion_mrad is not None]
        table.append(
            {
                "kind": kind,
                "report_kind": KINDS[kind] if kind in KINDS else "— (completed)",
                "count": len(rs),
                "detected": sum(1 for r in rs if KINDS.get(kind) and r.report_kind == KINDS[kind]),
                "passed": sum(1 for r in rs if r.ok),
                "worst_latency_cycles": max(lat) if lat else None,
                "bound_cycles": BOUND.get(KINDS.get(kind) or "", None),
                "worst_excursion_mrad": round(max(exc), 2) if exc else None,
                "exit_codes": sorted({r.exit_code for r in rs if r.exit_code is not None}),
                "cycles": sum(r.cycles for r in rs),
            }
        )
    return table


def markdown(table: list[dict[str, Any]]) -> str:
    head = "| fault kind | report `kind` | runs | detected | passed | worst latency [cycles] | bound | worst excursion [mrad] | exit codes | cycles |\n"
    head += "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n"

    def cell(v: Any) -> str:
        return "—" if v is None else str(v)

    for t in table:
        det = "—" if t["kind"] == "none" else str(t["detected"])
        head += (
            f"| {t['kind']} | {t['report_kind']} | {t['count']} | {det} | {t['passed']} | "
            f"{cell(t['worst_latency_cycles'])} | {cell(t['bound_cycles'])} | "
            f"{cell(t['worst_excursion_mrad'])} | {', '.join(map(str, t['exit_codes']))} | "
            f"{t['cycles']} |\n"
        )
    return head


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--cycles", type=int, help="total cyclic-phase cycles (default 10^6; --quick: no minimum)"
    )
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--per-kind", type=int, default=20, help="runs of each fault kind")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "soak")
    ap.add_argument("--json", type=Path, help="write the summary JSON here too")
    ap.add_argument("--md", type=Path, help="write the Markdown table here too")
    ap.add_argument("--quick", action="store_true", help="each kind once, short (make test)")
    ap.add_argument("--long-gait-s", type=float, default=100.0, help="the long run's gait [s]")
    ap.add_argument("--max-excursion-mrad", type=float, default=20.0)
    ap.add_argument("--lockstep-wait-ms", type=int, default=1000)
    ap.add_argument("--keep", action="store_true", help="keep every run's files")
    ap.add_argument("--no-build", action="store_true")
    a = ap.parse_args(argv)
    if a.cycles is None:
        a.cycles = 0 if a.quick else 1_000_000
    if not a.no_build:
        build()
    out: Path = a.out
    if (out / "runs").exists():
        shutil.rmtree(out / "runs")
    (out / "runs").mkdir(parents=True)
    rng = random.Random(a.seed)
    t_start = time.monotonic()
    hub = Stack(out, "soak")
    hub_rss: list[list[float]] = []
    results: list[Result] = []
    failed = 0

    def execute(s: Spec, total: int, target: int) -> str:
        """Run and check `s`; returns its telemetry text."""
        nonlocal failed
        use_hub = None if s.kind == "kill_hub" else hub
        res, texts = run_one(s, use_hub, out, a.lockstep_wait_ms)
        check_run(res, texts, a.max_excursion_mrad)
        results.append(res)
        kb, hwm = proc_kb(hub.p.pid, "VmRSS"), proc_kb(hub.p.pid, "VmHWM")
        if kb is not None and hwm is not None:
            hub_rss.append([len(results), kb, hwm])
        if res.ok and not a.keep:
            shutil.rmtree(texts["dir"], ignore_errors=True)
        if not res.ok:
            failed += 1
            log(f"FAILED run {s.index} {s.kind}: {'; '.join(res.failures)} ({texts['dir']})")
        cyc = sum(r.cycles for r in results)
        el = time.monotonic() - t_start
        eta = el / max(cyc, 1) * max(target - cyc, 0)
        log(
            f"run {len(results)}/{total} {s.kind:<22} exit {res.exit_code} latency "
            f"{res.latency}/{res.bound} exc {res.excursion_mrad if res.excursion_mrad is None else round(res.excursion_mrad, 2)} mrad "
            f"| cycles {cyc}/{target} | {failed} failed | ETA {eta / 60:.1f} min"
        )
        return texts["telemetry"]

    # 1. The baseline (fault-free, longest gait): its measured trajectory places the limit runs.
    gait = (0.5, 1.5) if a.quick else (1.0, 8.0)
    rows = parse_telemetry(execute(Spec(index=0, kind="none", gait_s=gait[1]), 0, a.cycles), [])
    baseline = [r[4:7] for r in rows]
    # 2. The schedule: every kind per_kind times (once in --quick), shuffled, then fault-free runs
    #    of random gait length until the cycle target is reached, then the long run.
    sched = make_schedule(rng, 1 if a.quick else a.per_kind, gait, baseline)
    for i, s in enumerate(sched):
        s.index = i + 1
    est = sum(expected_cycles(s) for s in sched) + results[0].cycles
    long_spec = None
    if not a.quick:
        long_spec = Spec(index=len(sched) + 1, kind="none", gait_s=a.long_gait_s, long=True)
        est += expected_cycles(long_spec)
    extra: list[Spec] = []
    while est < a.cycles:
        s = Spec(
            index=len(sched) + 2 + len(extra), kind="none", gait_s=round(rng.uniform(*gait), 3)
        )
        extra.append(s)
        est += expected_cycles(s)
    # Fault-free runs interleaved with the fault runs (each restarts the stack the same way).
    for s in extra:
        sched.insert(rng.randint(0, len(sched)), s)
    total = len(sched) + 1 + (1 if long_spec else 0)
    log(f"schedule: {total} runs, ~{est} cycles, seed {a.seed}")
    for s in sched:
        execute(s, total, a.cycles)
    long_res = None
    if long_spec:
        execute(long_spec, total, a.cycles)
        long_res = results[-1]
    while sum(r.cycles for r in results) < a.cycles:
        s = Spec(index=len(results) + 1, kind="none", gait_s=round(rng.uniform(*gait), 3))
        execute(s, total, a.cycles)
    hub_code = hub.stop()
    hub_err = _read(out / "hub_soak.err")
    hub_stats = _read(out / "hub_soak.out").strip()
    if any(m in hub_err for m in PANIC_MARKERS) or hub_code not in (0, -signal.SIGTERM):
        failed += 1
        log(f"FAILED: the long-lived hub exit {hub_code}: {hub_err[-500:]}")
    table = summarize(results)
    rt_growth = [r.rt_rss_kb[1] - r.rt_rss_kb[0] for r in results if len(r.rt_rss_kb) == 2]
    summary: dict[str, Any] = {
        "seed": a.seed,
        "quick": a.quick,
        "runs": len(results),
        "failed": failed,
        "total_cycles": sum(r.cycles for r in results),
        "wall_s": round(time.monotonic() - t_start, 1),
        "load_avg_end": os.getloadavg(),
        "transport": "socketcand over the hub's Unix-domain socket (uwml-vcan --unix), lock-step",
        "table": table,
        "hub_rss_kb": {
            "first_run": hub_rss[0][1] if hub_rss else None,
            "last_run": hub_rss[-1][1] if hub_rss else None,
            "growth": hub_rss[-1][1] - hub_rss[0][1] if hub_rss else None,
            "hwm": hub_rss[-1][2] if hub_rss else None,
            "runs_served": sum(1 for r in results if r.spec.kind != "kill_hub"),
            "series": hub_rss,
            "final_stats": hub_stats,
        },
        "rt_rss_kb": {
            "per_run_growth_max": max(rt_growth) if rt_growth else None,
            "per_run_growth_median": sorted(rt_growth)[len(rt_growth) // 2] if rt_growth else None,
            "long_run": None
            if long_res is None
            else {
                "gait_s": long_res.spec.gait_s,
                "cycles": long_res.cycles,
                "start": long_res.rt_rss_kb[0] if long_res.rt_rss_kb else None,
                "end": long_res.rt_rss_kb[1] if long_res.rt_rss_kb else None,
                "growth": long_res.rt_rss_kb[1] - long_res.rt_rss_kb[0]
                if long_res.rt_rss_kb
                else None,
                "series": long_res.rt_rss_series,
            },
        },
        "failures": [
            {"index": r.spec.index, "kind": r.spec.kind, "failures": r.failures}
            for r in results
            if not r.ok
        ],
        "schedule": [asdict(r.spec) | {"ok": r.ok, "latency": r.latency} for r in results],
    }
    md = markdown(table)
    print(md)
    h, rr = summary["hub_rss_kb"], summary["rt_rss_kb"]
    print(
        f"hub RSS: {h['first_run']} kB after the first run, {h['last_run']} kB after run "
        f"{len(results)} (growth {h['growth']} kB, high-water {h['hwm']} kB, {h['runs_served']} runs served)"
    )
    print(f"runtime RSS growth within a run: max {rr['per_run_growth_max']} kB")
    if rr["long_run"]:
        lr = rr["long_run"]
        print(
            f"long run ({lr['cycles']} cycles): RSS {lr['start']} -> {lr['end']} kB (growth {lr['growth']} kB)"
        )
    print(
        f"{summary['runs']} runs, {summary['total_cycles']} cycles, {failed} failed, {summary['wall_s']} s"
    )
    out.mkdir(parents=True, exist_ok=True)
    (out / "soak.json").write_text(json.dumps(summary, indent=1) + "\n")
    (out / "soak.md").write_text(md)
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(summary, indent=1) + "\n")
    if a.md:
        a.md.parent.mkdir(parents=True, exist_ok=True)
        a.md.write_text(md)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
