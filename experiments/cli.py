"""What every experiment's `python -m experiments.NAME` shares: the flags of its subcommands and the entry
point (parse, run, map errors).

Each `add_*` helper adds one flag to a (sub)parser with its type, and the default and help given to it;
runkit.cli's HelpFormatter shows the default in --help.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from runkit.cli import ArgumentParser, float_range, nonnegative_int, positive_int
from runkit.errors import UsageError, fail

#: argparse type of a discount factor: a number in [0, 1).
DISCOUNT = float_range(0.0, 1.0, include_high=False)


def experiment_parser(
    name: str, description: str, parser_class: type[ArgumentParser] = ArgumentParser
) -> tuple[ArgumentParser, argparse._SubParsersAction]:
    """The parser of `python -m experiments.NAME` (of `parser_class`) and its required subcommands, to which
    each subcommand adds its parser (`add_parser`)."""
    parser = parser_class(prog=f"python -m experiments.{name}", description=description)
    return parser, parser.add_subparsers(required=True, metavar="command")


def add_folder(parser: argparse.ArgumentParser, flag: str, default: Path | None, text: str) -> None:
    """`flag FOLDER` (a Path), e.g. --sources or --out."""
    parser.add_argument(flag, type=Path, default=default, help=text)


def add_count(parser: argparse.ArgumentParser, flag: str, default: int | None, text: str) -> None:
    """`flag N`, an integer >= 1 (env steps, episodes, seeds); None: the command chooses."""
    parser.add_argument(flag, type=positive_int, default=default, help=text)


def add_seed(parser: argparse.ArgumentParser, default: int, text: str) -> None:
    """--seed, an integer >= 0."""
    parser.add_argument("--seed", type=nonnegative_int, default=default, help=text)


def add_discount(parser: argparse.ArgumentParser, default: float | None, text: str) -> None:
    """--gamma, a discount factor in [0, 1)."""
    parser.add_argument("--gamma", type=DISCOUNT, default=default, help=text)


def add_jobs(parser: argparse.ArgumentParser, what: str, default: int = 1) -> None:
    """--jobs: how many of `what` (e.g. "sources trained") run in parallel, one process each."""
    parser.add_argument("--jobs", type=positive_int, default=default, help=f"{what} in parallel (one process each)")


def add_switch(parser: argparse.ArgumentParser, flag: str, text: str) -> None:
    """`flag`, off unless given (e.g. --force, --quick)."""
    parser.add_argument(flag, action="store_true", help=text)


def add_json(parser: argparse.ArgumentParser, what: str) -> None:
    """--json PATH (also write `what`, e.g. "the matrix", as JSON there) and --force (overwrite an existing one)."""
    parser.add_argument("--json", type=Path, default=None, help=f"also write {what} as JSON here")
    add_switch(parser, "--force", "overwrite an existing --json file")


def add_tasks(parser: argparse.ArgumentParser, flag: str, tasks: Iterable[str], text: str) -> None:
    """`flag NAME [NAME ...]`, some of the source `tasks` (default all of them, in the order given)."""
    names = list(tasks)
    parser.add_argument(flag, nargs="+", choices=names, default=list(names), help=text)


def add_targets(parser: argparse.ArgumentParser, kind: Callable[[str], str], text: str) -> None:
    """--targets TARGET [TARGET ...], each read by `kind` (a target's canonical name); None: the command's own."""
    parser.add_argument("--targets", nargs="+", type=kind, default=None, help=text)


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
