"""Advisory locks between processes that share a folder: one holds a lock, the others wait their turn or pass."""

from __future__ import annotations

import errno
import fcntl
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TypeVar

__all__ = ["claim", "compute_once", "exclusive_lock", "lock_file_for"]

R = TypeVar("R")


def lock_file_for(path: str | os.PathLike[str]) -> Path:
    """The lock file that claims ``path`` while it is made: ``.NAME.lock`` beside it (``.gitignore``: ``.*.lock``)."""
    path = Path(path)
    return path.parent / f".{path.name}.lock"


@contextmanager
def claim(path: str | os.PathLike[str], wait: bool = True, on_wait: Callable[[], None] | None = None) -> Iterator[bool]:
    """Take an exclusive ``flock`` on ``path`` (created empty if missing, never removed) for the ``with`` block;
    yields True once it is held. Other processes, and other takes in this process, that ask for the same
    ``path`` wait until it is released (calling ``on_wait()`` first, if given, when they have to wait); with
    ``wait`` False they do not wait and get False (not held) instead.

    It is not re-entrant: a waiting take nested inside a held one waits forever. The kernel releases the lock
    when its holder exits, killed or not, so a crash leaves no stale lock behind. POSIX only. On NFS Linux
    emulates flock with a process-wide byte-range lock: it still excludes other processes, but not a second
    take in the same process; a mount with ``local_lock=flock|all`` or ``nolock`` excludes nothing across
    machines.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        yield _take(fd, wait, on_wait)
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def _take(fd: int, wait: bool, on_wait: Callable[[], None] | None) -> bool:
    """flock ``fd`` exclusively: True once held; False at once when another holds it and ``wait`` is False."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        if not wait:
            return False
    if on_wait is not None:
        on_wait()
    fcntl.flock(fd, fcntl.LOCK_EX)
    return True


@contextmanager
def exclusive_lock(
    path: str | os.PathLike[str], blocking: bool = True, on_wait: Callable[[], None] | None = None
) -> Iterator[Path]:
    """`claim` that must be held: yields ``path``, or raises ``BlockingIOError`` at once when ``blocking`` is
    False and another holds it."""
    with claim(path, wait=blocking, on_wait=on_wait) as held:
        if not held:
            raise BlockingIOError(errno.EWOULDBLOCK, "locked by another holder", str(path))
        yield Path(path)


def compute_once(
    path: str | os.PathLike[str], wait: bool, find: Callable[[], R | None], make: Callable[[], R]
) -> R | None:
    """The result that lives at ``path``, computed by one process only among those sharing the folder:
    ``find()`` (the result when its files exist, else None), checked again once ``path``'s claim
    (`lock_file_for`) is held, else ``make()``, which computes and writes it holding the claim. None when
    ``wait`` is False and another process holds the claim (runkit.sweep.run_shared_tasks)."""
    found = find()
    if found is not None:
        return found
    with claim(lock_file_for(path), wait) as held:
        found = find()  # made by another process since the check above
        if found is not None or not held:
            return found
        return make()
