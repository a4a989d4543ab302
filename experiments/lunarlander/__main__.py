"""python -m experiments.lunarlander {sources,weights,compare,report,all}: the paper's LunarLander experiment."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from experiments.cli import run_command
from experiments.lunarlander import commands


def main(argv: Sequence[str] | None = None) -> int:
    return run_command(commands.build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
