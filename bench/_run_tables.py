"""BENCHMARKS.md's tables: the rows of the headline and detail tables from a results dict."""

from __future__ import annotations

from typing import Any


# ---- BENCHMARKS.md -------------------------------------------------------------------------------
def g(d: Any, *path: str) -> Any:
    for p in path:
        if not isinstance(d, dict) or p not in d:
            return None
        d = d[p]
    return d


def fmt_ns(ns: float | None) -> str:
    if ns is None:
        return "—"
    if ns >= 1e9:
        return f"{ns / 1e9:.3g} s"
    if ns >= 1e6:
        return f"{ns / 1e6:.3g} ms"
    if ns >= 1e3:
        return f"{ns / 1e3:.3g} µs"
    return f"{ns:.3g} ns"


def ratio(base: float | None, ours: float | None) -> str:
    if not base or not ours:
        return "—"
    return f"{base / ours:.1f}×"


def verdict(ok: bool | None) -> str:
    return "—" if ok is None else ("met" if ok else "**not met**")


def rows(r: dict[str, Any]) -> tuple[list[list[str]], list[list[str]]]:
    """(headline rows, detail rows): figure, uwml, baseline, baseline value, ratio, target, verdict."""
    rust = r.get("rust", {})
    ic = r.get("icount", {})
    pc = g(r, "pinocchio_cpp", "figures") or {}
    pp = g(r, "pinocchio_py", "figures") or {}
    npb = r.get("numpy", {})
    mj = g(r, "mujoco", "figures") or {}
    ps = r.get("paper_sim", {})
    py = r.get("python", {})
    rt = r.get("runtime", {})

    def crit(name: str) -> float | None:
        return g(rust, name, "median_ns")

    acc: list[list[str]] = []
    ast = crit("controller_step/astsmc_eso")
    npp = r.get("numpy_pin", {})
    # The stronger of the two Python baselines (numpy law + Pinocchio dynamics) where it ran.
    np_step = g(npp, "controller_step", "median_ns") or g(npb, "controller_step", "median_ns")
    np_label = (
        "numpy + Pinocchio (Python)"
        if g(npp, "controller_step", "median_ns")
        else "numpy (same law)"
    )
    acc.append(
        [
            "ASTSMC-ESO step, Table 3, no underwater terms",
            fmt_ns(ast),
            np_label,
            fmt_ns(np_step),
            ratio(np_step, ast),
            "≤ 100 ns",
            verdict(None if ast is None else ast <= 100),
        ]
    )
    astuw = crit("controller_step/astsmc_eso_uw")
    acc.append(
        [
            "ASTSMC-ESO step with underwater compensation",
            fmt_ns(astuw),
            "—",
            "—",
            "—",
            "report (aim ≤ 500 ns)",
            verdict(None if astuw is None else astuw <= 500),
        ]
    )
    pr = g(r, "paired", "mcg")
    if pr:
        acc.append(
            [
                "M + C + G (matrices), wall time, paired rounds (same loop, alternating)",
                fmt_ns(pr["uwml_median_ns"]),
                "Pinocchio C++ crba + computeCoriolisMatrix + computeGeneralizedGravity",
                fmt_ns(pr["pinocchio_median_ns"]),
                f"{pr['ratio_median']:.1f}×",
                "≥ 10× (aim 20×)",
                verdict(pr["ratio_median"] >= 10)
                + (" (aim 20× " + ("met" if pr["ratio_median"] >= 20 else "not met") + ")"),
            ]
        )
    mcg, pmcg = crit("dynamics/mcg"), g(pc, "mcg", "median_ns")
    acc.append(
        [
            "M + C + G (matrices), wall time, criterion vs the C++ harness (separate moments)",
            fmt_ns(mcg),
            "Pinocchio C++ crba + computeCoriolisMatrix + computeGeneralizedGravity",
            fmt_ns(pmcg),
            ratio(pmcg, mcg),
            "≥ 10× (aim 20×)",
            verdict(None if not (mcg and pmcg) else pmcg / mcg >= 10),
        ]
    )
    pn = g(r, "paired", "m_nle")
    if pn:
        acc.append(
            [
                "M and C q̇ + G (what a controller needs), paired rounds",
                fmt_ns(pn["uwml_median_ns"]),
                "Pinocchio C++ crba + nonLinearEffects",
                fmt_ns(pn["pinocchio_median_ns"]),
                f"{pn['ratio_median']:.1f}×",
                "(report)",
                "—",
            ]
        )
    imcg, ipmcg = g(ic, "uwml", "mcg"), g(ic, "pinocchio_cpp", "mcg")
    if imcg and ipmcg:
        acc.append(
            [
                "M + C + G, instructions per call (callgrind)",
                f"{imcg:.0f}",
                "Pinocchio C++",
                f"{ipmcg:.0f}",
                ratio(ipmcg, imcg),
                "(stable cross-check)",
                "—",
            ]
        )
    w10, w1 = g(ps, "wall_s_10_substeps", "median"), g(ps, "wall_s_1_substep", "median")
    diff = ps.get("max_abs_q_diff_1_vs_10_rad")
    sim_s = ps.get("simulated_s", 100.0)
    np100 = g(npp, "paper_sim", "wall_100s_extrapolated_s") or g(
        npb, "paper_sim", "wall_100s_extrapolated_s"
    )
    np100_from = g(npp, "paper_sim", "extrapolated_from_s") or g(
        npb, "paper_sim", "extrapolated_from_s"
    )
    scale = 100.0 / sim_s if sim_s else 1.0
    acc.append(
        [
            f"paper-sim 100 s, 10 RK4 sub-steps{'' if sim_s == 100 else f' (from {sim_s} s ×{scale:g})'}",
            fmt_ns(w10 * scale * 1e9) if w10 else "—",
            f"{np_label} loop (extrapolated from {np100_from} s)",
            fmt_ns(np100 * 1e9) if np100 else "—",
            ratio(np100, w10 * scale if w10 else None),
            "≤ 0.3 s",
            verdict(None if w10 is None else w10 * scale <= 0.3),
        ]
    )
    acc.append(
        [
            f"paper-sim 100 s, 1 RK4 sub-step{'' if sim_s == 100 else f' (from {sim_s} s ×{scale:g})'}",
            fmt_ns(w1 * scale * 1e9) if w1 else "—",
            "—",
            "—",
            "—",
            "≤ 0.1 s",
            verdict(None if w1 is None else w1 * scale <= 0.1),
        ]
    )
    acc.append(
        [
            "max abs q(1 sub-step) − q(10 sub-steps) over paper-sim",
            f"{diff:.2e} rad" if diff is not None else "—",
            "—",
            "—",
            "—",
            "≤ 1e-9 rad",
            verdict(None if diff is None else diff <= 1e-9),
        ]
    )
    pstep = g(py, "test_step_numpy", "median_ns")
    pmin = g(py, "test_step_numpy", "min_ns")
    acc.append(
        [
            "Python `step()`, numpy in/out (median; min in brackets)",
            f"{fmt_ns(pstep)} ({fmt_ns(pmin)})" if pstep else "—",
            np_label,
            fmt_ns(np_step),
            ratio(np_step, pstep),
            "≤ 1 µs",
            verdict(None if pstep is None else pstep <= 1000),
        ]
    )
    lo = {k: g(py, f"test_{k}", "median_ns") for k in ("step_into", "step_tuple")}
    lo = {k: v for k, v in lo.items() if v}
    best = min(lo, key=lambda k: lo[k]) if lo else None
    acc.append(
        [
            f"Python low-overhead step (best of {', '.join(f'`{k}`' for k in lo) or 'none'})",
            f"{fmt_ns(lo[best])} (`{best}`)" if best else "not provided",
            "—",
            "—",
            "; ".join(f"{k} {fmt_ns(v)}" for k, v in lo.items()) or "—",
            "≤ 300 ns",
            verdict(None if best is None else lo[best] <= 300),
        ]
    )
    b1, b2 = (
        g(py, "test_simulate_batch_1_thread", "median_ns"),
        g(py, "test_simulate_batch_2_threads", "median_ns"),
    )
    cpw = g(py, "test_simulate_batch_2_threads", "extra", "cpu_per_wall")
    lb = g(py, "test_simulate_batch_2_threads", "extra", "load_before")
    acc.append(
        [
            "`simulate_batch` speed-up, 2 threads vs 1 (wall)",
            ratio(b1, b2) if (b1 and b2) else "—",
            "—",
            "—",
            f"CPU/wall on 2 threads {cpw} (2.0 = both cores got), load {', '.join(f'{x:.2f}' for x in lb) if lb else '?'}"
            if cpw
            else "—",
            "≥ 1.8×",
            verdict(None if not (b1 and b2) else b1 / b2 >= 1.8),
        ]
    )
    rc = g(r, "master", "runtime_cycle")
    if rc:
        w = rc["work_us"]
        acc.append(
            [
                f"Runtime's own per-cycle work WITHOUT I/O (master SYNC/TPDO/RPDO + CycleCore::step, {rc.get('controller')} with its configured nominal model), p99",
                f"{w['p99']:.2f} µs",
                "—",
                "—",
                f"{rc['cycles']} cycles; p50 {w['p50']:.2f}, p99.9 {w['p999']:.2f}, max {w['max']:.0f} µs",
                "≤ 20 µs",
                verdict(w["p99"] <= 20),
            ]
        )
    tr = g(rt, "conditions", "transport")
    for tag, label in (
        ("realtime", f"real time, SCHED_FIFO 80, measurement profile, {tr or 'tcp'}"),
        ("lockstep", f"lock-step, {tr or 'tcp'}"),
    ):
        rep = g(rt, tag, "report") or {}
        w99 = g(rep, "compute_us", "p99")
        lb = g(rt, tag, "load_before")
        cond = (
            f"{rep.get('total_cycles')} cycles, {rep.get('missed_cycles')} missed, outcome {rep.get('outcome')}, load {', '.join(f'{x:.2f}' for x in lb) if lb else '?'}"
            if rep
            else "not run"
        )
        acc.append(
            [
                f"Runtime's own per-cycle work (last TPDO in → RPDOs sent), p99, {label}",
                f"{w99:.1f} µs" if w99 is not None else "—",
                "—",
                "—",
                cond,
                "≤ 20 µs",
                verdict(None if w99 is None else w99 <= 20),
            ]
        )

    demo = g(rt, "realtime_demo_config", "report") or {}
    if demo:
        faults = demo.get("faults") or []
        first = faults[0] if faults else None
        acc.append(
            [
                "Real time with the deployment thresholds (configs/demo.toml: N = 3, drives' SYNC timeout 3 periods)",
                f"{demo.get('total_cycles')} cycles",
                "—",
                "—",
                f"{demo.get('missed_cycles')} missed, outcome {demo.get('outcome')}"
                + (
                    f", first fault {first.get('kind')} at cycle {first.get('detected_cycle')}"
                    if first
                    else ""
                ),
                "(report: does this host hold them?)",
                "—",
            ]
        )

    # Detail rows: figure, uwml time, uwml instr, baseline, baseline time, baseline instr, ratio.
    det: list[list[str]] = []

    def instr(v: float | None) -> str:
        return f"{v:.0f}" if v else "—"

    for name in (
        "astsmc_eso",
        "astsmc_eso_uw",
        "smc_eso",
        "smc_eso_uw",
        "smc",
        "smc_uw",
        "afsmc",
        "afsmc_uw",
    ):
        v = crit(f"controller_step/{name}")
        det.append(
            [f"controller step `{name}`", fmt_ns(v), instr(g(ic, "uwml", name)), "", "", "", ""]
        )
        if name == "astsmc_eso":
            for lab, src in (("numpy", npb), ("numpy + Pinocchio (Python)", npp)):
                b = g(src, "controller_step", "median_ns")
                if b:
                    det.append(
                        [
                            f"controller step `{name}`",
                            fmt_ns(v),
                            instr(g(ic, "uwml", name)),
                            lab,
                            fmt_ns(b),
                            "",
                            ratio(b, v),
                        ]
                    )
    for lab, src in (("numpy", npb), ("numpy + Pinocchio (Python)", npp)):
        b = g(src, "paper_sim", "wall_100s_extrapolated_s")
        w10_ = g(ps, "wall_s_10_substeps", "median")
        if b and w10_:
            det.append(
                [
                    "paper-sim 100 s, 10 RK4 sub-steps",
                    fmt_ns(w10_ * scale * 1e9),
                    "",
                    f"{lab} (extrapolated from {g(src, 'paper_sim', 'extrapolated_from_s')} s)",
                    fmt_ns(b * 1e9),
                    "",
                    ratio(b, w10_ * scale),
                ]
            )
    for name, label in (
        ("crba", "M (crba)"),
        ("coriolis_matrix", "C matrix"),
        ("gravity", "G"),
        ("mcg", "M + C + G"),
        ("m_nle", "M and C q̇ + G (Pinocchio: crba + nonLinearEffects)"),
    ):
        ours, base, basepy = (
            crit(f"dynamics/{name}"),
            g(pc, name, "median_ns"),
            g(pp, name, "median_ns"),
        )
        iu, ip = g(ic, "uwml", name), g(ic, "pinocchio_cpp", name)
        det.append(
            [
                label,
                fmt_ns(ours),
                instr(iu),
                "Pinocchio C++",
                fmt_ns(base),
                instr(ip),
                f"{ratio(base, ours)} (instr {ratio(ip, iu)})",
            ]
        )
        det.append(
            [
                label,
                fmt_ns(ours),
                instr(iu),
                "Pinocchio Python",
                fmt_ns(basepy),
                "",
                ratio(basepy, ours),
            ]
        )
    det.append(
        [
            "underwater nominal Mn + Fn (Morison drag, buoyancy, added mass; seal, oil)",
            fmt_ns(crit("dynamics/uw_nominal_m_bias")),
            instr(g(ic, "uwml", "uw_nominal_m_bias")),
            "",
            "",
            "",
            "",
        ]
    )
    p10 = crit("plant/plant_period_10")
    mjp = g(mj, "plant_period_10_substeps", "median_ns")
    det.append(
        [
            "plant, one 1 ms period, 10 RK4 sub-steps",
            fmt_ns(p10),
            instr(g(ic, "uwml", "plant_period_10")),
            "MuJoCo RK4 (Python, mj_step nstep=10)",
            fmt_ns(mjp),
            "",
            ratio(mjp, p10),
        ]
    )
    for lab, src in (("numpy", npb), ("numpy + Pinocchio (Python)", npp)):
        np_plant = g(src, "plant_period", "median_ns")
        if np_plant:
            det.append(
                [
                    "plant, one 1 ms period, 10 RK4 sub-steps",
                    fmt_ns(p10),
                    instr(g(ic, "uwml", "plant_period_10")),
                    lab,
                    fmt_ns(np_plant),
                    "",
                    ratio(np_plant, p10),
                ]
            )
    det.append(
        [
            "plant, one 1 ms period, 1 RK4 sub-step",
            fmt_ns(crit("plant/plant_period_1")),
            instr(g(ic, "uwml", "plant_period_1")),
            "",
            "",
            "",
            "",
        ]
    )
    mc = r.get("master", {})
    if g(mc, "master_cycle", "median_ns") is not None:
        det.append(
            [
                "CANopen master per-cycle PDO work (SYNC, 3 TPDO1 decoded, 3 RPDO encoded)",
                fmt_ns(g(mc, "master_cycle", "median_ns")),
                instr(mc.get("instructions_per_cycle")),
                "",
                "",
                "",
                f"{mc.get('frames_per_cycle')} frames/cycle",
            ]
        )
    for tag in ("realtime", "lockstep"):
        rep = g(rt, tag, "report") or {}
        for key in ("period_error_us", "sync_to_tpdo_us", "compute_us"):
            pc_ = rep.get(key) or {}
            if pc_.get("count"):
                det.append(
                    [
                        f"runtime {tag}: {key[:-3]} [µs] p50 / p99 / p99.9 / max",
                        " / ".join(
                            f"{pc_.get(q, float('nan')):.0f}" for q in ("p50", "p99", "p999", "max")
                        ),
                        "",
                        "",
                        "",
                        "",
                        f"{pc_.get('count')} samples",
                    ]
                )
        if rep:
            det.append(
                [
                    f"runtime {tag}: missed cycles / total",
                    f"{rep.get('missed_cycles')} / {rep.get('total_cycles')}",
                    "",
                    "",
                    "",
                    "",
                    f"outcome {rep.get('outcome')}",
                ]
            )
    if g(rt, "lockstep", "wall_per_cycle_us") is not None:
        det.append(
            [
                "lock-step cycle cost (wall / cycle: hub round trip + plant + runtime)",
                f"{g(rt, 'lockstep', 'wall_per_cycle_us'):.0f} µs",
                "",
                "",
                "",
                "",
                "",
            ]
        )
    prof = g(rt, "realtime", "profile")
    if prof:
        cd = g(rt, "conditions") or {}
        det.append(
            [
                "runtime realtime: conditions",
                "",
                "",
                "",
                "",
                "",
                f"{prof}; kernel {cd.get('kernel')}, {cd.get('cpus')} CPUs, hub on CPU {cd.get('hub_cpu')}, transport {cd.get('transport')}",
            ]
        )
    for tag in ("sched_other", "sched_fifo_80", "sched_fifo_80_qos0", "sched_fifo_80_qos0_spin100"):
        hw = g(rt, "host_wakeup", tag) or {}
        for key in ("lateness_us", "period_error_us"):
            pc_ = hw.get(key)
            if pc_:
                det.append(
                    [
                        f"host alone ({tag}): wake-up {key[:-3].replace('_', ' ')} [µs] p50 / p99 / p99.9 / max",
                        " / ".join(f"{pc_[q]:.0f}" for q in ("p50", "p99", "p999", "max")),
                        "",
                        "",
                        "",
                        "",
                        f"{hw.get('cycles')} cycles, {hw.get('conditions', '')}, load {', '.join(f'{x:.2f}' for x in hw.get('load_before') or [])}",
                    ]
                )
    for key, label in (
        ("test_simulate_paper_sim", "Python `uwml.simulate` paper-sim"),
        ("test_simulate_batch_1_thread", "`simulate_batch`, 1 thread"),
        ("test_simulate_batch_2_threads", "`simulate_batch`, 2 threads"),
        ("test_step_numpy", "Python `step()` numpy in/out"),
        ("test_step_into", "Python `step_into(out, ...)`"),
        ("test_step_tuple", "Python `step_tuple(...)`"),
    ):
        v = g(py, key, "median_ns")
        if v is not None:
            extra = g(py, key, "extra")
            det.append(
                [
                    label,
                    fmt_ns(v),
                    "",
                    ", ".join(f"{k}={val}" for k, val in extra.items()) if extra else "",
                    "",
                    "",
                    "",
                ]
            )
    return acc, det
