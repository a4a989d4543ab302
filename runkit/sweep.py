"""The sweep runner of every multi-run command: independent tasks in worker processes on this machine.

Each task must be self-contained (seeded by its own arguments) and should write its own result file
atomically, so that a sweep that stops keeps every finished task and a rerun skips them.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterable
from typing import TypeVar

from runkit.processes import die_with_parent, ignore_stop_signals

T = TypeVar("T")
R = TypeVar("R")


def _init_worker(parent_pid: int) -> None:
    die_with_parent(parent_pid)
    ignore_stop_signals()


def run_tasks(
    function: Callable[[T], R],
    items: Iterable[T],
    workers: int,
    on_done: Callable[[int, R], None] | None = None,
) -> list[R]:
    """`[function(x) for x in items]`, in `workers` spawned worker processes when workers > 1 (results in the
    order of `items`). `on_done(index, result)` is called in this process as each task finishes (in finishing
    order). Workers die with this process, even when it is killed with SIGKILL, and leave Ctrl-C and SIGTERM
    to it; `function` must be picklable (a module-level function)."""
    items = list(items)
    results: list[R] = [None] * len(items)  # type: ignore[list-item]
    if workers <= 1 or len(items) <= 1:
        for i, x in enumerate(items):
            results[i] = function(x)
            if on_done is not None:
                on_done(i, results[i])
        return results
    pool = mp.get_context("spawn").Pool(min(workers, len(items)), initializer=_init_worker, initargs=(os.getpid(),))
    with pool:
        for i, result in pool.imap_unordered(_Indexed(function), enumerate(items), chunksize=1):
            results[i] = result
            if on_done is not None:
                on_done(i, result)
    return results


class _Indexed:
    """function(x) -> (index, result), picklable."""

    def __init__(self, function: Callable) -> None:
        self.function = function

    def __call__(self, pair: tuple[int, object]) -> tuple[int, object]:
        index, item = pair
        return index, self.function(item)
