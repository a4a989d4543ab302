"""python -m experiments.carracing COMMAND: the paper's CarRacing experiment (road friction; see --help)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from experiments.carracing import commands
from experiments.cli import run_command


def main(argv: Sequence[str] | None = None) -> int:
    return run_command(commands.build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
