"""The dm_control front end: dm_env's EnvironmentTestMixin on every preset, the same rewards, terminations and
observations as the Gymnasium env step for step, named observations read through dm_control's indexing."""

import dm_env
import numpy as np
import pytest
from absl.testing import absltest
from dm_control.rl import control
from dm_env import test_utils

from offroad_sim import constants as C
from offroad_sim.config import OffroadNavConfig
from offroad_sim.dm_control_env import load
from offroad_sim.env import OffroadNavEnv
from terrains import PRESETS

SHORT = OffroadNavConfig(time_limit=1.0, goal_distance=(1.5, 2.5))
"""10 steps per episode: the mixin's action sequence reaches LAST and the FIRST after it."""


class _MixinOnPreset(test_utils.EnvironmentTestMixin):
    preset = "grass"

    def make_object_under_test(self):
        return load(self.preset, random=0, config=SHORT)

    def make_action_sequence(self):
        for _ in range(25):
            yield self.make_action()


for _preset in PRESETS:  # one absltest case per preset, collected by pytest
    globals()[f"EnvironmentTestMixinOn{_preset.capitalize()}"] = type(
        f"EnvironmentTestMixinOn{_preset.capitalize()}", (_MixinOnPreset, absltest.TestCase), {"preset": _preset}
    )


def test_load_returns_a_control_environment_with_named_observations():
    env = load("rock", random=3)
    assert isinstance(env, control.Environment)
    timestep = env.step(np.zeros(2, dtype=np.float32))  # a fresh environment resets
    assert timestep.first()
    assert list(timestep.observation) == ["terrain_code", "heading_error", "speed", "lateral_speed", "yaw_rate",
                                          "roll", "pitch", "wheel_slip", "velocity", "gyro",
                                          "joint_velocities"]  # fmt: skip
    timestep = env.step(np.array([0.0, 1.0], dtype=np.float32))
    named = env.physics.named.data
    assert np.array_equal(timestep.observation["gyro"], named.sensordata[C.SENSORS["gyro"]])
    assert np.array_equal(timestep.observation["velocity"], named.sensordata[C.SENSORS["velocimeter"]])
    assert timestep.observation["joint_velocities"].shape == (10,)
    assert timestep.observation["velocity"][0] > 0.1  # driving forward
    assert env.control_timestep() == pytest.approx(0.1)


@pytest.mark.parametrize("preset", PRESETS)
def test_rewards_terminations_and_observations_equal_the_gymnasium_envs(preset):
    dm, gym = load(preset, random=7), OffroadNavEnv(terrain=preset)
    timestep, (obs, _) = dm.reset(), gym.reset(seed=7)
    ends = 0
    for action in np.random.default_rng(0).uniform(-1.0, 1.0, (300, 2)).astype(np.float32):
        timestep = dm.step(action)
        obs, reward, terminated, truncated, info = gym.step(action)
        assert timestep.reward == reward
        assert timestep.last() == (terminated or truncated)
        for name, value in timestep.observation.items():
            if name in gym.observation_structure:
                assert np.array_equal(value, obs[gym.observation_structure[name]]), name
        if timestep.last():
            ends += 1
            assert timestep.discount == (0.0 if terminated else 1.0)
            assert dm.task.last_info["is_success"] == info["is_success"]
            obs, _ = gym.reset()
            assert dm.step(action).first()
    assert ends >= 1


def test_truncation_keeps_the_discount_and_termination_zeroes_it():
    env = load("grass", random=0, config=SHORT)
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(np.zeros(2, dtype=np.float32))
    assert timestep.discount == 1.0 and not env.task.last_info["is_success"]  # time limit
    assert env.step(np.zeros(2, dtype=np.float32)).step_type is dm_env.StepType.FIRST

    at_goal = load("grass", random=0, config=OffroadNavConfig(start_goal_pairs=((0.0, 0.0, 0.2, 0.0),)))
    at_goal.reset()
    timestep = at_goal.step(np.zeros(2, dtype=np.float32))
    assert timestep.last() and timestep.discount == 0.0 and at_goal.task.last_info["is_success"]


def test_a_non_finite_action_raises_like_the_gymnasium_env():
    env = load("grass", random=0)
    env.reset()
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([np.nan, 0.0], dtype=np.float32))


def test_a_diverged_reset_is_never_stepped():
    env = load("grass", random=0)
    gym_env = env.task.env
    place = gym_env.vehicle.place

    def broken(x, y, z, heading):  # MuJoCo resets this state inside mj_step (BADQVEL) while settling
        place(x, y, z, heading)
        gym_env.data.qvel[:] = 1e12

    gym_env.vehicle.place = broken
    env.reset()
    assert env.task.last_info["physics_diverged"]
    qpos, sim_time = env.physics.data.qpos.copy(), env.physics.data.time
    step = env.step(np.zeros(2))
    assert step.last() and env.task.last_info["physics_diverged"]
    assert np.array_equal(env.physics.data.qpos, qpos) and env.physics.data.time == sim_time
