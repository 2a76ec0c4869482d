"""``uwml tune``: robust gain tuning — an Optuna study over a controller's gains, each trial
scored on a batch of perturbed models of a scenario, certified by the validator of Theorem 2
and written as a gains file that ``uwml rt`` and ``uwml demo --gains`` run (docs/tuning.md).

Each trial evaluates its gains on the same ``--perturbations`` runs (``perturb=True``, seeds
``0..P-1`` offset by ``--seed``), in one ``simulate_batch`` over every core (GIL released) or
split across a Ray cluster's nodes (``--ray``), the results gathered in perturbation order so
the sampler sees the same history either way. The objective is the mean, the 95th percentile
or the CVaR (mean of the worst 10 %) over runs of the max-over-axes μe [mm]; the constraints
(feasible when ≤ 0) are every Theorem-2 condition of ``validate_gains``, the torque budget
(saturated at most 1 % of the time in every run) and the chattering budget (mean RMS of Δτ per
period at most Table 6's on the same runs).
"""

from __future__ import annotations

import argparse
import json
import math
import socket
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..cli import Command, command

if TYPE_CHECKING:
    pass

#: The runtime's controller names (``kind``) -> the parameter class and its default gains.
CONTROLLERS = ("astsmc-eso", "smc-eso", "smc", "afsmc")
OBJECTIVES = ("mean", "p95", "cvar")
SAMPLERS = ("tpe", "random", "nsga2", "gp")
#: Torque budget: share of steps with a saturated command, per run.
TORQUE_BUDGET = 0.01
#: CVaR level: the mean of the worst (1 - CVAR_ALPHA) share of runs.
CVAR_ALPHA = 0.9
#: Default search range of each gain: Table 6's value times [1/DEFAULT_SPAN, DEFAULT_SPAN],
#: log scale. Wider ranges mostly find unstable gains (Table 6's basin is narrow on the rig).
DEFAULT_SPAN = 2.0
#: The gains searched by default (the rest stay at Table 6): the sliding surface, the reaching
#: law's (A17)/(35) gains and the observer bandwidth. `--gains` widens or narrows the set.
DEFAULT_GAINS = {
    "astsmc-eso": ["omega0", "lambda1", "k10", "k20", "alpha0", "beta0", "a"],
}
#: A diverged or failed run's objective (μe [mm]): far above any real run, finite so the
#: sampler can still rank it.
FAILED_MU_MM = 1e4
#: Held-out seeds start here (never used by a study: tuning seeds are seed*P .. seed*P+P-1).
HELDOUT_SEED0 = 1_000_000_007


class TuneError(Exception):
    """A user error of ``uwml tune`` (printed without a traceback)."""


def _require(module: str, extra: str) -> Any:
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise TuneError(
            f"uwml tune needs {module}: pip install 'uwml[{extra}]' (or pip install {module})"
        ) from None


def params_class(controller: str) -> Any:
    """The parameter class of a runtime controller name (``astsmc-eso``, ...)."""
    import uwml

    classes = {
        "astsmc-eso": uwml.AstSmcEsoParams,
        "smc-eso": uwml.SmcEsoParams,
        "smc": uwml.SmcParams,
        "afsmc": uwml.AfsmcParams,
    }
    if controller not in classes:
        raise TuneError(
            f"--controller {controller!r}: unknown controller; allowed: {', '.join(CONTROLLERS)}"
        )
    return classes[controller]


# --- Search space -------------------------------------------------------------------------


@dataclass(frozen=True)
class Dim:
    """One searched number: gain ``gain`` of joint ``joint`` (None for a scalar gain), log scale
    in [low, high]. ``mode`` "value" searches the gain itself; ASTSMC-ESO's k20 and a are
    searched relative to their Theorem-2 bounds instead (docs/tuning.md): "a17_margin" is
    k20 / (A17's bound on k20), "a_fraction" is a · β0, so (A17) and a < 1/β0 (35) hold wherever
    the margin exceeds 1 and the fraction stays below 1."""

    gain: str
    joint: int | None
    low: float
    high: float
    mode: str = "value"

    @property
    def name(self) -> str:
        g = {"value": self.gain, "a17_margin": "k20_margin", "a_fraction": "a_fraction"}[self.mode]
        return g if self.joint is None else f"{g}_{self.joint + 1}"


#: ASTSMC-ESO's relative dimensions: (gain, mode, default bounds).
RELATIVE = {"k20": ("a17_margin", (1.01, 10.0)), "a": ("a_fraction", (0.3, 0.99))}
#: Lower limits of Theorem 2 on α0 (> 5^¼) and β0 (> 1), with a margin, applied to the bounds.
STRICT_LOWER = {"alpha0": 1.5, "beta0": 1.05}


