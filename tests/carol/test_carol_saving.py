"""Adapted targets save as plain SB3 zips (no sources or CARoL settings) and load with the SB3 class."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import DQN, TD3

from carol import CarolDQN, CarolTD3


@pytest.mark.parametrize("kind", ["dqn", "td3"])
def test_target_zip_loads_with_the_plain_class(tmp_path: Path, kind, dqn_source, td3_source):
    if kind == "dqn":
        env, plain = gym.make("CartPole-v1"), DQN
        model = CarolDQN("MlpPolicy", env, sources=[dqn_source((1.0, 0.0))], weights=[1.0], seed=0)
    else:
        env, plain = gym.make("Pendulum-v1"), TD3
        model = CarolTD3("MlpPolicy", env, sources=[td3_source(0.2)], weights=[1.0], seed=0)
    model.save(tmp_path / "m.zip")
    loaded = plain.load(tmp_path / "m.zip")
    assert type(loaded) is plain and not hasattr(loaded, "carol")
    space = env.observation_space
    space.seed(0)
    obs = np.stack([space.sample() for _ in range(16)])
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    again = type(model).load(tmp_path / "m.zip")
    assert again.carol.rl_coef == 1.0 and not again.carol.sources
    obs_t = torch.as_tensor(obs)
    with pytest.raises(ValueError, match="no source contributes"):
        if kind == "dqn":
            again.knowledge_target(torch.zeros(16, 1), torch.zeros(16, 1), obs_t, 0.99)
        else:
            again.knowledge_loss(obs_t)


def test_invalid_critic_choice(td3_source):
    with pytest.raises(ValueError, match="critic"):
        CarolTD3("MlpPolicy", gym.make("Pendulum-v1"), sources=[td3_source(0.2)], weights=[1.0], critic="mean")
