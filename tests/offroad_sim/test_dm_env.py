"""The dm_env adapter, checked with dm_env's own EnvironmentTestMixin (skipped without dm_env)."""

import numpy as np
import pytest

dm_env = pytest.importorskip("dm_env")
test_utils = pytest.importorskip("dm_env.test_utils")
absltest = pytest.importorskip("absl.testing.absltest")

from offroad_sim.config import OffroadNavConfig  # noqa: E402
from offroad_sim.dm_env_adapter import OffroadNavDmEnv  # noqa: E402
from terrains import TerrainSpec  # noqa: E402

SMALL = TerrainSpec(kind="grass", size_x=6.0, size_y=6.0, seed=0)
"""A small fixed map so the mixin's many resets stay cheap."""


def make_env(**config) -> OffroadNavDmEnv:
    return OffroadNavDmEnv(
        seed=0, terrain=SMALL, config=OffroadNavConfig(time_limit=1.0, goal_distance=(1.5, 2.5), **config)
    )


class OffroadNavDmEnvTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self):
        return make_env()

    def make_action_sequence(self):
        for _ in range(25):  # 10 steps per episode: reaches LAST and the FIRST after it
            yield self.make_action()


def test_truncation_keeps_the_discount_and_termination_zeroes_it():
    env = make_env()
    env.reset()
    timestep = env.step(np.zeros(2, dtype=np.float32))
    while not timestep.last():
        timestep = env.step(np.zeros(2, dtype=np.float32))
    assert timestep.discount == 1.0 and not env.last_info["is_success"]  # time limit
    assert env.step(np.zeros(2, dtype=np.float32)).first()

    at_goal = make_env(start_goal_pairs=((0.0, 0.0, 0.2, 0.0),))  # the goal within its radius of the start
    at_goal.reset()
    timestep = at_goal.step(np.zeros(2, dtype=np.float32))
    assert timestep.last() and timestep.discount == 0.0 and at_goal.last_info["is_success"]


def test_seeded_adapters_agree():
    first, second = make_env().reset(), make_env().reset()
    assert np.array_equal(first.observation, second.observation)
    assert make_env().observation_spec().shape == (18,)
