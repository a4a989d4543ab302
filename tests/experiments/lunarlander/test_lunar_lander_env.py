"""The contextual LunarLander: constant wind, gravity, both action types, argument checks."""

import numpy as np
import pytest

pytest.importorskip("Box2D", reason="needs the box2d extra")

import gymnasium as gym  # noqa: E402

from experiments.lunarlander.env import ConstantWindLunarLander, make_lunar_lander  # noqa: E402


def rollout(env: gym.Env, actions: list, seed: int = 3) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    states = [obs]
    for action in actions:
        obs, *_ = env.step(action)
        states.append(obs)
    return np.array(states)


def test_no_wind_is_exactly_lunar_lander_v3():
    actions = [np.array([0.3, -0.2], dtype=np.float32)] * 40
    ours = rollout(make_lunar_lander(-7.0, 0.0), actions)
    reference = rollout(gym.make("LunarLander-v3", continuous=True, gravity=-7.0, enable_wind=False), actions)
    np.testing.assert_array_equal(ours, reference)


def test_wind_is_a_constant_push_in_plus_x_while_airborne():
    actions = [np.zeros(2, dtype=np.float32)] * 30  # engines off: the lander falls, no ground contact yet
    calm = rollout(make_lunar_lander(-5.0, 0.0), actions)
    windy = rollout(make_lunar_lander(-5.0, 10.0), actions)
    extra_vx = windy[:, 2] - calm[:, 2]  # obs[2]: horizontal velocity
    per_step = np.diff(extra_vx)
    assert np.all(per_step > 0)  # pushes towards +x
    np.testing.assert_allclose(per_step, per_step[0], rtol=5e-3)  # the same push on every step
    stronger = rollout(make_lunar_lander(-5.0, 5.0), actions)
    np.testing.assert_allclose(np.diff(stronger[:, 2] - calm[:, 2]), per_step / 2, rtol=5e-3)  # linear in F_w


def test_gravity_sets_the_fall_rate():
    actions = [np.zeros(2, dtype=np.float32)] * 20
    dv = {g: np.diff(rollout(make_lunar_lander(g, 0.0), actions)[:, 3]).mean() for g in (-5.0, -10.0)}
    assert dv[-10.0] == pytest.approx(2 * dv[-5.0], rel=1e-2)


def test_discrete_version_and_time_limit():
    env = make_lunar_lander(-10.0, 10.0, continuous=False, max_episode_steps=5)
    assert env.action_space == gym.spaces.Discrete(4)
    env.reset(seed=0)
    truncated = [env.step(0)[3] for _ in range(5)]
    assert truncated == [False] * 4 + [True]


@pytest.mark.parametrize("kwargs", [{"gravity": 0.0}, {"gravity": -12.0}, {"wind_power": -1.0}, {"wind_power": 25.0}])
def test_out_of_range_task_is_refused(kwargs):
    with pytest.raises(ValueError, match="gravity|wind_power"):
        ConstantWindLunarLander(**kwargs)
    with pytest.raises(ValueError, match="max_episode_steps"):
        make_lunar_lander(-5.0, 0.0, max_episode_steps=0)
