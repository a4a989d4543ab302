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

Several values of --terrain, --seed or --friction make a sweep: one run per combination, each in its own
folder <out>/<terrain>[-f<friction>]-seed<seed> (default --out runs/train), trained as tasks of runkit.sweep
(docs/scale.md): --workers at once, or as Ray tasks with --backend ray. Each task trains its run as the
single-run command above would, in a child process (its config.json records that command), with --n-envs 1
unless given: a run's result depends on its settings alone, not on the worker count or the backend. Ctrl-C or
SIGTERM stops a sweep at once. The same command again skips the finished runs and continues the others from
their checkpoints (a stopped run or a lost worker's from its last one, a run without a checkpoint anew); a
larger --timesteps trains finished runs longer. --resume, --export, --rerun and --force take one run.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import os
import shlex
import subprocess
import sys
import zipfile
from pathlib import Path

from offroad_sim.cli.common import (
    FRICTION,
    add_rerun_argument,
    add_run_folder_arguments,
    add_sweep_arguments,
    check_rerun_target,
)
from offroad_sim.training.config import (
    CHECKPOINT,
    FINAL_MODEL,
    MINIBATCH_CAP,
    PPOConfig,
    TrainConfig,
    default_minibatch,
    minibatch_bounds,
)
from runkit.cli import ArgumentParser, check_input_dir, check_output_dir, positive_int
from runkit.errors import UsageError, fail
from runkit.interrupts import Interrupted, StopSignals
from runkit.runs import prepare_output_dir
from terrains import PRESETS

CONFIG_FLAGS = ("terrain", "seed", "n_envs", "friction", "eval_every", "eval_episodes", "checkpoint_every")
"""Flags that set a run's TrainConfig: fixed once the run exists (a resume refuses other values)."""
SWEEP_FLAGS = ("terrain", "seed", "friction")
"""Flags that take several values: a sweep trains one run per combination."""
SWEEP_OUT = Path("runs") / "train"
"""A sweep's default --out: the folder of its run folders."""


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="python -m offroad_sim.train", description=__doc__)
    parser.add_argument(
        "--terrain",
        nargs="+",
        choices=PRESETS,
        default=None,
        help="terrain preset(s) to train on (required; several: a sweep)",
    )
    parser.add_argument("--timesteps", type=positive_int, default=None, help="total env steps (default 200000)")
    parser.add_argument("--seed", nargs="+", type=int, default=None, help="seed(s) of PPO and the envs (default 0)")
    parser.add_argument(
        "--n-envs", type=positive_int, default=None, help="env processes per run (default: one per core; in a sweep 1)"
    )
    add_run_folder_arguments(
        parser,
        f"runs/train-<terrain>-seed<seed>; of a sweep: the folder of its run folders, {SWEEP_OUT}",
        "run folder / export folder",
        "(or its checkpoints/latest.zip) from its checkpoint",
    )
    parser.add_argument(
        "--friction",
        nargs="+",
        type=FRICTION,
        default=None,
        help=f"override the preset's friction, in {FRICTION.interval} (default: the preset's)",
    )
    parser.add_argument("--eval-every", type=positive_int, default=None, help="env steps between evaluations (25000)")
    parser.add_argument("--eval-episodes", type=positive_int, default=None, help="episodes per evaluation (20)")
    parser.add_argument("--checkpoint-every", type=positive_int, default=None, help="env steps between checkpoints")
    parser.add_argument(
        "--batch-size",
        type=positive_int,
        default=None,
        help=f"PPO minibatch size, in samples: at least 2, at most n_steps x --n-envs ({PPOConfig.n_steps} per env; "
        f"default: half of that, at most {MINIBATCH_CAP}: {default_minibatch(PPOConfig.n_steps, 1)} at --n-envs 1, "
        f"{default_minibatch(PPOConfig.n_steps, 2)} at 2 or more)",
    )
    parser.add_argument(
        "--export",
        type=Path,
        default=None,
        help="after training, publish the model as a source in this new folder: fits its transition model "
        "and writes a model card (the shipped policies/ sources are regenerated by the README's commands)",
    )
    add_rerun_argument(parser, "the first episode of every evaluation")
    parser.add_argument(
        "--no-progress", action="store_true", help="disable the progress bar (a sweep shows none with several workers)"
    )
    add_sweep_arguments(parser, "a sweep's runs trained at once (1: one after another)")
    return parser


def one_run(args: argparse.Namespace, **values) -> argparse.Namespace:
    """`args` with each of SWEEP_FLAGS set to one value: from `values`, else its only value (None if not given)."""
    single = {name: (getattr(args, name) or [None])[0] for name in SWEEP_FLAGS}
    return argparse.Namespace(**{**vars(args), **single, **values})


def run_count(args: argparse.Namespace) -> int:
    """How many runs the command line asks for (more than one: a sweep)."""
    return math.prod(len(getattr(args, name) or [None]) for name in SWEEP_FLAGS)


