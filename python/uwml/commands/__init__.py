"""Subcommands of ``uwml``; each module registers itself with :func:`uwml.cli.command`."""

from . import (  # noqa: F401
    compare,
    config,
    demo,
    info,
    reproduce,
)
