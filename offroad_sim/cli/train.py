"""Train a PPO source policy on one terrain preset, or continue a run exactly where it stopped; or a sweep.

    python -m offroad_sim.train --terrain grass [--timesteps 200000] [--seed 0] [--export runs/my-grass]
    python -m offroad_sim.train --resume runs/train-grass-seed0 [--timesteps 300000]
    python -m offroad_sim.train --terrain concrete grass --seed 0 1 2 [--friction 0.4 0.8] [--workers 4]

The run folder (default runs/train-<terrain>-seed<seed>) receives config.json (the run's settings, PPO
hyperparameters, env config, versions, git commit, one entry per resume), progress.csv (SB3's training
log), eval.csv (periodic evaluation: success rate, mean |roll| and |pitch| in degrees, episode time),
checkpoints/latest.zip and final_model.zip. Observations are bounded by construction, so no normalisation
statistics exist: the zip works on raw env observations.

Ctrl-C or SIGTERM stops at the end of the current PPO iteration with a checkpoint (a second signal stops at
once and keeps the previous checkpoint); --resume continues from the checkpoint to the same final model and
the same log rows as an uninterrupted run. A resumed run keeps its recorded settings: only --timesteps (to
train a finished run longer), --export, --rerun and --no-progress may be given with it.

Several values of --terrain, --seed or --friction make a sweep: one run per combination in
<out>/<terrain>[-f<friction>]-seed<seed> (default --out runs/train), each trained by the single-run command
(--n-envs 1 unless given) in a child process, as tasks of runkit.sweep (docs/scale.md): --workers at once, or
Ray tasks with --backend ray; a run's result depends on its settings alone. Ctrl-C or SIGTERM stops a sweep at
once; the same command again skips the finished runs and continues the others from their checkpoints (a larger
--timesteps trains finished runs longer). --resume, --export, --rerun and --force take one run. From Python:
offroad_sim.training.loop.train(offroad_sim.training.runs.new_config({...})).
"""

from __future__ import annotations

import argparse
import math
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

from offroad_sim.cli.common import (
    FRICTION,
    add_rerun_argument,
    add_run_folder_arguments,
    add_sweep_arguments,
    check_rerun_target,
    check_run_kind,
)
from offroad_sim.training import runs
from offroad_sim.training.config import MINIBATCH_CAP, PPOConfig, TrainConfig, default_minibatch
from offroad_sim.training.sweep import SWEEP_FIELDS, SWEEP_OUT
from runkit.cli import ArgumentParser, check_output_dir, positive_int
from runkit.errors import UsageError, fail
from runkit.interrupts import Interrupted
from terrains import PRESETS


def build_parser() -> argparse.ArgumentParser:
    d = TrainConfig(terrain="grass")
    parser = ArgumentParser(prog="python -m offroad_sim.train", description=__doc__)
    parser.add_argument("--terrain", nargs="+", choices=PRESETS, default=None,
                        help="terrain preset(s) to train on (required; several: a sweep)")  # fmt: skip
    parser.add_argument("--timesteps", type=positive_int, default=None, help=f"total env steps (default {d.timesteps})")
    parser.add_argument("--seed", nargs="+", type=int, default=None,
                        help=f"seed(s) of PPO and the envs (default {d.seed})")  # fmt: skip
    parser.add_argument("--n-envs", type=positive_int, default=None,
                        help="env processes per run (default: one per core; in a sweep 1)")  # fmt: skip
    add_run_folder_arguments(parser, f"runs/train-<terrain>-seed<seed>; of a sweep: the folder of its run folders, "
                             f"{SWEEP_OUT}", "run folder / export folder", "(or its checkpoints/latest.zip) from its "
                             "checkpoint")  # fmt: skip
    parser.add_argument("--friction", nargs="+", type=FRICTION, default=None, help="override the preset's "
                        f"friction, in {FRICTION.interval} (default: the preset's)")  # fmt: skip
    parser.add_argument("--eval-every", type=positive_int, default=None,
                        help=f"env steps between evaluations (default {d.eval_every})")  # fmt: skip
    parser.add_argument("--eval-episodes", type=positive_int, default=None,
                        help=f"episodes per evaluation (default {d.eval_episodes})")  # fmt: skip
    parser.add_argument("--checkpoint-every", type=positive_int, default=None,
                        help=f"env steps between checkpoints (default {d.checkpoint_every})")  # fmt: skip
    parser.add_argument(
        "--batch-size", type=positive_int, default=None,
        help=f"PPO minibatch size, in samples: at least 2, at most n_steps x --n-envs ({PPOConfig.n_steps} per env; "
        f"default: half of that, at most {MINIBATCH_CAP}: {default_minibatch(PPOConfig.n_steps, 1)} at --n-envs 1, "
        f"{default_minibatch(PPOConfig.n_steps, 2)} at 2 or more)",
    )  # fmt: skip
    parser.add_argument("--export", type=Path, default=None,
                        help="after training, publish the model as a source in this new folder: fits its transition "
                        "model and writes a model card (the shipped policies/ sources are regenerated by the "
                        "README's commands)")  # fmt: skip
    add_rerun_argument(parser, "the first episode of every evaluation")
    parser.add_argument("--no-progress", action="store_true",
                        help="disable the progress bar (a sweep shows none with several workers)")  # fmt: skip
    add_sweep_arguments(parser, "a sweep's runs trained at once (1: one after another)")
    return parser


