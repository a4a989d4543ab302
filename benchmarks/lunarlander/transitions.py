"""The lander's context data: transitions in free flight, where gravity and wind act and nothing else does.

Transitions that touch the ground (a leg in contact before or after the step, or the step that ends the
episode by a crash or landing) are left out: their velocity jumps come from collisions, are nearly
unpredictable from (s, a), and are rare, so in a mean squared error they would swamp the gravity and wind
signal that tells the tasks apart (measured: with them in, the fitted models barely beat predicting no
change, and the own-task weight of the source tasks fell to 0.07-0.55 for three of the four DQN sources).
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np

import carol

#: Observation dims the transition models predict: x, y, vx, vy, angle, angular velocity (not the leg flags).
TRANSITION_TARGET_DIMS = (0, 1, 2, 3, 4, 5)
LEG_CONTACT_DIMS = (6, 7)


def collect_airborne(
    env: gym.Env, n_steps: int, *, policy: Callable[[np.ndarray], np.ndarray] | None = None, seed: int = 0
) -> carol.Transitions:
    """Step ``env`` for ``n_steps`` (uniform random actions if no ``policy``); keep the free-flight transitions.

    Kept: neither leg in contact in s nor in s', and the step did not end the episode. Seeded and deterministic.
    """
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    legs = list(LEG_CONTACT_DIMS)
    for _ in range(n_steps):
        action = env.action_space.sample() if policy is None else np.asarray(policy(obs))
        next_obs, _, terminated, truncated, _ = env.step(action)
        if not terminated and not obs[legs].any() and not next_obs[legs].any():
            rows.append((np.asarray(obs), np.asarray(action), np.asarray(next_obs)))
        obs = env.reset()[0] if (terminated or truncated) else next_obs
    if not rows:
        raise ValueError(f"no free-flight transitions in {n_steps} steps")
    obs_a, act_a, next_a = (np.stack(col) for col in zip(*rows, strict=True))
    return carol.Transitions(obs_a.astype(np.float32), act_a, next_a.astype(np.float32))
