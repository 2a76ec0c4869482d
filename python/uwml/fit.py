"""Fit the parametric seal and compensation-oil models to bench data (docs/disturbances.md).

The paper took τf and τs from bench tests over speed × pressure (its Figs. 3–4). With such a
CSV — columns ``speed_rad_s``, ``pressure_mpa``, ``torque_nm`` and, for oil, optionally
``temperature_c`` — these functions estimate the parameters of the core's models:

- seal (``uwml_core::underwater::SealParams``)::

      τf = [TC + (TS − TC) exp(−(q̇/ωSt)²)] tanh(q̇/ωε) + bf0 exp(αp p) q̇,
      TC = TC0 + kp p,  TS = rS TC

  For fixed (ωSt, ωε, αp, rS) the model is linear in (TC0, kp, bf0), so the fit is a linear
  least-squares problem inside a coarse-to-fine grid search over the four nonlinear parameters.
- oil (``OilParams``): ``τs = K exp(αp p − bT (T − Tref)) q̇`` with ``K = N² cv μref`` is
  log-linear in (ln K, αp, bT): ordinary least squares on ``ln(τ/q̇)`` for |q̇| above a floor.

Both return a dict of the fitted parameters (names and units as in the core) and the RMS
residual [N·m]. numpy only.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable
from pathlib import Path
from typing import cast

import numpy as np
import numpy.typing as npt

__all__ = ["read_bench_csv", "fit_seal", "fit_oil", "fit_bench_csv", "seal_torque", "oil_torque"]

PathLike = str | Path
_F64 = npt.NDArray[np.float64]


def read_bench_csv(path: PathLike) -> dict[str, _F64]:
    """Read a bench CSV into float64 columns; errors name the file, the row and the column."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as e:
        raise ValueError(f"{path}: cannot read: {e.strerror}") from None
    if size > MAX_CSV_BYTES:
        raise ValueError(
            f"{path}: {size} bytes; a bench CSV may have at most {MAX_CSV_BYTES} bytes (split it)"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise ValueError(
            f"{path}: not UTF-8 text (byte {e.start}: {e.reason}); a bench CSV is plain text"
        ) from None
    with io.StringIO(text, newline="") as f:
        reader = csv.DictReader(f, restkey=_EXTRA)
        if reader.fieldnames is None:
            raise ValueError(f"{path}: empty file")
        required = {"speed_rad_s", "pressure_mpa", "torque_nm"}
        missing = required - set(reader.fieldnames)
        if missing:
            raise ValueError(
                f"{path}: missing column(s) {sorted(missing)}; have {reader.fieldnames}"
            )
        cols: dict[str, list[float]] = {k: [] for k in reader.fieldnames}
        for i, row in enumerate(reader, start=2):
            if _EXTRA in row:
                raise ValueError(
                    f"{path}: line {i}: {len(reader.fieldnames) + len(row[_EXTRA])} fields, the "
                    f"header has {len(reader.fieldnames)}"
                )
            for k in reader.fieldnames:
                try:
                    v = float(row[k])
                except (TypeError, ValueError):
                    raise ValueError(
                        f"{path}: line {i}, column {k!r}: {row[k]!r} is not a number"
                    ) from None
                if not math.isfinite(v):
                    raise ValueError(f"{path}: line {i}, column {k!r}: {v} is not finite")
                cols[k].append(v)
    out = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    if len(out["torque_nm"]) < 8:
        raise ValueError(f"{path}: {len(out['torque_nm'])} rows; at least 8 are needed")
    return out


def seal_torque(
    v: npt.ArrayLike,
    p: npt.ArrayLike,
    tc0: float,
    kp: float,
    ts_ratio: float,
    w_stribeck: float,
    w_eps: float,
    bf0: float,
    alpha_p: float,
) -> _F64:
    """The seal model [N·m] at speed ``v`` [rad/s] and pressure ``p`` [MPa] (numpy-vectorised:
    an array, or a numpy scalar for scalar inputs)."""
    v = np.asarray(v, dtype=float)
    p = np.asarray(p, dtype=float)
    tc = tc0 + kp * p
    out = (tc + (ts_ratio - 1.0) * tc * np.exp(-((v / w_stribeck) ** 2))) * np.tanh(v / w_eps) + (
        bf0 * np.exp(alpha_p * p) * v
    )
    return cast(_F64, out)


def oil_torque(
    v: npt.ArrayLike,
    p: npt.ArrayLike,
    t_c: npt.ArrayLike,
    coefficient: float,
    alpha_p: float,
    b_temp: float,
    t_ref_c: float = 2.0,
) -> _F64:
    """The oil model [N·m]: ``coefficient`` = N² cv μref [N·m·s/rad] at ``t_ref_c``
    (numpy-vectorised like :func:`seal_torque`)."""
    v = np.asarray(v, dtype=float)
    out = coefficient * np.exp(alpha_p * np.asarray(p) - b_temp * (np.asarray(t_c) - t_ref_c)) * v
    return cast(_F64, out)


def _seal_linear(
    v: _F64, p: _F64, w_st: float, w_eps: float, alpha_p: float, rs: float, tau: _F64
) -> tuple[_F64, float]:
    shape = (1.0 + (rs - 1.0) * np.exp(-((v / w_st) ** 2))) * np.tanh(v / w_eps)
    a = np.column_stack([shape, p * shape, np.exp(alpha_p * p) * v])
    coef, *_ = np.linalg.lstsq(a, tau, rcond=None)
    resid = tau - a @ coef
    return cast(_F64, coef), float(np.sqrt(np.mean(resid**2)))


# DictReader's key for the fields of a row beyond the header's (a row too long).
_EXTRA = "\x00extra"
# Largest bench CSV read [bytes] (a bench log of 10^6 rows is ~40 MB).
MAX_CSV_BYTES = 256 * 1024 * 1024


def _check(
    speed: npt.ArrayLike, pressure: npt.ArrayLike, torque: npt.ArrayLike
) -> tuple[_F64, _F64, _F64]:
    v, p, tau = (np.asarray(x, dtype=float).ravel() for x in (speed, pressure, torque))
    if not (len(v) == len(p) == len(tau)):
        raise ValueError(f"speed, pressure, torque lengths differ: {len(v)}, {len(p)}, {len(tau)}")
    if len(v) < 8:
        raise ValueError(f"{len(v)} samples; at least 8 are needed")
    for name, x in (("speed_rad_s", v), ("pressure_mpa", p), ("torque_nm", tau)):
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{name}: contains non-finite values")
    if not np.any(v != 0.0):
        raise ValueError(
            "speed_rad_s: every speed is 0 rad/s; friction cannot be identified without motion"
        )
    return v, p, tau


def fit_seal(
    speed: npt.ArrayLike, pressure: npt.ArrayLike, torque: npt.ArrayLike, *, rounds: int = 7
) -> dict[str, float]:
    """Fit SealParams to samples (speed [rad/s], pressure [MPa], torque [N·m]).

    Grid search over ωSt, ωε (log-spaced), αp and rS, refined ``rounds`` times around the best
    point with a span halved each round; TC0, kp, bf0 by linear least squares at each point.
    """
    v, p, tau = _check(speed, pressure, torque)
    vmax = max(float(np.max(np.abs(v))), 1e-6)
    grids = {
        "w_stribeck": np.geomspace(1e-3, vmax, 12),
        "w_eps": np.geomspace(1e-4, vmax / 2, 12),
        "alpha_p": np.linspace(0.0, 0.05, 11),
        "ts_ratio": np.linspace(1.0, 3.0, 9),
    }
    best: tuple[float, float, float, float, float, _F64] | None = None
    for r in range(max(1, rounds)):
        for w_st in grids["w_stribeck"]:
            for w_eps in grids["w_eps"]:
                for ap in grids["alpha_p"]:
                    for rs in grids["ts_ratio"]:
                        coef, rms = _seal_linear(v, p, w_st, w_eps, ap, rs, tau)
                        if best is None or rms < best[0]:
                            best = (rms, w_st, w_eps, ap, rs, coef)
        assert best is not None
        _, w_st, w_eps, ap, rs, _ = best
        # Refine: a grid around the best point that halves its span every round.
        shrink = 0.5**r
        f = 1.6**shrink
        grids = {
            "w_stribeck": np.geomspace(w_st / f, w_st * f, 7),
            "w_eps": np.geomspace(w_eps / f, w_eps * f, 7),
            "alpha_p": np.clip(np.linspace(ap - 0.005 * shrink, ap + 0.005 * shrink, 7), 0.0, 0.05),
            "ts_ratio": np.clip(np.linspace(rs - 0.25 * shrink, rs + 0.25 * shrink, 7), 1.0, 5.0),
        }
    assert best is not None
    rms, w_st, w_eps, ap, rs, coef = best
    return {
        "tc0": float(coef[0]),
        "kp": float(coef[1]),
        "ts_ratio": float(rs),
        "w_stribeck": float(w_st),
        "w_eps": float(w_eps),
        "bf0": float(coef[2]),
        "alpha_p": float(ap),
        "rms_nm": rms,
        "n": int(len(v)),
    }


def fit_oil(
    speed: npt.ArrayLike,
    pressure: npt.ArrayLike,
    torque: npt.ArrayLike,
    temperature: Iterable[float] | None = None,
    *,
    t_ref_c: float = 2.0,
    gear_ratio: float = 160.0,
    cv: float = 1.8e-2,
    min_speed: float = 1e-3,
) -> dict[str, float]:
    """Fit OilParams to samples; ``temperature`` [°C] optional (then bT is not identifiable and
    is reported as NaN, the data being at one temperature). ``mu_ref`` [Pa·s] follows from the
    fitted coefficient with the given gear ratio and geometric coefficient cv [m³]."""
    for name, x, unit in (("gear_ratio", gear_ratio, "1"), ("cv", cv, "m³")):
        if not (math.isfinite(x) and x > 0):
            raise ValueError(f"{name} = {x} [{unit}]: must be finite and > 0")
    v, p, tau = _check(speed, pressure, torque)
    t = None if temperature is None else np.asarray(list(temperature), dtype=float).ravel()
    if t is not None and len(t) != len(v):
        raise ValueError(f"temperature length {len(t)} differs from speed length {len(v)}")
    use = (np.abs(v) > min_speed) & (tau * v > 0)
    if use.sum() < 4:
        raise ValueError(
            f"only {int(use.sum())} samples with |speed| > {min_speed} rad/s and "
            "torque of the sign of the speed; at least 4 are needed"
        )
    y = np.log(tau[use] / v[use])
    cols = [np.ones(use.sum()), p[use]]
    varies_t = t is not None and bool(np.ptp(t[use]) > 1e-9)
    if t is not None and varies_t:
        cols.append(-(t[use] - t_ref_c))
    a = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    k = math.exp(coef[0])
    alpha_p = float(coef[1])
    b_temp = float(coef[2]) if varies_t else float("nan")
    t_all = np.full_like(v, t_ref_c) if t is None else t
    pred = oil_torque(v, p, t_all, k, alpha_p, 0.0 if not varies_t else b_temp, t_ref_c)
    if not varies_t and t is not None:
        # One temperature: the coefficient is the viscosity at that temperature.
        t_ref_c = float(t[0])
    return {
        "coefficient_nms_per_rad": k,
        "mu_ref": k / (gear_ratio**2 * cv),
        "t_ref_c": t_ref_c,
        "alpha_p": alpha_p,
        "b_temp": b_temp,
        "rms_nm": float(np.sqrt(np.mean((tau - pred) ** 2))),
        "n": int(len(v)),
    }


def fit_bench_csv(path: PathLike, model: str) -> dict[str, float]:
    """Fit ``model`` ("seal" or "oil") to the bench CSV at ``path``."""
    if model not in ("seal", "oil"):
        raise ValueError(f"model = {model!r}: expected 'seal' or 'oil'")
    cols = read_bench_csv(path)
    if model == "seal":
        return fit_seal(cols["speed_rad_s"], cols["pressure_mpa"], cols["torque_nm"])
    if model == "oil":
        return fit_oil(
            cols["speed_rad_s"], cols["pressure_mpa"], cols["torque_nm"], cols.get("temperature_c")
        )
    raise ValueError(f"model = {model!r}: expected 'seal' or 'oil'")
