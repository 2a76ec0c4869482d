"""``uwml calibrate``: fit the twin's calibrated parameters to Table 7's SMC row only.

Protocol (docs/twin.md): the prior ``scenarios/twin.prior.toml`` fixes the model, every other
value, the calibrated parameters' bounds, the seeds, the number of starts, the tolerance and the
rejection rules. This command

1. checks that Table 6's SMC is stable on the prior over the declared ranges (the prior point,
   the 16 corners of the box and 8 Sobol points); if it is stable nowhere it stops, writes that
   evidence to the report and exits with status 3 — no ``scenarios/twin.toml`` is written;
2. fits the parameters (log space, bounds of the prior) to the 9 numbers of SMC's row — Me, μe,
   σe per axis, mean over the seeds — by Nelder–Mead (scipy) from ``starts`` Sobol starts;
   the cost is the sum of squared log ratios; rejected points (torque saturated more than
   ``max_saturated_fraction`` of the window, or a sustained limit cycle) cost 1e3 + their misfit;
3. reports the residual per number, an identifiability analysis (the Jacobian of the 9 log
   numbers in the log parameters at the best fit: its singular values and which parameters the
   numbers determine), every start that fits within ``tolerance``, the seeds and the command line,
   and writes ``scenarios/twin.toml``.

The rollouts run in the Rust program ``twin_eval`` (``cargo build --release -p uwml_sim
--example twin_eval``; override with ``UWML_TWIN_EVAL``). Reproducible: Sobol starts with a
fixed scrambling seed, deterministic rollouts.

Runnable without the extension module: ``python python/uwml/commands/calibrate.py``.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:
    from ..cli import Command, Configure

# A reply of ``twin_eval`` (JSON) and a parsed TOML table.
Reply = dict[str, Any]
Table = dict[str, Any]
# A progress wrapper over an iterable (tqdm's signature: the iterable, then keywords like desc).
Progress = Callable[..., Iterable[Any]]
_T = TypeVar("_T")


def cli_command() -> Callable[[str, str], Callable[[Configure], Configure]] | None:
    """``uwml.cli.command`` inside the package; None when run as a script (nothing to register)."""
    try:
        from ..cli import command
    except ImportError:  # run as a script: no parent package
        return None
    return command


command = cli_command()

ROOT = Path(__file__).resolve().parents[3]
PRIOR = ROOT / "scenarios" / "twin.prior.toml"
OUT = ROOT / "scenarios" / "twin.toml"
TABLE7 = ROOT / "docs" / "data" / "table7.csv"
AXES: tuple[str, ...] = ("x", "y", "z")
KINDS: tuple[str, ...] = ("me", "mu", "sigma")


def load_table7(path: Path = TABLE7) -> dict[str, dict[str, list[float]]]:
    """``{controller: {"me"|"mu"|"sigma": [x, y, z]}}`` in mm."""
    rows: dict[str, dict[str, list[float]]] = {}
    with open(path) as f:
        lines = [ln for ln in f if not ln.startswith("#")]
    for r in csv.DictReader(lines):
        d = rows.setdefault(r["controller"], {k: [0.0] * 3 for k in KINDS})
        i = AXES.index(r["axis"])
        d["me"][i] = float(r["me_mm"])
        d["mu"][i] = float(r["mu_e_mm"])
        d["sigma"][i] = float(r["sigma_e_mm"])
    return rows


def nine(d: Mapping[str, Sequence[float]]) -> list[float]:
    """The 9 numbers in the order Me x y z, μe x y z, σe x y z."""
    return [float(v) for k in KINDS for v in d[k]]


def _toml() -> ModuleType:
    """The TOML reader: ``tomllib`` (Python 3.11+) or its backport ``tomli`` (the same API)."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10: the `tomli` backport
        import tomli as tomllib
    reader: ModuleType = tomllib
    return reader


def read_prior(path: Path = PRIOR) -> Table:
    """The twin file at ``path`` as nested tables."""
    with open(path, "rb") as f:
        prior: Table = _toml().load(f)
    return prior


def calibrated_params(prior: Table) -> list[tuple[str, float, float]]:
    """``[(section.key, lower, upper)]`` of the prior's [calibration] section."""
    out: list[tuple[str, float, float]] = []
    for sec, table in prior["calibration"].items():
        if isinstance(table, dict):
            for key, (lo, hi) in table.items():
                out.append((f"{sec}.{key}", float(lo), float(hi)))
    if not 1 <= len(out) <= 4:
        raise SystemExit(f"{PRIOR}: [calibration] must name 1 to 4 parameters, found {len(out)}")
    return out


