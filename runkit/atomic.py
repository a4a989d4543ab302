"""Atomic file writing: write to a temp file in the same folder, fsync, rename over the target."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from io import BufferedWriter
from pathlib import Path

__all__ = ["atomic_write"]


def atomic_write(path: str | os.PathLike[str], write: Callable[[BufferedWriter], object]) -> Path:
    """Call ``write(f)`` on a temp file next to ``path`` and atomically move it into place.

    The parent folder is created if missing. On any error (or interrupt) the temp file is removed and
    ``path`` is left as it was: readers see the old file or the complete new one, never a partial one.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; give the file the usual permissions
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