def a17_bound(alpha0: np.ndarray, beta0: np.ndarray, k10: np.ndarray) -> np.ndarray:
    """(A17)'s lower bound on k20 (docs/control.md): k10² (8 β0 + 22 + 9 α0²) / (4 (β0 − 1))."""
    return np.asarray(k10**2 * (8 * beta0 + 22 + 9 * alpha0**2) / (4 * (beta0 - 1)), dtype=float)


def search_space(
    base: Any,
    gains: Sequence[str] | None,
    bounds: dict[str, tuple[float, float]],
    relative: bool = True,
) -> list[Dim]:
    """The dimensions: each listed gain (default: every gain), per joint, log scale, within
    ``bounds[gain]`` (absolute) or Table 6's value × [1/2, 2]. For ASTSMC-ESO (``relative``)
    k20 and a are searched relative to their Theorem-2 bounds (names ``k20_margin``,
    ``a_fraction`` in ``bounds``), and α0, β0 stay above Theorem 2's lower limits."""
    fields = list(base.gain_fields())
    rel = relative and "k20" in fields and "beta0" in fields
    names = fields + (["k20_margin", "a_fraction"] if rel else [])
    chosen = list(gains) if gains else fields
    for g in chosen:
        if g not in fields:
            raise TuneError(
                f"--gains: {g!r} is not a gain of this controller; gains: {', '.join(fields)}"
            )
    for g, (lo, hi) in bounds.items():
        if g not in names:
            raise TuneError(
                f"--bound {g}: not a gain of this controller; allowed: {', '.join(names)}"
            )
        if rel and g in RELATIVE:
            raise TuneError(
                f"--bound {g}: {g} is searched relative to its Theorem-2 bound; give "
                f"--bound {'k20_margin' if g == 'k20' else 'a_fraction'}=LOW:HIGH"
            )
        if not (math.isfinite(lo) and math.isfinite(hi) and lo > 0):
            raise TuneError(f"--bound {g}={lo}:{hi}: bounds must be finite and > 0 (log scale)")
        if lo >= hi:
            raise TuneError(f"--bound {g}={lo}:{hi}: inverted bounds (low must be below high)")
    dims: list[Dim] = []
    for g in chosen:
        value = np.atleast_1d(np.asarray(getattr(base, g), dtype=float))
        for j, v in enumerate(value):
            joint = None if value.size == 1 else j
            if rel and g in RELATIVE:
                mode, default = RELATIVE[g]
                key = "k20_margin" if g == "k20" else "a_fraction"
                lo, hi = bounds.get(key, default)
                dims.append(Dim(g, joint, float(lo), float(hi), mode))
                continue
            if g in bounds:
                lo, hi = bounds[g]
            elif v > 0:
                lo, hi = v / DEFAULT_SPAN, v * DEFAULT_SPAN
            else:
                # A zero default (e.g. delta0 = 0) has no log-scale neighbourhood.
                continue
            if rel and g in STRICT_LOWER:
                lo = max(lo, STRICT_LOWER[g])
                if lo >= hi:
                    raise TuneError(
                        f"--bound {g}: the range must reach above {STRICT_LOWER[g]} (Theorem 2)"
                    )
            dims.append(Dim(g, joint, float(lo), float(hi)))
    if not dims:
        raise TuneError("nothing to tune: every chosen gain is 0 in Table 6 (give --bound)")
    return dims


def params_from(base: Any, dims: Sequence[Dim], values: dict[str, float]) -> Any:
    """``base`` with the dimensions' values (a ValueError for values the core refuses)."""
    changes: dict[str, Any] = {}

    def cur(g: str) -> Any:
        if g not in changes:
            v = getattr(base, g)
            changes[g] = float(v) if np.ndim(v) == 0 else list(np.asarray(v, dtype=float))
        return changes[g]

    for d in dims:
        if d.mode != "value":
            continue
        if d.joint is None:
            changes[d.gain] = values[d.name]
        else:
            cur(d.gain)[d.joint] = values[d.name]
    for d in dims:
        if d.mode == "value":
            continue
        j = d.joint if d.joint is not None else 0
        al, be, k1 = (float(np.atleast_1d(cur(g))[j]) for g in ("alpha0", "beta0", "k10"))
        if d.mode == "a17_margin":
            bound = float(a17_bound(np.array(al), np.array(be), np.array(k1)))
            cur("k20")[j] = values[d.name] * bound
        else:
            cur("a")[j] = values[d.name] / be
    return base.replace(**changes)


