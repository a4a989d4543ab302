"""A sweep of training runs: one run per (terrain, seed, friction), each trained by `python -m offroad_sim.train`
in a child process as a task of runkit.sweep, continued from its checkpoint when it has one.

    from offroad_sim.training.sweep import plan_sweep, train_sweep

    todo, skipped = plan_sweep({"terrain": ["grass", "rock"], "seed": [0, 1]})
    train_sweep(todo, workers=2)          # runs/train/grass-seed0, ...; finished runs are skipped

Each run lives in <out>/<terrain>[-f<friction>]-seed<seed> (default out: runs/train) and trains with --n-envs 1
unless given, --workers at once or as Ray tasks (docs/scale.md); its result depends on its settings alone.
A stop signal ends a sweep at once; planning the same sweep again skips the finished runs and continues the
others from their checkpoints (a larger timesteps trains finished runs longer).
"""

from __future__ import annotations

import itertools
import os
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

from offroad_sim.training.config import CHECKPOINT, FINAL_MODEL, TrainConfig
from offroad_sim.training.runs import (
    CONFIG_FIELDS,
    check_checkpoint,
    finished,
    new_config,
    resumed_config,
    run_name,
)
from runkit.cli import check_output_dir
from runkit.errors import UsageError

SWEEP_FIELDS = ("terrain", "seed", "friction")
"""The TrainConfig fields that take several values in a sweep."""
SWEEP_OUT = Path("runs") / "train"
"""A sweep's default folder of run folders."""
SweepTask = tuple[list[str], Path, int, bool]
"""A run's task: its command-line flags, run folder, timesteps and whether its child shows a progress bar."""


def plan_run(values: dict[str, Any], batch_size: int | None, out: Path) -> TrainConfig | None:
    """The TrainConfig still to train in sweep run folder `out` (None when finished): the recorded one of an
    existing run (a different value in `values` is refused, as with --resume), else a new one."""
    cfg = new_config(values, batch_size)
    if (out / "config.json").is_file():
        cfg = resumed_config(out, values, batch_size, values.get("timesteps"))
        if finished(out, cfg):
            return None
        if (out / CHECKPOINT).is_file():
            check_checkpoint(out, cfg)
    elif out.is_dir() and any(out.iterdir()):
        raise UsageError(f"--out {out}: not a run folder (no config.json); delete it or give another --out")
    else:
        check_output_dir(out, "--out", force=False)
    return cfg


def plan_sweep(
    grid: dict[str, list[Any]],
    values: dict[str, Any] | None = None,
    batch_size: int | None = None,
    out: Path = SWEEP_OUT,
) -> tuple[list[tuple[TrainConfig, Path]], int]:
    """(the runs still to train as (TrainConfig, run folder out/<run_name>), the number of finished runs skipped)
    for every combination of `grid` (SWEEP_FIELDS -> values; terrain required) with the other `values`
    (n_envs 1 unless given); UsageError on bad input, before any work."""
    if not grid.get("terrain"):
        raise UsageError("--terrain is required (or --resume RUN to continue a run)")
    for name in SWEEP_FIELDS:
        given = grid.get(name) or []
        if len(set(given)) != len(given):
            raise UsageError(f"--{name} repeats a value: {given}")
    todo, skipped = [], 0
    for combination in itertools.product(*(grid.get(name) or [None] for name in SWEEP_FIELDS)):
        run = {"n_envs": 1, **{k: v for k, v in (values or {}).items() if v is not None},
               **dict(zip(SWEEP_FIELDS, combination, strict=True))}  # fmt: skip
        folder = out / run_name(new_config(run, batch_size))
        cfg = plan_run(run, batch_size, folder)
        if cfg is None:
            skipped += 1
        else:
            todo.append((cfg, folder))
    return todo, skipped


def config_flags(cfg: TrainConfig) -> list[str]:
    """The command line of a new run of `cfg` (its PPO settings are the defaults but for the minibatch)."""
    values = {name: getattr(cfg, name) for name in (*CONFIG_FIELDS, "timesteps")} | {"batch_size": cfg.ppo.batch_size}
    return [word for name, value in values.items() if value is not None
            for word in (f"--{name.replace('_', '-')}", str(value))]  # fmt: skip


CHILD = (
    "import runpy, sys; from runkit.processes import die_with_parent; die_with_parent(int(sys.argv.pop(1))); "
    "runpy.run_module('offroad_sim.train', run_name='__main__', alter_sys=True)"
)
"""`python -c CHILD PARENT_PID ARGS...`: `python -m offroad_sim.train ARGS...` that dies with process PARENT_PID."""


def sweep_run(task: SweepTask) -> Path:
    """A runkit.sweep task: one run of a sweep by `python -m offroad_sim.train` in a child process, continued
    from its checkpoint to `timesteps` when it has one (a lost worker's run), else trained anew with `flags` in
    the emptied folder `out`; returns its final model. The child has processes of its own for its envs and
    dies with the task's process (a pool worker cannot start multiprocessing children, and a run in one would
    hold off the pool's stop). CalledProcessError if the child fails."""
    flags, out, timesteps, progress = task
    if (out / CHECKPOINT).is_file():
        argv = ["--resume", str(out), "--timesteps", str(timesteps)]
    else:
        argv = [*flags, "--out", str(out), "--force"]
    progress_flag = [] if progress else ["--no-progress"]
    subprocess.run([sys.executable, "-c", CHILD, str(os.getpid()), *argv, *progress_flag], check=True)
    return out / FINAL_MODEL


def train_sweep(
    todo: list[tuple[TrainConfig, Path]],
    workers: int,
    backend: str = "local",
    address: str | None = None,
    progress: bool = True,
) -> list[Path]:
    """Train the runs `todo` (of `plan_sweep`) with runkit.sweep.run_tasks; returns their final models. A
    progress bar only where the runs train in this process, one after another. CalledProcessError when a
    run fails; runkit.interrupts.Interrupted on a stop signal."""
    from runkit.interrupts import StopSignals
    from runkit.sweep import run_tasks

    in_process = backend == "local" and (workers == 1 or len(todo) == 1)  # as run_tasks runs them
    tasks = [(config_flags(cfg), out, cfg.timesteps, in_process and progress) for cfg, out in todo]
    with StopSignals(deferred=False):
        return run_tasks(sweep_run, tasks, workers, backend=backend, address=address)


def run_sweep(
    todo: list[tuple[TrainConfig, Path]],
    skipped: int,
    out: Path,
    workers: int,
    backend: str = "local",
    address: str | None = None,
    progress: bool = True,
) -> int:
    """train_sweep with the sweep's progress printed: returns the exit code, 0 when every run finished, 1 when a
    run failed, 128 + signal when a stop signal ended it (both reported on stderr)."""
    print(f"sweep: {len(todo)} runs to train, {skipped} finished runs skipped", flush=True)
    again = "the same command continues the sweep from the runs' checkpoints"
    from runkit.interrupts import Interrupted

    try:
        train_sweep(todo, workers, backend, address, progress)
    except Interrupted as stop:
        print(f"\n{stop}: sweep stopped; {again}", file=sys.stderr)
        return stop.exit_code
    except subprocess.CalledProcessError as err:
        command = "python -m offroad_sim.train " + shlex.join(err.cmd[4:])  # err.cmd: python -c CHILD PID ARGS
        print(f"sweep stopped: a run failed (exit code {err.returncode}: {command}); {again}", file=sys.stderr)
        return 1
    print(f"sweep: {skipped + len(todo)} runs finished in {out}")
    return 0
