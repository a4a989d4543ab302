"""Shared fixtures for the carol tests: one torch thread, quick distinct (untrained) SB3 sources."""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import DQN, PPO, TD3

from carol import Source


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


@pytest.fixture
def pendulum_obs() -> torch.Tensor:
    """A fixed batch of Pendulum observations."""
    space = gym.make("Pendulum-v1").observation_space
    space.seed(0)
    return torch.as_tensor(np.stack([space.sample() for _ in range(256)]))


@pytest.fixture
def ppo_source() -> Callable[..., Source]:
    """PPO source on Pendulum whose mean action is the constant ``bias`` (distinct behaviour, no training)."""

    def make(bias: float, seed: int = 1, name: str | None = None, env_id: str = "Pendulum-v1") -> Source:
        model = PPO("MlpPolicy", gym.make(env_id), seed=seed)
        with torch.no_grad():
            model.policy.action_net.weight.zero_()
            model.policy.action_net.bias.fill_(bias)
        return Source(name or f"ppo{bias:+g}", model)

    return make


@pytest.fixture
def dqn_source() -> Callable[..., Source]:
    """DQN source on CartPole whose Q-values are offset per action by ``offsets`` (distinct, untrained)."""

    def make(offsets: tuple[float, float], seed: int = 1) -> Source:
        model = DQN("MlpPolicy", gym.make("CartPole-v1"), seed=seed)
        with torch.no_grad():
            model.q_net.q_net[-1].bias.copy_(torch.tensor(offsets))
        return Source(f"dqn{seed}", model)

    return make


@pytest.fixture
def td3_source() -> Callable[..., Source]:
    """TD3 source on Pendulum whose actor outputs the constant ``action`` (in [-1, 1]); critic random."""

    def make(action: float, seed: int = 1) -> Source:
        model = TD3("MlpPolicy", gym.make("Pendulum-v1"), seed=seed)
        with torch.no_grad():
            last = model.actor.mu[-2]  # Linear before the Tanh
            last.weight.zero_()
            last.bias.fill_(float(np.arctanh(action)))
        return Source(f"td3{action:+g}", model)

    return make
