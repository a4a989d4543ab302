"""Run folders and the files in them: create an output folder safely, write JSON atomically."""

from __future__ import annotations

import json
import math
import numbers
import shutil
from pathlib import Path
from typing import Any

from runkit.atomic import atomic_write
from runkit.cli import check_output_dir
from runkit.errors import UsageError


def write_json(path: Path, data: Any) -> None:
    """Atomically write `data` as indented JSON (non-JSON values as their str)."""
    atomic_write(path, lambda f: f.write((json.dumps(data, indent=2, default=str) + "\n").encode()))


def finite_or_null(data: Any) -> Any:
    """`data` with every float that is NaN or infinite (a mean over no episodes, say) replaced by None, in nested
    dicts, lists and tuples; numpy numbers become Python ones."""
    if isinstance(data, numbers.Integral) and not isinstance(data, bool):
        return int(data)  # numpy integers too
    if isinstance(data, numbers.Real):
        value = float(data)  # numpy floats too
        return value if math.isfinite(value) else None
    if isinstance(data, dict):
        return {k: finite_or_null(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [finite_or_null(v) for v in data]
    return data


def write_strict_json(path: Path, data: Any) -> None:
    """Atomically write `data` as strict, indented JSON: NaN and infinities become null (`finite_or_null`)."""
    text = json.dumps(finite_or_null(data), indent=2, allow_nan=False, default=str) + "\n"
    atomic_write(path, lambda f: f.write(text.encode()))


def prepare_output_dir(path: Path, force: bool, flag: str = "--out", hint: str = "") -> Path:
    """Create the output folder `path`, checked first by `runkit.cli.check_output_dir` (a file there, an
    unwritable location, or an existing non-empty folder without `force` is a UsageError naming `flag`);
    with `force` an existing folder is emptied."""
    check_output_dir(path, flag, force, hint)
    if path.is_dir() and any(path.iterdir()):
        shutil.rmtree(path)
    path.mkdir(parents=True, exist_ok=True)
    return path


UNITS_ARCHIVE = "units.tar.gz"
"""A benchmark folder's committed units, packed: in the folder itself or in each of its subfolders (one per
target, which keeps every archive small), paths inside relative to the archive's own folder."""


def check_unpacked(folder: Path) -> None:
    """UsageError when an archive `folder`/UNITS_ARCHIVE or `folder`/*/UNITS_ARCHIVE holds unit files that are
    not on disk: resuming or summarising would silently leave them out (the message gives the tar command that
    unpacks the first such archive, and the one that unpacks them all)."""
    import tarfile

    archives = [a for a in [folder / UNITS_ARCHIVE, *sorted(folder.glob(f"*/{UNITS_ARCHIVE}"))] if a.is_file()]
    every = (
        ""
        if len(archives) < 2
        else f" (all {len(archives)}: find {folder} -name {UNITS_ARCHIVE} -execdir tar xzf {UNITS_ARCHIVE} \\;)"
    )
    for archive in archives:
        with tarfile.open(archive) as packed:
            missing = [m.name for m in packed.getmembers() if m.isfile() and not (archive.parent / m.name).is_file()]
        if missing:
            raise UsageError(f"{archive}: {len(missing)} of its unit files are not unpacked; first run: "
                             f"tar xzf {archive} -C {archive.parent}{every}")  # fmt: skip
