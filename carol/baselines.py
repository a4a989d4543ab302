"""The paper's baselines on CARoL's own code path: SK, PD (uniform weights) and LfS (no knowledge)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from carol.actor_critic_adaptation import adapt_actor_critic
from carol.knowledge import Source
from carol.policy_adaptation import adapt_policy
from carol.value_adaptation import adapt_value

__all__ = ["Evaluation", "evaluate_source", "learn_from_scratch", "policy_distillation", "uniform_weights"]

Algorithm = Literal["policy", "value", "actor_critic"]

_ADAPT: dict[str, Callable[..., BaseAlgorithm]] = {
    "policy": adapt_policy,
    "value": adapt_value,
    "actor_critic": adapt_actor_critic,
}


@dataclass(frozen=True)
class Evaluation:
    """Evaluation episodes, one per reset seed: pair two methods' ``returns`` on the same ``seeds`` with
    :func:`carol.paired_difference`."""

    seeds: tuple[int, ...]
    """The reset seed of each episode, in order."""
    returns: tuple[float, ...]
    """Undiscounted return of each episode (the env's reward units)."""
    lengths: tuple[int, ...]
    """Env steps of each episode."""

    @property
    def mean(self) -> float:
        """Mean return over the episodes."""
        return float(np.mean(self.returns))

    @property
    def std(self) -> float:
        """Standard deviation of the returns over the episodes (population, ddof 0)."""
        return float(np.std(self.returns))


def evaluate_source(
    source: Source | BaseAlgorithm,
    env: gym.Env,
    seeds: Sequence[int],
    *,
    deterministic: bool = True,
) -> Evaluation:
    """SK baseline (or any model): one episode of ``env`` per reset seed in ``seeds``, each started with
    ``env.reset(seed=s)``; with ``deterministic=False`` the actions are drawn from torch's generator seeded by
    ``s`` too, so every episode repeats exactly. ValueError for no seeds."""
    model = source.model if isinstance(source, Source) else source
    if len(seeds) == 0:
        raise ValueError("evaluate_source needs at least one reset seed")
    returns, lengths = [], []
    for seed in seeds:
        with th.random.fork_rng(devices=[]):
            th.manual_seed(int(seed))
            total, steps = _episode(model, env, int(seed), deterministic)
        returns.append(total)
        lengths.append(steps)
    return Evaluation(tuple(int(s) for s in seeds), tuple(returns), tuple(lengths))


def _episode(model: BaseAlgorithm, env: gym.Env, seed: int, deterministic: bool) -> tuple[float, int]:
    """(return, steps) of one episode of ``model`` on ``env`` from ``env.reset(seed=seed)``."""
    obs, _ = env.reset(seed=seed)
    total, steps, done = 0.0, 0, False
    while not done:
        action, _ = model.predict(obs, deterministic=deterministic)
        obs, reward, terminated, truncated, _ = env.step(action)
        total, steps, done = total + float(reward), steps + 1, bool(terminated or truncated)
    return total, steps


def uniform_weights(n_sources: int) -> np.ndarray:
    """PD's weights: every source counts the same."""
    if n_sources < 1:
        raise ValueError("uniform_weights needs at least one source")
    return np.full(n_sources, 1.0 / n_sources)


def policy_distillation(
    env: gym.Env | VecEnv, sources: Sequence[Source], *, algorithm: Algorithm = "policy", **kwargs: Any
) -> BaseAlgorithm:
    """PD baseline: the chosen CARoL algorithm with uniform weights (kwargs go to ``adapt_*``)."""
    return _ADAPT[algorithm](env, sources, uniform_weights(len(sources)), **kwargs)


def learn_from_scratch(env: gym.Env | VecEnv, *, algorithm: Algorithm = "policy", **kwargs: Any) -> BaseAlgorithm:
    """LfS baseline: the target architecture trained by the plain RL algorithm (no sources)."""
    return _ADAPT[algorithm](env, [], [], knowledge_coef=0.0, rl_coef=1.0, **kwargs)
