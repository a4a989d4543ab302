"""Algorithm 3 (CarolTD3): L_C raises the weighted source value, L_P pulls actions; CARoL+; critics."""

from __future__ import annotations

import math

import gymnasium as gym
import pytest
import torch
from stable_baselines3 import SAC, TD3

from carol import CarolTD3, Source, adapt_actor_critic
from carol.actor_critic_adaptation import source_critic

FAST = {
    "learning_starts": 100,
    "batch_size": 64,
    "buffer_size": 5000,
    "policy_kwargs": {"net_arch": [32, 32]},
}


def _weighted_source_value(sources, weights, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    with torch.no_grad():
        return sum(w * s.model.critic.q1_forward(obs, actions) for w, s in zip(weights, sources, strict=True)).ravel()


def test_critic_term_raises_weighted_source_value(td3_source, pendulum_obs):
    sources, weights = [td3_source(0.5, seed=1), td3_source(-0.5, seed=2)], [0.6, 0.4]
    for src in sources:
        with torch.no_grad():
            src.model.critic.qf0[-1].weight.mul_(50.0)  # make Q strongly action-dependent: L_C dominates
    model = CarolTD3(
        "MlpPolicy",
        gym.make("Pendulum-v1"),
        sources=sources,
        weights=weights,
        beta=1.0,
        learning_rate=1e-3,
        seed=0,
        **FAST,
    )
    n = len(pendulum_obs)
    best = (
        torch.stack(
            [
                _weighted_source_value(sources, weights, pendulum_obs, torch.full((n, 1), a))
                for a in torch.linspace(-1, 1, 41)
            ]
        )
        .max(0)
        .values.mean()
    )
    with torch.no_grad():
        before = _weighted_source_value(sources, weights, pendulum_obs, model.actor(pendulum_obs)).mean()
        assert torch.isclose(-model.knowledge_loss(pendulum_obs)[1], before)  # L_C is minus this value
    model.adapt(400)
    with torch.no_grad():
        after = _weighted_source_value(sources, weights, pendulum_obs, model.actor(pendulum_obs)).mean()
    assert after - before > 0.5 * (best - before)


def test_policy_term_pulls_actions_to_the_source(td3_source, pendulum_obs):
    a, b = td3_source(0.8, seed=1), td3_source(-0.8, seed=2)
    model = adapt_actor_critic(
        gym.make("Pendulum-v1"), [a, b], [1.0, 0.0], total_timesteps=400, beta=0.0, learning_rate=1e-3, **FAST
    )
    with torch.no_grad():
        actions = model.actor(pendulum_obs)
    assert (actions - 0.8).abs().mean() < 0.1


def test_carol_keeps_own_critic_frozen_carol_plus_trains_it(td3_source):
    src = td3_source(0.3)
    unchanged = {}
    for rl_coef in (0.0, 1.0):
        history: list[dict] = []
        model = CarolTD3(
            "MlpPolicy",
            gym.make("Pendulum-v1"),
            sources=[src],
            weights=[1.0],
            rl_coef=rl_coef,
            seed=0,
            **FAST,
        )
        before = [p.clone() for p in model.critic.parameters()]
        model.adapt(300, callback=history.append)
        unchanged[rl_coef] = all(torch.equal(x, y) for x, y in zip(before, model.critic.parameters(), strict=True))
        assert [h["episodes"] for h in history] == [1] and history[0]["env_steps"] == 200
    assert unchanged == {0.0: True, 1.0: False}


def test_source_critic_choice(pendulum_obs):
    act = torch.rand(256, 1) * 2 - 1
    sac = SAC("MlpPolicy", gym.make("Pendulum-v1"), seed=0)
    q1, q2 = sac.critic(pendulum_obs, act)
    torch.testing.assert_close(source_critic(sac)(pendulum_obs, act), torch.min(q1, q2))
    torch.testing.assert_close(source_critic(sac, "first")(pendulum_obs, act), q1)
    td3 = TD3("MlpPolicy", gym.make("Pendulum-v1"), seed=0)
    torch.testing.assert_close(source_critic(td3)(pendulum_obs, act), td3.critic.q1_forward(pendulum_obs, act))
    with pytest.raises(ValueError, match="critic"):
        source_critic(td3, "mean")  # type: ignore[arg-type]


def test_sac_sources_are_accepted(pendulum_obs):
    sac = Source("sac", SAC("MlpPolicy", gym.make("Pendulum-v1"), seed=0))
    model = adapt_actor_critic(gym.make("Pendulum-v1"), [sac], [1.0], total_timesteps=150, **FAST)
    policy_loss, critic_loss = model.knowledge_loss(pendulum_obs)
    assert policy_loss >= 0 and torch.isfinite(critic_loss)


def test_no_sources_is_bitwise_plain_td3():
    kwargs = {**FAST, "seed": 2}
    ours = CarolTD3("MlpPolicy", gym.make("Pendulum-v1"), rl_coef=1.0, knowledge_coef=0.0, **kwargs)
    ours.learn(250)
    plain = TD3("MlpPolicy", gym.make("Pendulum-v1"), **kwargs)
    plain.learn(250)
    for key, value in plain.policy.state_dict().items():
        assert torch.equal(value, ours.policy.state_dict()[key]), key


def test_actor_critic_gradients_reach_only_the_target_actor(td3_source, pendulum_obs):
    src = td3_source(0.4)
    model = CarolTD3("MlpPolicy", gym.make("Pendulum-v1"), sources=[src], weights=[1.0], seed=0, **FAST)
    policy_loss, critic_loss = model.knowledge_loss(pendulum_obs)
    (policy_loss + critic_loss).backward()
    assert all(p.grad is None for p in src.model.policy.parameters())
    assert all(p.grad is None for p in model.critic.parameters())
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in model.actor.parameters())


def test_each_knowledge_term_is_reported(td3_source):
    """The callback gets L_P and L_C apart (action_loss, source_critic_loss) and their sum with beta is the
    knowledge loss; before the first update, and for plain TD3, they are NaN."""
    rows: list[dict[str, float]] = []
    beta = 0.25
    first_update_after_episode_1 = {**FAST, "learning_starts": 300}  # Pendulum episodes are 200 steps
    adapt_actor_critic(gym.make("Pendulum-v1"), [td3_source(0.3)], [1.0], total_timesteps=600, beta=beta,
                       callback=rows.append, **first_update_after_episode_1)  # fmt: skip
    assert all({"action_loss", "source_critic_loss"} <= set(r) for r in rows)
    trained = [r for r in rows if not math.isnan(r["knowledge_loss"])]
    assert trained and math.isnan(rows[0]["action_loss"])
    for r in trained:
        assert 0 <= r["action_loss"] <= 4  # squared distance of 1-D actions in [-1, 1]
        assert r["knowledge_loss"] == pytest.approx(r["action_loss"] + beta * r["source_critic_loss"], rel=1e-5)
    plain: list[dict[str, float]] = []
    adapt_actor_critic(gym.make("Pendulum-v1"), [], None, total_timesteps=400, rl_coef=1.0, knowledge_coef=0.0,
                       callback=plain.append, **FAST)  # fmt: skip
    assert plain and all(math.isnan(r["source_critic_loss"]) for r in plain)
