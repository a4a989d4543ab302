"""Algorithm 2 (CarolDQN): Q_g fits the weighted bootstrapped target of eqs. 7-8; plain-DQN equivalence."""

from __future__ import annotations

import math

import gymnasium as gym
import torch
from stable_baselines3 import DQN
from torch.nn import functional as F

from carol import CarolDQN, adapt_value

FAST = {"learning_starts": 100, "buffer_size": 5000, "batch_size": 64, "train_freq": 1, "gradient_steps": 1}


def _fit_error(q_net, batch, target) -> float:
    with torch.no_grad():
        q = torch.gather(q_net(batch.observations), 1, batch.actions.long())
    return F.mse_loss(q, target).item()


def test_q_fits_the_weighted_bootstrapped_target(dqn_source):
    a, b = dqn_source((5.0, 0.0), seed=1), dqn_source((0.0, 20.0), seed=2)
    history: list[dict] = []
    model = CarolDQN(
        "MlpPolicy",
        gym.make("CartPole-v1"),
        sources=[a, b],
        weights=[0.7, 0.3],
        seed=0,
        learning_rate=3e-3,
        policy_kwargs={"net_arch": [32, 32]},
        **FAST,
    )
    start = DQN("MlpPolicy", gym.make("CartPole-v1"), policy_kwargs={"net_arch": [32, 32]})
    start.q_net.load_state_dict(model.q_net.state_dict())
    model.adapt(1500, callback=history.append)

    batch = model.replay_buffer.sample(512)
    target = model.knowledge_target(batch.rewards, batch.dones, batch.next_observations, model.gamma)
    with torch.no_grad():
        best = [src.model.q_net(batch.next_observations).max(1).values.reshape(-1, 1) for src in (a, b)]
    not_done = 1 - batch.dones
    torch.testing.assert_close(target, batch.rewards + not_done * model.gamma * (0.7 * best[0] + 0.3 * best[1]))
    assert _fit_error(model.q_net, batch, target) < 0.02 * _fit_error(start.q_net, batch, target)

    # on non-terminal samples Q_g matches the 0.7/0.3 mixture, not another weighting
    keep = not_done.ravel() > 0
    sub = type(batch)(*(x[keep] if x is not None else None for x in batch))
    for wrong in ((1.0, 0.0), (0.5, 0.5)):
        wrong_target = sub.rewards + model.gamma * (wrong[0] * best[0][keep] + wrong[1] * best[1][keep])
        assert _fit_error(model.q_net, sub, target[keep]) < 0.1 * _fit_error(model.q_net, sub, wrong_target)
    assert [h["iteration"] for h in history] == [h["episodes"] for h in history] == list(range(1, len(history) + 1))
    losses = [h["knowledge_loss"] for h in history if math.isfinite(h["knowledge_loss"])]  # nan before learning
    assert losses[-1] < 0.1 * losses[0]


def test_carol_plus_adds_the_td_loss(dqn_source):
    src = dqn_source((1.0, 0.0))
    runs = {}
    for rl_coef in (0.0, 1.0):
        history: list[dict] = []
        runs[rl_coef] = adapt_value(
            gym.make("CartPole-v1"),
            [src],
            [1.0],
            total_timesteps=300,
            rl_coef=rl_coef,
            callback=history.append,
            **FAST,
        )
        assert math.isfinite(history[-1]["rl_loss"]) is (rl_coef > 0)
        assert history[-1]["knowledge_loss"] >= 0
    assert not torch.equal(runs[0.0].q_net.q_net[0].weight, runs[1.0].q_net.q_net[0].weight)


def test_no_sources_is_bitwise_plain_dqn():
    kwargs = {**FAST, "seed": 4, "policy_kwargs": {"net_arch": [16]}}
    ours = CarolDQN("MlpPolicy", gym.make("CartPole-v1"), rl_coef=1.0, knowledge_coef=0.0, **kwargs)
    ours.learn(300)
    plain = DQN("MlpPolicy", gym.make("CartPole-v1"), **kwargs)
    plain.learn(300)
    for key, value in plain.policy.state_dict().items():
        assert torch.equal(value, ours.policy.state_dict()[key]), key
