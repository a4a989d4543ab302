"""The one kind of user error every command line reports the same way: one line on stderr, exit code 2."""

from __future__ import annotations

import sys
from typing import NoReturn

__all__ = ["EXIT_USAGE", "UsageError", "fail", "one_line"]

EXIT_USAGE = 2
"""Exit status of a command given bad arguments or bad input (argparse's own convention)."""


class UsageError(Exception):
    """A user mistake (bad argument, missing or unusable file): reported in one line, exit code 2."""


def one_line(message: str) -> str:
    """`message` with its lines joined by spaces (an error report is always a single line)."""
    return " ".join(line.strip() for line in str(message).splitlines() if line.strip())


def fail(message: str) -> NoReturn:
    """Print `error: message` (on one line) to stderr and exit with code 2."""
    print(f"error: {one_line(message)}", file=sys.stderr)
    raise SystemExit(EXIT_USAGE)