class TwinEval:
    """A pool of ``twin_eval`` processes on one twin file (requests are lines, replies JSON)."""

    def __init__(self, twin_file: Path, jobs: int = 1) -> None:
        exe = self.exe()
        self.procs = [
            subprocess.Popen(
                [exe, str(twin_file)],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                text=True,
                bufsize=1,
            )
            for _ in range(max(1, jobs))
        ]
        self.calls = 0

    @staticmethod
    def exe() -> str:
        """The ``twin_eval`` program (``UWML_TWIN_EVAL`` or the release build)."""
        exe = os.environ.get("UWML_TWIN_EVAL") or str(
            ROOT / "target" / "release" / "examples" / "twin_eval"
        )
        if not Path(exe).exists():
            raise SystemExit(
                f"{exe} not found: build it with `cargo build --release -p uwml_sim --example twin_eval`"
            )
        return exe

    @staticmethod
    def effects() -> list[str]:
        """The twin's effect switches (``effects.NAME``), in the ablation's order, from the twin."""
        out = subprocess.run(
            [TwinEval.exe(), "--list-effects"], capture_output=True, text=True, check=True
        ).stdout
        names = json.loads(out)
        assert isinstance(names, list) and all(isinstance(n, str) for n in names)
        return names

    def run_many(self, requests: list[str]) -> list[Reply]:
        out: list[Reply | None] = [None] * len(requests)
        for start in range(0, len(requests), len(self.procs)):
            batch = requests[start : start + len(self.procs)]
            for p, r in zip(self.procs, batch, strict=False):
                assert p.stdin is not None
                p.stdin.write(r + "\n")
                p.stdin.flush()
            for i, p in enumerate(self.procs[: len(batch)]):
                assert p.stdout is not None
                line = p.stdout.readline()
                if not line:
                    raise SystemExit(f"twin_eval exited (request {batch[i]!r})")
                out[start + i] = json.loads(line)
        self.calls += len(requests)
        return [o for o in out if o is not None]

    def close(self) -> None:
        for p in self.procs:
            if p.stdin:
                p.stdin.close()
            p.wait()


def request(controller: str, seed: int, values: dict[str, float]) -> str:
    return " ".join([controller, str(seed)] + [f"{k}={v!r}" for k, v in values.items()])


def verdict(reply: Reply, rules: Table, quantum: float) -> tuple[bool, str]:
    """(accepted, reason) by the prior's rejection rules."""
    if "error" in reply:
        return False, "error: " + reply["error"]
    if reply["sat"] > rules["max_saturated_fraction"]:
        return False, f"torque saturated {100 * reply['sat']:.1f} % of the window"
    for j in range(3):
        if reply["hf_ratio"][j] > rules["max_hf_ratio"] and reply["hf_rms"][j] > 3 * quantum:
            return False, f"limit cycle on joint {j + 1} (hf ratio {reply['hf_ratio'][j]:.2f})"
    return True, "ok"


def mean_over_seeds(
    ev: TwinEval, controller: str, seeds: Sequence[int], values: dict[str, float]
) -> Reply:
    replies = ev.run_many([request(controller, s, values) for s in seeds])
    bad = [r for r in replies if "error" in r]
    if bad:
        return bad[0]
    m: Reply = {k: [sum(r[k][i] for r in replies) / len(replies) for i in range(3)] for k in KINDS}
    m["sat"] = max(r["sat"] for r in replies)
    m["hf_ratio"] = [max(r["hf_ratio"][i] for r in replies) for i in range(3)]
    m["hf_rms"] = [max(r["hf_rms"][i] for r in replies) for i in range(3)]
    m["per_seed"] = [nine(r) for r in replies]
    m["tau_peak"] = [max(r["tau_peak"][i] for r in replies) for i in range(3)]
    return m


