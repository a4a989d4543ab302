"""Vectorised OffroadNav for training: picklable factories, env snapshots for exact resume, a safe close.

Each env is Monitor(OffroadNavEnv) inside a RolloutActor (offroad_sim.training.rollouts), which collects
the PPO rollouts in the env's own process."""

from __future__ import annotations

import functools
import pickle
from collections.abc import Callable

import gymnasium as gym
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

from offroad_sim.env import OffroadNavEnv
from offroad_sim.training.rollouts import RolloutActor
from runkit.processes import die_with_parent, ignore_stop_signals

ACTOR_NOISE_STREAM = 1
"""The second entry of every actor's noise seed: keeps its stream apart from the env's, which Gymnasium seeds
with the bare reset seed."""
WORKER_CLOSE_TIMEOUT_S = 10.0
"""How long `SafeSubprocVecEnv.close` waits for a worker process before terminating it, seconds."""


def _in_worker() -> None:
    """Settings of a SubprocVecEnv worker process (called by its factory, in the worker)."""
    import torch

    torch.set_num_threads(1)  # one torch thread per worker process
    # The main process handles Ctrl-C / SIGTERM (it stops at a checkpoint, then closes the workers); a
    # worker killed by the same signal would break that shutdown. A worker whose parent died (even by
    # SIGKILL) goes with it.
    ignore_stop_signals()
    die_with_parent()


def _make(terrain: str, friction: float | None, seed: list[int]) -> gym.Env:
    monitor = Monitor(OffroadNavEnv(terrain=terrain, friction=friction), info_keywords=("is_success",))
    return RolloutActor(monitor, seed=seed)


def _restore(snapshot: bytes) -> gym.Env:
    return pickle.loads(snapshot)


def _in_subprocess(factory: Callable[[], gym.Env]) -> gym.Env:
    _in_worker()
    return factory()


def _vec_env(factories: list[Callable[[], gym.Env]]) -> VecEnv:
    """One env in this process (DummyVecEnv: it keeps this process's signal handling, wherever this process
    runs, e.g. in a sweep's worker), or a SubprocVecEnv of one worker process per factory."""
    if len(factories) == 1:
        return DummyVecEnv(factories)
    # spawn, not SB3's default forkserver: the workers are then children of this process (die_with_parent
    # refers to it), and no forkserver process shares the terminal's process group (a SIGTERM sent to the
    # group would kill it, and its workers with it).
    return SafeSubprocVecEnv([functools.partial(_in_subprocess, f) for f in factories], start_method="spawn")


def make_vec_env(terrain: str, n_envs: int, seed: int, friction: float | None = None) -> VecEnv:
    """`n_envs` OffroadNav copies (SubprocVecEnv when more than one, one process each), seeded
    seed, seed + 1, ...; env k's actor noise comes from the generator seeded [seed + k, ACTOR_NOISE_STREAM].
    The monitor records episode return, length and success."""
    factories: list[Callable[[], gym.Env]] = [
        functools.partial(_make, terrain, friction, [seed + k, ACTOR_NOISE_STREAM]) for k in range(n_envs)
    ]
    venv = _vec_env(factories)
    venv.seed(seed)
    return venv


def snapshot_vec_env(venv: VecEnv) -> list[bytes]:
    """Every env's complete state (physics, random generators, episode bookkeeping), in env order."""
    return venv.env_method("snapshot")


def restore_vec_env(snapshots: list[bytes]) -> VecEnv:
    """A VecEnv whose envs continue exactly where `snapshot_vec_env` captured them (no reset needed)."""
    return _vec_env([functools.partial(_restore, s) for s in snapshots])


def model_vec_env(model: BaseAlgorithm) -> VecEnv:
    """The VecEnv `model` trains on; RuntimeError when it holds none."""
    venv = model.get_env()
    if venv is None:
        raise RuntimeError("the model holds no VecEnv")
    return venv


class SafeSubprocVecEnv(SubprocVecEnv):
    """SubprocVecEnv whose close() cannot hang: it waits at most WORKER_CLOSE_TIMEOUT_S for a worker
    (one may be mid-step when an interrupt arrives), then terminates it."""

    def close(self) -> None:  # SB3 override: bounded waits instead of blocking recv() and join()
        if self.closed:
            return
        for remote in self.remotes:
            try:
                if self.waiting and remote.poll(WORKER_CLOSE_TIMEOUT_S):
                    remote.recv()  # the result of an interrupted step
                remote.send(("close", None))
            except (BrokenPipeError, EOFError, ConnectionResetError):
                pass  # that worker is gone already
        for process in self.processes:
            process.join(WORKER_CLOSE_TIMEOUT_S)
            if process.is_alive():
                process.terminate()
                process.join()
        for remote in self.remotes:
            remote.close()
        self.closed = True
