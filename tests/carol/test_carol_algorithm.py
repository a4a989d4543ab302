"""The CARoL source contract (carol.algorithm.CarolAlgorithm) as each of the three targets uses it."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import gymnasium as gym
import pytest
import torch
from stable_baselines3 import A2C, DQN, PPO, SAC, TD3

from carol import CarolDQN, CarolPPO, CarolTD3, Source, adapt_target, adapt_value
from carol.algorithm import CarolAlgorithm

TARGETS = {"ppo": (CarolPPO, PPO), "dqn": (CarolDQN, DQN), "td3": (CarolTD3, TD3)}


@pytest.mark.parametrize("kind", list(TARGETS))
def test_each_target_is_a_carol_algorithm_before_its_sb3_class(kind):
    carol_cls, plain = TARGETS[kind]
    mro = carol_cls.__mro__
    assert issubclass(carol_cls, CarolAlgorithm) and mro.index(CarolAlgorithm) < mro.index(plain)


@pytest.mark.parametrize(
    ("kind", "env_id", "wrong", "message"),
    [
        ("ppo", "Pendulum-v1", TD3, "source 'wrong' is TD3; policy-based CARoL needs PPO/A2C"),
        ("ppo", "CartPole-v1", DQN, "source 'wrong' is DQN; policy-based CARoL needs PPO/A2C"),
        ("dqn", "CartPole-v1", PPO, "source 'wrong' is PPO; value-based CARoL needs DQN"),
        ("dqn", "CartPole-v1", A2C, "source 'wrong' is A2C; value-based CARoL needs DQN"),
        ("td3", "Pendulum-v1", PPO, "source 'wrong' is PPO; actor-critic CARoL needs TD3/SAC"),
    ],
)
def test_each_target_refuses_a_source_of_the_wrong_policy_type(kind, env_id, wrong, message):
    source = Source("wrong", wrong("MlpPolicy", gym.make(env_id), seed=0))
    with pytest.raises(TypeError) as info:
        TARGETS[kind][0]("MlpPolicy", gym.make(env_id), sources=[source], weights=[1.0], seed=0)
    assert str(info.value) == message


@pytest.mark.parametrize(
    ("kind", "env_id", "right"),
    [("ppo", "CartPole-v1", A2C), ("td3", "Pendulum-v1", TD3), ("td3", "Pendulum-v1", SAC)],
)
def test_each_policy_type_a_target_names_is_accepted(kind, env_id, right):
    source = Source("right", right("MlpPolicy", gym.make(env_id), seed=0))
    model = TARGETS[kind][0]("MlpPolicy", gym.make(env_id), sources=[source], weights=[1.0], seed=0)
    assert model.carol.sources == [source] and not any(p.requires_grad for p in source.model.policy.parameters())


@pytest.mark.parametrize("kind", list(TARGETS))
def test_a_saved_zip_holds_no_carol_state(tmp_path: Path, kind, ppo_source, dqn_source, td3_source):
    carol_cls, plain = TARGETS[kind]
    env, source = {
        "ppo": (gym.make("Pendulum-v1"), lambda: ppo_source(0.3)),
        "dqn": (gym.make("CartPole-v1"), lambda: dqn_source((1.0, 0.0))),
        "td3": (gym.make("Pendulum-v1"), lambda: td3_source(0.2)),
    }[kind]
    model = carol_cls("MlpPolicy", env, sources=[source()], weights=[1.0], seed=0)
    model.save(tmp_path / "m.zip")
    with zipfile.ZipFile(tmp_path / "m.zip") as archive:
        saved = set(json.loads(archive.read("data")))
        saved_files = set(archive.namelist())
    carol_names = {"carol", *carol_cls.carol_settings}
    assert carol_names <= set(vars(model)) and not carol_names & saved
    plain_model = plain("MlpPolicy", env, seed=0)
    plain_model.save(tmp_path / "plain.zip")
    with zipfile.ZipFile(tmp_path / "plain.zip") as archive:
        assert saved == set(json.loads(archive.read("data"))) and saved_files == set(archive.namelist())
    assert not any(hasattr(plain.load(tmp_path / "m.zip"), name) for name in carol_names)


def test_mlp_builds_the_named_hidden_layers_and_keeps_other_policy_kwargs():
    model = CarolDQN.mlp(
        gym.make("CartPole-v1"),
        [],
        [],
        (16, 8),
        knowledge_coef=0.0,
        rl_coef=1.0,
        policy_kwargs={"activation_fn": torch.nn.Tanh},
    )
    assert model.policy_kwargs == {"net_arch": [16, 8], "activation_fn": torch.nn.Tanh}
    linears = [m for m in model.q_net.q_net if isinstance(m, torch.nn.Linear)]
    assert [m.out_features for m in linears] == [16, 8, 2]


@pytest.mark.parametrize("kind", list(TARGETS))
def test_adapt_target_builds_the_algorithms_default_target(kind):
    carol_cls, _ = TARGETS[kind]
    env = gym.make("CartPole-v1" if kind == "dqn" else "Pendulum-v1")
    budget, sb3 = (1, {"n_steps": 64, "batch_size": 32}) if kind == "ppo" else (50, {})
    model = adapt_target(carol_cls, env, [], [], budget, rl_coef=1.0, knowledge_coef=0.0, **sb3)
    assert isinstance(model, carol_cls)
    assert model.policy_kwargs["net_arch"] == list(carol_cls.default_net_arch)
    assert model.learning_rate == carol_cls.default_learning_rate and model.num_timesteps >= budget


def test_adapt_target_with_cartpole_dqn_is_adapt_value(dqn_source):
    def run(adapt):
        sources = [dqn_source((1.0, 0.0), seed=1), dqn_source((0.0, 1.0), seed=2)]
        model = adapt(sources)
        return torch.cat([p.detach().flatten() for p in model.policy.parameters()])

    fast = {"learning_starts": 50, "buffer_size": 1000, "batch_size": 32, "seed": 3}
    env = gym.make("CartPole-v1")
    via_value = run(lambda s: adapt_value(env, s, [0.7, 0.3], total_timesteps=150, **fast))
    via_target = run(lambda s: adapt_target(CarolDQN, env, s, [0.7, 0.3], 150, **fast))
    torch.testing.assert_close(via_value, via_target, rtol=0, atol=0)
