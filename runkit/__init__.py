"""runkit: the bottom layer every package of the project may import (stdlib only; imports nothing of the project).

- `runkit.errors`: `UsageError` (a user mistake, reported in one line) and `fail` (print it, exit 2).
- `runkit.cli`: an `ArgumentParser` whose errors are one line, argparse `type=` checks for numbers, and
  path checks that run before any work starts and create nothing.
- `runkit.atomic`: `atomic_write` (temp file in the same folder, fsync, rename).
- `runkit.locking`: `exclusive_lock`, `claim` (an flock that processes sharing a folder take in turn, or pass
  while another holds it) and `compute_once` (a result file made by one of those processes only).
"""

from runkit.atomic import atomic_write
from runkit.errors import UsageError, fail

__all__ = ["UsageError", "atomic_write", "fail"]
