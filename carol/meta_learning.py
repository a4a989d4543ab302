"""The paper's MAML baseline, first-order: Reptile (Nichol, Achiam and Schulman, 2018) over the source tasks.

Reptile meta-trains an initialisation. Each iteration copies the meta-parameters into a fresh learner on
one source task (drawn uniformly, seeded), trains it for ``inner_timesteps`` env steps with its own RL
algorithm, and moves the meta-parameters a fraction of the way toward the trained ones:
theta <- theta + step * (phi - theta), the step annealed linearly from ``meta_step`` to 0 over the
iterations (so the initialisation settles instead of following the last task drawn). Every float tensor of
the learner's policy (for TD3: actor, critics and their targets) is meta-learned; optimiser states and
replay buffers start empty in every inner loop. The target then starts from the meta-initialisation and
trains on its own (`fine_tune`), with the same budget as the other methods.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm

__all__ = ["MetaTraining", "fine_tune", "reptile"]

ModelFactory = Callable[[gym.Env, int], BaseAlgorithm]
"""Builds an untrained learner on an env with a seed: the same architecture for every task and the target."""


@dataclass(frozen=True)
class MetaTraining:
    """A Reptile meta-initialisation and what it cost."""

    state: dict[str, torch.Tensor]
    """The meta-learned `policy.state_dict()` of the learner."""
    tasks: tuple[int, ...]
    """Index (into the task list) of each iteration's task."""
    env_steps: int
    """Env steps of meta-training: iterations x inner_timesteps."""
    wall_seconds: float


def reptile(
    make_model: ModelFactory,
    task_envs: Sequence[Callable[[], gym.Env]],
    *,
    iterations: int,
    inner_timesteps: int,
    meta_step: float = 0.1,
    seed: int = 0,
) -> MetaTraining:
    """Meta-train an initialisation over the tasks whose envs ``task_envs`` build (see the module docstring).

    ``meta_step`` is the initial outer step size in [0, 1] (1: the first iteration adopts its task's
    solution), annealed linearly: iteration k of n steps by meta_step * (1 - k / n). Iteration k trains with
    seed ``seed + k``; tasks are drawn with ``numpy.random.default_rng(seed)``. The factory's first call
    (seed ``seed``, on the first task's env) gives the starting parameters.
    """
    if iterations < 1 or inner_timesteps < 1:
        raise ValueError(f"iterations and inner_timesteps must be >= 1, got {iterations}, {inner_timesteps}")
    if not task_envs:
        raise ValueError("reptile needs at least one task")
    if not 0.0 <= meta_step <= 1.0:
        raise ValueError(f"meta_step must lie in [0, 1], got {meta_step}")
    start = time.perf_counter()
    rng = np.random.default_rng(seed)
    start_model = make_model(task_envs[0](), seed)
    meta = {name: value.detach().clone() for name, value in start_model.policy.state_dict().items()}
    tasks = []
    for k in range(iterations):
        task = int(rng.integers(len(task_envs)))
        tasks.append(task)
        learner = make_model(task_envs[task](), seed + k)
        learner.policy.load_state_dict(meta)
        learner.learn(inner_timesteps)
        step = meta_step * (1.0 - k / iterations)
        with torch.no_grad():
            for name, adapted in learner.policy.state_dict().items():
                if meta[name].is_floating_point():
                    meta[name] += step * (adapted - meta[name])
    return MetaTraining(meta, tuple(tasks), iterations * inner_timesteps, time.perf_counter() - start)


def fine_tune(
    model: BaseAlgorithm, initialisation: dict[str, torch.Tensor], total_timesteps: int, **learn_kwargs: Any
) -> BaseAlgorithm:
    """Load a meta-initialisation (`MetaTraining.state`) into ``model``, a learner built by the same factory,
    and train it for ``total_timesteps`` env steps on its env (``learn_kwargs`` go to ``model.learn``)."""
    model.policy.load_state_dict(initialisation)
    return model.learn(total_timesteps, **learn_kwargs)
