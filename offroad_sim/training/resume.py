"""Exact resume of a training run: what a checkpoint holds beyond SB3's model zip, and how it comes back.

Checkpoints are taken between PPO iterations (after an update, before the next rollout), the only point
where nothing is half done. Besides the SB3 model (parameters, optimizer, step count, episode buffers and
the last observation) a checkpoint zip carries RESUME_STATE: every env's complete state, the torch / numpy /
Python random states, the logger's pending values and how many log rows existed. Resuming from it continues
the run exactly: the final model and every log row equal an uninterrupted run's (wall-clock columns aside).
"""

from __future__ import annotations

import io
import pickle
import random
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm

from offroad_sim.training.config import CHECKPOINT
from offroad_sim.training.logs import LOGS, data_rows, pending_log, rewind_log
from offroad_sim.training.rollouts import collect_rollouts
from offroad_sim.training.vec_env import model_vec_env, restore_vec_env, snapshot_vec_env
from runkit.atomic import atomic_write

RESUME_STATE = "resume_state.pkl"
"""The member of a checkpoint zip that holds what SB3 does not save (SB3's load ignores it)."""


class ResumablePPO(PPO):
    """PPO whose rollouts are collected inside the env processes (offroad_sim.training.rollouts) and whose
    logged `time/iterations` counts every iteration of the run, across resumes."""

    def collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps: int) -> bool:  # SB3 override
        return collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps)

    def dump_logs(self, iteration: int = 0) -> None:  # SB3 override: `iteration` restarts at each learn()
        super().dump_logs(self._n_updates // self.n_epochs + 1)


def save_checkpoint(model: BaseAlgorithm, out: Path, schedule: dict[str, int]) -> None:
    """Write out/CHECKPOINT atomically: the SB3 model plus RESUME_STATE (`schedule`: the callback's next
    evaluation and checkpoint steps)."""
    state = {
        "num_timesteps": int(model.num_timesteps),
        "env_snapshots": snapshot_vec_env(model_vec_env(model)),
        "rng": {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()},
        "log_rows": {name: data_rows(out / name) for name in LOGS},
        "pending_log": pending_log(model.logger),
        "schedule": schedule,
    }
    buffer = io.BytesIO()
    model.save(buffer)
    with zipfile.ZipFile(buffer, "a") as archive:
        archive.writestr(RESUME_STATE, pickle.dumps(state))
    atomic_write(out / CHECKPOINT, lambda f: f.write(buffer.getvalue()))


def read_resume_state(checkpoint: Path) -> dict[str, Any]:
    """The RESUME_STATE of a checkpoint zip (KeyError if it has none)."""
    with zipfile.ZipFile(checkpoint) as archive:
        return pickle.loads(archive.read(RESUME_STATE))


def resume_model(out: Path) -> tuple[ResumablePPO, dict[str, Any]]:
    """The learner, its envs and its random generators exactly as at the run's checkpoint, the logs rewound to
    it; returns (model, resume state)."""
    state = read_resume_state(out / CHECKPOINT)
    for name in LOGS:
        rewind_log(out / name, state["log_rows"][name], tag=str(state["num_timesteps"]))
    venv = restore_vec_env(state["env_snapshots"])
    # force_reset=False keeps the saved last observation: the envs continue mid-episode, as they were.
    model = ResumablePPO.load(out / CHECKPOINT, env=venv, device="cpu", force_reset=False)
    torch.set_rng_state(state["rng"]["torch"])  # after load, which reseeds the global generators
    np.random.set_state(state["rng"]["numpy"])
    random.setstate(state["rng"]["python"])
    return model, state