class Problem:
    def __init__(
        self,
        prior: Table,
        params: list[tuple[str, float, float]],
        target: list[float],
        ev: TwinEval,
        seeds: Sequence[int],
    ) -> None:
        self.prior, self.params, self.target, self.ev, self.seeds = (
            prior,
            params,
            target,
            ev,
            list(seeds),
        )
        self.rules: Table = prior["calibration"]
        self.log_lo = [math.log(lo) for _, lo, _ in params]
        self.log_hi = [math.log(hi) for _, _, hi in params]
        self.cache: dict[tuple[float, ...], tuple[float, Reply]] = {}

    def values(self, u: Sequence[float]) -> dict[str, float]:
        u = [min(1.0, max(0.0, x)) for x in u]
        return {
            name: math.exp(lo + x * (hi - lo))
            for (name, _, _), x, lo, hi in zip(
                self.params, u, self.log_lo, self.log_hi, strict=False
            )
        }

    def quantum(self, values: dict[str, float]) -> float:
        return float(
            values.get("sensor.position_quantum_rad", self.prior["sensor"]["position_quantum_rad"])
        )

    def evaluate(self, u: Sequence[float]) -> tuple[float, Reply]:
        key = tuple(round(min(1.0, max(0.0, x)), 12) for x in u)
        if key in self.cache:
            return self.cache[key]
        vals = self.values(u)
        m = mean_over_seeds(self.ev, "smc", self.seeds, vals)
        ok, why = verdict(m, self.rules, self.quantum(vals))
        if "error" in m:
            cost = 1e6
        else:
            model = nine(m)
            cost = sum(
                math.log(max(a, 1e-9) / b) ** 2 for a, b in zip(model, self.target, strict=False)
            )
            if not ok:
                cost += 1e3
        m["accepted"], m["reason"], m["values"] = ok, why, vals
        self.cache[key] = (cost, m)
        return cost, m


def stability_check(pb: Problem, progress: Progress) -> list[Reply]:
    """SMC (seed 1) at the prior point, the box corners and 8 Sobol points."""
    from scipy.stats import qmc

    n = len(pb.params)
    prior_u: list[float] = []
    for name, lo, hi in pb.params:
        sec, key = name.split(".")
        v = float(pb.prior[sec][key])
        prior_u.append((math.log(v) - math.log(lo)) / (math.log(hi) - math.log(lo)))
    points = [prior_u] + [list(c) for c in itertools.product([0.0, 1.0], repeat=n)]
    points += [list(x) for x in qmc.Sobol(n, scramble=True, seed=1).random(8)]
    rows: list[Reply] = []
    for u in progress(points, desc="stability (SMC, Table 6)"):
        vals = pb.values(u)
        r = pb.ev.run_many([request("smc", 1, vals)])[0]
        ok, why = verdict(r, pb.rules, pb.quantum(vals))
        rows.append({"values": vals, "stable": ok, "reason": why, "reply": r})
    return rows


def identifiability(pb: Problem, u_best: Sequence[float]) -> Reply:
    """Jacobian of the 9 log numbers in the log parameters (central differences, ±5 %)."""
    import numpy as np

    base = pb.values(u_best)
    cols: list[list[float]] = []
    for i, (_name, lo, hi) in enumerate(pb.params):
        span = math.log(hi) - math.log(lo)
        du = math.log(1.05) / span
        up = list(u_best)
        dn = list(u_best)
        up[i] = u_best[i] + du
        dn[i] = u_best[i] - du
        mu = pb.evaluate(up)[1]
        md = pb.evaluate(dn)[1]
        if "error" in mu or "error" in md:
            cols.append([float("nan")] * 9)
            continue
        cols.append(
            [
                (math.log(a) - math.log(b)) / (2 * math.log(1.05))
                for a, b in zip(nine(mu), nine(md), strict=False)
            ]
        )
    J = np.array(cols).T  # 9 x n: d log(number) / d log(param)
    if not np.all(np.isfinite(J)):
        return {"jacobian": J.tolist(), "note": "not finite near the best fit"}
    s = np.linalg.svd(J, compute_uv=False)
    # With ±15 % read as one standard deviation per number, the 1-sigma relative uncertainty of
    # each log parameter from the Gauss–Newton covariance 0.15² (JᵀJ)⁻¹.
    try:
        cov = 0.15**2 * np.linalg.inv(J.T @ J)
        sd = np.sqrt(np.diag(cov)).tolist()
    except np.linalg.LinAlgError:
        sd = [float("inf")] * len(pb.params)
    return {
        "params": [p[0] for p in pb.params],
        "base": base,
        "jacobian": J.tolist(),
        "singular_values": s.tolist(),
        "log_sd": sd,
        "determined": [bool(x < math.log(2.0)) for x in sd],
    }