def new_config(args: argparse.Namespace, default_n_envs: int | None = None) -> TrainConfig:
    """The TrainConfig of the flags given in `args` (one run), the defaults for the others (`default_n_envs`, when
    given, for --n-envs); UsageError for a --batch-size that PPO cannot split the rollout into."""
    values = {name: getattr(args, name) for name in (*CONFIG_FLAGS, "timesteps")}
    if values["n_envs"] is None:
        values["n_envs"] = default_n_envs
    cfg = TrainConfig(**{k: v for k, v in values.items() if v is not None})
    if args.batch_size is not None:
        cfg = dataclasses.replace(cfg, ppo=dataclasses.replace(cfg.ppo, batch_size=args.batch_size))
    low, high = minibatch_bounds(cfg.ppo.n_steps, cfg.n_envs)
    if not low <= cfg.ppo.batch_size <= high:
        raise UsageError(f"--batch-size {cfg.ppo.batch_size} must lie in [{low}, {high}] (n_steps "
                         f"{cfg.ppo.n_steps} x {cfg.n_envs} env processes per PPO iteration)")  # fmt: skip
    return cfg


def run_name(cfg: TrainConfig) -> str:
    """A sweep run's folder name: <terrain>[-f<friction>]-seed<seed>."""
    friction = "" if cfg.friction is None else f"-f{cfg.friction}"
    return f"{cfg.terrain}{friction}-seed{cfg.seed}"


def run_folder_of(resume: Path) -> Path:
    """The run folder that --resume names (the folder itself, or the folder of its checkpoint zip)."""
    if resume.is_file() and resume.parent.name == CHECKPOINT.parent.name:
        return resume.parent.parent
    return resume


