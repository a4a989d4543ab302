"""runkit.sweep's Ray backend: a sweep's tasks as Ray remote tasks, on a running cluster or a new local instance.

runkit.sweep imports this module only for backend "ray", and this module imports ray only inside
`run_on_ray`, so every runkit module imports without ray installed.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Callable
from typing import Any

from runkit.errors import UsageError

__all__ = ["MAX_RETRIES", "run_on_ray"]

MAX_RETRIES = 3
"""Times Ray reruns a task whose worker process died (killed, out of memory, its node lost)."""


def _call(function: Callable[[Any], Any], item: Any, cwd: str) -> Any:
    os.chdir(cwd)  # relative paths in `item` mean what they mean to the process that started the sweep
    return function(item)


def _check_reachable(address: str) -> None:
    """UsageError when nothing accepts a connection at a `host:port` address within 5 s (ray.init would
    retry it for minutes); other forms (`auto`) are left to ray.init."""
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=5).close()
    except OSError as err:
        raise UsageError(f"nothing answers at --address {address}: {err}") from None


def run_on_ray(
    function: Callable[[Any], Any],
    items: list[Any],
    address: str | None,
    on_done: Callable[[int, Any], None] | None,
) -> list[Any]:
    """`[function(x) for x in items]` as Ray tasks of 1 CPU each, results in the order of `items`.

    `address`: the cluster to join (`host:port`, or `auto` for the one started on this machine); None
    starts a new Ray instance on this machine, stopped at the end. Each task runs in this process's working
    directory (the same path must exist on every node), and `on_done(index, result)` is called here as each
    task finishes. A task whose worker dies is rerun up to MAX_RETRIES times; an exception raised by
    `function` is re-raised here as itself (the Ray error, with the remote traceback, chained to it). No
    items: no Ray session (a rerun of a finished sweep needs no cluster).
    """
    if not items:
        return []
    import ray
    from ray.exceptions import RayTaskError

    if address is None:
        ray.init(address="local", include_dashboard=False)
    else:
        _check_reachable(address)
        try:
            ray.init(address=address)
        except ConnectionError as err:
            raise UsageError(f"cannot reach the Ray cluster at --address {address}: {err}") from None
    try:
        task = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(_call)
        pending = {task.remote(function, x, os.getcwd()): i for i, x in enumerate(items)}
        results: list[Any] = [None] * len(items)
        while pending:
            (ref,), _ = ray.wait(list(pending), num_returns=1)
            index = pending.pop(ref)
            try:
                results[index] = ray.get(ref)
            except RayTaskError as err:
                raise err.cause from err
            if on_done is not None:
                on_done(index, results[index])
        return results
    finally:
        ray.shutdown()
