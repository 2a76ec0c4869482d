"""``uwml config example``: print a commented starter configuration for ``uwml rt``/``uwml demo``.

The starter is the configuration ``uwml demo`` runs by default (the repository's
``configs/demo.toml``, shipped with the package): every key with its unit and a comment on why
it has its value. ``uwml config example > my.toml``, edit, then ``uwml demo --config my.toml``
or ``uwml rt --config my.toml --bus ...``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..cli import Command, command, log

HEADER = """\
# A starter configuration for `uwml rt --config FILE` and `uwml demo --config FILE`, printed by
# `uwml config example` (uwml {version}). It is the one `uwml demo` runs by default: the paper's
# experiment (Table 6 ASTSMC-ESO) against the simulated drives of `uwml plant`. The bench file
# it names is compiled into uwml (uwml.paper_experiment_bench_toml()); the documentation it
# names is in the project's docs/ folder.

"""


def example_text() -> str:
    """The commented starter configuration (a header, then the shipped demo configuration)."""
    from .. import __version__
    from ..data import demo_config_text

    return HEADER.format(version=__version__) + demo_config_text()


@command("config", "print a commented starter configuration (uwml config example > my.toml)")
def configure(parser: argparse.ArgumentParser) -> Command:
    parser.add_argument(
        "what",
        choices=["example", "path"],
        help="example: print the starter configuration; path: print where the shipped "
        "default configuration of uwml demo is",
    )
    parser.add_argument(
        "--out", type=Path, metavar="FILE", help="write to FILE instead of standard output"
    )

    def run(args: argparse.Namespace) -> int:
        from ..data import demo_config_path

        text = example_text() if args.what == "example" else f"{demo_config_path()}\n"
        if args.out is None:
            sys.stdout.write(text)
        else:
            args.out.write_text(text, encoding="utf-8")
            log.info("wrote %s", args.out)
        return 0

    return run