def dim_value(p: Any, d: Dim) -> float:
    """The value of dimension ``d`` at the parameters ``p`` (Table 6's starting point)."""

    def at(g: str) -> float:
        v = np.atleast_1d(np.asarray(getattr(p, g), dtype=float))
        return float(v[0 if d.joint is None else d.joint])

    if d.mode == "a17_margin":
        b = float(a17_bound(np.array(at("alpha0")), np.array(at("beta0")), np.array(at("k10"))))
        return at("k20") / b
    if d.mode == "a_fraction":
        return at("a") * at("beta0")
    return at(d.gain)


# --- Evaluation ----------------------------------------------------------------------------


@dataclass
class Stats:
    """Per-run figures of one batch, in run order."""

    mu: np.ndarray  # max over axes of μe [mm]; NaN for a failed run
    sat: np.ndarray  # share of steps with a saturated command
    chat: np.ndarray  # RMS of Δτ per period [N·m]
    errors: list[str | None]

    @property
    def failed(self) -> int:
        return sum(e is not None for e in self.errors)


def run_batch(
    runs: list[dict[str, Any]], threads: int | None = None, progress: bool = False
) -> list[tuple[float, float, float, str | None]]:
    """(max-axis μe [mm], saturated share, chattering RMS [N·m], error) per run, in order —
    the unit of work of a trial, also what a Ray worker runs. A failed run gives NaNs and its
    error (``on_error="nan"``): one diverging perturbation does not lose the batch."""
    import uwml

    results = uwml.simulate_batch(
        runs, record=False, progress=progress, threads=threads, on_error="nan"
    )
    out: list[tuple[float, float, float, str | None]] = []
    for r in results:
        if r.error is not None:
            out.append((math.nan, math.nan, math.nan, r.error))
            continue
        mu = float(np.max(r.metrics()["mu_e"]))
        sat = float(r.tau_saturated_fraction)
        chat = float(r.chattering_rms)
        if not math.isfinite(mu):
            out.append((math.nan, math.nan, math.nan, "non-finite μe"))
        else:
            out.append((mu, sat, chat, None))
    return out


def uncertainty_of(scenario: str) -> dict[str, Any] | None:
    """What the scenario's ``[uncertainty]`` table declares (``uwml.scenario_uncertainty``), or
    None when this build cannot say (then ``perturb=True`` runs differ by their noise only)."""
    import uwml

    f = getattr(uwml, "scenario_uncertainty", None)
    if f is None:
        return None
    return dict(f(scenario))


class Pool:
    """Where a trial's batch runs: this machine's cores, or a Ray cluster split into one chunk
    per CPU, gathered in run order."""

    def __init__(self, ray_address: str | None = None, threads: int | None = None) -> None:
        self.threads = threads
        self.ray: Any = None
        self._remote: Any = None
        self.chunks = 1
        if ray_address is not None:
            self._connect(ray_address)

    def _connect(self, address: str) -> None:
        ray = _require("ray", "ray")
        if address != "auto":
            _check_reachable(address)
        try:
            ray.init(address=address, logging_level="ERROR", log_to_driver=False)
        except ConnectionError as e:
            raise TuneError(f"--ray {address}: cannot connect to the Ray cluster: {e}") from None
        self.ray = ray
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.chunks = max(1, cpus)
        self._remote = ray.remote(num_cpus=1)(_ray_chunk)

    def evaluate(self, runs: list[dict[str, Any]], progress: bool = False) -> Stats:
        if self.ray is None:
            rows = run_batch(runs, self.threads, progress)
        else:
            n = len(runs)
            k = min(self.chunks, n) or 1
            bounds = [round(i * n / k) for i in range(k + 1)]
            refs = [
                self._remote.remote(runs[a:b]) for a, b in zip(bounds, bounds[1:], strict=False)
            ]
            rows = [row for part in self.ray.get(refs) for row in part]
        return Stats(
            mu=np.array([r[0] for r in rows], dtype=float),
            sat=np.array([r[1] for r in rows], dtype=float),
            chat=np.array([r[2] for r in rows], dtype=float),
            errors=[r[3] for r in rows],
        )

    def close(self) -> None:
        if self.ray is not None:
            self.ray.shutdown()
            self.ray = None


def _ray_chunk(runs: list[dict[str, Any]]) -> list[tuple[float, float, float, str | None]]:
    # One CPU per chunk (the task's num_cpus), so the node's share of the batch runs serially.
    return run_batch(runs, threads=1)


def _check_reachable(address: str) -> None:
    # ray.init retries an unreachable address for a long time: say so at once instead.
    host, _, port = address.removeprefix("ray://").rpartition(":")
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)), timeout=3.0):
            pass
    except (OSError, ValueError) as e:
        raise TuneError(
            f"--ray {address}: unreachable ({e}); give HOST:PORT of a running Ray head "
            "(`ray start --head`) or `auto`"
        ) from None


