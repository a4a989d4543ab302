"""The install is locked and CI cannot pass on an empty suite.

- requirements/constraints.txt pins (==) every distribution the project (with its dev extra) pulls into the
  running environment, at the installed version;
- every pip install in the Makefile uses it as a constraint file, and the install stamp depends on it;
- .ci/run runs exactly `make test`, and a pytest exit code 5 ("no tests collected") fails it.

No network; a few seconds (two make runs with a stand-in python).
"""

import os
import re
import shutil
import subprocess
import sys
from importlib.metadata import PackageNotFoundError, distribution

import pytest
from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet
from packaging.utils import canonicalize_name

from offroad_sim.constants import REPO_DIR

LOCK = REPO_DIR / "requirements" / "constraints.txt"
MAKEFILE = REPO_DIR / "Makefile"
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


def test_the_lock_has_no_cuda_packages_and_torch_matches_the_makefile():
    pins = locked()
    assert not [n for n in pins if n.startswith(("nvidia-", "cuda-", "triton"))]
    assert "+" not in pins["torch"]
    spec = re.search(r"^TORCH_SPEC \?= *(\S+)$", MAKEFILE.read_text(), re.M)
    assert spec and spec.group(1) == pins["torch"]


def _make(*args: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(["make", "--no-print-directory", *args], cwd=REPO_DIR, capture_output=True, text=True,
                          timeout=60, env={**os.environ, "MAKEFLAGS": "", **env})


needs_make = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")


@needs_make
def test_every_pip_install_in_the_makefile_is_constrained_by_the_lock(tmp_path):
    text = MAKEFILE.read_text()
    assert re.search(r"^LOCK\s*:?=\s*requirements/constraints\.txt$", text, re.M)
    stamp_rule = re.search(r"^\$\(STAMP\):(.*)$", text, re.M)
    assert stamp_rule and "$(LOCK)" in stamp_rule.group(1).split(), "the install stamp must depend on the lock"
    lock = str(LOCK.relative_to(REPO_DIR))
    for target in ("install", "lock"):
        # A dry run with a missing stamp and lock venv prints every install command, variables expanded.
        run = _make("-n", target, f"STAMP={tmp_path / 'stamp'}", f"LOCK_VENV={tmp_path / 'lockvenv'}")
        assert run.returncode == 0, run.stderr
        installs = [line for line in run.stdout.splitlines() if re.search(r"\bpip install\b", line)]
        assert installs, run.stdout
        for line in installs:
            assert f"-c {lock}" in line, line
    plain = _make("-n", "install", f"STAMP={tmp_path / 'stamp'}").stdout
    assert "torch==" in plain and "--index-url" not in plain and "--extra-index-url" not in plain
    cpu = _make("-n", "install", f"STAMP={tmp_path / 'stamp'}", "TORCH_INDEX=https://download.pytorch.org/whl/cpu")
    torch_line = next(line for line in cpu.stdout.splitlines() if "torch==" in line)
    assert "--extra-index-url https://download.pytorch.org/whl/cpu" in torch_line


def test_ci_runs_exactly_make_test():
    text = CI.read_text()
    commands = [line.strip() for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    assert text.startswith("#!/usr/bin/env bash")
    assert commands[0] == "set -euo pipefail"
    assert commands[-1] == "make test"
    assert [c for c in commands if "make" in c.split()] == ["make test"]
    assert os.access(CI, os.X_OK)


@needs_make
@pytest.mark.parametrize("pytest_exit", [0, 1, 5])
def test_ci_fails_unless_pytest_passes(tmp_path, pytest_exit):
    """.ci/run -> make test -> `$(PY) -m pytest -q -n auto --dist loadfile`, with a stand-in python exiting as
    pytest would."""
    (tmp_path / "stamp").touch()  # newer than pyproject.toml and the lock: no install
    fake = tmp_path / "python"
    fake.write_text(f'#!/bin/sh\necho "$@" > {tmp_path / "args"}\nexit {pytest_exit}\n')
    fake.chmod(0o755)
    run = subprocess.run([str(CI)], capture_output=True, text=True, timeout=60,
                         env={**os.environ, "MAKEFLAGS": f"PY={fake} STAMP={tmp_path / 'stamp'}"})
    assert (tmp_path / "args").read_text().split() == ["-m", "pytest", "-q", "-n", "auto", "--dist", "loadfile"], (
        run.stdout + run.stderr)
    assert (run.returncode == 0) == (pytest_exit == 0), (run.returncode, run.stdout, run.stderr)


@pytest.mark.parametrize("workers", [[], ["-n", "2", "--dist", "loadfile"]], ids=["one-process", "xdist"])
def test_pytest_reports_no_tests_collected_as_exit_code_5(tmp_path, workers):
    """Nothing in the project's pytest options, nor make test's worker processes, turns an empty run into a pass."""
    (tmp_path / "test_nothing.py").write_text("")
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *workers,
                          "-c", str(REPO_DIR / "pyproject.toml"), "--rootdir", str(tmp_path), str(tmp_path)],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 5, run.stdout + run.stderr
