"""Rollouts collected in the env processes (offroad_sim.training.rollouts) against SB3's policy and loop."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.monitor import Monitor

from offroad_sim.training.rollouts import ActorWeights, RolloutActor


class Countdown(gym.Env):
    """A 3-d observation (step count, 1, -1); every `limit` steps a truncation (no termination); reward 1."""

    observation_space = gym.spaces.Box(-10.0, 10.0, (3,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def __init__(self, limit: int = 4) -> None:
        self.limit, self.t, self.actions = limit, 0, []

    def _obs(self) -> np.ndarray:
        return np.array([self.t, 1.0, -1.0], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        self.actions.append(np.asarray(action).copy())
        self.t += 1
        return self._obs(), 1.0, False, self.t >= self.limit, {"is_success": False}


@pytest.fixture(scope="module")
def policy():
    model = PPO("MlpPolicy", Countdown(), policy_kwargs={"net_arch": [8, 8], "log_std_init": -0.5}, seed=0,
                device="cpu")  # fmt: skip
    return model.policy


def test_the_numpy_actor_matches_the_torch_policy(policy):
    weights = ActorWeights.from_policy(policy)
    obs = np.random.default_rng(0).uniform(-3, 3, (20, 3)).astype(np.float32)
    noise = np.random.default_rng(1).standard_normal((20, 2)).astype(np.float32)
    with torch.no_grad():
        mean = policy.get_distribution(torch.as_tensor(obs)).distribution.mean.numpy()
    for o, n, m in zip(obs, noise, mean, strict=True):
        action, value, log_prob = weights.act(o, n)
        np.testing.assert_allclose(action, m + np.exp(policy.log_std.detach().numpy()) * n, rtol=1e-5, atol=1e-6)
        with torch.no_grad():
            values, log_probs, _ = policy.evaluate_actions(torch.as_tensor(o[None]), torch.as_tensor(action[None]))
        assert value == pytest.approx(float(values), rel=1e-5, abs=1e-6)
        assert log_prob == pytest.approx(float(log_probs), rel=1e-5, abs=1e-5)


def test_collect_marks_episode_starts_resets_and_bootstraps_truncations(policy):
    actor = RolloutActor(Monitor(Countdown(limit=4), info_keywords=("is_success",)), seed=[0, 1])
    actor.reset(seed=0)
    weights, gamma = ActorWeights.from_policy(policy), 0.9
    rollout = actor.collect(weights, 10, gamma)
    # Steps 0..9 see t = 0,1,2,3, 0,1,2,3, 0,1: starts at 0, 4 and 8; truncations at steps 3 and 7.
    np.testing.assert_array_equal(rollout.observations[:, 0], [0, 1, 2, 3, 0, 1, 2, 3, 0, 1])
    np.testing.assert_array_equal(rollout.episode_starts, [1, 0, 0, 0, 1, 0, 0, 0, 1, 0])
    terminal_value = weights.value(np.array([4.0, 1.0, -1.0], dtype=np.float32))
    expected = np.ones(10)
    expected[[3, 7]] += gamma * terminal_value
    np.testing.assert_allclose(rollout.rewards, expected, rtol=1e-6)
    assert len(rollout.episodes) == 2 and [e["l"] for e in rollout.episodes] == [4, 4]
    np.testing.assert_array_equal(rollout.last_observation, [2.0, 1.0, -1.0])
    assert rollout.last_done is False
    # the env got the clipped actions; the rollout keeps them unclipped
    sent = np.array(actor.env.env.actions)
    np.testing.assert_array_equal(sent, np.clip(rollout.actions, -1.0, 1.0))


def test_a_restored_snapshot_continues_with_the_same_noise(policy):
    actor = RolloutActor(Monitor(Countdown()), seed=[3, 1])
    actor.reset(seed=0)
    weights = ActorWeights.from_policy(policy)
    actor.collect(weights, 5, 0.99)
    copy = pickle.loads(actor.snapshot())
    first, second = actor.collect(weights, 7, 0.99), copy.collect(weights, 7, 0.99)
    for a, b in zip(first[:6], second[:6], strict=True):
        np.testing.assert_array_equal(a, b)


def test_collect_before_reset_and_unsupported_policies_are_refused(policy):
    with pytest.raises(RuntimeError, match="before the first reset"):
        RolloutActor(Monitor(Countdown()), seed=0).collect(ActorWeights.from_policy(policy), 1, 0.99)
    model = PPO("MlpPolicy", Countdown(), policy_kwargs={"activation_fn": torch.nn.ELU}, device="cpu")
    with pytest.raises(TypeError, match="unsupported layer"):
        ActorWeights.from_policy(model.policy)
