"""Every bad-input case of reliability_cases.CASES (the table in docs/reliability.md): exit code 2, one line,
no traceback, nothing changed or created; and the docs match the case list."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from reliability_cases import CASES, DOC, REPO, Case, build_sandbox, render, snapshot


def _sandbox_root() -> Path:
    return Path(tempfile.mkdtemp(prefix="reliability-"))


def _make_read_only(folder: Path) -> None:
    """chmod 555; under root (which permission bits do not bind) also the immutable attribute, if allowed."""
    os.chmod(folder, 0o555)
    if os.access(folder, os.W_OK) and shutil.which("chattr"):
        subprocess.run(["chattr", "+i", str(folder)], capture_output=True)


def _remove(base: Path) -> None:
    for path in [base, *base.rglob("*")]:
        if path.is_dir() and not path.is_symlink():
            if not os.access(path, os.W_OK) and shutil.which("chattr"):
                subprocess.run(["chattr", "-i", str(path)], capture_output=True)
            os.chmod(path, 0o777)
    shutil.rmtree(base, ignore_errors=True)


def _changes(before: dict[str, str], after: dict[str, str]) -> dict[str, tuple[str | None, str | None]]:
    keys = sorted(before.keys() | after.keys())
    return {k: (before.get(k), after.get(k)) for k in keys if before.get(k) != after.get(k)}


def _prepare(base: Path, case: Case) -> Path:
    sandbox = base / "sandbox"
    sandbox.mkdir()
    build_sandbox(sandbox, case)
    _make_read_only(sandbox / "ro")
    if "ro/" in case.command and os.access(sandbox / "ro", os.W_OK):
        pytest.skip("cannot make a folder read-only here (root without chattr +i)")
    return sandbox


def run_cli(case: Case) -> tuple[subprocess.CompletedProcess, dict]:
    """Run a command-line case in a fresh sandbox; (the finished process, what changed in the sandbox)."""
    base = _sandbox_root()
    try:
        sandbox = _prepare(base, case)
        before = snapshot(sandbox)
        env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
        env["PYTHONPATH"] = str(REPO)
        argv = [sys.executable, *case.argv[1:]]
        result = subprocess.run(argv, cwd=sandbox, env=env, capture_output=True, text=True, timeout=180)
        return result, _changes(before, snapshot(sandbox))
    finally:
        _remove(base)


@pytest.mark.parametrize("case", [c for c in CASES if not c.python], ids=lambda c: c.id[:80])
def test_command_line_case(case: Case) -> None:
    result, changed = run_cli(case)
    lines = result.stderr.splitlines()
    assert result.returncode == 2, result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    assert len(lines) == 1, result.stderr[-3000:]
    assert lines[0].startswith(case.message) if case.prefix else lines[0] == case.message, lines[0]
    assert not changed, f"the sandbox changed: {changed}"


@pytest.fixture(scope="module")
def namespace() -> dict:
    import gymnasium
    import numpy as np

    import offroad_sim  # noqa: F401  (registers the env id)
    from offroad_sim.env import OffroadNavEnv
    from terrains import TerrainSpec

    env = gymnasium.make("offroad_sim/OffroadNav-v0", terrain="grass")
    env.reset(seed=0)
    yield {"gymnasium": gymnasium, "np": np, "OffroadNavEnv": OffroadNavEnv, "TerrainSpec": TerrainSpec, "env": env}
    env.close()


@pytest.mark.parametrize("case", [c for c in CASES if c.python], ids=lambda c: c.id[:80])
def test_python_case(case: Case, namespace: dict, monkeypatch) -> None:
    base = _sandbox_root()
    try:
        sandbox = _prepare(base, case)
        before = snapshot(sandbox)
        monkeypatch.chdir(sandbox)
        with pytest.raises(Exception) as info:  # noqa: B017 - the type is checked by name below
            exec(case.command, dict(namespace))
        message = str(info.value)
        assert type(info.value).__name__ == case.exception, repr(info.value)
        assert message.startswith(case.message) if case.prefix else message == case.message, message
        assert "\n" not in message
        assert not _changes(before, snapshot(sandbox))
    finally:
        _remove(base)


def test_docs_table_is_generated_from_the_case_list() -> None:
    assert DOC.is_file() and DOC.read_text() == render(), "run `python tests/reliability/make_table.py`"


def test_cases_are_distinct() -> None:
    commands = [c.command for c in CASES]
    assert len(set(commands)) == len(commands)
