"""What every run folder and model card records: package versions, git commit, atomic writes, CLI errors."""

from __future__ import annotations

import importlib.metadata
import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any, NoReturn

from carol._io import atomic_write  # the one atomic writer (temp file, fsync, rename)
from offroad_sim.constants import REPO_DIR

PACKAGES = ("mujoco", "stable-baselines3", "torch", "gymnasium", "numpy")


class UsageError(Exception):
    """A user mistake on the command line: reported in one line, exit code 2."""


def fail(message: str) -> NoReturn:
    """Print `error: message` to stderr and exit with code 2 (bad arguments or input)."""
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


RERUN_SPAWN = "spawn"
"""The --rerun value that opens a viewer instead of writing a .rrd file."""


def check_rerun_target(target: str | None) -> None:
    """UsageError unless `target` is None, 'spawn' or a path ending in .rrd (the --rerun flag)."""
    if target is not None and target != RERUN_SPAWN and not str(target).endswith(".rrd"):
        raise UsageError(f"--rerun takes a path ending in .rrd or '{RERUN_SPAWN}', got {target!r}")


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


def prepare_output_dir(path: Path, force: bool) -> Path:
    """Create `path`; an existing non-empty folder is refused unless `force` (then it is emptied)."""
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        if not force:
            raise UsageError(f"output folder {path} already exists; pass --force to overwrite it")
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    path.mkdir(parents=True, exist_ok=True)
    return path
