"""The ``uwml`` command line.

Subcommands implemented in Python (analysis, plots) live in this package; the Rust programs
(``vcan``, ``plant``, ``rt``) are linked into the extension module and run through
``uwml._uwml.run_program`` with the GIL released (see docs/architecture.md).

Diagnostics go through :mod:`logging` (logger ``uwml``) to stderr: ``-v`` shows debug
messages, ``-q`` only warnings and errors (and no progress bars). What a command produces —
``uwml info``'s tables, ``uwml config example``'s file — goes to stdout.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from collections.abc import Callable

# Each subcommand registers (help, configure(parser), run(args) -> int).
Command = Callable[[argparse.Namespace], int]
Configure = Callable[[argparse.ArgumentParser], Command]
_COMMANDS: dict[str, tuple[str, Configure]] = {}

log = logging.getLogger("uwml")

#: Exit code of a command stopped by Ctrl-C (SIGINT) before its work began, or of a Python
#: subcommand interrupted: 128 + 2, as the shell reports a process ended by SIGINT.
EXIT_INTERRUPTED = 130

#: Exit code of a command whose standard output was closed early (``uwml info | head``): the
#: shell's code for a process ended by SIGPIPE (128 + 13).
EXIT_BROKEN_PIPE = 141


def command(name: str, help: str) -> Callable[[Configure], Configure]:
    """Register a subcommand: decorate a function ``configure(parser) -> run``."""

    def deco(configure: Configure) -> Configure:
        _COMMANDS[name] = (help, configure)
        return configure

    return deco


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Help that states every option's default (except flags and options without one)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if (
            "%(default)" not in text
            and "default" not in text
            and action.default not in (None, False, argparse.SUPPRESS)
            and action.option_strings
        ):
            text += " (default: %(default)s)"
        return text


def _load_commands() -> None:
    # Importing the modules registers their subcommands.
    from . import commands  # noqa: F401


def _add_verbosity(p: argparse.ArgumentParser) -> None:
    # On the main parser and on every subcommand, so `uwml -q compare` and `uwml compare -q`
    # both work; SUPPRESS keeps a subcommand's absent flag from resetting the main one's.
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        default=argparse.SUPPRESS,
        help="also print debug messages",
    )
    g.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        default=argparse.SUPPRESS,
        help="print only warnings and errors (no summary, no progress bar)",
    )


def build_parser() -> argparse.ArgumentParser:
    _load_commands()
    parser = argparse.ArgumentParser(
        prog="uwml",
        description="uwml: ASTSMC-ESO joint control of the underwater mechanical leg — "
        "simulation, comparison, and CANopen deployment.",
        formatter_class=HelpFormatter,
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"uwml {__version__}")
    _add_verbosity(parser)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _rust_programs():
        sub.add_parser(
            name,
            help=RUST_HELP.get(name, "Rust program") + f" (see uwml {name} --help)",
            add_help=False,
        )
    for name, (help_text, configure) in sorted(_COMMANDS.items()):
        p = sub.add_parser(
            name, help=help_text, description=help_text, formatter_class=HelpFormatter
        )
        _add_verbosity(p)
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


def setup_logging(verbose: bool = False, quiet: bool = False) -> None:
    """Messages of the ``uwml`` logger to stderr, ``uwml: `` first; idempotent."""
    level = logging.DEBUG if verbose else logging.WARNING if quiet else logging.INFO
    log.setLevel(level)
    if not any(getattr(h, "_uwml", False) for h in log.handlers):
        h = logging.StreamHandler()  # sys.stderr at the time of each message
        h.setFormatter(logging.Formatter("uwml: %(message)s"))
        h._uwml = True  # type: ignore[attr-defined]
        log.addHandler(h)
        log.propagate = False


def is_quiet(args: argparse.Namespace) -> bool:
    """Whether ``-q`` was given (to the main parser or the subcommand)."""
    return bool(getattr(args, "quiet", False))


def _main(argv: list[str]) -> int:
    if argv and argv[0] in _rust_programs():
        # Rust programs parse their own arguments (and print their own --help).
        from . import _uwml

        if {"-h", "--help"} & set(argv[1:]) and hasattr(signal, "SIGPIPE"):
            # Rust's print! panics on a closed pipe (Python ignores SIGPIPE); for the help text
            # the shell's way is right: `uwml rt --help | head` ends quietly (exit 141). Not for
            # a run: the runtime must reach its braked stop whatever happens to its stdout.
            signal.signal(signal.SIGPIPE, signal.SIG_DFL)
        return int(_uwml.run_program(argv[0], argv[1:]))
    parser = build_parser()
    args = parser.parse_args(argv)
    setup_logging(bool(getattr(args, "verbose", False)), is_quiet(args))
    run = getattr(args, "_run", None)
    if run is None:
        parser.print_help()
        return 0
    return int(run(args) or 0)


def main(argv: list[str] | None = None) -> int:
    try:
        code = _main(list(sys.argv[1:] if argv is None else argv))
        sys.stdout.flush()
        return code
    except KeyboardInterrupt:
        # Ctrl-C in a Python subcommand (or before a Rust program took over its signals): a
        # line instead of a traceback. A running `uwml rt` handles SIGINT itself (braked stop).
        print("uwml: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader went away (`uwml info | head`): stop quietly, as the shell's tools do.
        # Later flushes at exit would raise again: point stdout at /dev/null first.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE


if __name__ == "__main__":
    raise SystemExit(main())
