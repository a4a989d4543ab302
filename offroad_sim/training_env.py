"""Vectorised OffroadNav construction shared by train, export and adapt (picklable for SubprocVecEnv)."""

from __future__ import annotations

import functools
import multiprocessing
import os
import signal

from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

from offroad_sim.env import OffroadNavEnv


def _make(terrain: str, friction: float | None) -> Monitor:
    import torch

    torch.set_num_threads(1)  # one torch thread per worker process
    if multiprocessing.parent_process() is not None:
        # A SubprocVecEnv worker: Ctrl-C is for the main process, which saves a checkpoint and then
        # closes the workers; a worker killed by the same SIGINT would break that shutdown.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    return Monitor(OffroadNavEnv(terrain=terrain, friction=friction), info_keywords=("is_success",))


def make_vec_env(terrain: str, n_envs: int, seed: int, friction: float | None = None) -> VecEnv:
    """`n_envs` OffroadNav copies (SubprocVecEnv when more than one, one process each), seeded
    seed, seed + 1, ... The Monitor wrapper records episode return, length and success."""
    factories = [functools.partial(_make, terrain, friction) for _ in range(n_envs)]
    venv = SubprocVecEnv(factories) if n_envs > 1 else DummyVecEnv(factories)
    venv.seed(seed)
    return venv


def default_n_envs() -> int:
    """One env process per core."""
    return max(1, os.cpu_count() or 1)