def objective_value(mu: np.ndarray, kind: str) -> float:
    """The study's objective over runs of the max-axis μe [mm] (failed runs count as
    ``FAILED_MU_MM``)."""
    x = np.where(np.isfinite(mu), mu, FAILED_MU_MM)
    if kind == "mean":
        return float(np.mean(x))
    if kind == "p95":
        return float(np.percentile(x, 95))
    if kind == "cvar":
        tail = np.sort(x)[int(math.floor(CVAR_ALPHA * len(x))) :]
        return float(np.mean(tail)) if len(tail) else float(np.max(x))
    raise TuneError(f"--objective {kind!r}: allowed {', '.join(OBJECTIVES)}")


def constraints(params: Any, s: Stats, chat_ref: float) -> list[float]:
    """Constraint values, feasible when ≤ 0: Theorem-2 violations (count), the torque budget
    (worst run's saturated share − 1 %), the chattering budget (mean RMS Δτ / Table 6's − 1), and
    failed runs (count)."""
    import uwml

    findings = len(uwml.validate_gains(params))
    ok = np.isfinite(s.mu)
    sat = float(np.max(s.sat[ok])) if ok.any() else 1.0
    chat = float(np.mean(s.chat[ok])) if ok.any() else math.inf
    chat_c = chat / chat_ref - 1.0 if chat_ref > 0 and math.isfinite(chat) else 1e3
    return [float(findings), sat - TORQUE_BUDGET, min(chat_c, 1e3), float(s.failed)]


CONSTRAINT_NAMES = ("theorem2_findings", "torque_budget", "chattering_budget", "failed_runs")
#: Whether the installed Optuna takes constraints on the trial (set by _sampler).
NATIVE_CONSTRAINTS = False


# --- The study -----------------------------------------------------------------------------


@dataclass
class TuneConfig:
    """Everything ``uwml tune`` takes (the Python entry point is :func:`tune`)."""

    controller: str = "astsmc-eso"
    scenario: str = "paper-experiment"
    trials: int = 200
    perturbations: int = 16
    objective: str = "p95"
    out: Path = Path("tune-out")
    storage: str | None = None
    study_name: str | None = None
    ray: str | None = None
    seed: int = 0
    duration: float | None = None
    sampler: str = "tpe"
    gains: list[str] | None = None
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    heldout: int = 64
    threads: int | None = None
    progress: bool = True
    plots: bool = True


@dataclass
class TuneResult:
    """What a study produced (also written to ``out/summary.json``)."""

    best: Any
    best_value: float
    best_trial: int
    feasible: bool
    table6_value: float
    trials_run: int
    trials_total: int
    wall_s: float
    rollouts: int
    summary: dict[str, Any]


def _runs(
    cfg: TuneConfig, params: Any, seeds: Sequence[int], perturb: bool
) -> list[dict[str, Any]]:
    runs = []
    for s in seeds:
        r: dict[str, Any] = {
            "params": params,
            "scenario": cfg.scenario,
            "seed": int(s),
            "perturb": perturb,
        }
        if cfg.duration is not None:
            r["duration"] = cfg.duration
        runs.append(r)
    return runs


def _sampler(
    optuna: Any, cfg: TuneConfig, constraints_func: Callable[[Any], Sequence[float]]
) -> Any:
    global NATIVE_CONSTRAINTS
    # Optuna ≥ 5 reads constraints set on the trial (Trial.set_constraint); before, the sampler
    # takes a constraints_func. Either way the same values.
    NATIVE_CONSTRAINTS = hasattr(optuna.trial.Trial, "set_constraint")
    if NATIVE_CONSTRAINTS:
        constraints_func = None  # type: ignore[assignment]
    if cfg.sampler == "tpe":
        return optuna.samplers.TPESampler(
            seed=cfg.seed, constraints_func=constraints_func, multivariate=True, n_startup_trials=10
        )
    if cfg.sampler == "random":
        return optuna.samplers.RandomSampler(seed=cfg.seed)
    if cfg.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=cfg.seed, constraints_func=constraints_func)
    if cfg.sampler == "gp":
        _require("torch", "tune")
        return optuna.samplers.GPSampler(seed=cfg.seed, constraints_func=constraints_func)
    raise TuneError(
        f"--sampler {cfg.sampler!r}: allowed {', '.join(SAMPLERS)} (CMA-ES has no constraints "
        "support in Optuna)"
    )


