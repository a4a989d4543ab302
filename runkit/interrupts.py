"""SIGINT / SIGTERM for long runs: stop at a safe point, resume later, exit 128 + signal number."""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable
from types import FrameType, TracebackType

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(Exception):
    """Raised in the main thread when a stop signal asks the run to end now."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        """The shell's convention for a process ended by a signal: 128 + its number (130 for SIGINT)."""
        return 128 + self.signum


class StopSignals:
    """Context manager that turns SIGINT and SIGTERM into an orderly stop.

    deferred=False: the first signal raises `Interrupted` at once (for work that writes each finished
    unit atomically, so nothing needs saving). deferred=True: the first signal only sets `requested`
    (the run checks it at its next safe point, e.g. a checkpoint boundary, and stops there); a second
    signal raises `Interrupted` at once. The previous handlers come back on exit.
    """

    def __init__(self, deferred: bool, notice: str = "") -> None:
        self.deferred = deferred
        self.notice = notice
        self.signum: int | None = None
        self._previous: dict[int, Callable[[int, FrameType | None], object] | int | signal.Handlers | None] = {}

    @property
    def requested(self) -> bool:
        """True once a stop signal has arrived."""
        return self.signum is not None

    @property
    def exit_code(self) -> int:
        """128 + the first signal's number."""
        return 128 + (self.signum or signal.SIGINT)

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        first = self.signum is None
        if first:
            self.signum = signum
        if self.deferred and first:
            if self.notice:
                print(f"\n{signal.Signals(signum).name}: {self.notice}", file=sys.stderr, flush=True)
            return
        raise Interrupted(signum)

    def __enter__(self) -> StopSignals:
        for sig in STOP_SIGNALS:
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(
        self, kind: type[BaseException] | None, value: BaseException | None, traceback: TracebackType | None
    ) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
