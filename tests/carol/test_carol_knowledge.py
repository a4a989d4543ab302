"""Sources: save/load round trip, algorithm detection, load errors, space checks, weight validation."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import DQN, PPO, SAC, TD3

from carol import (
    CarolDQN,
    CarolPPO,
    CarolTD3,
    Source,
    SourceLoadError,
    SpaceMismatchError,
    collect_transitions,
    deterministic_action,
    fit_transition_model,
    load_source,
    save_source,
)
from carol.knowledge import validate_weights


def test_save_and_load_source_round_trip(tmp_path: Path, ppo_source, pendulum_obs):
    src = ppo_source(0.7, name="grass")
    d = collect_transitions(gym.make("Pendulum-v1"), 100, seed=0)
    src = Source(src.name, src.model, fit_transition_model(d.obs, d.actions, d.next_obs, epochs=1)[0])
    save_source(src, tmp_path / "grass")
    loaded = load_source(tmp_path / "grass")
    assert loaded.name == "grass" and isinstance(loaded.model, PPO)
    obs = pendulum_obs.numpy()
    np.testing.assert_array_equal(
        loaded.model.predict(obs, deterministic=True)[0], src.model.predict(obs, deterministic=True)[0]
    )
    np.testing.assert_array_equal(
        loaded.transition_model.predict(d.obs, d.actions), src.transition_model.predict(d.obs, d.actions)
    )


@pytest.mark.parametrize(
    "cls,env_id", [(PPO, "Pendulum-v1"), (DQN, "CartPole-v1"), (TD3, "Pendulum-v1"), (SAC, "Pendulum-v1")]
)
def test_algorithm_is_detected_from_a_bare_zip(tmp_path: Path, cls, env_id):
    cls("MlpPolicy", gym.make(env_id), seed=0).save(tmp_path / "m.zip")
    src = load_source((tmp_path / "m.zip", None), name="x")
    assert type(src.model) is cls and src.transition_model is None and src.name == "x"


def test_load_errors_name_the_file(tmp_path: Path):
    with pytest.raises(FileNotFoundError, match="nowhere"):
        load_source(tmp_path / "nowhere")
    with pytest.raises(FileNotFoundError, match="missing.zip"):
        load_source((tmp_path / "missing.zip", None))
    (tmp_path / "bad.zip").write_bytes(b"garbage")
    with pytest.raises(SourceLoadError, match="bad.zip"):
        load_source((tmp_path / "bad.zip", None))
    with pytest.raises(SourceLoadError, match="bad.zip"):
        load_source((tmp_path / "bad.zip", None), algorithm="PPO")
    (tmp_path / "d").mkdir()
    with pytest.raises(FileNotFoundError, match="model.zip"):
        load_source(tmp_path / "d")


def test_space_mismatch_is_rejected_naming_source_and_spaces(ppo_source):
    wrong_obs = ppo_source(0.0, name="car", env_id="MountainCarContinuous-v0")  # obs 2-d, action Box(-1, 1)
    with pytest.raises(SpaceMismatchError, match="car") as info:
        CarolPPO("MlpPolicy", gym.make("Pendulum-v1"), sources=[wrong_obs], weights=[1.0])
    message = str(info.value)
    assert "observation" in message and "(2,)" in message and "(3,)" in message
    assert isinstance(info.value, ValueError)


def test_action_space_mismatch_is_rejected(td3_source):
    class Rescaled(gym.ActionWrapper):
        def __init__(self, env):
            super().__init__(env)
            self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

        def action(self, action):
            return 2.0 * action

    with pytest.raises(SpaceMismatchError, match="action space") as info:
        CarolTD3("MlpPolicy", Rescaled(gym.make("Pendulum-v1")), sources=[td3_source(0.5)], weights=[1.0])
    assert "td3+0.5" in str(info.value) and "-2.0" in str(info.value)


def test_wrong_source_algorithm_is_rejected(ppo_source, dqn_source):
    with pytest.raises(TypeError, match="needs DQN"):
        CarolDQN(
            "MlpPolicy",
            gym.make("CartPole-v1"),
            sources=[ppo_source(0.0, env_id="CartPole-v1")],
            weights=[1.0],
        )
    with pytest.raises(TypeError, match="PPO/A2C"):
        CarolPPO("MlpPolicy", gym.make("CartPole-v1"), sources=[dqn_source((0.0, 0.0))], weights=[1.0])


def test_weight_validation(ppo_source):
    torch.testing.assert_close(validate_weights([0.25, 0.75], 2), torch.tensor([0.25, 0.75]))
    for bad in ([1.0], [0.5, 0.6], [-0.5, 1.5], [np.nan, 1.0]):
        with pytest.raises(ValueError, match="weights"):
            validate_weights(bad, 2)
    with pytest.raises(ValueError, match="weights are required"):
        CarolPPO("MlpPolicy", gym.make("Pendulum-v1"), sources=[ppo_source(0.0)])
    with pytest.raises(ValueError, match="nothing to learn"):
        CarolPPO("MlpPolicy", gym.make("Pendulum-v1"))


def _transition(obs_dim: int, act_dim: int, n_discrete: int | None = None):
    """A quickly fitted transition model taking `obs_dim` observations and `act_dim` (or discrete) actions."""
    rng = np.random.default_rng(0)
    obs = rng.standard_normal((32, obs_dim)).astype(np.float32)
    actions = rng.integers(0, n_discrete, 32) if n_discrete else rng.standard_normal((32, act_dim)).astype(np.float32)
    return fit_transition_model(obs, actions, obs, epochs=1, val_fraction=0.0, n_discrete_actions=n_discrete)[0]


def test_transition_model_of_another_env_is_rejected_naming_the_file(tmp_path: Path, ppo_source):
    from carol import check_sources

    src = ppo_source(0.0, name="pend")
    space = gym.make("Pendulum-v1")
    save_source(Source("pend", src.model, _transition(3, 1)), tmp_path / "ok")
    check_sources([load_source(tmp_path / "ok")], space.observation_space, space.action_space)  # fits: no error

    save_source(Source("pend", src.model, _transition(8, 2)), tmp_path / "x")
    with pytest.raises(SpaceMismatchError) as info:
        check_sources([load_source(tmp_path / "x")], space.observation_space, space.action_space)
    assert str(info.value) == (
        f"{tmp_path / 'x' / 'transition.pt'}: transition model takes obs dim 8, action dim 2; "
        "the env has obs 3, action 1"
    )
    with pytest.raises(SpaceMismatchError, match="source 'pend': transition model takes obs dim 8"):
        check_sources([Source("pend", src.model, _transition(8, 2))], space.observation_space, space.action_space)


def test_discrete_transition_model_must_match_the_number_of_actions(dqn_source):
    from carol import check_sources

    env = gym.make("CartPole-v1")
    check_sources(
        [Source("d", dqn_source((0.0, 0.0)).model, _transition(4, 1, n_discrete=2))],
        env.observation_space,
        env.action_space,
    )
    with pytest.raises(SpaceMismatchError, match="takes obs dim 4, 3 discrete actions; the env has obs 4, 2 discrete"):
        check_sources(
            [Source("d", dqn_source((0.0, 0.0)).model, _transition(4, 1, n_discrete=3))],
            env.observation_space,
            env.action_space,
        )
    with pytest.raises(SpaceMismatchError, match="action dim 1; the env has obs 4, 2 discrete actions"):
        check_sources(
            [Source("d", dqn_source((0.0, 0.0)).model, _transition(4, 1))], env.observation_space, env.action_space
        )


def test_policy_mismatch_names_the_model_file(tmp_path: Path, ppo_source):
    from carol import check_sources

    save_source(ppo_source(0.0, name="car", env_id="MountainCarContinuous-v0"), tmp_path / "car")
    env = gym.make("Pendulum-v1")
    with pytest.raises(SpaceMismatchError, match="space") as info:
        check_sources([load_source(tmp_path / "car")], env.observation_space, env.action_space)
    assert str(info.value).startswith(f"{tmp_path / 'car' / 'model.zip'}: source 'car' has observation space")


def test_truncated_or_corrupt_files_are_one_line_naming_the_file(tmp_path: Path, ppo_source):
    from carol import TransitionModelLoadError

    save_source(Source("p", ppo_source(0.0).model, _transition(3, 1)), tmp_path / "s")
    model, transition, meta = (tmp_path / "s" / n for n in ("model.zip", "transition.pt", "source.json"))
    good = model.read_bytes(), transition.read_bytes(), meta.read_bytes()
    model.write_bytes(good[0][: len(good[0]) // 2])
    with pytest.raises(SourceLoadError) as info:
        load_source(tmp_path / "s")
    assert str(model) in str(info.value) and "\n" not in str(info.value)
    model.write_bytes(good[0])
    transition.write_bytes(good[1][:500])
    with pytest.raises(TransitionModelLoadError) as info:
        load_source(tmp_path / "s")
    assert str(transition) in str(info.value) and "\n" not in str(info.value)
    transition.write_bytes(good[1])
    meta.write_text("{not json")
    with pytest.raises(SourceLoadError, match="source.json"):
        load_source(tmp_path / "s")


def test_deterministic_action_gives_predicts_numbers(pendulum_obs, td3_source):
    model = PPO("MlpPolicy", gym.make("Pendulum-v1"), seed=3)  # random weights: the actor's layers all count
    for source in (Source("ppo", model), td3_source(0.3)):
        act = deterministic_action(source.model)
        for obs in pendulum_obs.numpy() * 10:  # beyond the bounds too: both clip alike
            expected = source.model.predict(obs, deterministic=True)[0]
            got = act(obs)
            assert got.dtype == expected.dtype and got.shape == expected.shape
            np.testing.assert_array_equal(got, expected)
    act, obs = deterministic_action(model), pendulum_obs.numpy()[0]
    batch = pendulum_obs.numpy()[:5]
    np.testing.assert_array_equal(act(batch), model.predict(batch, deterministic=True)[0])
    frozen = obs.copy()
    frozen.flags.writeable = False
    np.testing.assert_array_equal(act(frozen), model.predict(obs, deterministic=True)[0])
    with pytest.raises(ValueError):  # predict's own refusal of a NaN observation
        act(np.full_like(obs, np.nan))
    model.policy = type(model.policy)(model.observation_space, model.action_space, lambda _: 1e-3)  # replaced
    np.testing.assert_array_equal(act(obs), model.predict(obs, deterministic=True)[0])
