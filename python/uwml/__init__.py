"""uwml — high-accuracy joint control for underwater legged robots.

The numerical work runs in Rust (the private extension module ``uwml._uwml``); this package
re-exports it with a Python-friendly surface. See ``uwml --help`` for the command line.
"""

from __future__ import annotations

from . import _uwml as _uwml  # the extension itself, for uwml._uwml.run_program
from ._uwml import (
    Afsmc,
    AfsmcParams,
    AstSmcEso,
    AstSmcEsoParams,
    Finding,
    Gait,
    LegModel,
    QuinticMove,
    SimResult,
    Smc,
    SmcEso,
    SmcEsoParams,
    SmcParams,
    __version__,
    bench_drive_apply,
    bench_effects,
    controller_kinds,
    paper_experiment_bench_toml,
    read_bench,
    scenario_uncertainty,
    scenarios,
    simulate,
    simulate_batch,
    uncertainty_names,
    underwater_terms,
    validate_gains,
)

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
    "controller_kinds",
    "paper_experiment_bench_toml",
    "read_bench",
    "simulate_batch",
    "scenario_uncertainty",
    "uncertainty_names",
    "bench_drive_apply",
    "underwater_terms",
]
