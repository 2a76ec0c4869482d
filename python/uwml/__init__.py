"""uwml — high-accuracy joint control for underwater legged robots.

The numerical work runs in Rust (the private extension module ``uwml._uwml``); this package
re-exports it with a Python-friendly surface. See ``uwml --help`` for the command line.
"""
from __future__ import annotations

from . import _uwml
from ._uwml import __version__
from ._uwml import Gait, LegModel, QuinticMove
from ._uwml import (
    Afsmc,
    AfsmcParams,
    AstSmcEso,
    AstSmcEsoParams,
    Finding,
    SimResult,
    Smc,
    SmcEso,
    SmcEsoParams,
    SmcParams,
    scenarios,
    simulate,
    validate_gains,
)
from ._uwml import bench_effects, paper_experiment_bench_toml, read_bench, simulate_batch
from ._uwml import bench_drive_apply, underwater_terms

__all__ = [
    "__version__",
    "Gait",
    "LegModel",
    "QuinticMove",
    "Afsmc",
    "AfsmcParams",
    "AstSmcEso",
    "AstSmcEsoParams",
    "Finding",
    "SimResult",
    "Smc",
    "SmcEso",
    "SmcEsoParams",
    "SmcParams",
    "scenarios",
    "simulate",
    "validate_gains",
    "bench_effects",
    "paper_experiment_bench_toml",
    "read_bench",
    "simulate_batch",
    "bench_drive_apply",
    "underwater_terms",
]
