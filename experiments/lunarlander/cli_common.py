"""Shared pieces of the LunarLander commands: output folders, model cards, parallel jobs."""

from __future__ import annotations

import shlex
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar

from runkit.errors import UsageError
from runkit.provenance import git_commit, versions
from runkit.runs import write_json
from runkit.sweep import run_tasks

T = TypeVar("T")
R = TypeVar("R")

CARD_FILE = "model_card.json"


def command_line() -> str:
    """The command that is running, as a user would type it."""
    return "python -m experiments.lunarlander " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def provenance() -> dict[str, Any]:
    """Command, package versions and git commit, for model cards and result files."""
    return {"command": command_line(), "versions": versions(), "git_commit": git_commit()}


def check_writable(folder: Path, force: bool) -> None:
    """UsageError if ``folder`` already holds a model card or result and ``force`` is not set."""
    if (folder / CARD_FILE).exists() and not force:
        raise UsageError(f"{folder} already holds a trained source; pass --force to overwrite it")


def write_card(folder: Path, body: dict[str, Any]) -> None:
    """Write ``model_card.json`` (provenance, then body: a command in body wins) into ``folder``."""
    write_json(folder / CARD_FILE, {**provenance(), **body})


def run_jobs(
    function: Callable[[T], R], items: Iterable[T], jobs: int, backend: str = "local", address: str | None = None
) -> list[R]:
    """``[function(x) for x in items]`` (order kept) with runkit.sweep's runner: in ``jobs`` worker processes
    when jobs > 1, which die with this process, even when it is killed with SIGKILL; with ``backend="ray"``
    as Ray tasks on the cluster at ``address`` (None: a new local Ray instance)."""
    return run_tasks(function, items, jobs, backend=backend, address=address)