def write_twin(prior_text: str, values: dict[str, float], fit: Table, path: Path) -> None:
    """The prior with the fitted values substituted and the [fit] record appended."""
    lines_in = prior_text.splitlines()
    section = ""
    done: set[str] = set()
    for i, line in enumerate(lines_in):
        bare = line.split("#", 1)[0].strip()
        if bare.startswith("[") and bare.endswith("]"):
            section = bare[1:-1].strip()
            continue
        if "=" not in bare or section == "calibration":
            continue
        key = bare.split("=", 1)[0].strip()
        name = f"{section}.{key}"
        if name in values and name not in done:
            lines_in[i] = f"{key} = {values[name]:.6g}"
            done.add(name)
    missing = set(values) - done
    if missing:
        raise SystemExit(f"{PRIOR}: cannot substitute {sorted(missing)}")
    text = "\n".join(lines_in) + "\n"
    head = (
        "# The digital twin of the paper's test rig: CALIBRATED (written by `uwml calibrate`; do not\n"
        "# edit by hand). It is scenarios/twin.prior.toml with the parameters of [calibration]\n"
        "# replaced by their fitted values; the fit's record is the [fit] section at the end.\n#\n"
    )
    lines = ["", "[fit]"]
    for k, v in fit.items():
        lines.append(f"# {k}: {v}")
    path.write_text(head + text + "\n".join(lines) + "\n")


def _no_progress(it: Iterable[_T], **_: object) -> Iterable[_T]:
    """The iterable itself (tqdm absent)."""
    return it


