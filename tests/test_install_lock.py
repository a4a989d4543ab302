"""The install is locked and CI fails unless the suite passes.

- requirements/constraints.txt pins (==) every distribution the project (with its dev extra) pulls into the
  running environment, at the installed version;
- every pip install in the Makefile uses the lock as a constraint file, and a newer lock reinstalls;
- .ci/run runs the suite as `make test` does and fails unless pytest passes (exit code 5, "no tests collected",
  included).

No network; a few seconds (make dry runs and .ci/run with a stand-in python).
"""

import os
import re
import shutil
import subprocess
import time
from importlib.metadata import PackageNotFoundError, distribution

import pytest
from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet
from packaging.utils import canonicalize_name

from offroad_sim.constants import REPO_DIR

LOCK = REPO_DIR / "requirements" / "constraints.txt"
CI = REPO_DIR / ".ci" / "run"
PROJECT = "carol-offroad"


def locked() -> dict[str, str]:
    pins = {}
    for line in LOCK.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, sep, version = line.partition("==")
            assert sep and version and not any(c in name for c in "<>=!~[;@ "), f"not an exact pin: {line!r}"
            pins[canonicalize_name(name)] = version.strip()
    return pins


def pulled_in(name: str, extras: frozenset[str]) -> dict[str, str]:
    """Installed distributions that ``name[extras]`` requires, recursively (markers evaluated here): name -> version."""
    found: dict[str, str] = {}
    seen: set[tuple[str, frozenset[str]]] = set()
    todo = [(canonicalize_name(name), extras)]
    while todo:
        key = todo.pop()
        if key in seen:
            continue
        seen.add(key)
        dist_name, dist_extras = key
        try:
            dist = distribution(dist_name)
        except PackageNotFoundError:
            pytest.fail(f"{dist_name} is required (by {PROJECT}[dev]) but not installed")
        found[dist_name] = dist.version
        for text in dist.requires or []:
            req = Requirement(text)
            if req.marker is None or any(req.marker.evaluate({"extra": e}) for e in dist_extras | {""}):
                todo.append((canonicalize_name(req.name), frozenset(req.extras)))
    del found[canonicalize_name(name)]
    return found


def _make(*args: str) -> subprocess.CompletedProcess:
    """`make args` in the checkout, with no MAKEFLAGS of the caller."""
    env = {**os.environ, "MAKEFLAGS": ""}
    return subprocess.run(["make", "--no-print-directory", *args], cwd=REPO_DIR, capture_output=True, text=True,
                          timeout=60, env=env)  # fmt: skip


needs_make = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")


def _pip_installs(run: subprocess.CompletedProcess) -> list[str]:
    """The pip install commands of a make dry run."""
    assert run.returncode == 0, run.stderr
    return [line for line in run.stdout.splitlines() if re.search(r"\bpip install\b", line)]


def test_the_lock_pins_every_installed_dependency_at_its_installed_version():
    pins = locked()
    installed = pulled_in(PROJECT, frozenset({"dev"}))
    assert {"torch", "gymnasium", "box2d", "dm-tree", "pytest", "ruff"} <= set(installed)
    missing = sorted(set(installed) - set(pins))
    assert not missing, f"not in {LOCK.name} (run `make lock`): {missing}"
    # `==2.13.0` matches the installed CPU wheel 2.13.0+cpu: the lock pins torch without the local tag.
    wrong = {n: (v, pins[n]) for n, v in installed.items() if not SpecifierSet(f"=={pins[n]}").contains(v, True)}
    assert not wrong, f"installed version differs from {LOCK.name} (installed, locked): {wrong}"
    for tool in ("pip", "setuptools"):  # the Makefile installs them from the lock first
        assert tool in pins


@needs_make
def test_the_lock_has_no_cuda_packages_and_the_install_asks_for_its_torch(tmp_path):
    pins = locked()
    assert not [n for n in pins if n.startswith(("nvidia-", "cuda-", "triton"))]
    assert "+" not in pins["torch"]
    installs = _pip_installs(_make("-n", "install", f"STAMP={tmp_path / 'stamp'}"))
    torch = [word for line in installs for word in line.split() if word.startswith("torch==")]
    assert torch == [f"torch=={pins['torch']}"]


