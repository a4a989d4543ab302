"""python -m experiments.carracing COMMAND: the paper's CarRacing experiment (road friction; see --help)."""

from __future__ import annotations

import signal
import sys
from collections.abc import Sequence

from experiments.carracing import commands
from runkit.errors import UsageError, fail


def main(argv: Sequence[str] | None = None) -> int:
    parser = commands.build_parser()
    args = parser.parse_args(argv)
    # SIGTERM unwinds like Ctrl-C, so worker pools are terminated instead of left running.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    try:
        return args.run(args)
    except UsageError as exc:
        fail(str(exc))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
