"""The CSV logs of a training run: SB3's progress.csv (continued across resumes) and eval.csv."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from stable_baselines3.common.logger import CSVOutputFormat, Logger

from runkit.atomic import atomic_write

LOGS = ("progress.csv", "eval.csv")
"""The run's CSV logs (one header line, then one row per PPO iteration / evaluation)."""
EVAL_FIELDS = ("timesteps", "success_rate", "roll_mean", "pitch_mean", "time_mean", "return_mean")
"""Columns of eval.csv (success rate in [0, 1], mean |roll| and |pitch| in degrees, time in s)."""
_PENDING = ("name_to_value", "name_to_count", "name_to_excluded")


class AppendingCSV(CSVOutputFormat):
    """SB3's CSV log writer continuing an existing file (SB3's own truncates it)."""

    def __init__(self, path: Path) -> None:  # SB3 override: open for appending, adopt the existing header
        path.touch()
        self.file = open(path, "r+")  # not "a": SB3 rewrites the header in place when new keys appear
        header = self.file.readline().strip()
        self.keys = header.split(",") if header else []
        self.file.seek(0, io.SEEK_END)
        self.separator, self.quotechar = ",", '"'


def data_rows(path: Path) -> int:
    """Rows after the header of a CSV log (0 if missing)."""
    if not path.is_file():
        return 0
    with open(path) as handle:
        return max(0, sum(1 for _ in handle) - 1)


def rewind_log(path: Path, rows: int, tag: str) -> None:
    """Keep the header and the first `rows` rows of `path`; the rows after them (written after the checkpoint,
    and about to be recomputed identically) move to `<stem>.after-<tag>.csv` beside it, so none is lost."""
    if not path.is_file():
        return
    lines = path.read_text().splitlines(keepends=True)
    head, tail = lines[: rows + 1], lines[rows + 1 :]
    if tail:
        (path.parent / f"{path.stem}.after-{tag}.csv").write_text("".join(lines[:1] + tail))
    atomic_write(path, lambda f: f.write("".join(head).encode()))


def append_eval_row(path: Path, row: dict[str, float]) -> None:
    """Append one evaluation row to eval.csv (header first if the file is new)."""
    new = not path.is_file() or path.stat().st_size == 0
    with open(path, "a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=EVAL_FIELDS, extrasaction="ignore")
        if new:
            writer.writeheader()
        writer.writerow(row)


def pending_log(logger: Logger) -> dict[str, dict]:
    """What the SB3 logger holds for its next row (the last update's train/* values are dumped with the next
    iteration's row): saved with a checkpoint, given back by `restore_pending_log`."""
    return {name: dict(getattr(logger, name)) for name in _PENDING}


def restore_pending_log(logger: Logger, pending: dict[str, dict]) -> None:
    """Put `pending_log`'s values back into a fresh logger."""
    for name, values in pending.items():
        getattr(logger, name).update(values)
