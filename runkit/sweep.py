"""The sweep runner of every multi-run command: independent tasks in worker processes on this machine
(backend "local", the default) or as Ray tasks on a cluster (backend "ray", runkit.ray_backend; docs/scale.md).

Each task must be self-contained (seeded by its own arguments) and should write its own result file
atomically, so that a sweep that stops keeps every finished task and a rerun skips them. Sweeps that several
calls may run at once on one output folder (`run_shared_tasks`) also claim each task's file with a lock, so a
task is computed by one call only.
"""

from __future__ import annotations

import importlib.util
import multiprocessing as mp
import os
from collections.abc import Callable, Iterable
from functools import partial
from typing import Generic, Protocol, TypeVar

from runkit.cli import ArgumentParser
from runkit.errors import UsageError
from runkit.processes import die_with_parent, ignore_interrupt

__all__ = [
    "BACKENDS",
    "RAY_MISSING",
    "SharedTask",
    "add_backend_arguments",
    "check_backend",
    "run_shared_tasks",
    "run_tasks",
]

T = TypeVar("T")
R = TypeVar("R")
T_contra = TypeVar("T_contra", contravariant=True)
R_co = TypeVar("R_co", covariant=True)

BACKENDS = ("local", "ray")
RAY_MISSING = "--backend ray needs the ray package: pip install -e '.[ray]'"


def check_backend(backend: str, address: str | None) -> None:
    """UsageError unless `backend` is one of BACKENDS, ray is installed for "ray", and an `address` comes
    with "ray" only. Imports nothing."""
    if backend not in BACKENDS:
        raise UsageError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "ray" and importlib.util.find_spec("ray") is None:
        raise UsageError(RAY_MISSING)
    if address is not None and backend != "ray":
        raise UsageError("--address is the Ray cluster's address: it needs --backend ray")


def add_backend_arguments(parser: ArgumentParser) -> None:
    """Add `--backend {local,ray}` and `--address ADDR` to `parser` (pass them to run_tasks), with check_backend
    as a parse-time check: a bad pair, or ray without the ray package, fails before any work."""
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="where the tasks run: local (worker processes on this machine) or ray (Ray tasks of "
        "1 CPU each on the cluster at --address, or on a new local Ray instance; docs/scale.md)",
    )
    parser.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="the Ray cluster to run on (host:port, or auto: the one started on this machine); only with --backend ray",
    )
    parser.add_check(lambda args: check_backend(args.backend, args.address))


def _init_worker(parent_pid: int) -> None:
    die_with_parent(parent_pid)
    ignore_interrupt()


def run_tasks(
    function: Callable[[T], R],
    items: Iterable[T],
    workers: int,
    on_done: Callable[[int, R], None] | None = None,
    backend: str = "local",
    address: str | None = None,
) -> list[R]:
    """`[function(x) for x in items]`, results in the order of `items`; `on_done(index, result)` is called in
    this process as each task finishes (in finishing order). `function` must be picklable (a module-level
    function).

    backend "local": in `workers` spawned worker processes when workers > 1, which die with this process,
    even when it is killed with SIGKILL, and leave Ctrl-C to it (SIGTERM stops them: Pool.terminate uses it).
    backend "ray": as Ray tasks of 1 CPU each on the cluster at `address` (None: a new local Ray instance), as
    many at once as it has CPUs (`workers` does not apply), a task whose worker dies rerun
    (runkit.ray_backend.run_on_ray).
    UsageError for a bad backend/address pair (check_backend)."""
    check_backend(backend, address)
    items = list(items)
    if backend == "ray":
        from runkit.ray_backend import run_on_ray

        return run_on_ray(function, items, address, on_done)
    if workers <= 1 or len(items) <= 1:
        results = []
        for i, x in enumerate(items):
            results.append(function(x))
            if on_done is not None:
                on_done(i, results[i])
        return results
    done: dict[int, R] = {}
    pool = mp.get_context("spawn").Pool(min(workers, len(items)), initializer=_init_worker, initargs=(os.getpid(),))
    try:
        for i, result in pool.imap_unordered(_Indexed(function), enumerate(items), chunksize=1):
            done[i] = result
            if on_done is not None:
                on_done(i, result)
        pool.close()  # the workers exit on the queue's end marker
        pool.join()
    finally:
        pool.terminate()  # on an error or a stop signal: SIGTERM (the workers do not ignore it), then join
    return [done[i] for i in range(len(items))]


class SharedTask(Protocol[T_contra, R_co]):
    """A task of `run_shared_tasks`: ``task(item, wait)`` returns the item's result, or None when ``wait`` is
    False and another call holds the claim on the item's result file."""

    def __call__(self, item: T_contra, /, wait: bool = True) -> R_co | None: ...


def run_shared_tasks(
    function: SharedTask[T, R],
    items: Iterable[T],
    workers: int,
    backend: str = "local",
    address: str | None = None,
) -> list[R]:
    """`run_tasks` for tasks that other calls on the same output folder may be running at the same time.
    `function(x, wait)` claims x's result file (runkit.locking.compute_once) and returns x's result; with `wait`
    False it returns None at once when another call holds the claim. Every task is first tried with `wait`
    False, so this call computes the tasks no other call is computing; the ones held elsewhere are then run
    with `wait` True, which waits for their holders and reads what they wrote (or computes a task whose holder
    died first). Results in the order of `items`."""
    items = list(items)
    results = run_tasks(partial(function, wait=False), items, workers, backend=backend, address=address)
    busy = [i for i, result in enumerate(results) if result is None]
    if busy:
        print(f"{len(busy)} of {len(items)} tasks are being run by another call: waiting for them", flush=True)
        waited = run_tasks(
            partial(function, wait=True), [items[i] for i in busy], workers, backend=backend, address=address
        )
        for i, result in zip(busy, waited, strict=True):
            results[i] = result
    missing = [i for i, result in enumerate(results) if result is None]
    if missing:
        raise RuntimeError(f"tasks {missing} returned no result when called with wait=True")
    return [result for result in results if result is not None]


class _Indexed(Generic[T, R]):
    """function(x) -> (index, result), picklable."""

    def __init__(self, function: Callable[[T], R]) -> None:
        self.function = function

    def __call__(self, pair: tuple[int, T]) -> tuple[int, R]:
        index, item = pair
        return index, self.function(item)
