"""An advisory lock between processes that share a folder: one holds it, the others wait their turn."""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["exclusive_lock"]


@contextmanager
def exclusive_lock(path: str | os.PathLike[str], blocking: bool = True) -> Iterator[Path]:
    """Hold an exclusive ``flock`` on ``path`` (created empty if missing, never removed) for the ``with`` block.

    Other processes, and other ``exclusive_lock`` calls in this process, that ask for the same ``path`` wait
    until it is released, or raise ``BlockingIOError`` at once when ``blocking`` is False. It is not
    re-entrant: a blocking take nested inside a held one waits forever. The kernel releases the lock when its
    holder exits, killed or not, so a crash leaves no stale lock behind. POSIX only. On NFS Linux emulates
    flock with a process-wide byte-range lock: it still excludes other processes, but not a second take in
    the same process; a mount with ``local_lock=flock|all`` or ``nolock`` excludes nothing across machines.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        yield path
    finally:
        os.close(fd)  # closing the descriptor releases the lock
