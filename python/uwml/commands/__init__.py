"""Subcommands of ``uwml``; each module registers itself with :func:`uwml.cli.command`."""

from . import (  # noqa: F401
    compare,
    demo,  # noqa: F401
    info,  # noqa: F401
    reproduce,
    tune,
)