@needs_make
def test_a_lock_newer_than_the_install_reinstalls_under_it(tmp_path):
    stamp, lock = tmp_path / "stamp", tmp_path / "constraints.txt"
    shutil.copy(LOCK, lock)
    stamp.touch()
    later = time.time() + 1000  # the stamp newer than pyproject.toml
    os.utime(stamp, (later, later))
    os.utime(lock, (later - 10, later - 10))
    assert _pip_installs(_make("-n", "install", f"STAMP={stamp}", f"LOCK={lock}")) == []
    os.utime(lock, (later + 10, later + 10))
    installs = _pip_installs(_make("-n", "install", f"STAMP={stamp}", f"LOCK={lock}"))
    assert installs and all(f"-c {lock}" in line for line in installs), installs


@needs_make
def test_every_pip_install_in_the_makefile_is_constrained_by_the_lock(tmp_path):
    lock = str(LOCK.relative_to(REPO_DIR))
    for target in ("install", "lock"):
        # A dry run with a missing stamp and lock venv prints every install command, variables expanded.
        dry_run = _make("-n", target, f"STAMP={tmp_path / 'stamp'}", f"LOCK_VENV={tmp_path / 'lockvenv'}")
        installs = _pip_installs(dry_run)
        assert installs, target
        for line in installs:
            assert f"-c {lock}" in line, line
    plain = _make("-n", "install", f"STAMP={tmp_path / 'stamp'}").stdout
    assert "torch==" in plain and "--index-url" not in plain and "--extra-index-url" not in plain
    cpu = _make("-n", "install", f"STAMP={tmp_path / 'stamp'}", "TORCH_INDEX=https://download.pytorch.org/whl/cpu")
    torch_line = next(line for line in cpu.stdout.splitlines() if "torch==" in line)
    assert "--extra-index-url https://download.pytorch.org/whl/cpu" in torch_line


@needs_make
@pytest.mark.parametrize("pytest_exit", [0, 1, 5])
def test_ci_runs_the_suite_and_fails_unless_pytest_passes(tmp_path, pytest_exit):
    """.ci/run with a stand-in python that logs every call and exits as pytest would for the pytest call (0 for
    any other, such as a linter's): the suite runs as `make test` runs it, and CI passes only when it passes."""
    (tmp_path / "stamp").touch()  # newer than pyproject.toml and the lock: no install
    calls = tmp_path / "calls"
    fake = tmp_path / "python"
    fake.write_text(f'#!/bin/sh\necho "$@" >> {calls}\n[ "$2" = pytest ] && exit {pytest_exit}\nexit 0\n')
    fake.chmod(0o755)
    run = subprocess.run([str(CI)], capture_output=True, text=True, timeout=60,
                         env={**os.environ, "MAKEFLAGS": f"PY={fake} STAMP={tmp_path / 'stamp'}"})  # fmt: skip
    suite = _make("-n", "test", f"PY={fake}", f"STAMP={tmp_path / 'stamp'}").stdout.split(maxsplit=1)[1].strip()
    assert suite in calls.read_text().splitlines(), (suite, run.stdout + run.stderr)
    assert (run.returncode == 0) == (pytest_exit == 0), (run.returncode, run.stdout, run.stderr)


@needs_make
@pytest.mark.parametrize("failing", ["ruff", "mypy", None])
def test_ci_runs_the_lint_checks_first_and_fails_when_one_fails(tmp_path, failing):
    """.ci/run with a stand-in python that fails the ``failing`` tool: ruff and mypy run, each before pytest; a
    failing check fails CI before the suite runs."""
    (tmp_path / "stamp").touch()
    calls = tmp_path / "calls"
    fake = tmp_path / "python"
    fake.write_text(f'#!/bin/sh\necho "$@" >> {calls}\n[ "$2" = "{failing}" ] && exit 1\nexit 0\n')
    fake.chmod(0o755)
    run = subprocess.run([str(CI)], capture_output=True, text=True, timeout=60,
                         env={**os.environ, "MAKEFLAGS": f"PY={fake} STAMP={tmp_path / 'stamp'}"})  # fmt: skip
    tools = [line.split()[1] for line in calls.read_text().splitlines()]
    assert (run.returncode == 0) == (failing is None), (run.returncode, run.stdout, run.stderr)
    if failing is None:
        assert {"ruff", "mypy"} <= set(tools) and tools[-1] == "pytest" and tools.count("pytest") == 1
        assert max(i for i, t in enumerate(tools) if t in ("ruff", "mypy")) < tools.index("pytest")
    else:
        assert tools[-1] == failing and "pytest" not in tools
