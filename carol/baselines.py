"""The paper's baselines on CARoL's own code path: SK, PD (uniform weights) and LfS (no knowledge)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from carol.actor_critic_adaptation import adapt_actor_critic
from carol.knowledge import Source
from carol.policy_adaptation import adapt_policy
from carol.value_adaptation import adapt_value

__all__ = ["evaluate_source", "learn_from_scratch", "policy_distillation", "uniform_weights"]

Algorithm = Literal["policy", "value", "actor_critic"]

_ADAPT: dict[str, Callable[..., BaseAlgorithm]] = {
    "policy": adapt_policy,
    "value": adapt_value,
    "actor_critic": adapt_actor_critic,
}


def evaluate_source(
    source: Source | BaseAlgorithm,
    env: gym.Env | VecEnv,
    *,
    n_episodes: int = 20,
    deterministic: bool = True,
    seed: int = 0,
) -> tuple[float, float]:
    """SK baseline (or any model): mean and std of the episode return over ``n_episodes`` (seeded)."""
    model = source.model if isinstance(source, Source) else source
    venv = env if isinstance(env, VecEnv) else DummyVecEnv([lambda: env])
    venv.seed(seed)
    mean, std = evaluate_policy(
        model, venv, n_eval_episodes=n_episodes, deterministic=deterministic, warn=False
    )
    assert isinstance(mean, float) and isinstance(std, float)  # not the per-episode lists
    return float(mean), float(std)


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


def learn_from_scratch(
    env: gym.Env | VecEnv, *, algorithm: Algorithm = "policy", **kwargs: Any
) -> BaseAlgorithm:
    """LfS baseline: the target architecture trained by the plain RL algorithm (no sources)."""
    return _ADAPT[algorithm](env, [], [], knowledge_coef=0.0, rl_coef=1.0, **kwargs)