def run(args: argparse.Namespace) -> int:
    from scipy.optimize import minimize
    from scipy.stats import qmc

    progress: Progress = _no_progress
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        pass
    else:
        progress = tqdm

    prior_path = Path(args.prior)
    prior_text = prior_path.read_text()
    prior = read_prior(prior_path)
    params = calibrated_params(prior)
    rules = prior["calibration"]
    seeds = [int(s) for s in rules["seeds"]]
    starts = args.starts if args.starts is not None else int(rules["starts"])
    table7 = load_table7()
    target = nine(table7["smc"])
    ev = TwinEval(prior_path, jobs=args.jobs)
    pb = Problem(prior, params, target, ev, seeds)
    report: Reply = {
        "command": " ".join(["uwml calibrate"] + list(getattr(args, "argv", sys.argv[2:]))),
        "seeds": seeds,
        "params": params,
    }
    t0 = time.time()

    rows = stability_check(pb, progress)
    report["stability"] = [
        {
            "values": r["values"],
            "stable": r["stable"],
            "reason": r["reason"],
            "mu": r["reply"].get("mu"),
            "sat": r["reply"].get("sat"),
            "tau_peak": r["reply"].get("tau_peak"),
        }
        for r in rows
    ]
    n_ok = sum(r["stable"] for r in rows)
    print(f"stability of Table 6's SMC on the prior: {n_ok} of {len(rows)} points stable")
    for r in rows:
        v = ", ".join(f"{k.split('.')[1]}={x:.3g}" for k, x in r["values"].items())
        mu = r["reply"].get("mu")
        mu_s = "" if mu is None else " mu_e=[" + ", ".join(f"{x:.2f}" for x in mu) + "] mm"
        print(f"  {'stable  ' if r['stable'] else 'UNSTABLE'} {v}: {r['reason']}{mu_s}")
    report_path = Path(args.report)
    report_path.parent.mkdir(parents=True, exist_ok=True)
    if n_ok == 0 and not args.force:
        report["result"] = (
            "stopped: Table 6's SMC is stable nowhere on the prior over the declared ranges"
        )
        report["secs"] = time.time() - t0
        report_path.write_text(json.dumps(report, indent=1))
        print(report["result"] + f"; evidence in {report_path}; no {OUT.name} written")
        ev.close()
        return 3

    sob = qmc.Sobol(len(params), scramble=True, seed=0).random(starts)
    fits: list[Reply] = []
    for i, u0 in enumerate(progress(list(sob), desc=f"fit ({starts} starts x {len(seeds)} seeds)")):
        res = minimize(
            lambda u: pb.evaluate(u)[0],
            u0,
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * len(params),
            options={"maxfev": args.maxfev, "xatol": 1e-3, "fatol": 1e-4, "initial_simplex": None},
        )
        cost, m = pb.evaluate(res.x)
        model = nine(m) if "error" not in m else [float("nan")] * 9
        rel = [a / b - 1.0 for a, b in zip(model, target, strict=False)]
        fits.append(
            {
                "start": i,
                "u": list(map(float, res.x)),
                "values": m["values"],
                "cost": cost,
                "accepted": m["accepted"],
                "reason": m["reason"],
                "model": model,
                "rel": rel,
                "per_seed": m.get("per_seed"),
                "within_tolerance": bool(
                    m["accepted"] and all(abs(x) <= rules["tolerance"] for x in rel)
                ),
            }
        )
    fits.sort(key=lambda f: f["cost"])
    best = fits[0]
    report["fits"] = fits
    ident: Reply = (
        identifiability(pb, best["u"]) if best["accepted"] else {"note": "best fit rejected"}
    )
    report["identifiability"] = ident
    report["evaluations"] = ev.calls
    report["secs"] = time.time() - t0
    names = [f"{k} {a}" for k in ("Me", "mu_e", "sigma_e") for a in AXES]
    print(f"best fit (start {best['start']}, cost {best['cost']:.4g}, {best['reason']}):")
    for k, v in best["values"].items():
        print(f"  {k} = {v:.6g}")
    for n, m, t, r in zip(names, best["model"], target, best["rel"], strict=False):
        print(f"  {n:12s} twin {m:8.3f}  Table 7 {t:8.3f}  residual {100 * r:+6.1f} %")
    ok = [f for f in fits if f["within_tolerance"]]
    print(f"{len(ok)} of {len(fits)} starts fit SMC within ±{100 * rules['tolerance']:.0f} %")
    fit = {
        "command": report["command"],
        "seeds": seeds,
        "starts": starts,
        "optimiser": f"scipy Nelder-Mead in log space, maxfev {args.maxfev} per start, Sobol starts (seed 0)",
        "best_start": best["start"],
        "best_cost": round(best["cost"], 6),
        "best_accepted": best["accepted"],
        "residuals_pct": {n: round(100 * r, 2) for n, r in zip(names, best["rel"], strict=False)},
        "identifiability_singular_values": [round(x, 4) for x in ident.get("singular_values", [])],
        "identifiability_log_sd": dict(
            zip(
                ident.get("params", []),
                [round(x, 3) for x in ident.get("log_sd", [])],
                strict=False,
            )
        ),
        "within_tolerance_starts": json.dumps(
            {f["start"]: {k: float(f"{v:.6g}") for k, v in f["values"].items()} for f in ok}
        ),
        "evaluations": ev.calls,
        "wall_s": round(report["secs"], 1),
    }
    write_twin(prior_text, best["values"], fit, Path(args.out))
    report_path.write_text(json.dumps(report, indent=1))
    print(f"wrote {args.out} and {report_path}")
    ev.close()
    return 0 if best["accepted"] else 4


def configure(p: argparse.ArgumentParser) -> Command:
    p.add_argument("--prior", default=str(PRIOR), help="the prior twin file (default %(default)s)")
    p.add_argument(
        "--out", default=str(OUT), help="where to write the calibrated twin (default %(default)s)"
    )
    p.add_argument(
        "--report",
        default=str(ROOT / "build" / "twin" / "calibrate.json"),
        help="JSON report (default %(default)s)",
    )
    p.add_argument(
        "--starts",
        type=int,
        default=None,
        help="override the prior's number of starts (short checks only)",
    )
    p.add_argument(
        "--maxfev", type=int, default=40, help="evaluations per start (default %(default)s)"
    )
    p.add_argument("--jobs", type=int, default=1, help="twin_eval processes (default %(default)s)")
    p.add_argument(
        "--force",
        action="store_true",
        help="fit even if the stability check fails everywhere (exploration only)",
    )
    return run


if command is not None:
    command("calibrate", "fit the digital twin to Table 7's SMC row (writes scenarios/twin.toml)")(
        configure
    )


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(
        prog="uwml calibrate", description=(__doc__ or "").partition("\n")[0]
    )
    run_fn = configure(p)
    args = p.parse_args(argv)
    args.argv = argv
    return run_fn(args)


if __name__ == "__main__":
    sys.exit(main())
