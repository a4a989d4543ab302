import numpy as np
import pytest

from offroad_sim.driver import ScriptedDriver
from offroad_sim.env import OffroadNavEnv
from offroad_sim.episodes import run_episode, summarise, wilson_interval


@pytest.mark.parametrize("terrain", ["concrete", "grass"])
def test_scripted_driver_reaches_most_goals(terrain):
    env = OffroadNavEnv(terrain=terrain)
    driver = ScriptedDriver()
    summary = summarise(run_episode(env, driver.act, seed) for seed in range(10))
    assert summary["success_rate"] >= 0.8, summary


def test_driver_steers_toward_the_goal_and_noise_is_seeded():
    obs = np.zeros(18, dtype=np.float32)
    obs[16] = 0.25  # goal 45 degrees to the left
    assert ScriptedDriver().act(obs)[0] > 0
    obs[16] = -0.25
    assert ScriptedDriver().act(obs)[0] < 0
    a = [ScriptedDriver(noise_std=0.3, seed=1).act(obs) for _ in range(2)]
    np.testing.assert_array_equal(a[0], a[1])
    assert not np.array_equal(a[0], ScriptedDriver(noise_std=0.3, seed=2).act(obs))
    with pytest.raises(ValueError):
        ScriptedDriver(speed=2.0)


def test_wilson_interval_known_values():
    low, high = wilson_interval(8, 10)
    assert low == pytest.approx(0.4902, abs=1e-3) and high == pytest.approx(0.9433, abs=1e-3)
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0
