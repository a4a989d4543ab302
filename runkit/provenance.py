"""What every run folder and model card records about where it came from: package versions, git commit, and
the sha256 of the source files a result was made with."""

from __future__ import annotations

import hashlib
import importlib.metadata
import subprocess
import sys
from pathlib import Path

from runkit.errors import UsageError

REPO_DIR = Path(__file__).resolve().parents[1]
"""The checkout this package lives in (git_commit reads its HEAD)."""

NUMERICS_PACKAGES = ("mujoco", "stable-baselines3", "torch", "gymnasium", "numpy")
"""The installed packages whose versions change numerical results (recorded with every artifact)."""


def versions(packages: tuple[str, ...] = NUMERICS_PACKAGES) -> dict[str, str]:
    """Installed versions of `packages`, plus Python ('not installed' for a missing one)."""
    found = {"python": sys.version.split()[0]}
    for name in packages:
        try:
            found[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def repo_relative(path: Path | str) -> str:
    """`path` as a result file records it: relative to the repository when it lies inside it, else absolute."""
    resolved = Path(path).resolve()
    try:
        return str(resolved.relative_to(REPO_DIR))
    except ValueError:
        return str(resolved)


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


SOURCE_FILES = ("model.zip", "transition.pt", "source.json")
"""The files of a carol source folder whose bytes decide what a result made with it is."""


def source_digests(sources: list[Path]) -> dict[str, dict[str, str]]:
    """sha256 of every file of every source folder (SOURCE_FILES that exist), by folder name (UsageError when
    two folders share a name)."""
    names = [folder.name for folder in sources]
    if len(set(names)) < len(names):
        raise UsageError(f"--sources: the source folders need distinct names, got {', '.join(names)}")
    return {
        folder.name: {f: hashlib.sha256((folder / f).read_bytes()).hexdigest()
                      for f in SOURCE_FILES if (folder / f).is_file()}
        for folder in sources
    }  # fmt: skip
