"""``uwml info``: the leg model at the paper's start pose and the trajectory's envelope."""
from __future__ import annotations

import argparse

from ..cli import command


@command("info", "print the leg model at the paper's start pose and the gait's joint-space envelope")
def configure(parser: argparse.ArgumentParser):
    def run(args: argparse.Namespace) -> int:
        from .. import _uwml

        print(f"uwml {_uwml.__version__}")
        return 0

    return run
