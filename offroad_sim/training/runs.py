"""Run folders of training: the config of a new run, the recorded config of a resumed one, finished runs.

    from offroad_sim.training.runs import new_config, default_out
    from offroad_sim.training.loop import train

    cfg = new_config({"terrain": "grass", "timesteps": 50_000})
    train(cfg, default_out(cfg))          # what `python -m offroad_sim.train --terrain grass --timesteps 50000` does

Every check raises runkit.errors.UsageError naming the flag of `python -m offroad_sim.train` it concerns, and
creates nothing.
"""

from __future__ import annotations

import dataclasses
import json
import zipfile
from pathlib import Path
from typing import Any

from offroad_sim.training.config import CHECKPOINT, FINAL_MODEL, TrainConfig, minibatch_bounds
from runkit.cli import check_input_dir, check_output_dir
from runkit.errors import UsageError

CONFIG_FIELDS = ("terrain", "seed", "n_envs", "friction", "eval_every", "eval_episodes", "checkpoint_every")
"""The TrainConfig fields a run fixes once it exists (a resume refuses other values)."""


def default_out(cfg: TrainConfig) -> Path:
    """A single run's default folder, runs/train-<terrain>-seed<seed>."""
    return Path("runs") / f"train-{cfg.terrain}-seed{cfg.seed}"


def run_name(cfg: TrainConfig) -> str:
    """A sweep run's folder name: <terrain>[-f<friction>]-seed<seed>."""
    friction = "" if cfg.friction is None else f"-f{cfg.friction}"
    return f"{cfg.terrain}{friction}-seed{cfg.seed}"


def new_config(values: dict[str, Any], batch_size: int | None = None) -> TrainConfig:
    """The TrainConfig of `values` (CONFIG_FIELDS and timesteps; None or absent: TrainConfig's default) with PPO's
    minibatch `batch_size` (None: the default); UsageError for a minibatch PPO cannot split the rollout into."""
    cfg = TrainConfig(**{k: v for k, v in values.items() if v is not None})
    if batch_size is not None:
        cfg = dataclasses.replace(cfg, ppo=dataclasses.replace(cfg.ppo, batch_size=batch_size))
    low, high = minibatch_bounds(cfg.ppo.n_steps, cfg.n_envs)
    if not low <= cfg.minibatch <= high:
        raise UsageError(f"--batch-size {cfg.minibatch} must lie in [{low}, {high}] (n_steps "
                         f"{cfg.ppo.n_steps} x {cfg.n_envs} env processes per PPO iteration)")  # fmt: skip
    return cfg


def run_folder_of(resume: Path) -> Path:
    """The run folder a resume names (the folder itself, or the folder of its checkpoint zip)."""
    if resume.is_file() and resume.parent.name == CHECKPOINT.parent.name:
        return resume.parent.parent
    return resume


def recorded_config(out: Path) -> TrainConfig:
    """The TrainConfig recorded in run folder `out`; UsageError when config.json is unreadable or not a
    training run's."""
    try:
        record = json.loads((out / "config.json").read_text())
        return TrainConfig.from_dict(record["config"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise UsageError(f"cannot resume {out}: unreadable config.json ({type(err).__name__}: {err})") from None


def resumed_config(
    out: Path, values: dict[str, Any], batch_size: int | None = None, timesteps: int | None = None
) -> TrainConfig:
    """The recorded TrainConfig of run `out` with `timesteps` (None: the recorded one); UsageError when a value
    in `values` (CONFIG_FIELDS; None: not given) or `batch_size` differs from the recorded one."""
    cfg = recorded_config(out)
    given = {**{name: values.get(name) for name in CONFIG_FIELDS}, "batch_size": batch_size}
    for name, value in given.items():
        recorded = cfg.ppo.batch_size if name == "batch_size" else getattr(cfg, name)
        if value is not None and value != recorded:
            raise UsageError(f"--{name.replace('_', '-')} {value} differs from the run's {recorded} "
                             f"({out / 'config.json'}); a resumed run keeps it")  # fmt: skip
    return dataclasses.replace(cfg, timesteps=timesteps) if timesteps else cfg


def check_checkpoint(out: Path, cfg: TrainConfig) -> int:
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


def plan_run(
    values: dict[str, Any],
    resume: Path | None = None,
    out: Path | None = None,
    force: bool = False,
    batch_size: int | None = None,
) -> tuple[TrainConfig, Path, bool | None]:
    """(config, run folder, resume?) of one run: the run folder (or checkpoint) `resume` continues with its
    recorded config and values["timesteps"], or a new run of `values` (`new_config`) in `out` (None:
    `default_out`; an existing folder only with `force`). resume? is None when the resumed run is finished."""
    if resume is None:
        if values.get("terrain") is None:
            raise UsageError("--terrain is required (or --resume RUN to continue a run)")
        cfg = new_config(values, batch_size)
        out = out or default_out(cfg)
        hint = f"(or continue it with --resume {out})" if (out / CHECKPOINT).is_file() else ""
        check_output_dir(out, "--out", force, hint=hint)
        return cfg, out, False
    folder = check_input_dir(run_folder_of(resume), "--resume")
    if out is not None and out.resolve() != folder.resolve():
        raise UsageError(f"--out {out} differs from the resumed run's folder {folder}; a run resumes in place")
    cfg = resumed_config(folder, values, batch_size, values.get("timesteps"))
    if finished(folder, cfg):
        return cfg, folder, None
    check_checkpoint(folder, cfg)
    return cfg, folder, True