def config_values(args: argparse.Namespace) -> dict[str, Any]:
    """The TrainConfig values the command line gives (None: not given), one value of each sweep flag."""
    single = {name: (getattr(args, name) or [None])[0] for name in SWEEP_FIELDS}
    return {**{name: getattr(args, name) for name in (*runs.CONFIG_FIELDS, "timesteps")}, **single}


def plan(args: argparse.Namespace) -> tuple[TrainConfig, Path, bool | None]:
    """offroad_sim.training.runs.plan_run for the command line, with the --rerun and --export checks."""
    check_rerun_target(args.rerun, force=args.force)
    if args.resume is not None:
        check_run_kind(runs.run_folder_of(args.resume), "offroad_sim.train")
    planned = runs.plan_run(config_values(args), args.resume, args.out, args.force, args.batch_size)
    if args.export is not None:
        check_output_dir(args.export, "--export", args.force)
    return planned


def plan_sweep(args: argparse.Namespace) -> tuple[list[tuple[TrainConfig, Path]], int]:
    """offroad_sim.training.sweep.plan_sweep for the command line; UsageError on flags that take one run."""
    from offroad_sim.training.sweep import plan_sweep as plan_runs

    if args.terrain is None:
        raise UsageError("--terrain is required (or --resume RUN to continue a run)")
    for flag in ("resume", "export", "rerun"):
        if getattr(args, flag) is not None:
            raise UsageError(f"--{flag} takes one run, not a sweep of several --terrain, --seed or --friction values")
    if args.force:
        raise UsageError("--force takes one run: a sweep keeps its finished runs and continues the others "
                         "(delete a run folder to train it anew)")  # fmt: skip
    grid = {name: getattr(args, name) for name in SWEEP_FIELDS}
    return plan_runs(grid, config_values(args), args.batch_size, args.out or SWEEP_OUT)


def train_sweep(args: argparse.Namespace, todo: list[tuple[TrainConfig, Path]], skipped: int) -> None:
    """Train a sweep's runs; exit code 1 when a run fails, 128 + signal when a stop signal ends the sweep."""
    from offroad_sim.training.sweep import train_sweep as train_runs

    print(f"sweep: {len(todo)} runs to train, {skipped} finished runs skipped", flush=True)
    again = "the same command continues the sweep from the runs' checkpoints"
    try:
        train_runs(todo, args.workers, args.backend, args.address, progress=not args.no_progress)
    except Interrupted as stop:
        print(f"\n{stop}: sweep stopped; {again}", file=sys.stderr)
        raise SystemExit(stop.exit_code) from None
    except subprocess.CalledProcessError as err:
        command = "python -m offroad_sim.train " + shlex.join(err.cmd[4:])  # err.cmd: python -c CHILD PID ARGS
        print(f"sweep stopped: a run failed (exit code {err.returncode}: {command}); {again}", file=sys.stderr)
        raise SystemExit(1) from None
    print(f"sweep: {skipped + len(todo)} runs finished in {args.out or SWEEP_OUT}")


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    sweep = math.prod(len(getattr(args, name) or [None]) for name in SWEEP_FIELDS) > 1
    try:
        if sweep:
            todo, skipped = plan_sweep(args)
        else:
            cfg, out, resume = plan(args)
    except UsageError as err:
        fail(str(err))
    if sweep:
        train_sweep(args, todo, skipped)
        return
    command = "python -m offroad_sim.train " + shlex.join(sys.argv[1:] if argv is None else argv)
    from offroad_sim.training.loop import run_planned  # heavy imports after the argument checks

    run_planned(cfg, out, resume, command, args.export, args.force, not args.no_progress, args.rerun)


if __name__ == "__main__":
    main()
