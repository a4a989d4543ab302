"""CarRacing with friction: friction changes the dynamics, the task is seeded-deterministic, friction is hidden."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("Box2D")

from experiments.carracing.env import FEATURE_NAMES, FrictionCarRacing, make_car_racing  # noqa: E402

#: A fixed action sequence: full gas, then hard steering while accelerating (slides at low grip).
ACTIONS = [np.array([0.0, 1.0, 0.0], np.float32)] * 60 + [np.array([1.0, 1.0, 0.0], np.float32)] * 40


def traces(
    friction: float, seed: int = 3, observation: str = "features", steps: int = len(ACTIONS)
) -> tuple[np.ndarray, list]:
    """(speed, gyroscope) after each of the first ``steps`` actions of ACTIONS, and the observations, on a fresh
    task."""
    env = make_car_racing(friction, observation=observation)  # type: ignore[arg-type]
    env.reset(seed=seed)
    states, observations = [], []
    for action in ACTIONS[:steps]:
        obs, _, terminated, truncated, _ = env.step(action)
        states.append(env.unwrapped.speed_and_gyroscope())
        observations.append(obs)
        if terminated or truncated:
            break
    return np.array(states), observations


@pytest.mark.parametrize(("low", "high"), [(0.2, 0.5), (0.5, 1.0), (1.0, 2.0)])
def test_friction_changes_speed_and_yaw(low: float, high: float) -> None:
    a, _ = traces(low)
    b, _ = traces(high)
    n = min(len(a), len(b))
    assert not np.allclose(a[:n, 0], b[:n, 0], atol=1e-3)  # speed
    assert not np.allclose(a[:n, 1], b[:n, 1], atol=1e-3)  # yaw rate


def test_more_grip_accelerates_faster_from_standstill() -> None:
    # Under full gas the driven wheels spin; the force they pass to the road is capped by the grip limit.
    speeds = [traces(mu)[0][30, 0] for mu in (0.2, 0.5, 1.0)]
    assert speeds[0] < speeds[1] < speeds[2]


def test_road_friction_below_grass_is_not_clamped() -> None:
    env = FrictionCarRacing(0.2)
    env.reset(seed=0)
    assert all(tile.road_friction == 0.2 for tile in env.road)
    low, _ = traces(0.2)
    grass_level, _ = traces(0.6)
    assert not np.allclose(low[:30, 0], grass_level[:30, 0], atol=1e-3)


@pytest.mark.parametrize(("observation", "steps"), [("features", len(ACTIONS)), ("pixels", 25)])
def test_seeded_runs_are_identical(observation: str, steps: int) -> None:
    a, obs_a = traces(0.7, seed=5, observation=observation, steps=steps)
    b, obs_b = traces(0.7, seed=5, observation=observation, steps=steps)
    assert np.array_equal(a, b)
    assert all(np.array_equal(x, y) for x, y in zip(obs_a, obs_b, strict=True))


def test_the_observation_does_not_depend_on_friction_at_reset() -> None:
    for observation in ("features", "pixels"):
        first = [make_car_racing(mu, observation=observation).reset(seed=2)[0] for mu in (0.5, 2.0)]  # type: ignore[arg-type]
        assert np.array_equal(*first)


def test_feature_observation_shape_and_space() -> None:
    env = make_car_racing(1.0)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (len(FEATURE_NAMES),) == env.observation_space.shape
    assert np.all(np.isfinite(obs))
    assert obs[FEATURE_NAMES.index("cos_heading_error")] > 0.99  # the car starts along the track


def test_leaving_the_road_ends_the_episode() -> None:
    env = make_car_racing(1.0)
    env.reset(seed=0)
    info: dict = {}
    for _ in range(1000):  # full left lock and gas: the car leaves the road in a circle
        _, _, terminated, truncated, info = env.step(np.array([-1.0, 1.0, 0.0], np.float32))
        if terminated or truncated:
            break
    assert terminated and info.get("off_road")


@pytest.mark.parametrize("friction", [0.0, -1.0, math.nan, math.inf])
def test_bad_friction_is_refused(friction: float) -> None:
    with pytest.raises(ValueError, match="friction"):
        FrictionCarRacing(friction)


def test_friction_one_is_gymnasiums_own_car() -> None:
    # At mu >= 0.6 gymnasium's clamp does nothing, so the car with it removed must drive exactly as CarRacing-v3's.
    from gymnasium.envs.box2d.car_racing import CarRacing

    ours, _ = traces(1.0, seed=4, steps=60)
    plain = CarRacing(continuous=True)
    plain.reset(seed=4)
    theirs = []
    for action in ACTIONS[:60]:
        plain.step(action)
        hull = plain.car.hull
        theirs.append([np.hypot(*hull.linearVelocity), hull.angularVelocity])
    assert np.allclose(ours, np.array(theirs, dtype=np.float32), atol=1e-6)
