"""Train a PPO source policy on one terrain preset.

    python -m offroad_sim.train --terrain grass [--timesteps 200000] [--seed 0] [--export policies/grass]

The run folder (default runs/train-<terrain>-seed<seed>) receives config.json (resolved arguments, PPO
hyperparameters, env config, versions, git commit), progress.csv (SB3's training log), eval.csv (periodic
evaluation: success rate, mean |roll| and |pitch| in degrees, episode time), checkpoints/latest.zip
(atomic, also written on Ctrl-C) and final_model.zip. Observations are bounded by construction, so no
normalisation statistics exist: the zip works on raw env observations.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import sys
from pathlib import Path

from offroad_sim.runinfo import (
    UsageError,
    check_rerun_target,
    fail,
    git_commit,
    prepare_output_dir,
    versions,
    write_json,
)
from terrains import PRESETS

EVAL_SEED_OFFSET = 10_000
"""Evaluation episode i during training uses env.reset(seed=EVAL_SEED_OFFSET + i)."""


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters (SB3 names); per-env rollout length n_steps."""

    learning_rate: float = 3e-4
    n_steps: int = 1024
    batch_size: int = 256
    n_epochs: int = 10
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    net_arch: tuple[int, ...] = (64, 64)
    log_std_init: float = -0.5


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m offroad_sim.train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--terrain", required=True, help=f"terrain preset to train on: {', '.join(PRESETS)}")
    parser.add_argument("--timesteps", type=int, default=200_000, help="total env steps (default 200000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of PPO and the envs (default 0)")
    parser.add_argument("--n-envs", type=int, default=None, help="parallel env processes (default: one per core)")
    parser.add_argument("--out", type=Path, default=None, help="run folder (default runs/train-<terrain>-seed<seed>)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing run folder / export folder")
    parser.add_argument(
        "--resume",
        type=Path,
        default=None,
        help="continue from a checkpoint zip; the step count carries on up to --timesteps",
    )
    parser.add_argument("--friction", type=float, default=None, help="override the preset's friction, in (0, 2]")
    parser.add_argument("--eval-every", type=int, default=25_000, help="env steps between evaluations")
    parser.add_argument("--eval-episodes", type=int, default=20, help="episodes per periodic evaluation")
    parser.add_argument("--checkpoint-every", type=int, default=25_000, help="env steps between checkpoints")
    parser.add_argument(
        "--export",
        type=Path,
        default=None,
        help="after training, publish the model as a source in this folder (e.g. policies/grass): "
        "fits its transition model and writes a model card",
    )
    parser.add_argument(
        "--rerun",
        default=None,
        metavar="PATH.rrd|spawn",
        help="record the first episode of every evaluation to a Rerun .rrd (or 'spawn' a viewer "
        "when a display exists; otherwise saved under runs/rerun/); see docs/viz.md",
    )
    parser.add_argument("--no-progress", action="store_true", help="disable the progress bar")
    return parser


def check_args(args: argparse.Namespace) -> None:
    """Reject bad input with a UsageError (one line, exit 2)."""
    if args.terrain not in PRESETS:
        raise UsageError(f"unknown terrain {args.terrain!r}; choose one of: {', '.join(PRESETS)}")
    if args.timesteps <= 0:
        raise UsageError(f"--timesteps must be positive, got {args.timesteps}")
    if args.n_envs is not None and args.n_envs <= 0:
        raise UsageError(f"--n-envs must be positive, got {args.n_envs}")
    if args.friction is not None and not 0 < args.friction <= 2:
        raise UsageError(f"--friction must lie in (0, 2], got {args.friction}")
    for name in ("eval_every", "eval_episodes", "checkpoint_every"):
        if getattr(args, name) <= 0:
            raise UsageError(f"--{name.replace('_', '-')} must be positive")
    check_rerun_target(args.rerun)
    if args.resume is not None:
        if not args.resume.is_file():
            raise UsageError(f"cannot read resume checkpoint {args.resume}: no such file")
        import zipfile

        if not zipfile.is_zipfile(args.resume):
            raise UsageError(f"cannot read resume checkpoint {args.resume}: not an SB3 zip")


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    try:
        check_args(args)
        out = args.out or (
            args.resume.parent.parent
            if args.resume and args.resume.parent.name == "checkpoints"
            else Path("runs") / f"train-{args.terrain}-seed{args.seed}"
        )
        if args.resume is None:
            prepare_output_dir(out, args.force)
        if args.export is not None and args.export.exists() and any(args.export.iterdir()) and not args.force:
            raise UsageError(f"export folder {args.export} already exists; pass --force to overwrite it")
    except UsageError as err:
        fail(str(err))
    from offroad_sim.training import train  # heavy imports after argument checks

    model_path = train(args, out, PPOConfig())
    if args.export is not None:
        from offroad_sim.export import export_source

        export_source(
            model_path,
            terrain=args.terrain,
            out_dir=args.export,
            seed=args.seed,
            force=True,
            train_config=out / "config.json",
            friction=args.friction,
            progress=not args.no_progress,
        )


def eval_row_writer(path: Path):
    """A function appending one evaluation row to eval.csv (header written once)."""
    fields = ["timesteps", "success_rate", "roll_mean", "pitch_mean", "time_mean", "return_mean"]
    new = not path.exists()

    def write(row: dict[str, float]) -> None:
        nonlocal new
        with open(path, "a", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=fields, extrasaction="ignore")
            if new:
                writer.writeheader()
                new = False
            writer.writerow(row)

    return write


def record_config(out: Path, args: argparse.Namespace, ppo: PPOConfig) -> None:
    from offroad_sim.config import OffroadNavConfig

    write_json(
        out / "config.json",
        {
            "command": "python -m offroad_sim.train " + " ".join(sys.argv[1:]),
            "args": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
            "ppo": dataclasses.asdict(ppo),
            "env": dataclasses.asdict(OffroadNavConfig()),
            "versions": versions(),
            "git_commit": git_commit(),
        },
    )


if __name__ == "__main__":
    main()
