"""Algorithm 1 (CarolPPO): one-hot and mixed weights, CARoL+ vs CARoL, PPO equivalence, saving, hooks."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv

from carol import CarolPPO, adapt_policy

FAST = {"batch_size": 64, "n_epochs": 10}


def _mean_action(model, obs) -> torch.Tensor:
    with torch.no_grad():
        return model.policy.get_distribution(obs).distribution.mean


def _distance(model, source, obs) -> float:
    return (_mean_action(model, obs) - _mean_action(source.model, obs)).abs().mean().item()


def test_one_hot_weights_drive_target_to_that_source(ppo_source, pendulum_obs):
    a, b = ppo_source(1.0, seed=1), ppo_source(-1.0, seed=2)
    model = CarolPPO(
        "MlpPolicy",
        gym.make("Pendulum-v1"),
        sources=[a, b],
        weights=[1.0, 0.0],
        seed=0,
        policy_kwargs={"net_arch": [32, 32]},
        learning_rate=1e-3,
        **FAST,
    )
    before_a, before_b = _distance(model, a, pendulum_obs), _distance(model, b, pendulum_obs)
    model.adapt(3, episodes_per_iteration=2)
    after_a, after_b = _distance(model, a, pendulum_obs), _distance(model, b, pendulum_obs)
    assert after_a < 0.2 * before_a and after_a < 0.15
    assert after_b > before_b


def test_equal_weights_land_between_two_sources(ppo_source, pendulum_obs):
    a, b = ppo_source(1.0, seed=1), ppo_source(-1.0, seed=2)
    model = adapt_policy(gym.make("Pendulum-v1"), [a, b], [0.5, 0.5], iterations=3, episodes_per_iteration=2, **FAST)
    mean = _mean_action(model, pendulum_obs)
    assert mean.abs().max() < 0.15  # the midpoint of the two sources (+1 and -1) is 0
    assert abs(_distance(model, a, pendulum_obs) - _distance(model, b, pendulum_obs)) < 0.1
    skewed = adapt_policy(gym.make("Pendulum-v1"), [a, b], [0.8, 0.2], iterations=3, episodes_per_iteration=2, **FAST)
    assert _mean_action(skewed, pendulum_obs).mean() == pytest.approx(0.6, abs=0.15)


def test_discrete_sources_with_exact_kl_and_eq6_softmax(ppo_source):
    src = ppo_source(0.0, env_id="CartPole-v1")
    with torch.no_grad():
        src.model.policy.action_net.bias.copy_(torch.tensor([2.0, -2.0]))  # prefers action 0 (p ~ 0.98)
    obs = torch.randn(128, 4, generator=torch.Generator().manual_seed(0)) * 0.1
    for divergence in ("kl", "softmax"):
        model = adapt_policy(
            gym.make("CartPole-v1"), [src], [1.0], iterations=2, n_steps=512, divergence=divergence, **FAST
        )
        with torch.no_grad():
            p0 = model.policy.get_distribution(obs).distribution.probs[:, 0]
        assert p0.mean() > 0.9


def test_softmax_divergence_rejected_for_1d_actions(ppo_source):
    with pytest.raises(ValueError, match="1-D action"):
        CarolPPO(
            "MlpPolicy",
            gym.make("Pendulum-v1"),
            sources=[ppo_source(0.0)],
            weights=[1.0],
            divergence="softmax",
        )


def test_carol_leaves_critic_untouched_carol_plus_trains_it(ppo_source):
    src = ppo_source(0.5)
    values = {}
    for rl_coef in (0.0, 1.0):
        model = CarolPPO(
            "MlpPolicy",
            gym.make("Pendulum-v1"),
            sources=[src],
            weights=[1.0],
            rl_coef=rl_coef,
            seed=0,
            n_steps=256,
            **FAST,
        )
        before = model.policy.value_net.weight.clone()
        history = []
        model.adapt(1, callback=history.append)  # steps mode: n_steps per iteration
        values[rl_coef] = torch.equal(before, model.policy.value_net.weight)
        assert history[0]["env_steps"] == 256 and np.isfinite(history[0]["knowledge_loss"])
    assert values == {0.0: True, 1.0: False}


def test_no_sources_is_bitwise_plain_ppo():
    kwargs = {"n_steps": 128, "batch_size": 32, "n_epochs": 2, "seed": 3, "policy_kwargs": {"net_arch": [16]}}
    ours = CarolPPO("MlpPolicy", gym.make("Pendulum-v1"), rl_coef=1.0, knowledge_coef=0.0, **kwargs)
    ours.learn(256)
    plain = PPO("MlpPolicy", gym.make("Pendulum-v1"), **kwargs)
    plain.learn(256)
    for key, value in plain.policy.state_dict().items():
        assert torch.equal(value, ours.policy.state_dict()[key]), key


def test_same_seed_same_result(ppo_source):
    src = ppo_source(0.5)
    runs = [
        adapt_policy(
            gym.make("Pendulum-v1"),
            [src],
            [1.0],
            iterations=2,
            episodes_per_iteration=1,
            seed=5,
            rl_coef=1.0,
            **FAST,
        )
        for _ in range(2)
    ]
    for key, value in runs[0].policy.state_dict().items():
        assert torch.equal(value, runs[1].policy.state_dict()[key])


def test_metrics_callback_per_iteration_and_early_stop(ppo_source):
    history: list[dict] = []
    adapt_policy(
        gym.make("Pendulum-v1"),
        [ppo_source(0.5)],
        [1.0],
        iterations=3,
        episodes_per_iteration=2,
        callback=history.append,
        progress_bar=True,
        **FAST,
    )
    assert [h["iteration"] for h in history] == [1, 2, 3]
    assert [h["episodes"] for h in history] == [2, 4, 6]
    assert [h["env_steps"] for h in history] == [400, 800, 1200]  # Pendulum episodes are 200 steps
    assert all(np.isfinite(h["mean_reward"]) and h["mean_reward"] < 0 for h in history)
    assert history[-1]["knowledge_loss"] < history[0]["knowledge_loss"]
    stopped: list[dict] = []
    adapt_policy(
        gym.make("Pendulum-v1"),
        [ppo_source(0.5)],
        [1.0],
        iterations=5,
        episodes_per_iteration=1,
        callback=lambda m: stopped.append(m) or m["iteration"] < 2,
        **FAST,
    )
    assert len(stopped) == 2


def test_vec_env_with_several_envs(ppo_source):
    env = DummyVecEnv([lambda: gym.make("Pendulum-v1")] * 2)
    history: list[dict] = []
    adapt_policy(env, [ppo_source(0.5)], [1.0], iterations=2, episodes_per_iteration=3, callback=history.append, **FAST)
    assert history[0]["episodes"] >= 3 and history[-1]["episodes"] >= 6


def test_saved_target_is_a_plain_ppo_zip(tmp_path: Path, ppo_source, pendulum_obs):
    model = adapt_policy(
        gym.make("Pendulum-v1"), [ppo_source(0.5)], [1.0], iterations=1, episodes_per_iteration=1, **FAST
    )
    model.save(tmp_path / "target.zip")
    loaded = PPO.load(tmp_path / "target.zip")
    assert not hasattr(loaded, "carol")
    obs = pendulum_obs.numpy()
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    assert loaded.policy.mlp_extractor.policy_net[0].out_features == 32
    again = CarolPPO.load(tmp_path / "target.zip", env=gym.make("Pendulum-v1"))  # continues as plain PPO
    assert again.carol.rl_coef == 1.0 and not again.carol.sources
    np.testing.assert_array_equal(again.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
