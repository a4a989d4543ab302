"""What every run folder and model card records: package versions and git commit; run-folder helpers.

The CLI error type and reporter (`UsageError`, `fail`) and the atomic writer live in runkit (the bottom
layer); they are re-exported here for the modules that still import them from runinfo.
"""

from __future__ import annotations

import importlib.metadata
import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

from offroad_sim.constants import REPO_DIR
from runkit.atomic import atomic_write  # the one atomic writer (temp file, fsync, rename)
from runkit.cli import check_output_dir, check_output_file, float_range
from runkit.errors import UsageError, fail
from terrains.spec import MAX_FRICTION, MIN_FRICTION

__all__ = [
    "FRICTION",
    "PACKAGES",
    "RERUN_SPAWN",
    "UsageError",  # re-exported from runkit.errors (import it from there)
    "atomic_write",  # re-exported from runkit.atomic
    "check_rerun_target",
    "fail",  # re-exported from runkit.errors
    "git_commit",
    "prepare_output_dir",
    "versions",
    "write_json",
]

PACKAGES = ("mujoco", "stable-baselines3", "torch", "gymnasium", "numpy")

FRICTION = float_range(MIN_FRICTION, MAX_FRICTION)
"""argparse `type=` of every --friction flag: the range TerrainSpec accepts (terrains.spec is the one source)."""

RERUN_SPAWN = "spawn"
"""The --rerun value that opens a viewer instead of writing a .rrd file."""


def check_rerun_target(target: str | None, force: bool | None = None) -> None:
    """UsageError unless `target` is None, 'spawn' or a writable path ending in .rrd (the --rerun flag).

    With `force` False an existing file is refused (pass the command's --force); None (callers without a
    --force flag) accepts one. Creates nothing.
    """
    if target is None or target == RERUN_SPAWN:
        return
    if not str(target).endswith(".rrd"):
        raise UsageError(f"--rerun takes a path ending in .rrd or '{RERUN_SPAWN}', got {target!r}")
    check_output_file(Path(target), "--rerun", force is None or force, suffixes=(".rrd",))


def versions() -> dict[str, str]:
    """Installed versions of the packages that change numerics, plus Python."""
    found = {"python": sys.version.split()[0]}
    for name in PACKAGES:
        try:
            found[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def git_commit() -> str:
    """HEAD of the repository (with '-dirty' when tracked files changed), or 'unknown' outside git."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO_DIR, capture_output=True, text=True, check=True)
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=REPO_DIR,
            capture_output=True,
            text=True,
            check=True,
        )
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def write_json(path: Path, data: Any) -> None:
    """Atomically write `data` as indented JSON."""
    atomic_write(path, lambda f: f.write((json.dumps(data, indent=2, default=str) + "\n").encode()))


def prepare_output_dir(path: Path, force: bool, flag: str = "--out", hint: str = "") -> Path:
    """Create the output folder `path`, checked first by `runkit.cli.check_output_dir` (a file there, an
    unwritable location, or an existing non-empty folder without `force` is a UsageError naming `flag`);
    with `force` an existing folder is emptied."""
    check_output_dir(path, flag, force, hint)
    if path.is_dir() and any(path.iterdir()):
        shutil.rmtree(path)
    path.mkdir(parents=True, exist_ok=True)
    return path
