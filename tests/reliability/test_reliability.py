"""Every bad-input case of reliability_cases.CASES (the table in docs/reliability.md): exit code 2, one line,
no traceback, nothing changed or created; and the docs match the case list."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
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


class Launcher:
    """launcher.py, started once: runs each command in a forked child of a process with the libraries imported."""

    def __init__(self) -> None:
        self.process = subprocess.Popen(
            [sys.executable, str(Path(__file__).with_name("launcher.py"))],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=_command_env(),
        )
        assert json.loads(self._reply()) == {"ready": True}

    def _reply(self) -> str:
        assert self.process.stdout is not None
        line = self.process.stdout.readline()
        if not line:
            raise RuntimeError(f"launcher.py stopped (exit code {self.process.poll()})")
        return line

    def run(self, argv: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
        """`python -m` argv[2:] in `cwd`: the finished process (text stdout and stderr), as subprocess.run gives."""
        with tempfile.TemporaryDirectory() as tmp:
            out, err = Path(tmp) / "stdout", Path(tmp) / "stderr"
            request = {"argv": argv[2:], "cwd": str(cwd), "env": env, "stdout": str(out), "stderr": str(err)}
            assert self.process.stdin is not None
            self.process.stdin.write(json.dumps(request) + "\n")
            self.process.stdin.flush()
            code = json.loads(self._reply())["returncode"]
            return subprocess.CompletedProcess(argv, code, out.read_text(), err.read_text())

    def close(self) -> None:
        assert self.process.stdin is not None
        try:
            self.process.stdin.close()
            self.process.wait(timeout=60)
        finally:
            self.process.kill()


def _command_env() -> dict[str, str]:
    """The environment a command runs in: this one, without a display, with the repository on the path."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = str(REPO)
    return env


@pytest.fixture(scope="module")
def launcher() -> Iterator[Launcher]:
    started = Launcher()
    yield started
    started.close()


def run_cli(case: Case, launcher: Launcher) -> tuple[subprocess.CompletedProcess, dict]:
    """Run a command-line case in a fresh sandbox; (the finished process, what changed in the sandbox)."""
    base = _sandbox_root()
    try:
        sandbox = _prepare(base, case)
        before = snapshot(sandbox)
        result = launcher.run(case.argv, sandbox, _command_env())
        return result, _changes(before, snapshot(sandbox))
    finally:
        _remove(base)


@pytest.mark.parametrize("case", [c for c in CASES if not c.python], ids=lambda c: c.id[:80])
def test_command_line_case(case: Case, launcher: Launcher) -> None:
    result, changed = run_cli(case, launcher)
    lines = result.stderr.splitlines()
    assert result.returncode == 2, result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    assert len(lines) == 1, result.stderr[-3000:]
    assert lines[0].startswith(case.message) if case.prefix else lines[0] == case.message, lines[0]
    assert not changed, f"the sandbox changed: {changed}"


SAMPLE = [next(c for c in CASES if c.id.startswith(m)) for m in ("offroad_sim.train", "offroad_sim.adapt", "terrains")]
"""One case per command family, run both ways."""


@pytest.mark.parametrize("case", SAMPLE, ids=lambda c: c.id[:80])
def test_the_launcher_gives_what_a_fresh_interpreter_gives(case: Case, launcher: Launcher) -> None:
    results = []
    for run in (launcher.run, _fresh_interpreter):
        base = _sandbox_root()
        try:
            results.append(run(case.argv, _prepare(base, case), _command_env()))
        finally:
            _remove(base)
    forked, fresh = results
    assert (forked.returncode, forked.stdout, forked.stderr) == (fresh.returncode, fresh.stdout, fresh.stderr)


def _fresh_interpreter(argv: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *argv[1:]], cwd=cwd, env=env, capture_output=True, text=True, timeout=180)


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
