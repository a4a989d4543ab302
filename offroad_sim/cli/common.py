"""Command-line pieces shared by the off-road CLIs: flag types, groups of flags and their checks.

Everything not specific to the simulator (errors, number and path checks, run folders, provenance) lives in
runkit, the bottom layer.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.constants import RERUN_SPAWN
from offroad_sim.seeds import MAX_CONTEXT_TRIALS
from offroad_sim.training.config import default_n_envs
from runkit.cli import ArgumentParser, check_input_dir, check_input_file, check_output_file, float_range, positive_int
from runkit.errors import UsageError
from runkit.sweep import add_backend_arguments
from terrains import PRESETS
from terrains.spec import MAX_FRICTION, MIN_FRICTION

FRICTION = float_range(MIN_FRICTION, MAX_FRICTION)
"""argparse `type=` of every --friction flag: the range TerrainSpec accepts (terrains.spec is the one source)."""


def check_preset(name: str, what: str = "terrain") -> None:
    """UsageError unless `name` is a terrain preset (`what`: the word naming it in the message)."""
    if name not in PRESETS:
        raise UsageError(f"unknown {what} {name!r}; choose one of: {', '.join(PRESETS)}")


def check_rerun_target(target: str | None, force: bool) -> None:
    """UsageError unless `target` (the --rerun flag) is None, 'spawn' or a writable path ending in .rrd, an
    existing file only with `force` (the command's --force). Creates nothing."""
    if target is None or target == RERUN_SPAWN:
        return
    if not str(target).endswith(".rrd"):
        raise UsageError(f"--rerun takes a path ending in .rrd or '{RERUN_SPAWN}', got {target!r}")
    check_output_file(Path(target), "--rerun", force, suffixes=(".rrd",))


def check_run_kind(out: Path, module: str) -> None:
    """UsageError when run folder `out`'s config.json records a command of another module than `module` (e.g.
    an adapt run given to `python -m offroad_sim.train --resume`), naming the command that resumes it."""
    try:
        words = json.loads((out / "config.json").read_text())["command"].split()
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return  # the resume's own checks report an unreadable config.json
    other = words[2] if words[:2] == ["python", "-m"] and len(words) > 2 else module
    if other != module:
        kind = other.rpartition(".")[2]
        raise UsageError(f"--resume {out}: this is {'an' if kind[0] in 'aeiou' else 'a'} {kind} run: "
                         f"use python -m {other} --resume {out}")  # fmt: skip


def add_rerun_argument(parser: argparse.ArgumentParser, what: str, default: str | None = None) -> None:
    """The --rerun flag: `what` is recorded to PATH.rrd, or 'spawn' opens a viewer (saved under runs/rerun/
    when no display exists)."""
    parser.add_argument("--rerun", default=default, metavar="PATH.rrd|spawn",
                        help=f"record {what} to a Rerun PATH.rrd, or '{RERUN_SPAWN}' to open a viewer (without a "
                        "display: saved under runs/rerun/ with a warning); see docs/viz.md")  # fmt: skip


def add_run_folder_arguments(parser: argparse.ArgumentParser, default_out: str, force: str, resume: str) -> None:
    """--out (default `default_out`), --force (`force`: what it overwrites) and --resume RUN (`resume`: how)."""
    parser.add_argument("--out", type=Path, default=None, help=f"run folder (default {default_out})")
    parser.add_argument("--force", action="store_true", help=f"overwrite an existing {force}")
    parser.add_argument(
        "--resume", type=Path, default=None, metavar="RUN", help=f"continue the run in this folder {resume}"
    )


def check_source_folders(folders: list[Path], flag: str = "--sources") -> None:
    """UsageError unless every folder is a readable source folder holding model.zip and transition.pt (the
    artifacts' contents are checked later, by sources.loading.load_sources). Creates nothing."""
    for folder in folders:
        check_input_dir(folder, flag)
        for name in ("model.zip", "transition.pt"):
            if not (folder / name).exists():
                raise UsageError(f"{flag} {folder}: no {name} (a source folder holds model.zip and transition.pt)")
            check_input_file(folder / name, flag)


def add_context_budget_arguments(parser: argparse.ArgumentParser, prefix: str = "") -> None:
    """The sequential context budget's flags, `--<prefix>trials`, `--<prefix>max-trials`, `--<prefix>width`, with
    AdaptConfig's defaults (offroad_sim.adaptation.context.measure_context)."""
    d = AdaptConfig()
    parser.add_argument(f"--{prefix}trials", type=positive_int, default=d.context_trials,
                        help="context episodes per target, first batch")  # fmt: skip
    parser.add_argument(f"--{prefix}max-trials", type=positive_int, default=d.context_max_trials,
                        help=f"cap of the sequential budget (= --{prefix}trials: a fixed budget)")  # fmt: skip
    parser.add_argument(f"--{prefix}width", type=float_range(0.0, 1.0), default=d.context_width,
                        help="double the trials while a weight's 90%% bootstrap interval is wider")  # fmt: skip


def check_context_budget(args: argparse.Namespace, prefix: str = "") -> None:
    """UsageError when the budget's cap is below its first batch or above what a run's reset seeds hold (the flags
    of add_context_budget_arguments)."""
    dest = prefix.replace("-", "_")
    trials, cap = getattr(args, f"{dest}trials"), getattr(args, f"{dest}max_trials")
    if cap < trials:
        raise UsageError(f"--{prefix}max-trials {cap} is below --{prefix}trials {trials}")
    if cap > MAX_CONTEXT_TRIALS:
        raise UsageError(f"--{prefix}max-trials {cap}: at most {MAX_CONTEXT_TRIALS} (seeds.context_seeds)")


def add_sweep_arguments(parser: ArgumentParser, what: str, default: int | None = default_n_envs()) -> None:
    """`--workers` (the local pool's processes, described by `what`; default one per core) and runkit.sweep's
    `--backend` / `--address`, for a command whose units run as tasks of runkit.sweep."""
    parser.add_argument("--workers", type=positive_int, default=default, help=what)
    add_backend_arguments(parser)
