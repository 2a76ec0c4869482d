"""``uwml twin-compare``: the three controllers (Table 6) on a twin file beside Table 7.

Prints and writes (CSV, and plots when matplotlib is present) the 27 numbers (Me, μe, σe per axis
for SMC, AFSMC, ASTSMC-ESO; mean over the seeds) beside Table 7 with their ratios, the ranking per
number, two trivial baselines (every controller predicted as SMC; the ideal twin with every
effect off), the acceptance checks of the held-out test, and an ablation (each effect off in
turn) naming the largest contributor to μe per controller.

On a calibrated ``scenarios/twin.toml`` it runs the best fit and every start of its [fit] record
that fitted SMC within tolerance, so the prediction's spread is visible. On the prior (or any
uncalibrated file) the output is labelled exploratory: it is not the held-out test.

Runnable without the extension module: ``python python/uwml/commands/twin_compare.py``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..cli import Command
    from . import calibrate as cal
elif __package__ in (None, ""):  # run as a script: calibrate.py is its neighbour
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import calibrate as cal
else:
    from . import calibrate as cal

# `uwml.cli.command` inside the package; None when run as a script (nothing to register).
command = cal.cli_command()

CONTROLLERS = ("smc", "afsmc", "astsmc_eso")
LABELS = {"smc": "SMC", "afsmc": "AFSMC", "astsmc_eso": "ASTSMC-ESO"}
NAMES = [f"{k} {a}" for k in ("Me", "mu_e", "sigma_e") for a in cal.AXES]


def fit_variants(path: Path) -> list[dict[str, float]]:
    """The best fit (the file as is) plus every within-tolerance start of its [fit] record."""
    variants: list[dict[str, float]] = [{}]
    for line in path.read_text().splitlines():
        if line.startswith("# within_tolerance_starts:"):
            starts = json.loads(line.split(":", 1)[1])
            variants += [dict(v) for v in starts.values()]
    return variants


def run(args: argparse.Namespace) -> int:
    path = Path(args.scenario)
    seeds = [int(s) for s in args.seeds.split(",")]
    calibrated = "[fit]" in path.read_text()
    table7 = cal.load_table7()
    ev = cal.TwinEval(path, jobs=args.jobs)
    # The effect names come from the twin itself (one list, in the ablation's order).
    effects = cal.TwinEval.effects()
    variants = fit_variants(path) if calibrated else [{}]
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    if not calibrated:
        print(f"EXPLORATORY: {path} is not a calibrated twin; this is not the held-out test.")

    # 27 numbers per variant (mean over seeds) and their spread over the variants.
    per_variant: list[dict[str, list[float]]] = []
    diag: dict[str, cal.Reply] = {}
    for v in variants:
        row: dict[str, list[float]] = {}
        for c in CONTROLLERS:
            m = cal.mean_over_seeds(ev, c, seeds, v)
            if "error" in m:
                print(f"{LABELS[c]}: {m['error']}")
                row[c] = [float("nan")] * 9
                continue
            row[c] = cal.nine(m)
            diag[c] = {"sat": m["sat"], "hf_ratio": m["hf_ratio"], "tau_peak": m["tau_peak"]}
        per_variant.append(row)
    best = per_variant[0]
    lo = {c: [min(r[c][i] for r in per_variant) for i in range(9)] for c in CONTROLLERS}
    hi = {c: [max(r[c][i] for r in per_variant) for i in range(9)] for c in CONTROLLERS}

    lines = ["controller,number,twin,twin_min,twin_max,table7,ratio"]
    print(f"{'':12s} {'number':10s} {'twin':>9s} {'spread':>19s} {'Table 7':>8s} {'ratio':>6s}")
    for c in CONTROLLERS:
        t = cal.nine(table7[c])
        for i, n in enumerate(NAMES):
            r = best[c][i] / t[i]
            print(
                f"{LABELS[c]:12s} {n:10s} {best[c][i]:9.3f} [{lo[c][i]:8.3f}, {hi[c][i]:8.3f}] {t[i]:8.3f} {r:6.2f}"
            )
            lines.append(f"{c},{n},{best[c][i]:.6g},{lo[c][i]:.6g},{hi[c][i]:.6g},{t[i]},{r:.4g}")
        d = diag.get(c)
        if d:
            print(
                f"{'':12s} torque saturated {100 * d['sat']:.1f} % of the window; peak |tau| {d['tau_peak']}"
            )
    (out_dir / "numbers.csv").write_text("\n".join(lines) + "\n")

    # Ranking ASTSMC-ESO < AFSMC < SMC per number, on every variant.
    def ranked(row: dict[str, list[float]]) -> list[bool]:
        return [row["astsmc_eso"][i] < row["afsmc"][i] < row["smc"][i] for i in range(9)]

    ok_best = ranked(best)
    ok_all = [all(ranked(r)[i] for r in per_variant) for i in range(9)]
    print(
        f"ranking ASTSMC-ESO < AFSMC < SMC: {sum(ok_best)} of 9 numbers (best fit); "
        f"{sum(ok_all)} of 9 on every variant; Table 7: 9 of 9"
    )

    # Acceptance of the held-out test (over the spread of fits).
    def within(c: str, idx: Iterable[int], factor: float) -> bool:
        t = cal.nine(table7[c])
        return all(t[i] / factor <= lo[c][i] and hi[c][i] <= t[i] * factor for i in idx)

    mu_idx, ms_idx = range(3, 6), [0, 1, 2, 6, 7, 8]
    checks = {
        "ranking on >= 8 of 9 numbers (every variant)": sum(ok_all) >= 8,
        **{
            f"{LABELS[c]} mu_e within x1.5": within(c, mu_idx, 1.5) for c in ("afsmc", "astsmc_eso")
        },
        **{
            f"{LABELS[c]} Me and sigma_e within x2": within(c, ms_idx, 2.0)
            for c in ("afsmc", "astsmc_eso")
        },
    }
    for check, passed in checks.items():
        print(f"  {'PASS' if passed else 'FAIL'}  {check}")

    # Baselines: every controller as SMC; the ideal twin (every effect off).
    smc_t7 = cal.nine(table7["smc"])
    print(
        "baseline 'every controller as SMC': ratios to Table 7 "
        + "; ".join(
            f"{LABELS[c]} mu_e "
            + ", ".join(f"{smc_t7[i] / cal.nine(table7[c])[i]:.2f}" for i in mu_idx)
            for c in ("afsmc", "astsmc_eso")
        )
    )
    ideal = {e: False for e in effects}
    ideal_vals = {f"effects.{e}": "false" for e in effects}
    ideal_row: dict[str, list[float]] = {}
    for c in CONTROLLERS:
        reply = ev.run_many(
            [" ".join([c, str(seeds[0])] + [f"{k}={v}" for k, v in ideal_vals.items()])]
        )[0]
        ideal_row[c] = cal.nine(reply) if "error" not in reply else [float("nan")] * 9
    print(
        "baseline 'ideal twin' (every effect off), mu_e ratios to Table 7: "
        + "; ".join(
            f"{LABELS[c]} "
            + ", ".join(f"{ideal_row[c][i] / cal.nine(table7[c])[i]:.3g}" for i in mu_idx)
            for c in CONTROLLERS
        )
    )
    del ideal

    # Ablation: each effect off in turn (seed 1, best fit), the largest change of mean μe.
    if not args.no_ablation:
        abl = ["controller,effect_off,mu_x,mu_y,mu_z"]
        for c in CONTROLLERS:
            base_mu = sum(best[c][3:6]) / 3
            changes: list[tuple[float, str]] = []
            reqs = [" ".join([c, str(seeds[0]), f"effects.{e}=false"]) for e in effects]
            for e, reply in zip(effects, ev.run_many(reqs), strict=False):
                if "error" in reply:
                    continue
                mu = reply["mu"]
                abl.append(f"{c},{e},{mu[0]:.6g},{mu[1]:.6g},{mu[2]:.6g}")
                changes.append((base_mu - sum(mu) / 3, e))
            changes.sort(reverse=True)
            if changes:
                top = ", ".join(f"{e} ({d:+.2f} mm)" for d, e in changes[:3])
                print(
                    f"{LABELS[c]}: mean mu_e {base_mu:.3f} mm; largest contributors (mu_e removed when off): {top}"
                )
        (out_dir / "ablation.csv").write_text("\n".join(abl) + "\n")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 3, figsize=(12, 3.5))
        for k, name in enumerate(("Me", "mu_e", "sigma_e")):
            for j, c in enumerate(CONTROLLERS):
                idx = range(3 * k, 3 * k + 3)
                ax[k].bar(
                    [3 * j + x * 0.8 for x in range(3)],
                    [best[c][i] for i in idx],
                    width=0.35,
                    label=f"{LABELS[c]} twin" if k == 0 else None,
                )
                ax[k].bar(
                    [3 * j + x * 0.8 + 0.35 for x in range(3)],
                    [cal.nine(table7[c])[i] for i in idx],
                    width=0.35,
                    alpha=0.5,
                    label=f"{LABELS[c]} Table 7" if k == 0 else None,
                )
            ax[k].set_title(f"{name} [mm] (x, y, z)")
            ax[k].set_yscale("log")
        fig.legend(loc="upper center", ncol=6, fontsize=7)
        fig.tight_layout(rect=(0, 0, 1, 0.88))
        fig.savefig(out_dir / "twin_vs_table7.png", dpi=120)
    except ImportError:
        pass
    print(
        f"wrote {out_dir}/numbers.csv" + ("" if args.no_ablation else f", {out_dir}/ablation.csv")
    )
    ev.close()
    return 0


def configure(p: argparse.ArgumentParser) -> Command:
    p.add_argument("--scenario", default=str(cal.OUT), help="twin file (default %(default)s)")
    p.add_argument("--seeds", default="1,2,3", help="comma-separated seeds (default %(default)s)")
    p.add_argument("--jobs", type=int, default=1, help="twin_eval processes (default %(default)s)")
    p.add_argument("--no-ablation", action="store_true", help="skip the ablation (the short check)")
    p.add_argument(
        "--out",
        default=str(cal.ROOT / "out" / "twin-compare"),
        help="output directory (default %(default)s)",
    )
    return run


if command is not None:
    command("twin-compare", "the three controllers on a twin file beside Table 7")(configure)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="uwml twin-compare", description=(__doc__ or "").partition("\n")[0]
    )
    return configure(p)(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
