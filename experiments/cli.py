"""The entry point every experiment's `python -m experiments.NAME` shares: parse, run, map errors."""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence

from runkit.errors import UsageError, fail


def run_command(parser: argparse.ArgumentParser, argv: Sequence[str] | None = None) -> int:
    """Parse `argv` and call the chosen subcommand's `run(args)`; a UsageError is one line and exit code 2,
    Ctrl-C exit code 130. SIGTERM unwinds like Ctrl-C, so worker pools are terminated instead of left running."""
    args = parser.parse_args(argv)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    try:
        return int(args.run(args))
    except UsageError as exc:
        fail(str(exc))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