def _storage(optuna: Any, cfg: TuneConfig) -> tuple[Any, str]:
    url = cfg.storage or f"sqlite:///{(cfg.out / 'study.db').resolve()}"
    try:
        return optuna.storages.RDBStorage(url), url
    except (
        Exception
    ) as e:  # SQLAlchemy raises many kinds (ArgumentError, OperationalError, ImportError)
        raise TuneError(f"--storage {url!r}: cannot open the study database: {e}") from None


def _constraints_of(trial: Any) -> Sequence[float]:
    return list(trial.user_attrs.get("constraints", [1.0]))


def _feasible(trial: Any) -> bool:
    return all(c <= 0 for c in _constraints_of(trial))


def tune(cfg: TuneConfig) -> TuneResult:
    """Run (or continue) the study of ``cfg`` and write its outputs to ``cfg.out``."""
    optuna = _require("optuna", "tune")
    if cfg.objective not in OBJECTIVES:
        raise TuneError(f"--objective {cfg.objective!r}: allowed {', '.join(OBJECTIVES)}")
    if cfg.trials < 1 or cfg.perturbations < 1:
        raise TuneError("--trials and --perturbations must be at least 1")
    cls = params_class(cfg.controller)
    base = cls.table6()
    dims = search_space(base, cfg.gains or DEFAULT_GAINS.get(cfg.controller), cfg.bounds)
    cfg.out.mkdir(parents=True, exist_ok=True)
    storage, url = _storage(optuna, cfg)
    name = cfg.study_name or (
        f"{cfg.controller}:{Path(cfg.scenario).stem}:{cfg.objective}:P{cfg.perturbations}:seed{cfg.seed}"
    )
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = _sampler(optuna, cfg, _constraints_of)
    study = optuna.create_study(
        study_name=name, storage=storage, sampler=sampler, direction="minimize", load_if_exists=True
    )
    seeds = [cfg.seed * cfg.perturbations + i for i in range(cfg.perturbations)]
    try:
        uncertainty = uncertainty_of(cfg.scenario)
    except ValueError as e:
        raise TuneError(f"--scenario {cfg.scenario!r}: {e}") from None
    perturb = bool(uncertainty)
    if not uncertainty:
        print(
            f"uwml tune: {cfg.scenario} declares no [uncertainty]: the runs differ by their noise "
            "only (e.g. scenarios/paper-experiment-uncertain.toml has one)",
            file=sys.stderr,
        )
    pool = Pool(cfg.ray, cfg.threads)
    t_start = time.perf_counter()
    rollouts = 0
    try:
        # Table 6 on the same runs: the chattering budget's reference and the baseline.
        if "table6" in study.user_attrs:
            ref = study.user_attrs["table6"]
        else:
            s6 = pool.evaluate(_runs(cfg, base, seeds, perturb))
            rollouts += len(seeds)
            ref = {
                "value": objective_value(s6.mu, cfg.objective),
                "chattering_rms": float(np.nanmean(s6.chat)),
                "mu_max_axis": [float(x) for x in s6.mu],
            }
            study.set_user_attr("table6", ref)
            study.set_user_attr(
                "config",
                {
                    "controller": cfg.controller,
                    "scenario": cfg.scenario,
                    "objective": cfg.objective,
                    "perturbations": cfg.perturbations,
                    "seed": cfg.seed,
                    "duration": cfg.duration,
                    "perturb": perturb,
                    "uncertainty": uncertainty,
                    "dims": [d.name for d in dims],
                },
            )
            # Table 6 (its gains clipped into the bounds) is the first trial: the sampler starts
            # from the paper's point.
            study.enqueue_trial(
                {d.name: min(max(dim_value(base, d), d.low), d.high) for d in dims},
                skip_if_exists=True,
            )
        chat_ref = float(ref["chattering_rms"])
        done = sum(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)
        todo = max(0, cfg.trials - done)

        bar = _progress(cfg, todo, done)

        def objective(trial: Any) -> float:
            nonlocal rollouts
            values = {d.name: trial.suggest_float(d.name, d.low, d.high, log=True) for d in dims}
            try:
                p = params_from(base, dims, values)
            except ValueError as e:
                c = [1.0, 1.0, 1.0, float(cfg.perturbations)]
                trial.set_user_attr("constraints", c)
                if NATIVE_CONSTRAINTS:
                    for k, v in zip(CONSTRAINT_NAMES, c, strict=True):
                        trial.set_constraint(k, v)
                trial.set_user_attr("error", str(e))
                return FAILED_MU_MM
            s = pool.evaluate(_runs(cfg, p, seeds, perturb))
            rollouts += len(seeds)
            c = constraints(p, s, chat_ref)
            trial.set_user_attr("constraints", c)
            if NATIVE_CONSTRAINTS:
                for k, v in zip(CONSTRAINT_NAMES, c, strict=True):
                    trial.set_constraint(k, v)
            trial.set_user_attr(
                "chattering_rms", float(np.nanmean(s.chat)) if np.isfinite(s.chat).any() else None
            )
            trial.set_user_attr(
                "tau_saturated_max", float(np.nanmax(s.sat)) if np.isfinite(s.sat).any() else None
            )
            if s.failed:
                trial.set_user_attr("errors", [e for e in s.errors if e][:3])
            return objective_value(s.mu, cfg.objective)

        def callback(study: Any, trial: Any) -> None:
            if bar is not None:
                best = _best_feasible(study, optuna)
                bar.set_postfix_str(
                    "best "
                    + (f"{best.value:.4g} mm (#{best.number})" if best else "— (none feasible yet)")
                    + f" · Table 6 {ref['value']:.4g} mm",
                    refresh=False,
                )
                bar.update(1)

        try:
            if todo:
                study.optimize(objective, n_trials=todo, callbacks=[callback], gc_after_trial=False)
        except KeyboardInterrupt:
            if bar is not None:
                bar.close()
            print(
                f"uwml tune: interrupted; {url} keeps the finished trials — the same command "
                "continues the study",
                file=sys.stderr,
            )
            raise
        if bar is not None:
            bar.close()
        wall = time.perf_counter() - t_start
        return _finish(
            cfg, study, optuna, pool, base, dims, ref, url, todo, wall, rollouts, perturb
        )
    finally:
        pool.close()


