"""Loss terms: KL properties, eq. 6 softmax form, one-hot reduction, gradient isolation, eqs. 7-9."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch
from stable_baselines3 import PPO

from carol import (
    CarolPPO,
    action_divergence,
    policy_divergence,
    weighted_bootstrap_target,
    weighted_critic_loss,
    weighted_policy_loss,
)


def _dist(model, obs):
    with torch.no_grad():
        return model.policy.get_distribution(obs)


@pytest.fixture
def cartpole_obs() -> torch.Tensor:
    return torch.randn(128, 4, generator=torch.Generator().manual_seed(0))


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "CartPole-v1"])
def test_kl_nonnegative_and_zero_for_identical_policies(env_id, pendulum_obs, cartpole_obs):
    obs = pendulum_obs if env_id == "Pendulum-v1" else cartpole_obs
    a, b = PPO("MlpPolicy", gym.make(env_id), seed=1), PPO("MlpPolicy", gym.make(env_id), seed=2)
    with torch.no_grad():
        for p in a.policy.parameters():
            p.add_(0.3 * torch.randn_like(p))
    d = policy_divergence(_dist(a, obs), _dist(b, obs))
    assert d.shape == (len(obs),) and torch.all(d >= 0) and d.mean() > 1e-3
    b.policy.load_state_dict(a.policy.state_dict())
    assert torch.allclose(policy_divergence(_dist(a, obs), _dist(b, obs)), torch.zeros(len(obs)), atol=1e-6)


def test_gaussian_kl_sums_dimensions_and_matches_closed_form(pendulum_obs):
    a, b = (
        PPO("MlpPolicy", gym.make("Pendulum-v1"), seed=1),
        PPO("MlpPolicy", gym.make("Pendulum-v1"), seed=2),
    )
    with torch.no_grad():
        b.policy.log_std.fill_(0.5)
    pa, pb = _dist(a, pendulum_obs), _dist(b, pendulum_obs)
    m1, s1 = pa.distribution.mean, pa.distribution.stddev
    m2, s2 = pb.distribution.mean, pb.distribution.stddev
    closed = (torch.log(s2 / s1) + (s1**2 + (m1 - m2) ** 2) / (2 * s2**2) - 0.5).sum(-1)
    torch.testing.assert_close(policy_divergence(pa, pb), closed)


def test_one_hot_weights_reduce_to_single_source(pendulum_obs):
    models = [PPO("MlpPolicy", gym.make("Pendulum-v1"), seed=s) for s in (1, 2, 3)]
    dists = [_dist(m, pendulum_obs) for m in models]
    target = _dist(models[2], pendulum_obs)
    for k in range(2):
        w = torch.zeros(2)
        w[k] = 1.0
        torch.testing.assert_close(
            weighted_policy_loss(dists[:2], target, w), policy_divergence(dists[k], target).mean()
        )
    mix = weighted_policy_loss(dists[:2], target, torch.tensor([0.25, 0.75]))
    torch.testing.assert_close(
        mix,
        0.25 * policy_divergence(dists[0], target).mean() + 0.75 * policy_divergence(dists[1], target).mean(),
    )
    assert weighted_policy_loss(dists[:2], target, torch.tensor([0.5, 0.5])) >= 0


def test_softmax_form_of_eq6(cartpole_obs):
    a, b = (
        PPO("MlpPolicy", gym.make("CartPole-v1"), seed=1),
        PPO("MlpPolicy", gym.make("CartPole-v1"), seed=2),
    )
    with torch.no_grad():
        a.policy.action_net.weight.mul_(20)
    pa, pb = _dist(a, cartpole_obs), _dist(b, cartpole_obs)
    # with T = 1 the softmax of the logits is the categorical distribution itself
    torch.testing.assert_close(policy_divergence(pa, pb, kind="softmax"), policy_divergence(pa, pb))
    hot = policy_divergence(pa, pb, kind="softmax", temperature=100.0)
    assert torch.all(hot >= -1e-7) and not torch.allclose(hot, policy_divergence(pa, pb))
    with pytest.raises(ValueError, match="identically zero"):
        p = PPO("MlpPolicy", gym.make("Pendulum-v1"), seed=1)
        obs = torch.zeros(4, 3)
        policy_divergence(_dist(p, obs), _dist(p, obs), kind="softmax")


def test_knowledge_loss_gradients_reach_only_the_target(ppo_source, pendulum_obs):
    sources = [ppo_source(1.0, seed=1), ppo_source(-0.5, seed=2)]
    target = CarolPPO("MlpPolicy", gym.make("Pendulum-v1"), sources=sources, weights=[0.3, 0.7], seed=0)
    loss = target.knowledge_loss(pendulum_obs)
    assert loss.requires_grad and loss > 0
    loss.backward()
    for src in sources:
        assert all(p.grad is None for p in src.model.policy.parameters())
    assert target.policy.action_net.weight.grad.abs().sum() > 0
    assert target.policy.log_std.grad.abs().sum() > 0
    assert target.policy.value_net.weight.grad is None  # L_P does not involve the critic


def test_action_divergence():
    a, b = torch.tensor([[1.0, 0.0], [0.5, 0.5]]), torch.tensor([[0.0, 0.0], [0.5, 0.5]])
    torch.testing.assert_close(action_divergence(a, b), torch.tensor([1.0, 0.0]))
    soft = action_divergence(a, b, kind="softmax")
    assert soft[0] > 0 and soft[1].abs() < 1e-7
    with pytest.raises(ValueError, match="identically zero"):
        action_divergence(a[:, :1], b[:, :1], kind="softmax")


def test_weighted_bootstrap_target_eq7_eq8():
    rewards, dones = torch.tensor([[1.0], [2.0]]), torch.tensor([[0.0], [1.0]])
    q1 = torch.tensor([[1.0, 3.0], [5.0, 0.0]])
    q2 = torch.tensor([[-2.0, -4.0], [1.0, 2.0]])
    y = weighted_bootstrap_target(rewards, dones, [q1, q2], torch.tensor([0.25, 0.75]), 0.9)
    # each source picks its own argmax: 3 and -2 for the first sample; the done sample keeps only r
    torch.testing.assert_close(y, torch.tensor([[1.0 + 0.9 * (0.25 * 3.0 + 0.75 * -2.0)], [2.0]]))


def test_weighted_critic_loss_sign():
    q = [torch.tensor([[1.0], [3.0]]), torch.tensor([[10.0], [10.0]])]
    torch.testing.assert_close(weighted_critic_loss(q, torch.tensor([0.5, 0.5])), torch.tensor(-(2.0 + 10.0) / 2))
    with pytest.raises(ValueError, match="expected 2 weights"):
        weighted_critic_loss(q, torch.tensor([1.0]))


def test_a_weighted_loss_over_no_source_is_refused():
    with pytest.raises(ValueError, match="at least one source"):
        weighted_critic_loss([], torch.zeros(0))
