"""Shared timing helper for the Python baselines: median ns per call over many repeats.

Why medians of batches: the machine is shared and noisy; a batch amortises the clock read,
the median discards the repeats another process disturbed.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any


def median_ns(fn: Callable[[], Any], *, batch: int, repeats: int) -> dict[str, float]:
    """Time `fn()` in `repeats` batches of `batch` calls; ns per call (median, min, p90)."""
    for _ in range(max(1, batch // 10)):
        fn()
    per = []
    clock = time.perf_counter_ns
    for _ in range(repeats):
        t0 = clock()
        for _ in range(batch):
            fn()
        per.append((clock() - t0) / batch)
    per.sort()
    return {
        "median_ns": per[len(per) // 2],
        "min_ns": per[0],
        "p90_ns": per[len(per) * 9 // 10],
        "repeats": repeats,
        "batch": batch,
    }


def quick() -> bool:
    """`UWML_BENCH_QUICK=1` shortens every baseline (for smoke runs, not for the table)."""
    return os.environ.get("UWML_BENCH_QUICK", "") not in ("", "0")
