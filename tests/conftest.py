"""Fixtures for every test folder: a command's `main(argv)` run in the test's own process.

A process start costs seconds of imports here (torch alone about 3 s), so tests run a command's refusals, and
the short runs they check, in process; the runs that must cross the interpreter boundary (signals, resumes)
start processes of their own, and tests/reliability checks every bad-input case across that boundary.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Sequence
from typing import NamedTuple

import pytest

Main = Callable[[list[str]], object]
"""A command's entry point: `main(argv)`, returning its exit code (None for 0) or raising SystemExit."""


class CommandResult(NamedTuple):
    """What a command run in process gave: exit code, standard output, standard error."""

    code: int
    out: str
    err: str


@pytest.fixture
def run_main(capsys: pytest.CaptureFixture[str]) -> Callable[[Main, Sequence[str]], CommandResult]:
    """`run_main(main, argv)`: run `main(argv)` here and return its CommandResult (only what the command
    printed). The SIGTERM and SIGINT handlers it installs (the long commands stop cleanly on a signal) are
    restored after it."""

    def run(main: Main, argv: Sequence[str]) -> CommandResult:
        capsys.readouterr()  # what the test printed before is not the command's
        handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT)}
        try:
            code = main(list(argv))
        except SystemExit as stop:
            code = stop.code
        finally:
            for sig, handler in handlers.items():
                signal.signal(sig, handler)
        out, err = capsys.readouterr()
        return CommandResult(0 if code is None else int(code), out, err)

    return run


@pytest.fixture
def refusal(run_main: Callable[[Main, Sequence[str]], CommandResult]) -> Callable[[Main, Sequence[str]], str]:
    """`refusal(main, argv)`: the error line of a command that must refuse `argv`; asserts the project's form
    of a refusal: exit code 2 and one line on standard error, starting "error: "."""

    def refused(main: Main, argv: Sequence[str]) -> str:
        code, _, err = run_main(main, argv)
        assert code == 2, err
        assert len(err.strip().splitlines()) == 1 and err.startswith("error: "), err
        return err

    return refused
