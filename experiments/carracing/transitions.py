"""The car's context data: (speed, gyroscope) transitions on the road under a fixed random explorer.

Only steps with all four wheels on road tiles before and after count (on grass every task has the same grip,
0.6 of the limit), and not the step that ends an episode. The explorer is the same on every task, so a
source's prediction error on a target measures the difference in dynamics, not in behaviour.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np

import carol
from experiments.carracing.env import FEATURE_NAMES

#: Env steps the explorer holds each random action (0.2 s at 50 Hz).
HOLD_STEPS = 10
#: Probability that a held action brakes (otherwise brake 0).
BRAKE_PROBABILITY = 0.2
_OFF_ROAD = FEATURE_NAMES.index("off_road_wheels")


def explorer(seed: int) -> Callable[[np.ndarray], np.ndarray]:
    """A random policy of piecewise-constant actions held HOLD_STEPS steps: steer uniform in [-1, 1], gas
    uniform in [0, 1], brake uniform in [0, 1] with probability BRAKE_PROBABILITY (else 0)."""
    rng = np.random.default_rng(seed)
    held = {"action": np.zeros(3, np.float32), "left": 0}

    def act(obs: np.ndarray) -> np.ndarray:
        if held["left"] == 0:
            brake = rng.uniform(0, 1) if rng.uniform() < BRAKE_PROBABILITY else 0.0
            held["action"] = np.array([rng.uniform(-1, 1), rng.uniform(0, 1), brake], np.float32)
            held["left"] = HOLD_STEPS
        held["left"] -= 1
        return held["action"]

    return act


def on_road(obs: np.ndarray, next_obs: np.ndarray, terminated: bool) -> bool:
    """True for a step with every wheel on the road before and after, that did not end the episode."""
    return not terminated and obs[_OFF_ROAD] == 0 and next_obs[_OFF_ROAD] == 0


def collect_on_road(env: gym.Env, n_steps: int, *, seed: int = 0) -> carol.Transitions:
    """The on-road transitions of ``n_steps`` explorer steps on ``env`` (feature observation), seeded."""
    return carol.collect_transitions(env, n_steps, policy=explorer(seed), seed=seed, keep=on_road)
