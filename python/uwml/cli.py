"""The ``uwml`` command line.

Subcommands implemented in Python (analysis, plots) live in this package; the Rust programs
(``vcan``, ``plant``, ``rt``) are linked into the extension module and run through
``uwml._uwml.run_program`` with the GIL released (see docs/architecture.md).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

# Each subcommand registers (help, configure(parser), run(args) -> int).
Command = Callable[[argparse.Namespace], int]
Configure = Callable[[argparse.ArgumentParser], Command]
_COMMANDS: dict[str, tuple[str, Configure]] = {}


def command(name: str, help: str) -> Callable[[Configure], Configure]:
    """Register a subcommand: decorate a function ``configure(parser) -> run``."""

    def deco(configure: Configure) -> Configure:
        _COMMANDS[name] = (help, configure)
        return configure

    return deco


def _load_commands() -> None:
    # Importing the modules registers their subcommands.
    from . import commands  # noqa: F401


def build_parser() -> argparse.ArgumentParser:
    _load_commands()
    parser = argparse.ArgumentParser(
        prog="uwml",
        description="uwml: ASTSMC-ESO joint control of the underwater mechanical leg — "
        "simulation, comparison, and CANopen deployment.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"uwml {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _rust_programs():
        sub.add_parser(
            name,
            help=RUST_HELP.get(name, "Rust program") + f" (see uwml {name} --help)",
            add_help=False,
        )
    for name, (help_text, configure) in sorted(_COMMANDS.items()):
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_run=configure(p))
    return parser


def _rust_programs() -> list[str]:
    from . import _uwml

    return list(_uwml.programs())


RUST_HELP = {
    "vcan": "run the socketcand-protocol virtual CAN hub on loopback",
    "plant": "run the simulated Elmo drives with leg physics on a bus",
    "rt": "run the 1 kHz deployment runtime against the drives on a bus",
}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in _rust_programs():
        # Rust programs parse their own arguments (and print their own --help).
        from . import _uwml

        return int(_uwml.run_program(argv[0], argv[1:]))
    parser = build_parser()
    args = parser.parse_args(argv)
    run = getattr(args, "_run", None)
    if run is None:
        parser.print_help()
        return 0
    return int(run(args) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
