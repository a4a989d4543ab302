"""The lander's context data: transitions in free flight, where gravity and wind act and nothing else does.

Transitions that touch the ground (the lander or a leg in contact with the moon before or after the step, read
from Box2D's contacts, or the step that ends the episode by a crash or landing) are left out: their velocity
jumps come from collisions, are nearly unpredictable from (s, a), and are rare, so in a mean squared error
they would swamp the gravity and wind signal that tells the tasks apart (measured: with them in, the fitted
models barely beat predicting no change, and the own-task weight of the source tasks fell to 0.07-0.55 for
three of the four DQN sources).
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np

import carol
from experiments.lunarlander.env import ConstantWindLunarLander

#: Observation dims the transition models predict: x, y, vx, vy, angle, angular velocity (not the leg flags).
TRANSITION_TARGET_DIMS = (0, 1, 2, 3, 4, 5)


def collect_airborne(
    env: gym.Env, n_steps: int, *, policy: Callable[[np.ndarray], np.ndarray] | None = None, seed: int = 0
) -> carol.Transitions:
    """The free-flight transitions of ``n_steps`` steps of ``policy`` (uniform random if None), seeded: those
    where neither the lander nor a leg touched the ground before or after the step (Box2D's contacts, see
    `ConstantWindLunarLander.touches_ground`) and the step did not end the episode. ``env`` wraps a
    `ConstantWindLunarLander`."""
    lander = env.unwrapped
    if not isinstance(lander, ConstantWindLunarLander):
        raise TypeError(f"collect_airborne needs a ConstantWindLunarLander, got {type(lander).__name__}")

    def free_flight(obs: np.ndarray, next_obs: np.ndarray, terminated: bool) -> bool:
        return not terminated and lander.last_step_in_free_flight

    return carol.collect_transitions(env, n_steps, policy=policy, seed=seed, keep=free_flight)