def resumed_config(args: argparse.Namespace, out: Path):
    """The recorded TrainConfig of run `out`, with --timesteps applied; UsageError on a conflicting flag."""
    try:
        cfg = TrainConfig.from_dict(json.loads((out / "config.json").read_text())["config"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise UsageError(f"cannot resume {out}: unreadable config.json ({type(err).__name__}: {err})") from None
    for name in CONFIG_FLAGS:
        given = getattr(args, name)
        if given is not None and given != getattr(cfg, name):
            flag, recorded = name.replace("_", "-"), getattr(cfg, name)
            raise UsageError(
                f"--{flag} {given} differs from the run's {recorded} ({out / 'config.json'}); a resumed run keeps it"
            )
    if args.batch_size is not None and args.batch_size != cfg.ppo.batch_size:
        raise UsageError(f"--batch-size {args.batch_size} differs from the run's {cfg.ppo.batch_size} "
                         f"({out / 'config.json'}); a resumed run keeps it")  # fmt: skip
    return dataclasses.replace(cfg, timesteps=args.timesteps) if args.timesteps else cfg


def check_checkpoint(out: Path, cfg) -> int:
    """The step count of run `out`'s checkpoint; UsageError unless it can be resumed to cfg.timesteps."""
    from offroad_sim.training.resume import read_resume_state

    checkpoint = out / CHECKPOINT
    if not checkpoint.is_file():
        raise UsageError(f"cannot resume {out}: no checkpoint {checkpoint} (the run stopped before its first one)")
    try:
        steps = int(read_resume_state(checkpoint)["num_timesteps"])
    except (OSError, KeyError, zipfile.BadZipFile, ValueError) as err:
        raise UsageError(
            f"cannot resume from {checkpoint}: not a resumable checkpoint ({type(err).__name__}); "
            "it still loads as a model with PPO.load"
        ) from None
    if cfg.timesteps < steps:
        raise UsageError(f"--timesteps {cfg.timesteps} is below the checkpoint's {steps} steps")
    return steps


def finished_steps(out: Path) -> int | None:
    """The step count of a finished run's final model (None while unfinished)."""
    summary = out / "summary.json"
    if not (out / FINAL_MODEL).is_file() or not summary.is_file():
        return None
    return int(json.loads(summary.read_text())["timesteps"])


def finished(out: Path, cfg: TrainConfig) -> bool:
    """Whether run `out` has a final model of at least cfg.timesteps steps."""
    done = finished_steps(out)
    return done is not None and done >= cfg.timesteps


def plan(args: argparse.Namespace):
    """(TrainConfig, run folder, resume?) for the command line; UsageError on bad input, before any work."""
    check_rerun_target(args.rerun, force=args.force)
    if args.resume is not None:
        out = check_input_dir(run_folder_of(args.resume), "--resume")
        if args.out is not None and args.out.resolve() != out.resolve():
            raise UsageError(f"--out {args.out} differs from the resumed run's folder {out}; a run resumes in place")
        cfg = resumed_config(args, out)
        if finished(out, cfg):
            return cfg, out, None  # nothing to do
        check_checkpoint(out, cfg)
        resume = True
    else:
        if args.terrain is None:
            raise UsageError("--terrain is required (or --resume RUN to continue a run)")
        cfg = new_config(args)
        out = args.out or Path("runs") / f"train-{cfg.terrain}-seed{cfg.seed}"
        hint = f"(or continue it with --resume {out})" if (out / CHECKPOINT).is_file() else ""
        check_output_dir(out, "--out", args.force, hint=hint)
        resume = False
    if args.export is not None:
        check_output_dir(args.export, "--export", args.force)
    return cfg, out, resume


def plan_sweep(args: argparse.Namespace) -> tuple[list[tuple[TrainConfig, Path]], int]:
    """(the runs of a sweep still to train, as (TrainConfig, run folder), the number of finished runs skipped);
    UsageError on bad input, before any work. An existing run folder keeps its recorded settings (a different
    one is refused, as with --resume)."""
    if args.terrain is None:
        raise UsageError("--terrain is required (or --resume RUN to continue a run)")
    for flag in ("resume", "export", "rerun"):
        if getattr(args, flag) is not None:
            raise UsageError(f"--{flag} takes one run, not a sweep of several --terrain, --seed or --friction values")
    if args.force:
        raise UsageError("--force takes one run: a sweep keeps its finished runs and continues the others "
                         "(delete a run folder to train it anew)")  # fmt: skip
    for name in SWEEP_FLAGS:
        values = getattr(args, name) or []
        if len(set(values)) != len(values):
            raise UsageError(f"--{name} repeats a value: {values}")
    todo, skipped = [], 0
    for terrain, seed, friction in itertools.product(args.terrain, args.seed or [None], args.friction or [None]):
        run = one_run(args, terrain=terrain, seed=seed, friction=friction)
        cfg = new_config(run, default_n_envs=1)
        out = (args.out or SWEEP_OUT) / run_name(cfg)
        if (out / "config.json").is_file():
            cfg = resumed_config(run, out)
            if finished(out, cfg):
                skipped += 1
                continue
            if (out / CHECKPOINT).is_file():
                check_checkpoint(out, cfg)
        elif out.is_dir() and any(out.iterdir()):
            raise UsageError(f"--out {out}: not a run folder (no config.json); delete it or give another --out")
        else:
            check_output_dir(out, "--out", force=False)
        todo.append((cfg, out))
    return todo, skipped


def config_flags(cfg: TrainConfig) -> list[str]:
    """The command line of a new run of `cfg` (its PPO settings are the defaults but for the minibatch)."""
    values = {name: getattr(cfg, name) for name in (*CONFIG_FLAGS, "timesteps")} | {"batch_size": cfg.ppo.batch_size}
    return [word for name, value in values.items() if value is not None
            for word in (f"--{name.replace('_', '-')}", str(value))]  # fmt: skip


CHILD = (
    "import runpy, sys; from runkit.processes import die_with_parent; die_with_parent(int(sys.argv.pop(1))); "
    "runpy.run_module('offroad_sim.train', run_name='__main__', alter_sys=True)"
)
"""`python -c CHILD PARENT_PID ARGS...`: `python -m offroad_sim.train ARGS...` that dies with process PARENT_PID."""


def sweep_run(task: tuple[list[str], Path, int, bool]) -> Path:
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


def train_sweep(args: argparse.Namespace, todo: list[tuple[TrainConfig, Path]], skipped: int) -> None:
    """Train the runs `todo` of a sweep with runkit.sweep.run_tasks; exit code 1 when a run fails, 128 + signal
    when a stop signal ends the sweep."""
    from runkit.sweep import run_tasks

    in_process = args.backend == "local" and (args.workers == 1 or len(todo) == 1)  # as run_tasks runs them
    print(f"sweep: {len(todo)} runs to train, {skipped} finished runs skipped", flush=True)
    tasks = [(config_flags(cfg), out, cfg.timesteps, in_process and not args.no_progress) for cfg, out in todo]
    again = "the same command continues the sweep from the runs' checkpoints"
    try:
        with StopSignals(deferred=False):
            run_tasks(sweep_run, tasks, args.workers, backend=args.backend, address=args.address)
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
    sweep = run_count(args) > 1
    try:
        if sweep:
            todo, skipped = plan_sweep(args)
        else:
            args = one_run(args)
            cfg, out, resume = plan(args)
    except UsageError as err:
        fail(str(err))
    if sweep:
        train_sweep(args, todo, skipped)
        return
    if resume is None:
        print(f"run {out} is complete at {finished_steps(out)} steps; give a larger --timesteps to train it longer")
        model_path = out / FINAL_MODEL
    else:
        if not resume:
            prepare_output_dir(out, args.force)
        from offroad_sim.training.loop import train  # heavy imports after the argument checks

        words = sys.argv[1:] if argv is None else argv
        command = "python -m offroad_sim.train " + " ".join(shlex.quote(a) for a in words)
        model_path = train(cfg, out, command, resume=resume, progress=not args.no_progress, rerun=args.rerun)
    if args.export is not None:  # a finished run's final model is exported as it stands
        from offroad_sim.sources.export import export_source

        export_source(
            model_path,
            terrain=cfg.terrain,
            out_dir=args.export,
            seed=cfg.seed,
            force=True,
            train_config=out / "config.json",
            friction=cfg.friction,
            progress=not args.no_progress,
        )


if __name__ == "__main__":
    main()
