"""CarRacing with friction: gymnasium's CarRacing-v3 with every road tile's friction set to the task's mu.

Gymnasium's car scales each wheel's grip limit by the ``road_friction`` of the tiles under it (1.0 in
CarRacing-v3) and gives a wheel on grass 0.6 of the limit. Its ``Car.step`` takes the larger of the grass
and the tile value, which would clamp any road friction below 0.6 up to grass; here the car's step is the
same function with that clamp removed (a wheel on a tile gets exactly ``mu`` times the limit; a wheel on
grass keeps 0.6). The friction is never in the observation.

Two observations:

- ``"pixels"``: CarRacing-v3's own 96x96x3 top-down image (rendered every step, as in the paper);
- ``"features"``: a 12-vector read from the car and the track (`FEATURE_NAMES`), with the image rendering
  skipped, which makes a step about 20 times cheaper.

Episodes end as in CarRacing-v3 (lap finished, out of the playfield, 1000 steps) and also when every wheel
has been off the road for ``OFF_ROAD_STEPS`` consecutive steps (the paper's "terminates when it goes off
track"); that adds no penalty.
"""

from __future__ import annotations

import math
import types
from typing import Any, Literal

import numpy as np
from gymnasium import spaces
from gymnasium.error import DependencyNotInstalled
from gymnasium.wrappers import TimeLimit

try:
    from gymnasium.envs.box2d import car_dynamics
    from gymnasium.envs.box2d.car_racing import TRACK_WIDTH, CarRacing
except (DependencyNotInstalled, ImportError) as exc:  # Box2D missing
    raise ImportError('experiments.carracing.env needs Box2D: pip install "gymnasium[box2d]"') from exc

Observation = Literal["pixels", "features"]

#: CarRacing-v3's episode limit (env steps at 50 Hz).
EPISODE_STEPS = 1000
#: Consecutive steps with every wheel off the road that end an episode (0.2 s at 50 Hz).
OFF_ROAD_STEPS = 10
#: Look-ahead of the curvature features, in track points (one point is about 3.5 m of centre line).
LOOK_AHEAD = (3, 6, 10, 15)
#: The feature observation's entries, in order.
FEATURE_NAMES = (
    "speed",  # |v| of the hull, m/s (Box2D units)
    "forward_speed",  # v along the car's axis, m/s
    "side_speed",  # v across the car's axis (slip), m/s
    "gyroscope",  # the hull's angular velocity, rad/s
    "sin_heading_error",  # sin(car heading - track direction at the nearest centre-line point)
    "cos_heading_error",
    "offset",  # signed distance to the centre line, in half road widths
    *(f"curvature_{k}" for k in LOOK_AHEAD),  # track direction k points ahead minus here, rad
    "off_road_wheels",  # fraction of the four wheels on grass
)


def _tile_grip(grass_limit: float, tile_limit: float) -> float:
    """A wheel on a tile gets the tile's grip limit (Car.step's ``max`` at its grip line, without the clamp)."""
    return tile_limit


#: Car.step with the grass clamp of the road friction removed: the same code, its ``max`` (used only at the
#: grip line) bound to `_tile_grip`.
_car_step = types.FunctionType(
    car_dynamics.Car.step.__code__, {**vars(car_dynamics), "max": _tile_grip}, "step",
    car_dynamics.Car.step.__defaults__, car_dynamics.Car.step.__closure__,
)  # fmt: skip


def _wrap(angle: float) -> float:
    """``angle`` (rad) in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


class FrictionCarRacing(CarRacing):
    """CarRacing-v3 (continuous actions: steer, gas, brake) with road friction ``friction`` (> 0)."""

    def __init__(self, friction: float, observation: Observation = "features", render_mode: str | None = None):
        if not (math.isfinite(friction) and friction > 0):
            raise ValueError(f"friction must be a finite number > 0, got {friction}")
        if observation not in ("pixels", "features"):
            raise ValueError(f"observation must be 'pixels' or 'features', got {observation!r}")
        super().__init__(render_mode=render_mode, continuous=True)
        self.friction, self.observation = float(friction), observation
        if observation == "features":
            self.observation_space = spaces.Box(-np.inf, np.inf, (len(FEATURE_NAMES),), np.float32)
        self._off_road, self._nearest = 0, 0

    def _create_track(self) -> bool:
        done = super()._create_track()
        for tile in self.road or []:
            tile.road_friction = self.friction
        return done

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        obs, info = super().reset(seed=seed, options=options)
        self.car.step = types.MethodType(_car_step, self.car)  # type: ignore[union-attr]
        self._off_road, self._nearest = 0, 0
        self._centre = np.array([(x, y) for _, _, x, y in self.track])
        self._direction = np.array([beta for _, beta, _, _ in self.track])
        return (self.features() if self.observation == "features" else obs), info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = super().step(action)
        if action is None:  # reset's own first step
            return obs, reward, terminated, truncated, info
        self._off_road = self._off_road + 1 if self.wheels_off_road() == 4 else 0
        if self._off_road >= OFF_ROAD_STEPS and not terminated:
            terminated, info = True, {**info, "off_road": True}
        return (self.features() if self.observation == "features" else obs), reward, terminated, truncated, info

    def _render(self, mode: str) -> Any:
        if mode == "state_pixels" and self.observation == "features":
            return None  # the feature observation needs no image
        return super()._render(mode)

    def wheels_off_road(self) -> int:
        """How many of the four wheels touch no road tile."""
        return sum(1 for w in self.car.wheels if not w.tiles)  # type: ignore[union-attr]

    def speed_and_gyroscope(self) -> np.ndarray:
        """(speed m/s, yaw rate rad/s) of the hull: the transition models' state."""
        hull = self.car.hull  # type: ignore[union-attr]
        return np.array([np.hypot(*hull.linearVelocity), hull.angularVelocity], dtype=np.float32)

    def _nearest_point(self, position: np.ndarray) -> int:
        """Index of the centre-line point nearest ``position``."""
        self._nearest = int(np.argmin(np.sum((self._centre - position) ** 2, axis=1)))
        return self._nearest

    def features(self) -> np.ndarray:
        """The feature observation (`FEATURE_NAMES`) of the current state."""
        hull = self.car.hull  # type: ignore[union-attr]
        position, velocity = np.array(hull.position), np.array(hull.linearVelocity)
        forward = np.array(hull.GetWorldVector((0, 1)))
        i = self._nearest_point(position)
        beta = self._direction[i]
        error = _wrap(hull.angle - beta)
        normal = np.array([math.cos(beta), math.sin(beta)])
        offset = float(np.dot(position - self._centre[i], normal)) / TRACK_WIDTH
        n = len(self._direction)
        curvature = [_wrap(self._direction[(i + k) % n] - beta) for k in LOOK_AHEAD]
        side = forward[0] * velocity[1] - forward[1] * velocity[0]
        values = [np.hypot(*velocity), float(np.dot(forward, velocity)), side, hull.angularVelocity,
                  math.sin(error), math.cos(error), offset, *curvature, self.wheels_off_road() / 4]  # fmt: skip
        return np.asarray(values, dtype=np.float32)


def make_car_racing(
    friction: float,
    *,
    observation: Observation = "features",
    max_episode_steps: int = EPISODE_STEPS,
    render_mode: str | None = None,
) -> TimeLimit:
    """A :class:`FrictionCarRacing` task of road friction ``friction`` with CarRacing-v3's time limit."""
    if max_episode_steps < 1:
        raise ValueError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
    env = FrictionCarRacing(friction, observation=observation, render_mode=render_mode)
    return TimeLimit(env, max_episode_steps=max_episode_steps)
