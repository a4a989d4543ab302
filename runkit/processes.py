"""Worker processes that cannot outlive the process that started them (Linux prctl PR_SET_PDEATHSIG)."""

from __future__ import annotations

import ctypes
import os
import signal
import sys

_PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int | None = None) -> None:
    """Make the calling process receive SIGKILL when its parent exits, even by SIGKILL.

    Call it first thing in a worker process (a Pool initializer, a VecEnv factory). `parent_pid`, when
    given, closes the race where the parent died before the call: the worker then exits at once. A no-op
    outside Linux.
    """
    if not sys.platform.startswith("linux"):
        return
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
    if parent_pid is not None and os.getppid() != parent_pid:
        os._exit(1)


def ignore_stop_signals() -> None:
    """Ignore SIGINT and SIGTERM in a worker: the main process handles them and then closes its workers
    (Ctrl-C in a terminal, or `kill` of the process group, reaches every process of the group)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def ignore_interrupt() -> None:
    """Ignore SIGINT in a pool worker: Ctrl-C in a terminal reaches every process of the group, and the main
    process handles it. SIGTERM stays deliverable, because multiprocessing's Pool.terminate stops its workers
    with it (a worker ignoring it would hang the pool's shutdown)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
