"""Baselines on the CARoL code path: SK evaluation, PD (uniform weights), LfS (no knowledge)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from carol import CarolDQN, CarolPPO, CarolTD3, evaluate_source, learn_from_scratch, policy_distillation
from carol import uniform_weights as uw


def test_evaluate_source_is_seeded_and_sensitive_to_the_policy(ppo_source):
    good, bad = ppo_source(0.0), ppo_source(2.0)  # constant full torque spins the pendulum: worse return
    env = gym.make("Pendulum-v1")
    first = evaluate_source(good, env, [1, 2, 3])
    assert evaluate_source(good, env, [1, 2, 3]) == first
    assert evaluate_source(good.model, env, [4, 5, 6]) != first
    assert evaluate_source(bad, env, [1, 2, 3]).mean < first.mean
    assert first.seeds == (1, 2, 3) and first.lengths == (200, 200, 200)
    assert first.mean == pytest.approx(np.mean(first.returns)) and first.std == pytest.approx(np.std(first.returns))


def test_each_episode_depends_on_its_own_seed_alone(ppo_source):
    """Episode k of a seeded evaluation is the episode of a loop that resets with seed k, whatever ran before:
    two methods' returns pair by seed (paired_difference)."""
    source, env = ppo_source(0.5), gym.make("Pendulum-v1")
    both = evaluate_source(source, env, [7, 8], deterministic=False)
    alone = [evaluate_source(source, env, [s], deterministic=False).returns[0] for s in (8, 7)]
    assert both.returns == (alone[1], alone[0])
    obs, _ = env.reset(seed=7)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(source.model.predict(obs, deterministic=True)[0])
        total, done = total + float(reward), terminated or truncated
    assert evaluate_source(source, env, [7]).returns == (total,)
    with pytest.raises(ValueError, match="at least one reset seed"):
        evaluate_source(source, env, [])


def test_uniform_weights():
    np.testing.assert_allclose(uw(4), 0.25)
    with pytest.raises(ValueError):
        uw(0)


def test_pd_uses_uniform_weights_on_each_algorithm(ppo_source, dqn_source, td3_source):
    ppo = policy_distillation(
        gym.make("Pendulum-v1"),
        [ppo_source(1.0), ppo_source(-1.0, seed=2)],
        iterations=1,
        episodes_per_iteration=1,
    )
    assert isinstance(ppo, CarolPPO) and ppo.carol.weights.tolist() == [0.5, 0.5] and ppo.carol.rl_coef == 0
    dqn = policy_distillation(
        gym.make("CartPole-v1"),
        [dqn_source((0.0, 1.0)), dqn_source((1.0, 0.0), seed=2)],
        algorithm="value",
        total_timesteps=50,
    )
    assert isinstance(dqn, CarolDQN) and dqn.carol.weights.tolist() == [0.5, 0.5]
    td3 = policy_distillation(
        gym.make("Pendulum-v1"), [td3_source(0.1)] * 4, algorithm="actor_critic", total_timesteps=50
    )
    assert isinstance(td3, CarolTD3) and td3.carol.weights.tolist() == [0.25] * 4


def test_lfs_is_the_plain_rl_algorithm_on_the_target_architecture():
    ppo = learn_from_scratch(gym.make("Pendulum-v1"), iterations=1, n_steps=64, batch_size=32)
    assert isinstance(ppo, CarolPPO) and not ppo.carol.sources and not ppo.carol.active
    assert ppo.carol.rl_coef == 1.0 and ppo.policy.mlp_extractor.policy_net[0].out_features == 32
    td3 = learn_from_scratch(gym.make("Pendulum-v1"), algorithm="actor_critic", total_timesteps=50)
    assert isinstance(td3, CarolTD3) and td3.carol.rl_coef == 1.0 and td3.num_timesteps == 50
