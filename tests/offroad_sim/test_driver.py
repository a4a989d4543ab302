import numpy as np
import pytest

from offroad_sim.driver import MANOEUVRES, ManoeuvreDriver, ScriptedDriver
from offroad_sim.env import OffroadNavEnv
from offroad_sim.episodes import run_episode, summarise, wilson_interval
from offroad_sim.observation import HEADING_ERROR, OBS_DIM


def test_friction_decides_whether_the_straight_line_is_passable():
    """The benchmark's premise in its simplest form: a driver that heads straight for the goal over the ridge
    reaches nearly every goal at concrete's friction (0.9) and clearly fewer at grass's (0.4), on the same
    geometries (the presets share the ridge kind and the reset seeds)."""
    driver = ScriptedDriver(speed=1.0)
    rates = {
        terrain: summarise(run_episode(OffroadNavEnv(terrain=terrain), driver.act, seed) for seed in range(16))[
            "success_rate"
        ]
        for terrain in ("concrete", "grass")
    }
    assert rates["concrete"] >= 0.8 and rates["grass"] <= rates["concrete"] - 0.2, rates


def test_driver_steers_toward_the_goal_and_noise_is_seeded():
    obs = np.zeros(OBS_DIM, dtype=np.float32)
    obs[HEADING_ERROR] = 0.25  # goal 45 degrees to the left
    assert ScriptedDriver().act(obs)[0] > 0
    obs[HEADING_ERROR] = -0.25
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


def test_manoeuvre_driver_runs_every_manoeuvre_seeded_and_in_range():
    obs = np.zeros(OBS_DIM, dtype=np.float32)
    driver = ManoeuvreDriver(steps=4, seed=3)
    actions, seen = [], set()
    for _ in range(400):
        actions.append(driver.act(obs))
        seen.add(driver.manoeuvre)
    actions = np.array(actions)
    assert seen == set(MANOEUVRES)
    assert actions.dtype == np.float32 and np.all(np.abs(actions) <= 1.0)
    assert actions[:, 1].min() <= -0.8 and actions[:, 1].max() >= 0.8  # launches brake and go full throttle
    assert np.abs(actions[:, 0]).max() >= 0.9  # steering steps reach full lock
    again = ManoeuvreDriver(steps=4, seed=3)
    np.testing.assert_array_equal(actions, [again.act(obs) for _ in range(400)])
    with pytest.raises(ValueError):
        ManoeuvreDriver(steps=1)
