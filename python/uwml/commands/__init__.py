"""Subcommands of ``uwml``; each module registers itself with :func:`uwml.cli.command`."""

from . import (  # noqa: F401
    calibrate,
    compare,
    config,
    demo,
    info,
    reproduce,
    tune,
    tune_compare,
    twin_compare,
)