def _progress(cfg: TuneConfig, todo: int, done: int) -> Any:
    if not cfg.progress or not todo:
        return None
    from tqdm import tqdm

    return tqdm(
        total=todo + done,
        initial=done,
        desc="uwml tune",
        unit="trial",
        file=sys.stderr,
        dynamic_ncols=True,
    )


def _best_feasible(study: Any, optuna: Any) -> Any:
    ok = [
        t
        for t in study.trials
        if t.state == optuna.trial.TrialState.COMPLETE and t.value is not None and _feasible(t)
    ]
    return min(ok, key=lambda t: (t.value, t.number)) if ok else None


def _finish(
    cfg: TuneConfig,
    study: Any,
    optuna: Any,
    pool: Pool,
    base: Any,
    dims: list[Dim],
    ref: dict[str, Any],
    url: str,
    trials_run: int,
    wall: float,
    rollouts: int,
    perturb: bool,
) -> TuneResult:
    import uwml

    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    best_t = _best_feasible(study, optuna)
    feasible = best_t is not None
    if best_t is None:
        best_t = min(complete, key=lambda t: (t.value, t.number))
    best = params_from(base, dims, best_t.params)
    findings = uwml.validate_gains(best)

    # Held-out: fresh seeds, never used by a study, Table 6 and the best on the same runs.
    held: dict[str, Any] = {}
    if cfg.heldout > 0:
        hseeds = [HELDOUT_SEED0 + cfg.seed * cfg.heldout + i for i in range(cfg.heldout)]
        s6 = pool.evaluate(_runs(cfg, base, hseeds, perturb))
        sb = pool.evaluate(_runs(cfg, best, hseeds, perturb))
        rollouts_h = 2 * len(hseeds)
        held = {
            "runs": cfg.heldout,
            "seeds": [hseeds[0], hseeds[-1]],
            "perturb": perturb,
            "table6": _figures(s6),
            "tuned": _figures(sb),
        }
        held["p95_ratio_table6_over_tuned"] = held["table6"]["p95_mm"] / held["tuned"]["p95_mm"]
        held["tuned_meets_budgets"] = bool(
            held["tuned"]["tau_saturated_max"] <= TORQUE_BUDGET
            and held["tuned"]["chattering_rms_mean"] <= held["table6"]["chattering_rms_mean"]
        )
    else:
        rollouts_h = 0

    header = (
        f"ASTSMC-ESO gains tuned by `uwml tune` (docs/tuning.md) — {cfg.controller} on {cfg.scenario}\n"
        f"objective {cfg.objective} of the max-axis mu_e over {cfg.perturbations} perturbed runs"
        f"{'' if _uncertain(study) else ' (no [uncertainty] known: the runs differ by noise only)'}, seed {cfg.seed}, "
        f"{len(complete)} trials ({cfg.sampler}); best trial #{best_t.number}: {best_t.value:.6g} mm "
        f"(Table 6: {ref['value']:.6g} mm)\n"
        f"validator: {'every Theorem-2 condition holds' if not findings else f'{len(findings)} finding(s)'}; "
        f"budgets {'met' if feasible else 'NOT met (no feasible trial)'}"
    ).replace("ASTSMC-ESO gains", f"{cfg.controller} gains")
    best.to_toml(cfg.out / "best.toml", header=header)
    cert = {
        "controller": cfg.controller,
        "holds": not findings,
        "findings": [
            {"condition": f.condition, "joint": f.joint, "detail": f.detail} for f in findings
        ],
        "constraints": dict(zip(CONSTRAINT_NAMES, _constraints_of(best_t), strict=True)),
        "torque_budget": TORQUE_BUDGET,
        "chattering_reference_rms_nm": ref["chattering_rms"],
    }
    (cfg.out / "certificate.json").write_text(json.dumps(cert, indent=2) + "\n")
    summary = {
        "study": study.study_name,
        "storage": url,
        "config": study.user_attrs.get("config"),
        "best_trial": best_t.number,
        "best_value_mm": best_t.value,
        "best_feasible": feasible,
        "table6_value_mm": ref["value"],
        "trials_complete": len(complete),
        "trials_run_now": trials_run,
        "wall_s": wall,
        "rollouts": rollouts,
        "rollouts_per_s": rollouts / wall if wall > 0 else None,
        "heldout": held,
        "heldout_rollouts": rollouts_h,
        "certificate": cert,
    }
    (cfg.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if cfg.plots:
        _plots(cfg, study, optuna, complete, ref)
    return TuneResult(
        best,
        float(best_t.value),
        best_t.number,
        feasible,
        float(ref["value"]),
        trials_run,
        len(complete),
        wall,
        rollouts,
        summary,
    )


def _uncertain(study: Any) -> bool:
    return bool((study.user_attrs.get("config") or {}).get("uncertainty"))


def _figures(s: Stats) -> dict[str, Any]:
    mu = np.where(np.isfinite(s.mu), s.mu, FAILED_MU_MM)
    return {
        "mean_mm": float(np.mean(mu)),
        "p95_mm": float(np.percentile(mu, 95)),
        "cvar_mm": objective_value(s.mu, "cvar"),
        "tau_saturated_max": float(np.nanmax(s.sat)) if np.isfinite(s.sat).any() else None,
        "chattering_rms_mean": float(np.nanmean(s.chat)) if np.isfinite(s.chat).any() else None,
        "failed": s.failed,
    }


def _plots(
    cfg: TuneConfig, study: Any, optuna: Any, complete: list[Any], ref: dict[str, Any]
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = [t.number for t in complete]
    v = [t.value for t in complete]
    feas = [_feasible(t) for t in complete]
    best = []
    cur = math.inf
    for val, f in zip(v, feas, strict=True):
        if f:
            cur = min(cur, val)
        best.append(cur)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.scatter(
        n,
        v,
        s=10,
        c=["tab:green" if f else "tab:gray" for f in feas],
        label="trial (green: feasible)",
    )
    ax.plot(n, best, color="tab:blue", label="best feasible")
    ax.axhline(ref["value"], color="tab:red", ls="--", label="Table 6")
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel(f"{cfg.objective} of max-axis μe [mm]")
    ax.legend()
    fig.tight_layout()
    fig.savefig(cfg.out / "convergence.png", dpi=110)
    plt.close(fig)

    try:
        imp = optuna.importance.get_param_importances(study)
    except Exception as e:  # too few trials, or a single distinct value
        imp = {}
        print(f"uwml tune: parameter importance not computed ({e})", file=sys.stderr)
    if imp:
        names = list(imp)[:20]
        fig, ax = plt.subplots(figsize=(7, 0.3 * len(names) + 1.2))
        ax.barh(names[::-1], [imp[k] for k in names][::-1])
        ax.set_xlabel("importance (fANOVA)")
        fig.tight_layout()
        fig.savefig(cfg.out / "importance.png", dpi=110)
        plt.close(fig)

    c = [t.user_attrs.get("chattering_rms") for t in complete]
    pts = [(ci, vi, f) for ci, vi, f in zip(c, v, feas, strict=True) if ci is not None]
    if pts:
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.scatter(
            [p[0] for p in pts],
            [p[1] for p in pts],
            s=10,
            c=["tab:green" if p[2] else "tab:gray" for p in pts],
        )
        ax.axvline(
            ref["chattering_rms"], color="tab:red", ls="--", label="Table 6's chattering (budget)"
        )
        ax.axhline(ref["value"], color="tab:red", ls=":", label="Table 6's objective")
        ax.set_xlabel("mean RMS Δτ per period [N·m]")
        ax.set_ylabel(f"{cfg.objective} of max-axis μe [mm]")
        ax.set_yscale("log")
        ax.legend()
        fig.tight_layout()
        fig.savefig(cfg.out / "error_vs_chattering.png", dpi=110)
        plt.close(fig)


# --- Command line --------------------------------------------------------------------------


def _bound(text: str) -> tuple[str, tuple[float, float]]:
    try:
        name, rng = text.split("=", 1)
        lo, hi = rng.split(":", 1)
        return name.strip(), (float(lo), float(hi))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected GAIN=LOW:HIGH, e.g. k10=1:100"
        ) from None


@command(
    "tune", "tune a controller's gains robustly (Optuna; perturbed models; validator-certified)"
)
def configure(p: argparse.ArgumentParser) -> Command:
    p.add_argument(
        "--controller",
        default="astsmc-eso",
        help=f"one of {', '.join(CONTROLLERS)} (default astsmc-eso)",
    )
    p.add_argument(
        "--scenario",
        default="paper-experiment",
        help="scenario name or .toml file whose [uncertainty] the runs draw from (default paper-experiment; the twin: scenarios/twin.toml)",
    )
    p.add_argument(
        "--trials",
        type=int,
        default=200,
        help="trials of the study in total (default 200; a resumed study runs the rest)",
    )
    p.add_argument(
        "--perturbations", type=int, default=16, help="perturbed runs per trial (default 16)"
    )
    p.add_argument(
        "--objective",
        choices=OBJECTIVES,
        default="p95",
        help="over runs of the max-axis μe (default p95)",
    )
    p.add_argument(
        "--out", type=Path, default=Path("tune-out"), help="output folder (default tune-out)"
    )
    p.add_argument(
        "--storage", help="SQLAlchemy URL of the study database (default sqlite:///OUT/study.db)"
    )
    p.add_argument(
        "--study-name",
        help="study name in the storage (default from controller, scenario, objective, P, seed)",
    )
    p.add_argument(
        "--ray", metavar="auto|ADDRESS", help="split each trial's runs across a Ray cluster"
    )
    p.add_argument(
        "--seed", type=int, default=0, help="sampler seed and tuning-seed offset (default 0)"
    )
    p.add_argument("--duration", type=float, help="run length [s] (default: the scenario's)")
    p.add_argument(
        "--sampler",
        choices=SAMPLERS,
        default="tpe",
        help="Optuna sampler (default tpe, constraint-aware)",
    )
    p.add_argument(
        "--gains",
        help="comma-separated gains to tune (default for astsmc-eso: "
        + ",".join(DEFAULT_GAINS["astsmc-eso"])
        + "; others: all)",
    )
    p.add_argument(
        "--bound",
        type=_bound,
        action="append",
        default=[],
        metavar="GAIN=LOW:HIGH",
        help="absolute log-scale bounds of a gain, every joint (default Table 6 × [1/2, 2]; "
        "k20_margin 1.01:10, a_fraction 0.3:0.99)",
    )
    p.add_argument(
        "--heldout",
        type=int,
        default=64,
        help="held-out perturbed runs on fresh seeds (default 64; 0 = none)",
    )
    p.add_argument("--threads", type=int, help="worker threads per batch (default: every core)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-plots", action="store_true", help="no plots")

    def run(a: argparse.Namespace) -> int:
        cfg = TuneConfig(
            controller=a.controller,
            scenario=a.scenario,
            trials=a.trials,
            perturbations=a.perturbations,
            objective=a.objective,
            out=a.out,
            storage=a.storage,
            study_name=a.study_name,
            ray=a.ray,
            seed=a.seed,
            duration=a.duration,
            sampler=a.sampler,
            gains=[g.strip() for g in a.gains.split(",")] if a.gains else None,
            bounds=dict(a.bound),
            heldout=a.heldout,
            threads=a.threads,
            progress=not a.no_progress,
            plots=not a.no_plots,
        )
        try:
            r = tune(cfg)
        except TuneError as e:
            print(f"uwml tune: {e}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            return 130
        s = r.summary
        print(
            f"best trial #{r.best_trial}: {cfg.objective} {r.best_value:.4g} mm "
            f"(Table 6 {r.table6_value:.4g} mm), {'feasible' if r.feasible else 'NOT feasible'}"
        )
        h = s["heldout"]
        if h:
            print(
                f"held-out ({h['runs']} runs): p95 Table 6 {h['table6']['p95_mm']:.4g} mm, "
                f"tuned {h['tuned']['p95_mm']:.4g} mm (ratio {h['p95_ratio_table6_over_tuned']:.3g})"
            )
        print(
            f"{r.trials_run} trials in {r.wall_s:.1f} s, {r.rollouts} rollouts "
            f"({s['rollouts_per_s']:.1f}/s); wrote {cfg.out}/best.toml, certificate.json, summary.json"
        )
        return 0

    return run


__all__ = ["TuneConfig", "TuneError", "TuneResult", "tune", "run_batch", "objective_value"]
